// controller_export: what of a scenario the exported header expresses (the keys it refuses
// rather than drop, the estimator's tables, the numbers a float header can hold).
#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <variant>

#include "dcoupling/codegen/c_header.hpp"
#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/io/input_error.hpp"
#include "dcoupling/io/number_format.hpp"
#include "dcoupling/sim/formation_scenario.hpp"
#include "dcoupling/sim/formation_simulation.hpp"

namespace dcoupling::codegen {
namespace {

void expect_only(const scenario::YamlValue& map, std::initializer_list<std::string_view> keys,
                 const std::string& why) {
  if (!map.is_map()) return;
  for (const auto& item : map.node()) {
    const std::string key = item.first.as<std::string>();
    if (std::find(keys.begin(), keys.end(), key) == keys.end()) {
      scenario::YamlValue value = map.at(key);
      // Name the setting itself (control.period), not only its section.
      if (value.is_map() && value.node().size() > 0)
        value = value.at(value.node().begin()->first.as<std::string>());
      value.fail_message("the exported header does not express this key (" + why +
                         "); export refuses rather than drop it");
    }
  }
}

}  // namespace

void check_exportable_keys(const scenario::YamlValue& root) {
  refuse_time_varying_targets(
      root, "the exported header's targets are constants (export refuses rather than drop it)");
  // Read by the export, or left to the simulated world (where the anchors really are, the
  // starts, the measurement noise, the integrator): neither changes the controller's code.
  // Sampled-data control (control.period, control.delay) is exported (<prefix>_sampled_step);
  // the agent model as the body's step from u (<prefix>_velocity, _acceleration, _wheel_command).
  expect_only(root,
              {"task", "name", "description", "seed", "anchors", "anchor_error", "formation", "start",
               "controller", "agents", "noise", "simulation", "control", "agent_model", "safety"},
              "the header holds the estimate, the law, its sampling, the safety filter and the agent's body");
  if (const auto safety = root.find("safety"))
    if (const auto deadlock = safety->find("deadlock"))
      if (const auto sidestep = deadlock->find("sidestep"); sidestep && sidestep->as_bool())
        sidestep->fail_message(
            "the exported header does not express this key (the header's filter keeps no deadlock "
            "timers: the sidestep is the simulation's); export refuses rather than drop it");
  if (const auto control = root.find("control"))
    expect_only(*control, {"period", "delay"}, "the sampled-data controller has a period and a delay");
  if (const auto controller = root.find("controller"))
    expect_only(*controller, {"law", "gain", "pairs", "edges"}, "the controller is u = C (x - x_eq)");
  // Outliers are the world's (the header reads whatever ranges come); dropouts change the
  // controller (the restricted estimate, the hold), which the header's fixed weights do not.
  if (const auto noise = root.find("noise"))
    expect_only(
        *noise, {"model", "magnitude", "outliers"},
        "the header's estimate uses every range: no restricted estimate or command hold for dropouts");
  if (const auto agents = root.find("agents"); agents && agents->is_sequence())
    for (const auto& agent : agents->items())
      expect_only(agent, {"start", "target", "heading"}, "each agent is a target x_eq");
}

ControllerExport controller_export(const scenario::Scenario& scenario, const scenario::YamlValue* root) {
  ControllerExport e;
  e.source = scenario.source;
  const DistanceCoupledEstimator* est = nullptr;
  std::optional<PreparedHoming> homing;
  std::optional<FormationProblem> problem;
  if (scenario.is_homing()) {
    homing = prepare_homing(scenario.homing());
    est = &homing->problem.estimator;
    e.task = ExportedTask::homing;
    e.gain = scenario.homing().gain;
    e.targets = scenario.homing().targets;
    e.control_period = scenario.homing().control.period;
    e.control_delay = scenario.homing().control.delay;
    e.model = scenario.homing().model;
    e.safety = homing->problem.safety;
  } else {
    const FormationScenario& f = scenario.formation();
    if (!std::holds_alternative<DistanceCoupledParameters>(f.law)) {
      const std::string expected =
          "law: distance-coupled (the gradient law has no position estimate to export)";
      if (root) root->at("controller").at("law").fail(expected);
      throw InvalidInput("controller.law", expected, std::string(law_name(f.law)));
    }
    problem = prepare_formation(f);
    const auto& law = std::get<DistanceCoupledFormation>(problem->controller);
    est = &law.estimator();
    e.task = ExportedTask::formation;
    e.gain = law.gain();
    e.targets = law.target();
    e.control_period = f.control.period;
    e.control_delay = f.control.delay;
    e.model = f.model;
    e.safety = problem->safety;
  }
  if (root) check_exportable_keys(*root);
  e.anchors = est->anchors();
  e.weights = est->squared_distance_weights();
  e.offset = est->offset();
  e.centroid = e.anchors.rowwise().mean();
  e.centred = e.anchors.colwise() - e.centroid;
  e.centred_squared_norms = e.centred.colwise().squaredNorm().transpose();
  e.pairs = est->pair_set().describe();
  e.all_pairs = est->pair_set().kind == PairSet::Kind::all;
  if (!e.all_pairs) e.pair_list = est->pairs();
  e.condition_number = est->gram_condition_number();
  return e;
}

void check_representable(const ControllerExport& e, HeaderPrecision precision,
                         const scenario::YamlValue* root) {
  if (precision != HeaderPrecision::single_precision) return;  // the scenario's doubles, as read
  constexpr double kMax = std::numeric_limits<float>::max(), kMin = std::numeric_limits<float>::min();
  const bool homing = e.task == ExportedTask::homing;
  const std::string points = homing ? "anchors" : "formation";
  const std::string targets = homing ? "agents" : "formation";
  struct Table {
    const char* what;
    const std::string& key;
    Eigen::MatrixXd values;
  };
  const Table tables[] = {{"the gain C", "controller", e.gain},
                          {"the anchors", points, e.anchors},
                          {"the targets x_eq", targets, e.targets},
                          {"the estimator's weights W", points, e.weights},
                          {"the estimator's offset c", points, e.offset},
                          {"the centred anchors' squared norms", points, e.centred_squared_norms}};
  for (const Table& t : tables)
    for (Eigen::Index i = 0; i < t.values.size(); ++i) {
      const double v = std::abs(t.values.data()[i]);
      if (v <= kMax && (v == 0.0 || v >= kMin)) continue;
      std::string message =
          std::string(t.what) + " holds " + io::format_number(t.values.data()[i]) + ", which " +
          (v > kMax ? "is beyond float's largest magnitude 3.40282e+38 (the header would say inf)"
                    : "is below float's smallest normal 1.17549e-38 (the header would flush it to 0)") +
          "; expected every number of a --precision float header within float's range "
          "(use --precision double, or rescale the scenario)";
      if (root) {
        const scenario::YamlValue node = root->at(t.key);
        if (t.key == "controller") node.at("gain").fail_message(message);
        node.fail_message(message);
      }
      throw InvalidInput(t.key,
                         "every number of a --precision float header within float's range (use --precision "
                         "double, or rescale the scenario)",
                         std::string(t.what) + " holds " + io::format_number(t.values.data()[i]));
    }
}

}  // namespace dcoupling::codegen
