// sweep(): the same trials, seeds and counts as `dcoupling sweep` (roa.csv) as numpy columns.
#include <pybind11/stl.h>

#include "common.hpp"
#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/io/scenario_sweep.hpp"
#include "dcoupling/studies/parallel.hpp"
#include "dcoupling/studies/sweep.hpp"

namespace dcoupling::python {
namespace {

std::vector<double> range_from(py::handle range, const char* name) {
  std::vector<double> parts;
  try {
    parts = range.cast<std::vector<double>>();
  } catch (const py::cast_error&) {
    throw py::value_error(std::string(name) + ": expected (from, to, step) numbers, got " +
                          std::string(py::repr(range)));
  }
  if (parts.size() != 3)
    throw py::value_error(std::string(name) + ": expected (from, to, step), got " +
                          std::to_string(parts.size()) + " numbers");
  try {
    return inclusive_range(parts[0], parts[1], parts[2]);
  } catch (const InvalidInput& e) {
    throw py::value_error(e.renamed(name).what());
  }
}

// vary: {key: (from, to, step)} (or a sequence of (key, (from, to, step))), in axis order.
std::vector<SweepKeyAxis> key_axes_from(py::handle vary) {
  std::vector<SweepKeyAxis> axes;
  if (vary.is_none()) return axes;
  const py::object items =
      py::isinstance<py::dict>(vary) ? vary.attr("items")() : py::reinterpret_borrow<py::object>(vary);
  for (py::handle item : items) {
    std::pair<std::string, std::vector<double>> entry;
    try {
      entry = item.cast<std::pair<std::string, std::vector<double>>>();
    } catch (const py::cast_error&) {
      throw py::value_error("vary: expected {key: (from, to, step)}, got " + std::string(py::repr(item)));
    }
    const auto& [key, range] = entry;
    if (range.size() != 3)
      throw py::value_error("vary['" + key + "']: expected (from, to, step), got " +
                            std::to_string(range.size()) + " numbers");
    try {
      axes.push_back(io::key_axis(key, range[0], range[1], range[2]));
    } catch (const InvalidInput& e) {
      throw py::value_error(e.renamed("vary['" + key + "']").what());
    }
  }
  return axes;
}

py::dict sweep(const io::Scenario& scenario, py::handle rotations, py::handle perturbations, py::handle vary,
               int trials, std::optional<int> threads, std::optional<std::uint64_t> seed) {
  SweepSpec spec;
  if (!rotations.is_none()) spec.rotations_deg = range_from(rotations, "rotations");
  if (!perturbations.is_none()) spec.perturbations = range_from(perturbations, "perturbations");
  spec.keys = key_axes_from(vary);
  if (spec.rotations_deg.empty() && spec.perturbations.empty() && spec.keys.empty())
    throw py::value_error("sweep: expected rotations, perturbations and/or vary, got none");
  if (!spec.keys.empty() && scenario.text.empty())
    throw py::value_error(
        "vary: expected a scenario read from a file or text (its YAML is read again per value)");
  if (trials < 1) throw py::value_error("trials: expected at least 1, got " + std::to_string(trials));
  if (threads && *threads < 1)
    throw py::value_error("threads: expected at least 1, got " + std::to_string(*threads));
  spec.trials = trials;
  spec.threads = threads ? *threads : hardware_threads();
  spec.seed = seed ? *seed : scenario.seed;
  const bool by_rotation = !spec.rotations_deg.empty(), by_perturbation = !spec.perturbations.empty();

  const std::vector<SweepCell> cells = run_interruptible([&](const std::atomic<bool>& cancel) {
    io::Scenario s = scenario;
    s.simulation.cancel = &cancel;  // a trial under way stops within one step
    const io::ScenarioSweep sw =
        spec.keys.empty() ? io::make_scenario_sweep(s, by_rotation, by_perturbation)
                          : io::make_scenario_sweep(s.text, s.source, spec, &cancel, io::KeySpelling::python);
    const TrialFunction trial = [&](const SweepPoint& p, std::uint64_t trial_seed) {
      if (cancel.load(std::memory_order_relaxed)) throw Cancelled();
      const TrialResult result = sw.trial(p, trial_seed);
      if (cancel.load(std::memory_order_relaxed)) throw Cancelled();  // its outcome is not a real one
      return result;
    };
    return run_sweep(spec, trial, sw.predicted);
  });

  const auto count = static_cast<py::ssize_t>(cells.size());
  py::array_t<double> rotation(count), perturbation(count), fraction(count);
  py::array_t<std::int64_t> trial_count(count), converged(count), diverged(count), undecided(count);
  py::array_t<bool> predicted(count);
  py::list verdicts;
  for (py::ssize_t i = 0; i < count; ++i) {
    const SweepCell& c = cells[static_cast<std::size_t>(i)];
    rotation.mutable_at(i) = c.point.rotation_deg;
    perturbation.mutable_at(i) = c.point.perturbation;
    trial_count.mutable_at(i) = c.trials;
    converged.mutable_at(i) = c.converged;
    diverged.mutable_at(i) = c.diverged;
    undecided.mutable_at(i) = c.undecided;
    fraction.mutable_at(i) = c.diverged_fraction();
    predicted.mutable_at(i) = c.predicted_stable;
    verdicts.append(std::string(to_string(c.prediction)));
  }
  // The columns of roa.csv, in its order.
  py::dict out;
  if (by_rotation) out["rotation_deg"] = rotation;
  for (std::size_t k = 0; k < spec.keys.size(); ++k) {  // roa.csv: the keys after rotations
    py::array_t<double> values(count);
    for (py::ssize_t i = 0; i < count; ++i)
      values.mutable_at(i) = cells[static_cast<std::size_t>(i)].point.key_value[k];
    out[py::str(spec.keys[k].key)] = values;
  }
  if (by_perturbation) out["perturbation"] = perturbation;
  out["trials"] = trial_count;
  out["converged"] = converged;
  out["diverged"] = diverged;
  out["undecided"] = undecided;
  out["diverged_fraction"] = fraction;
  out["predicted_stable"] = predicted;
  out["prediction"] = py::module_::import("numpy").attr("array")(verdicts);
  // A safety scenario's trials: roa.csv's deadlock and collision columns (io/roa_output.cpp).
  bool safety = false;
  for (const SweepCell& c : cells) safety = safety || c.safety_trials > 0;
  if (safety) {
    py::array_t<std::int64_t> deadlock_trials(count), collision_trials(count);
    py::array_t<double> deadlock_rate(count), collision_rate(count);
    for (py::ssize_t i = 0; i < count; ++i) {
      const SweepCell& c = cells[static_cast<std::size_t>(i)];
      deadlock_trials.mutable_at(i) = c.deadlock_trials;
      deadlock_rate.mutable_at(i) = c.deadlock_rate();
      collision_trials.mutable_at(i) = c.collision_trials;
      collision_rate.mutable_at(i) = c.collision_rate();
    }
    out["deadlock_trials"] = deadlock_trials;
    out["deadlock_rate"] = deadlock_rate;
    out["collision_trials"] = collision_trials;
    out["collision_rate"] = collision_rate;
  }
  return out;
}

}  // namespace

void init_sweep(py::module_& m) {
  m.def("_sweep", &sweep, py::arg("scenario"), py::arg("rotations") = py::none(),
        py::arg("perturbations") = py::none(), py::arg("vary") = py::none(), py::arg("trials") = 100,
        py::arg("threads") = py::none(), py::arg("seed") = py::none());
}

}  // namespace dcoupling::python
