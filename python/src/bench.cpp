// dcoupling._core._bench: the C++ side of bench/python/bench_python.py, timed in this
// process with the same build so the ratios compare the bindings' overhead alone.
#include <chrono>

#include "common.hpp"
#include "dcoupling/estimation/distance_coupled_estimator.hpp"
#include "dcoupling/scenario/scenario.hpp"

namespace dcoupling::python {
namespace {

// The recorder simulate() uses (simulate.cpp), repeated here so the C++ time includes the
// same per-sample copies.
class Recorder final : public FormationObserver {
 public:
  void on_sample(double time, const Eigen::MatrixXd& X, const Eigen::MatrixXd* estimate, double w) override {
    t.push_back(time);
    W.push_back(w);
    positions.insert(positions.end(), X.data(), X.data() + X.size());
    if (estimate) estimates.insert(estimates.end(), estimate->data(), estimate->data() + estimate->size());
  }
  std::vector<double> t, W, positions, estimates;
};

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// Seconds per run of prepare + start + simulate_formation (recording, or not).
double formation_core_seconds(const scenario::Scenario& s, bool record, int repeats) {
  py::gil_scoped_release release;
  const auto start = std::chrono::steady_clock::now();
  for (int i = 0; i < repeats; ++i) {
    const FormationProblem problem = prepare_formation(s.formation());
    const Eigen::MatrixXd x0 = formation_start(s.formation(), s.seed);
    Recorder recorder;
    const std::size_t samples =
        static_cast<std::size_t>(s.simulation.step_count() / s.simulation.record_every) + 2;
    const std::size_t block = static_cast<std::size_t>(x0.size());
    recorder.t.reserve(samples), recorder.W.reserve(samples);
    recorder.positions.reserve(samples * block), recorder.estimates.reserve(samples * block);
    const FormationResult r =
        simulate_formation(problem, x0, s.simulation, s.seed, record ? &recorder : nullptr);
    if (r.steps < 0) throw std::logic_error("unreachable");
  }
  return seconds_since(start) / repeats;
}

// Seconds per row of the estimate loop over a (k, p) batch, as Estimator.estimate runs it.
double estimate_core_seconds_per_row(const DistanceCoupledEstimator& est, const DoubleArray& d, int repeats) {
  const py::ssize_t k = d.shape(0);
  const int p = est.anchor_count(), n = est.dimension();
  std::vector<double> out(static_cast<std::size_t>(k) * static_cast<std::size_t>(n));
  py::gil_scoped_release release;
  const auto start = std::chrono::steady_clock::now();
  for (int r = 0; r < repeats; ++r)
    for (py::ssize_t i = 0; i < k; ++i)
      est.estimate(Eigen::Map<const Eigen::VectorXd>(d.data() + i * p, p),
                   Eigen::Map<Eigen::VectorXd>(out.data() + i * n, n));
  return seconds_since(start) / repeats / static_cast<double>(k);
}

}  // namespace

void init_bench(py::module_& m) {
  auto b = m.def_submodule("_bench", "C++ timings for bench/python (not part of the API)");
  b.def("formation_core_seconds", &formation_core_seconds, py::arg("scenario"), py::arg("record"),
        py::arg("repeats"));
  b.def(
      "estimate_core_seconds_per_row",
      [](const DistanceCoupledEstimator& est, py::handle distances, int repeats) {
        const DoubleArray d = as_array(distances, "distances", 2, "(k, p)");
        if (d.shape(1) != est.anchor_count())
          throw py::value_error("distances: expected (k, p) for the estimator's p");
        return estimate_core_seconds_per_row(est, d, repeats);
      },
      py::arg("estimator"), py::arg("distances"), py::arg("repeats"));
}

}  // namespace dcoupling::python
