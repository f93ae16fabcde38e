#pragma once
// Shared by the binding files: numpy <-> Eigen conversions (points as rows in numpy, as
// columns in the library) and running long calls without the GIL, interruptible by Ctrl-C.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <Eigen/Core>
#include <atomic>
#include <chrono>
#include <condition_variable>
#include <exception>
#include <functional>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <thread>
#include <type_traits>
#include <utility>
#include <vector>

namespace dcoupling::python {

namespace py = pybind11;

/// C-contiguous float64 view of any array-like: no copy when it already is one.
using DoubleArray = py::array_t<double, py::array::c_style | py::array::forcecast>;

std::string shape_text(const py::array& array);

/// `obj` as a float64 array of `ndim` dimensions; ValueError naming `name`, the expected
/// and the given shape otherwise. `expected` is the shape in words, e.g. "(p, n)".
DoubleArray as_array(py::handle obj, const char* name, int ndim, const std::string& expected);

/// Rows-as-points (count, n) -> the library's n x count (one point per column), copied.
/// dimension < 0: any n. min_count: at least this many rows.
Eigen::MatrixXd points_from(py::handle obj, const char* name, int dimension = -1, int min_count = 1);
Eigen::VectorXd vector_from(py::handle obj, const char* name, int size = -1);
Eigen::MatrixXd matrix_from(py::handle obj, const char* name, int rows, int cols);

/// The library's n x count columns -> a (count, n) array (a copy).
py::array_t<double> rows_of(const Eigen::MatrixXd& columns);
py::array_t<double> vector_to(const Eigen::VectorXd& v);
py::array_t<double> matrix_to(const Eigen::MatrixXd& m);
/// A JSON value (a summary, a prediction) as Python's json module reads it.
py::object json_to_python(const nlohmann::json& j);
/// A scenario's value (a controller key, a pair set) in Python: rows of floating-point numbers
/// (a gain matrix) as a 2-D array, rows of integers (pairs, edges) as a list of tuples,
/// anything else as json_to_python.
py::object json_value_to_python(const nlohmann::json& value);

/// A numpy array owning `data` (moved, no copy) with a C-order `shape`.
template <class T>
py::array_t<T> adopt(std::vector<T>&& data, std::vector<py::ssize_t> shape) {
  if (data.capacity() > 2 * data.size() + 64) data.shrink_to_fit();
  auto* owned = new std::vector<T>(std::move(data));
  py::capsule owner(owned, [](void* p) { delete static_cast<std::vector<T>*>(p); });
  return py::array_t<T>(std::move(shape), owned->data(), owner);
}

/// Thrown by work that noticed the cancel flag; never escapes run_interruptible.
struct Cancelled : std::exception {
  const char* what() const noexcept override { return "cancelled"; }
};

/// Runs `job` on a long-lived worker thread (started on first use, again after a fork) and
/// sets `done` under `mutex` with `finished` notified when it returns. Used by run_interruptible: starting a
/// thread per call would cost a few percent of a millisecond-long simulation.
void run_on_worker(const std::function<void()>& job, std::mutex& mutex, std::condition_variable& finished,
                   bool& done);

/// Runs work(cancel) on the worker thread with the GIL released. The calling thread wakes
/// every 50 ms, takes the GIL and runs Python's signal handlers: when one raises (Ctrl-C:
/// KeyboardInterrupt) it sets `cancel`, waits for the work to notice it (the simulators poll
/// it every step) and re-raises. Exceptions of the work are rethrown here. A call made while
/// the worker is busy with another Python thread's call gets a thread of its own.
template <class Work>
auto run_interruptible(Work&& work) -> std::invoke_result_t<Work&, const std::atomic<bool>&> {
  using Result = std::invoke_result_t<Work&, const std::atomic<bool>&>;
  std::atomic<bool> cancel{false};
  std::exception_ptr error;
  std::optional<std::conditional_t<std::is_void_v<Result>, bool, Result>> result;
  std::mutex mutex;
  std::condition_variable finished;
  bool done = false, interrupted = false;
  {
    py::gil_scoped_release release;
    const std::function<void()> job = [&] {
      try {
        if constexpr (std::is_void_v<Result>) {
          work(cancel);
          result.emplace(true);
        } else {
          result.emplace(work(cancel));
        }
      } catch (...) {
        error = std::current_exception();
      }
    };
    run_on_worker(job, mutex, finished, done);  // `job` outlives the run: we wait for `done` below
    std::unique_lock lock(mutex);
    while (!finished.wait_for(lock, std::chrono::milliseconds(50), [&] { return done; })) {
      if (interrupted) continue;
      lock.unlock();
      {
        py::gil_scoped_acquire acquire;
        // On failure the exception stays set in this thread's state until rethrown below.
        interrupted = PyErr_CheckSignals() != 0;
      }
      if (interrupted) cancel = true;
      lock.lock();
    }
  }
  if (interrupted) throw py::error_already_set();
  if (error) std::rethrow_exception(error);
  if constexpr (!std::is_void_v<Result>) return std::move(*result);
}

void init_estimation(py::module_& m);
void init_scenario(py::module_& m);
void init_simulate(py::module_& m);
void init_sweep(py::module_& m);
void init_localization(py::module_& m);
void init_survey(py::module_& m);
void init_bench(py::module_& m);
void init_live(py::module_& m);

}  // namespace dcoupling::python
