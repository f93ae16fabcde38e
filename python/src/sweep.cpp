// sweep(): the same trials, seeds and counts as `dcoupling sweep` (roa.csv) as numpy columns.
#include <pybind11/stl.h>

#include "common.hpp"
#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/scenario/scenario_sweep.hpp"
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
      axes.push_back(scenario::key_axis(key, range[0], range[1], range[2]));
    } catch (const InvalidInput& e) {
      throw py::value_error(e.renamed("vary['" + key + "']").what());
    }
  }
  return axes;
}

// The grid and trial settings from the Python arguments, checked as `dcoupling sweep` checks its flags.
SweepSpec sweep_spec(const scenario::Scenario& scenario, py::handle rotations, py::handle perturbations,
                     py::handle vary, int trials, std::optional<int> threads,
                     std::optional<std::uint64_t> seed) {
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
  return spec;
}

// One numpy column of the cells: value(cell) for each.
template <class T, class Value>
py::array_t<T> cell_column(const std::vector<SweepCell>& cells, const Value& value) {
  const auto count = static_cast<py::ssize_t>(cells.size());
  py::array_t<T> column(count);
  for (py::ssize_t i = 0; i < count; ++i) column.mutable_at(i) = value(cells[static_cast<std::size_t>(i)]);
  return column;
}

// The columns of roa.csv, in its order, as numpy arrays.
py::dict roa_columns(const SweepSpec& spec, const std::vector<SweepCell>& cells) {
  py::dict out;
  if (!spec.rotations_deg.empty())
    out["rotation_deg"] = cell_column<double>(cells, [](const SweepCell& c) { return c.point.rotation_deg; });
  for (std::size_t k = 0; k < spec.keys.size(); ++k)  // roa.csv: the keys after rotations
    out[py::str(spec.keys[k].key)] =
        cell_column<double>(cells, [k](const SweepCell& c) { return c.point.key_value[k]; });
  if (!spec.perturbations.empty())
    out["perturbation"] = cell_column<double>(cells, [](const SweepCell& c) { return c.point.perturbation; });
  out["trials"] = cell_column<std::int64_t>(cells, [](const SweepCell& c) { return c.trials; });
  out["converged"] = cell_column<std::int64_t>(cells, [](const SweepCell& c) { return c.converged; });
  out["diverged"] = cell_column<std::int64_t>(cells, [](const SweepCell& c) { return c.diverged; });
  out["undecided"] = cell_column<std::int64_t>(cells, [](const SweepCell& c) { return c.undecided; });
  out["diverged_fraction"] =
      cell_column<double>(cells, [](const SweepCell& c) { return c.diverged_fraction(); });
  out["predicted_stable"] = cell_column<bool>(cells, [](const SweepCell& c) { return c.predicted_stable; });
  py::list verdicts;
  for (const SweepCell& c : cells) verdicts.append(std::string(to_string(c.prediction)));
  out["prediction"] = py::module_::import("numpy").attr("array")(verdicts);
  // A safety scenario's trials: roa.csv's deadlock and collision columns (io/roa_output.cpp).
  bool safety = false;
  for (const SweepCell& c : cells) safety = safety || c.safety_trials > 0;
  if (safety) {
    out["deadlock_trials"] =
        cell_column<std::int64_t>(cells, [](const SweepCell& c) { return c.deadlock_trials; });
    out["deadlock_rate"] = cell_column<double>(cells, [](const SweepCell& c) { return c.deadlock_rate(); });
    out["collision_trials"] =
        cell_column<std::int64_t>(cells, [](const SweepCell& c) { return c.collision_trials; });
    out["collision_rate"] = cell_column<double>(cells, [](const SweepCell& c) { return c.collision_rate(); });
  }
  return out;
}

py::dict sweep(const scenario::Scenario& scenario, py::handle rotations, py::handle perturbations,
               py::handle vary, int trials, std::optional<int> threads, std::optional<std::uint64_t> seed) {
  const SweepSpec spec = sweep_spec(scenario, rotations, perturbations, vary, trials, threads, seed);
  const bool by_rotation = !spec.rotations_deg.empty(), by_perturbation = !spec.perturbations.empty();
  const std::vector<SweepCell> cells = run_interruptible([&](const std::atomic<bool>& cancel) {
    scenario::Scenario s = scenario;
    s.simulation.cancel = &cancel;  // a trial under way stops within one step
    const scenario::ScenarioSweep sw =
        spec.keys.empty()
            ? scenario::make_scenario_sweep(s, by_rotation, by_perturbation)
            : scenario::make_scenario_sweep(s.text, s.source, spec, &cancel, scenario::KeySpelling::python);
    const TrialFunction trial = [&](const SweepPoint& p, std::uint64_t trial_seed) {
      if (cancel.load(std::memory_order_relaxed)) throw Cancelled();
      const TrialResult result = sw.trial(p, trial_seed);
      if (cancel.load(std::memory_order_relaxed)) throw Cancelled();  // its outcome is not a real one
      return result;
    };
    return run_sweep(spec, trial, sw.predicted);
  });
  return roa_columns(spec, cells);
}

}  // namespace

void init_sweep(py::module_& m) {
  m.def("_sweep", &sweep, py::arg("scenario"), py::arg("rotations") = py::none(),
        py::arg("perturbations") = py::none(), py::arg("vary") = py::none(), py::arg("trials") = 100,
        py::arg("threads") = py::none(), py::arg("seed") = py::none());
}

}  // namespace dcoupling::python
