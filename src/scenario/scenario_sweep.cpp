#include "dcoupling/scenario/scenario_sweep.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <algorithm>
#include <memory>
#include <stdexcept>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/io/number_format.hpp"
#include "dcoupling/scenario/scenario_override.hpp"
#include "dcoupling/scenario/yaml_reader.hpp"

namespace dcoupling::scenario {

namespace {
// Why a sweep refuses agents[].waypoints and formation_schedule (the program says it in its
// own words first, naming its verbs).
constexpr const char* kSweepRefusesSchedules =
    "a sweep's region of attraction is about one fixed equilibrium (run the schedule as one "
    "simulation, or sweep each target as its own scenario)";
}  // namespace

ScenarioSweep make_scenario_sweep(const Scenario& scenario, bool sweep_rotation, bool sweep_perturbation) {
  const bool varying = std::visit(Overloaded{[](const HomingScenario& h) {
                                               return std::any_of(h.waypoints.begin(), h.waypoints.end(),
                                                                  [](const auto& w) { return !w.empty(); });
                                             },
                                             [](const FormationScenario& f) { return !f.schedule.empty(); }},
                                  scenario.task());
  if (varying) {
    // Located at the key when the text is at hand; else named by the key alone.
    if (!scenario.text.empty())
      refuse_time_varying_targets(load_yaml_text(scenario.text, scenario.source), kSweepRefusesSchedules);
    std::string key = "formation_schedule", what = "formation_schedule";
    if (const auto* h = std::get_if<HomingScenario>(&scenario.task())) {
      const auto k =
          std::find_if(h->waypoints.begin(), h->waypoints.end(), [](const auto& w) { return !w.empty(); });
      key = "agents[" + value_text(k - h->waypoints.begin()) + "].waypoints", what = "waypoints";
    }
    throw io::InputError(
        {scenario.source, 0, 0}, key,
        "a time-varying target (" + what + ") is not supported here: " + kSweepRefusesSchedules);
  }
  if (scenario.is_formation()) {
    const std::shared_ptr<const FormationProblem> problem = scenario.formation_problem();
    const FormationScenario formation = scenario.formation();
    const SimulationOptions options = scenario.simulation;
    return {std::string("formation (") + std::string(law_name(formation.law)) + ") " + scenario.source,
            [problem, formation, options, sweep_rotation, sweep_perturbation](const SweepPoint& p,
                                                                              std::uint64_t seed) {
              return formation_trial(*problem, formation, options, p, sweep_rotation, sweep_perturbation,
                                     seed);
            },
            [problem, formation, sweep_rotation](const SweepPoint& p) {
              return formation_sweep_prediction(*problem, formation, p, sweep_rotation);
            }};
  }
  const bool keep = !sweep_rotation;
  const HomingScenario homing = scenario.homing();
  const SimulationOptions options = scenario.simulation;
  return {"homing " + scenario.source,
          [homing, options, keep](const SweepPoint& p, std::uint64_t seed) {
            return homing_trial(homing, options, p, keep, seed);
          },
          [homing, keep](const SweepPoint& p) { return homing_sweep_prediction(homing, p, keep); }};
}

namespace {

// Keys that name or seed the scenario: sweeping them changes nothing a trial does (every
// trial draws its own seed), or makes it another task.
void require_sweepable(const std::string& key, KeySpelling spelling) {
  const std::string first = parse_key_path(key).front().key;
  for (const char* fixed : {"seed", "task", "name", "description"})
    if (first == fixed)
      throw InvalidInput(spell_swept_key(key, spelling),
                         "a sweep parameter (every trial draws its own seed from the scenario's seed and the "
                         "grid; name, description and task are not numbers of the problem)",
                         "'" + first + "'");
}

}  // namespace

ScenarioSweep make_scenario_sweep(const std::string& scenario_text, const std::string& name,
                                  const SweepSpec& spec, const std::atomic<bool>* cancel,
                                  KeySpelling spelling) {
  const bool rotation = !spec.rotations_deg.empty(), perturbation = !spec.perturbations.empty();
  (void)sweep_axes(spec);  // at most two axes
  for (std::size_t k = 0; k < spec.keys.size(); ++k) {
    require_sweepable(spec.keys[k].key, spelling);
    for (std::size_t j = 0; j < k; ++j)
      if (spec.keys[j].key == spec.keys[k].key)
        throw InvalidInput(spell_swept_key(spec.keys[k].key, spelling), "each key once", "it twice");
  }
  auto read = [&](const std::vector<double>& values) {
    const YamlValue root = load_yaml_text(scenario_text, name);
    refuse_time_varying_targets(root, kSweepRefusesSchedules);
    std::string swept;
    for (std::size_t k = 0; k < values.size(); ++k) {
      set_scenario_number(root, spec.keys[k].key, values[k], spelling);
      // Command line: "--vary a = 1, b = 2" (as before); Python: "vary['a'] = 1, vary['b'] = 2".
      const std::string key =
          spelling == KeySpelling::python ? spell_swept_key(spec.keys[k].key, spelling) : spec.keys[k].key;
      swept += (k ? ", " : "") + key + " = " + io::format_number(values[k]);
    }
    const std::string context =
        values.empty()
            ? ""
            : std::string(" (at ") + (spelling == KeySpelling::python ? "" : "--vary ") + swept + ")";
    try {
      Scenario scenario = parse_scenario(root);
      scenario.simulation.cancel = cancel;
      return make_scenario_sweep(scenario, rotation, perturbation);
    } catch (const io::InputError& e) {
      throw io::InputError(e.where(), e.key(), e.message() + context);
    } catch (const std::invalid_argument& e) {
      throw io::InputError({name, 0, 0}, spec.keys.empty() ? "" : spec.keys.front().key, e.what() + context);
    }
  };
  if (spec.keys.empty()) return read({});

  // One scenario per combination of key values, key 0 slowest.
  const std::size_t second = spec.keys.size() > 1 ? spec.keys[1].values.size() : 1;
  auto cells = std::make_shared<std::vector<ScenarioSweep>>();
  for (std::size_t i = 0; i < spec.keys[0].values.size(); ++i)
    for (std::size_t j = 0; j < second; ++j) {
      std::vector<double> values{spec.keys[0].values[i]};
      if (spec.keys.size() > 1) values.push_back(spec.keys[1].values[j]);
      cells->push_back(read(values));
    }
  auto cell_of = [cells, second](const SweepPoint& p) -> const ScenarioSweep& {
    const std::size_t index =
        static_cast<std::size_t>(p.key_index[0]) * second + static_cast<std::size_t>(p.key_index[1]);
    if (index >= cells->size()) throw std::out_of_range("sweep: a grid point beyond the swept key values");
    return (*cells)[index];
  };
  ScenarioSweep sweep = (*cells)[0];
  sweep.trial = [cell_of](const SweepPoint& p, std::uint64_t seed) { return cell_of(p).trial(p, seed); };
  sweep.predicted = [cell_of](const SweepPoint& p) { return cell_of(p).predicted(p); };
  return sweep;
}

SweepKeyAxis key_axis(const std::string& key, double from, double to, double step) {
  SweepKeyAxis axis{key, {}};
  (void)parse_key_path(key);
  for (double v : inclusive_range(from, to, step)) axis.values.push_back(io::rounded_time(v));
  return axis;
}

}  // namespace dcoupling::scenario
