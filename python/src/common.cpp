#include "common.hpp"

#include <unistd.h>

#include <deque>

namespace dcoupling::python {

std::string shape_text(const py::array& array) {
  std::string s = "(";
  for (py::ssize_t i = 0; i < array.ndim(); ++i) s += (i ? ", " : "") + std::to_string(array.shape(i));
  return s + (array.ndim() == 1 ? ",)" : ")");
}

DoubleArray as_array(py::handle obj, const char* name, int ndim, const std::string& expected) {
  if (obj.is_none())
    throw py::value_error(std::string(name) + ": expected an array of shape " + expected + ", got None");
  DoubleArray a;
  try {
    a = DoubleArray::ensure(obj);
  } catch (const py::error_already_set&) {
  }
  if (!a) {
    PyErr_Clear();
    throw py::value_error(std::string(name) + ": expected numbers in an array of shape " + expected +
                          ", got " + std::string(py::str(py::type::of(obj).attr("__name__"))) +
                          " that is not numeric");
  }
  if (a.ndim() != ndim)
    throw py::value_error(std::string(name) + ": expected an array of shape " + expected + ", got shape " +
                          shape_text(a));
  return a;
}

Eigen::MatrixXd points_from(py::handle obj, const char* name, int dimension, int min_count) {
  const std::string expected = std::string("(") +
                               (min_count > 1 ? "count >= " + std::to_string(min_count) : "count") + ", " +
                               (dimension < 0 ? "n" : std::to_string(dimension)) + ")";
  const DoubleArray a = as_array(obj, name, 2, expected);
  if ((dimension >= 0 && a.shape(1) != dimension) || a.shape(0) < min_count || a.shape(1) < 1)
    throw py::value_error(std::string(name) + ": expected an array of shape " + expected + ", got shape " +
                          shape_text(a));
  // C-order (count, n) is the column-major n x count the library uses.
  return Eigen::Map<const Eigen::MatrixXd>(a.data(), a.shape(1), a.shape(0));
}

Eigen::VectorXd vector_from(py::handle obj, const char* name, int size) {
  const std::string expected = size < 0 ? "(n,)" : "(" + std::to_string(size) + ",)";
  const DoubleArray a = as_array(obj, name, 1, expected);
  if (size >= 0 && a.shape(0) != size)
    throw py::value_error(std::string(name) + ": expected an array of shape " + expected + ", got shape " +
                          shape_text(a));
  return Eigen::Map<const Eigen::VectorXd>(a.data(), a.shape(0));
}

Eigen::MatrixXd matrix_from(py::handle obj, const char* name, int rows, int cols) {
  const std::string expected = "(" + std::to_string(rows) + ", " + std::to_string(cols) + ")";
  const DoubleArray a = as_array(obj, name, 2, expected);
  if (a.shape(0) != rows || a.shape(1) != cols)
    throw py::value_error(std::string(name) + ": expected an array of shape " + expected + ", got shape " +
                          shape_text(a));
  return Eigen::Map<const Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(a.data(),
                                                                                                  rows, cols);
}

py::array_t<double> rows_of(const Eigen::MatrixXd& columns) {
  py::array_t<double> out({columns.cols(), columns.rows()});
  Eigen::Map<Eigen::MatrixXd>(out.mutable_data(), columns.rows(), columns.cols()) = columns;
  return out;
}

py::array_t<double> vector_to(const Eigen::VectorXd& v) {
  py::array_t<double> out(v.size());
  std::copy(v.data(), v.data() + v.size(), out.mutable_data());
  return out;
}

py::array_t<double> matrix_to(const Eigen::MatrixXd& m) {
  py::array_t<double> out({m.rows(), m.cols()});
  Eigen::Map<Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor>>(out.mutable_data(),
                                                                                     m.rows(), m.cols()) = m;
  return out;
}

py::object json_to_python(const nlohmann::json& j) {
  return py::module_::import("json").attr("loads")(j.dump());
}

py::object json_value_to_python(const nlohmann::json& value) {
  const auto rows_where = [&value](auto entry_is) {
    if (!value.is_array() || value.empty()) return false;
    for (const auto& row : value) {
      if (!row.is_array() || row.empty() || row.size() != value.front().size()) return false;
      for (const auto& entry : row)
        if (!entry_is(entry)) return false;
    }
    return true;
  };
  if (rows_where([](const nlohmann::json& e) { return e.is_number_float(); })) {
    Eigen::MatrixXd m(value.size(), value.front().size());
    for (Eigen::Index r = 0; r < m.rows(); ++r)
      for (Eigen::Index c = 0; c < m.cols(); ++c) m(r, c) = value[r][c].get<double>();
    return matrix_to(m);
  }
  if (rows_where([](const nlohmann::json& e) { return e.is_number_integer(); })) {
    py::list rows;
    for (const auto& row : value) {
      py::tuple t(row.size());
      for (std::size_t k = 0; k < row.size(); ++k) t[k] = row[k].get<std::int64_t>();
      rows.append(std::move(t));
    }
    return rows;
  }
  return json_to_python(value);
}

namespace {

struct Job {
  const std::function<void()>* run;
  std::mutex* mutex;
  std::condition_variable* finished;
  bool* done;
};

// Never destroyed: the thread outlives every caller and is killed with the process.
struct Worker {
  std::mutex mutex;
  std::condition_variable wake;
  std::deque<Job> jobs;
  pid_t owner = 0;  // the process that started the thread (a forked child has none)
  bool busy = false;

  void loop() {
    for (;;) {
      Job job;
      {
        std::unique_lock lock(mutex);
        wake.wait(lock, [&] { return !jobs.empty(); });
        job = jobs.front();
        jobs.pop_front();
      }
      run(job);
      std::lock_guard lock(mutex);
      busy = false;
    }
  }
  static void run(const Job& job) {
    (*job.run)();  // never throws: run_interruptible's job catches everything
    std::lock_guard lock(*job.mutex);
    *job.done = true;
    job.finished->notify_one();
  }
};

Worker* worker = nullptr;

}  // namespace

void run_on_worker(const std::function<void()>& job, std::mutex& mutex, std::condition_variable& finished,
                   bool& done) {
  static std::mutex start_mutex;
  {
    std::lock_guard lock(start_mutex);
    if (!worker || worker->owner != ::getpid()) {
      worker = new Worker;  // a forked child's old one (if any) is left behind: its thread did not fork
      worker->owner = ::getpid();
      std::thread([w = worker] { w->loop(); }).detach();
    }
  }
  const Job j{&job, &mutex, &finished, &done};
  std::lock_guard lock(worker->mutex);
  if (worker->busy) {  // another Python thread's call is running: this one gets its own thread
    std::thread([j] { Worker::run(j); }).detach();
    return;
  }
  worker->busy = true;
  worker->jobs.push_back(j);
  worker->wake.notify_one();
}

}  // namespace dcoupling::python
