// Estimator (eq:distance-coupled_position, closed form x = W d^2 + c) and Kabsch alignment.
#include <pybind11/stl.h>

#include <memory>

#include "common.hpp"
#include "dcoupling/estimation/distance_coupled_estimator.hpp"
#include "dcoupling/geometry/kabsch.hpp"
#include "dcoupling/scenario/detail/summary_json.hpp"

namespace dcoupling::python {

/// "all", "reference", {"reference": k} or a list of (i, j) pairs -> PairSet.
PairSet pairs_from(py::handle pairs, int count, const char* member) {
  if (py::isinstance<py::str>(pairs)) {
    const std::string kind = pairs.cast<std::string>();
    if (kind == "all") return PairSet::all_pairs();
    if (kind == "reference") return PairSet::reference_to(0);
    throw py::value_error(
        "pairs: expected 'all', 'reference', {'reference': k} or a list of (i, j) pairs, got '" + kind + "'");
  }
  const std::string in_range =
      "an " + std::string(member) + " index in [0, " + std::to_string(count - 1) + "]";
  auto index = [&](py::handle v, const std::string& where) {
    if (!py::isinstance<py::int_>(v) && !py::hasattr(v, "__index__"))
      throw py::value_error("pairs" + where + ": expected " + in_range + ", got " + std::string(py::repr(v)));
    const long k = py::int_(py::reinterpret_borrow<py::object>(v)).cast<long>();
    if (k < 0 || k >= count)
      throw py::value_error("pairs" + where + ": expected " + in_range + ", got " + std::to_string(k));
    return static_cast<int>(k);
  };
  if (py::isinstance<py::dict>(pairs)) {
    const py::dict d = py::reinterpret_borrow<py::dict>(pairs);
    if (d.size() != 1 || !d.contains("reference"))
      throw py::value_error("pairs: expected {'reference': k}, got " + std::string(py::repr(pairs)));
    return PairSet::reference_to(index(d["reference"], "['reference']"));
  }
  std::vector<std::pair<int, int>> list;
  std::size_t r = 0;
  for (py::handle item : pairs) {
    const std::string where = "[" + std::to_string(r++) + "]";
    const py::sequence ij = py::reinterpret_borrow<py::sequence>(item);
    if (!py::isinstance<py::sequence>(item) || ij.size() != 2)
      throw py::value_error("pairs" + where + ": expected a pair (i, j) of " + member + " indices, got " +
                            std::string(py::repr(item)));
    list.emplace_back(index(ij[0], where), index(ij[1], where));
  }
  if (list.empty())
    throw py::value_error("pairs: expected a non-empty list of (i, j) pairs, got an empty one");
  return PairSet::from_list(std::move(list));
}

namespace {

constexpr py::ssize_t kRowsPerPoll = 1 << 16;  // rows between two looks at the cancel flag

/// x_k = W d_k^2 + c for rows k in [begin, end) of d (k x p, C order) into out (k x n).
void estimate_rows(const DistanceCoupledEstimator& est, const double* d, double* out, py::ssize_t begin,
                   py::ssize_t end) {
  const int p = est.anchor_count(), n = est.dimension();
  for (py::ssize_t k = begin; k < end; ++k)
    est.estimate(Eigen::Map<const Eigen::VectorXd>(d + k * p, p),
                 Eigen::Map<Eigen::VectorXd>(out + k * n, n));
}

py::array_t<double> estimate(const DistanceCoupledEstimator& est, py::handle distances) {
  const int p = est.anchor_count(), n = est.dimension();
  const DoubleArray d = DoubleArray::ensure(distances);
  if (!d || (d.ndim() != 1 && d.ndim() != 2) || d.shape(d.ndim() - 1) != p) {
    if (!d) PyErr_Clear();
    throw py::value_error("distances: expected an array of shape (" + std::to_string(p) + ",) or (k, " +
                          std::to_string(p) + "), got " +
                          (d ? "shape " + shape_text(d) : std::string("no numbers")));
  }
  if (d.ndim() == 1) {
    py::array_t<double> out(n);
    estimate_rows(est, d.data(), out.mutable_data(), 0, 1);
    return out;
  }
  const py::ssize_t k = d.shape(0);
  py::array_t<double> out({k, static_cast<py::ssize_t>(n)});
  const double* in = d.data();
  double* x = out.mutable_data();
  if (k <= kRowsPerPoll) {
    py::gil_scoped_release release;
    estimate_rows(est, in, x, 0, k);
    return out;
  }
  run_interruptible([&](const std::atomic<bool>& cancel) {
    for (py::ssize_t begin = 0; begin < k; begin += kRowsPerPoll) {
      if (cancel.load(std::memory_order_relaxed)) throw Cancelled();
      estimate_rows(est, in, x, begin, std::min(k, begin + kRowsPerPoll));
    }
  });
  return out;
}

void bind_estimator(py::module_& m) {
  py::class_<DistanceCoupledEstimator, std::shared_ptr<DistanceCoupledEstimator>>(m, "Estimator", R"(
Distance-coupled position estimate (eq:distance-coupled_position) from ranges to anchors.

The least-squares solution of the pairwise-differenced range equations, stored in closed
form x = W d^2 + c, so one estimate costs O(p n).

Parameters
----------
anchors : (p, n) array, p >= n + 1, not affinely dependent (length units)
pairs : "all" (default, the paper's choice), "reference" (anchor 0 against the others),
    {"reference": k}, or a list of (i, j) anchor pairs.
max_condition_number : anchors are refused (ValueError) when cond(A^T A) exceeds it.

Attributes
----------
weights : (n, p) W, offset : (n,) c, condition_number : cond(A^T A) in the 2-norm,
anchors : (p, n), dimension, anchor_count, pairs, pair_list (the expanded (i, j) list).
)")
      .def(py::init([](py::handle anchors, py::handle pairs, double max_condition_number) {
             Eigen::MatrixXd a = points_from(anchors, "anchors", -1, 2);
             const int p = static_cast<int>(a.cols());
             EstimatorOptions options;
             options.max_condition_number = max_condition_number;
             return std::make_shared<DistanceCoupledEstimator>(std::move(a), pairs_from(pairs, p, "anchor"),
                                                               options);
           }),
           py::arg("anchors"), py::arg("pairs") = "all", py::arg("max_condition_number") = 1e12)
      .def("estimate", &estimate, py::arg("distances"), R"(
Positions from ranges: (p,) -> (n,), or a batch (k, p) -> (k, n), one row per epoch.

distances are read in place when they are a C-contiguous float64 array (otherwise
converted once); the result is a new array. Batches run without the GIL; beyond 65536
rows they stop on Ctrl-C (KeyboardInterrupt).
)")
      .def_property_readonly(
          "weights",
          [](const DistanceCoupledEstimator& e) { return matrix_to(e.squared_distance_weights()); })
      .def_property_readonly("offset",
                             [](const DistanceCoupledEstimator& e) { return vector_to(e.offset()); })
      .def_property_readonly("condition_number", &DistanceCoupledEstimator::gram_condition_number)
      .def_property_readonly("anchors",
                             [](const DistanceCoupledEstimator& e) { return rows_of(e.anchors()); })
      .def_property_readonly("dimension", &DistanceCoupledEstimator::dimension)
      .def_property_readonly("anchor_count", &DistanceCoupledEstimator::anchor_count)
      .def_property_readonly("pairs",
                             [](const DistanceCoupledEstimator& e) {
                               return json_value_to_python(scenario::pair_set_json(e.pair_set()));
                             })
      .def_property_readonly("pair_list", &DistanceCoupledEstimator::pairs)
      .def("matrix_A", [](const DistanceCoupledEstimator& e) { return matrix_to(e.matrix_A()); })
      .def("vector_b", [](const DistanceCoupledEstimator& e) { return vector_to(e.vector_b()); })
      .def("matrix_K", [](const DistanceCoupledEstimator& e) { return matrix_to(e.matrix_K()); })
      .def("__repr__", [](const DistanceCoupledEstimator& e) {
        return "Estimator(" + std::to_string(e.anchor_count()) + " anchors in " +
               std::to_string(e.dimension()) + "-D, pairs " + e.pair_set().describe() + ")";
      });
}

void bind_kabsch(py::module_& m) {
  m.def(
      "kabsch",
      [](py::handle points, py::handle reference) {
        const Eigen::MatrixXd q = points_from(reference, "reference");
        const Eigen::MatrixXd p = points_from(points, "points", static_cast<int>(q.rows()));
        if (p.cols() != q.cols())
          throw py::value_error("points: expected an array of shape (" + std::to_string(q.cols()) + ", " +
                                std::to_string(q.rows()) + ") like reference, got shape (" +
                                std::to_string(p.cols()) + ", " + std::to_string(p.rows()) + ")");
        if (q.cols() < q.rows())
          throw py::value_error("reference: expected at least n = " + std::to_string(q.rows()) +
                                " points (fewer leave the rotation undetermined), got " +
                                std::to_string(q.cols()));
        KabschAligner aligner(static_cast<int>(q.rows()), static_cast<int>(q.cols()));
        const double W = aligner.formation_error(p, q);
        return py::make_tuple(matrix_to(aligner.rotation()), vector_to(aligner.translation()), W);
      },
      py::arg("points"), py::arg("reference"), R"(
Kabsch: the proper rigid motion that best superposes `points` onto `reference`.

Parameters
----------
points, reference : (m, n) arrays, row k of one paired with row k of the other, m >= n.

Returns
-------
(R, t, W) : R (n, n) with det(R) = +1 (never a reflection), t (n,), minimising
sum_k |R p_k + t - q_k|^2, i.e. points @ R.T + t ~ reference; and W = sum_k |R p_k + t - q_k|,
the formation error (eq:formation_error).
)");
}

}  // namespace

void init_estimation(py::module_& m) {
  bind_estimator(m);
  bind_kabsch(m);
}

}  // namespace dcoupling::python
