#include "dcoupling/scenario/scenario.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>
#include <optional>
#include <stdexcept>

#include "dcoupling/geometry/transform.hpp"
#include "dcoupling/io/number_format.hpp"
#include "scenario_fields.hpp"

namespace dcoupling::scenario {
namespace {

constexpr std::int64_t kMaxAgents = 1'000'000;

}  // namespace

PairSet parse_pairs(const YamlValue& value, int anchor_count, const std::string& member) {
  const std::string index_in_range = "an " + member + " index in [0, " + value_text(anchor_count - 1) + "]";
  if (value.is_scalar()) {
    const std::string kind = value.as_choice({"all", "reference"});
    return kind == "all" ? PairSet::all_pairs() : PairSet::reference_to(0);
  }
  if (value.is_map()) {
    value.expect_keys({"reference"});
    const auto ref = value.at("reference");
    const std::int64_t k = ref.as_integer();
    if (k < 0 || k >= anchor_count)
      throw io::InputError(ref.location(), ref.key_path(), index_in_range, value_text(k));
    return PairSet::reference_to(static_cast<int>(k));
  }
  std::vector<std::pair<int, int>> list;
  for (const auto& item : value.items()) {
    if (!item.is_sequence() || item.node().size() != 2) item.fail("a pair [i, j] of " + member + " indices");
    const auto ij = item.items();
    const std::int64_t i = ij[0].as_integer(), j = ij[1].as_integer();
    for (const auto& [idx, node] : {std::pair{i, ij[0]}, std::pair{j, ij[1]}})
      if (idx < 0 || idx >= anchor_count)
        throw io::InputError(node.location(), node.key_path(), index_in_range, value_text(idx));
    list.emplace_back(static_cast<int>(i), static_cast<int>(j));
  }
  if (list.empty()) value.fail("'all', 'reference', {reference: k} or a non-empty list of pairs");
  return PairSet::from_list(std::move(list));
}

[[noreturn]] void fail_at(const YamlValue& node, const InvalidInput& error) {
  if (error.entries().size() == 1 && node.is_sequence()) {
    const auto items = node.items();
    if (error.entries()[0] < items.size()) items[error.entries()[0]].fail_message(error.detail());
  }
  node.fail_message(error.entries().empty() ? error.detail() : error.what());
}

namespace {

AffineTransform parse_anchor_error(const YamlValue& value, int n) {
  value.expect_keys({"rotation", "matrix", "translation"});
  AffineTransform t = AffineTransform::identity(n);
  const auto rotation = value.find("rotation");
  const auto matrix = value.find("matrix");
  if (rotation && matrix) matrix->fail_message("give either 'rotation' or 'matrix', not both");
  if (rotation) t.linear = parse_rotation(*rotation, n);
  if (matrix) {
    t.linear = matrix->as_matrix(n, n);
    try {
      t.validate();
    } catch (const std::invalid_argument& e) {
      matrix->fail_message(e.what());
    }
  }
  if (const auto translation = value.find("translation")) t.translation = translation->as_vector(n);
  return t;
}

Eigen::MatrixXd parse_agent_field(const std::vector<YamlValue>& agents, const char* key, int n,
                                  const Eigen::VectorXd* fallback) {
  Eigen::MatrixXd out(n, static_cast<Eigen::Index>(agents.size()));
  for (std::size_t k = 0; k < agents.size(); ++k) {
    const auto v = agents[k].find(key);
    if (v)
      out.col(static_cast<Eigen::Index>(k)) = v->as_vector(n);
    else if (fallback)
      out.col(static_cast<Eigen::Index>(k)) = *fallback;
    else
      agents[k].at(key);  // throws "required"
  }
  return out;
}

// The scenario key of each field the homing problem's core types name in their errors.
[[noreturn]] void locate_homing_error(const InvalidInput& e, const YamlValue& root) {
  const std::string& field = e.field();
  // An error about one or two anchors keeps their names in its text.
  const std::string message = field == "anchors" && !e.entries().empty() ? e.what() : e.detail();
  if (field == "pairs")
    if (auto controller = root.find("controller"))
      if (auto pairs = controller->find("pairs")) pairs->fail_message(message);
  if (field == "gain") root.at("controller").at("gain").fail_message(message);
  if (field == "anchor_error" || field.starts_with("transform"))
    root.at("anchor_error").fail_message(message);
  root.at("anchors").fail_message(message);
}

// agents[k].waypoints: [{t, target}, ...] replacing `target`.
std::vector<HomingWaypoint> parse_waypoints(const YamlValue& value, int n) {
  if (!value.is_sequence() || value.node().size() == 0)
    value.fail("a non-empty list of waypoints {t: seconds, target: [" + value_text(n) + " coordinates]}");
  std::vector<HomingWaypoint> out;
  const auto items = value.items();
  for (std::size_t w = 0; w < items.size(); ++w) {
    const YamlValue& item = items[w];
    if (!item.is_map()) item.fail("a waypoint {t: seconds, target: [" + value_text(n) + " coordinates]}");
    item.expect_keys({"t", "target"});
    HomingWaypoint wp;
    wp.t = parse_schedule_time(item, w, w == 0 ? 0.0 : out.back().t);
    wp.target = item.at("target").as_vector(n);
    out.push_back(std::move(wp));
  }
  return out;
}

HomingScenario parse_homing(const YamlValue& root, const SampledControl& control, double dt,
                            std::shared_ptr<const PreparedHoming>& prepared) {
  HomingScenario s;
  const YamlValue anchors = root.at("anchors");
  s.believed_anchors = anchors.as_points(-1, 2);
  const int n = static_cast<int>(s.believed_anchors.rows());
  const int p = static_cast<int>(s.believed_anchors.cols());
  s.world_T_anchor = AffineTransform::identity(n);
  if (const auto err = root.find("anchor_error")) s.world_T_anchor = parse_anchor_error(*err, n);

  const YamlValue controller = root.at("controller");
  controller.expect_keys({"gain", "pairs"});
  s.gain = parse_gain(controller.at("gain"), n);
  s.pairs = PairSet::all_pairs();
  if (const auto pairs = controller.find("pairs")) s.pairs = parse_pairs(*pairs, p);

  const YamlValue agents_value = root.at("agents");
  const auto agents = agents_value.items();
  if (agents.empty()) agents_value.fail("a list of at least 1 agent {start, target}");
  if (static_cast<std::int64_t>(agents.size()) > kMaxAgents)
    agents_value.fail("at most " + value_text(kMaxAgents) + " agents");
  for (const auto& a : agents) a.expect_keys({"start", "target", "waypoints", "heading"});
  s.starts = parse_agent_field(agents, "start", n, nullptr);
  const Eigen::VectorXd origin = Eigen::VectorXd::Zero(n);
  s.targets = parse_agent_field(agents, "target", n, &origin);
  for (std::size_t k = 0; k < agents.size(); ++k) {
    const auto waypoints = agents[k].find("waypoints");
    if (!waypoints) continue;
    if (const auto target = agents[k].find("target"))
      target->fail_message("give either 'target' or 'waypoints' (a time-varying target), not both");
    s.waypoints.resize(agents.size());
    s.waypoints[k] = parse_waypoints(*waypoints, n);
    s.targets.col(static_cast<Eigen::Index>(k)) = s.waypoints[k].back().target;
  }
  if (const auto model = root.find("agent_model")) s.model = parse_agent_model(*model, n);
  for (std::size_t k = 0; k < agents.size(); ++k)
    if (const auto heading = parse_heading(agents[k].find("heading"), s.model)) {
      if (s.headings.size() == 0)
        s.headings = Eigen::VectorXd::Zero(static_cast<Eigen::Index>(agents.size()));
      s.headings[static_cast<Eigen::Index>(k)] = *heading;
    }
  s.noise = NoiseModel::exact();
  if (const auto noise = root.find("noise")) s.noise = parse_noise(*noise);
  s.control = control;
  if (const auto safety = root.find("safety")) s.safety = parse_safety(*safety, n, s.model, dt);

  try {
    prepared = std::make_shared<const PreparedHoming>(prepare_homing(s));
  } catch (const InvalidInput& e) {
    locate_homing_error(e, root);
  } catch (const std::invalid_argument& e) {  // not a field of the scenario: say it at the anchors
    root.at("anchors").fail_message(e.what());
  }
  return s;
}

}  // namespace

Eigen::MatrixXd parse_rotation(const YamlValue& value, int n) {
  if (n == 2) return rotation_2d(value.as_number());
  if (n == 3) {
    if (!value.is_map()) value.fail("{axis: [x, y, z], angle: degrees} for a 3-D rotation");
    value.expect_keys({"axis", "angle"});
    const auto axis_value = value.at("axis");
    const Eigen::Vector3d axis = axis_value.as_vector(3);
    if (axis.norm() == 0.0) axis_value.fail("a non-zero axis");
    return rotation_3d(axis, value.at("angle").as_number());
  }
  value.fail_message("a rotation is defined here for 2-D and 3-D only; give 'matrix' in " + value_text(n) +
                     "-D");
}

Eigen::MatrixXd parse_gain(const YamlValue& value, int n) {
  if (value.is_scalar()) return value.as_number() * Eigen::MatrixXd::Identity(n, n);
  if (!value.is_sequence()) value.fail("a number or a " + value_text(n) + "x" + value_text(n) + " matrix");
  return value.as_matrix(n, n);
}

namespace {

// A probability in [0, hi) (or [0, hi] when inclusive), with the value in the message.
double parse_probability(const YamlValue& value, bool inclusive_one) {
  const double v = value.as_number();
  if (!(v >= 0.0 && (inclusive_one ? v <= 1.0 : v < 1.0)))
    throw io::InputError(value.location(), value.key_path(),
                         std::string("a probability in ") + (inclusive_one ? "[0, 1]" : "[0, 1)"),
                         io::format_number(v));
  return v;
}

// noise.dropout and noise.outliers: the range faults, added after the noise model.
void parse_range_faults(const YamlValue& value, NoiseModel& noise) {
  if (const auto v = value.find("dropout")) noise.dropout = parse_probability(*v, false);
  const auto outliers = value.find("outliers");
  if (!outliers) return;
  if (!outliers->is_map()) outliers->fail("a mapping {probability: p, magnitude: [lo, hi]}");
  outliers->expect_keys({"probability", "magnitude"});
  noise.outlier_probability = parse_probability(outliers->at("probability"), true);
  const YamlValue magnitude = outliers->at("magnitude");
  if (!magnitude.is_sequence() || magnitude.node().size() != 2)
    magnitude.fail("[lo, hi]: two numbers, the NLOS excess range U[lo, hi] in metres");
  const auto bounds = magnitude.items();
  noise.outlier_low = bounds[0].as_number_at_least(0.0);
  noise.outlier_high = bounds[1].as_number();
  if (noise.outlier_high < noise.outlier_low)
    throw io::InputError(bounds[1].location(), bounds[1].key_path(),
                         "hi >= lo = " + io::format_number(noise.outlier_low),
                         io::format_number(noise.outlier_high));
}

}  // namespace

NoiseModel parse_noise(const YamlValue& value) {
  if (value.is_null()) return NoiseModel::exact();  // `noise:` with nothing: the default, none
  value.expect_keys({"model", "magnitude", "dropout", "outliers"});
  const auto model_value = value.find("model");
  const std::string model = model_value ? model_value->as_choice({"none", "uniform", "gaussian"}) : "none";
  NoiseModel noise = NoiseModel::exact();
  if (model == "none") {
    // A magnitude with no model would be silently ignored: say which model it needs.
    if (const auto m = value.find("magnitude"))
      m->fail_message(std::string("a magnitude needs noise.model uniform or gaussian") +
                      (model_value ? " (model is none)" : " (no model given, so none)"));
  } else {
    const double magnitude = value.at("magnitude").as_number_at_least(0.0);
    noise = model == "uniform" ? NoiseModel::uniform(magnitude) : NoiseModel::gaussian(magnitude);
  }
  parse_range_faults(value, noise);
  return noise;
}

SimulationOptions parse_simulation(const YamlValue& value) {
  value.expect_keys(
      {"integrator", "dt", "duration", "converged_below", "diverged_above", "record_every", "max_steps"});
  SimulationOptions o;
  if (auto v = value.find("integrator"))
    o.integrator = v->as_choice({"euler", "rk4"}) == "euler" ? Integrator::euler : Integrator::rk4;
  if (auto v = value.find("dt")) o.dt = v->as_number_at_least(0.0, false);
  if (auto v = value.find("duration")) o.duration = v->as_number_at_least(0.0, false);
  if (auto v = value.find("converged_below")) o.converged_below = v->as_number_at_least(0.0);
  if (auto v = value.find("diverged_above")) o.diverged_above = v->as_number_at_least(0.0, false);
  if (auto v = value.find("record_every")) {
    const std::int64_t k = v->as_whole_number();
    if (k < 1 || k > 1'000'000'000) v->fail("an integer in [1, 1e9]");
    o.record_every = static_cast<int>(k);
  }
  if (auto v = value.find("max_steps")) {
    const std::int64_t k = v->as_whole_number();  // the documented default is written 1e8
    if (k < 1) v->fail("an integer >= 1");
    o.max_steps = k;
  }
  try {
    o.validate();
  } catch (const InvalidInput& e) {
    // "simulation.dt": at the key when the file gives it, else at `simulation`.
    const std::string key = e.field().substr(e.field().find('.') + 1);
    if (const auto v = value.find(key)) fail_at(*v, e);
    value.fail_message(key + ": " + e.detail());
  }
  return o;
}

double parse_schedule_time(const YamlValue& item, std::size_t index, double previous) {
  const YamlValue t = item.at("t");
  const double v = t.as_number();
  if (index == 0 && v != 0.0)
    throw io::InputError(t.location(), t.key_path(), "0 (the first entry is in force from the start)",
                         io::format_number(v));
  if (index > 0 && !(v > previous))
    throw io::InputError(
        t.location(), t.key_path(),
        "a time after the previous entry's t = " + io::format_number(previous) + " (strictly increasing)",
        io::format_number(v));
  return v;
}

void refuse_time_varying_targets(const YamlValue& root, const std::string& why) {
  if (!root.is_map()) return;
  if (const auto schedule = root.find("formation_schedule"))
    schedule->fail_message("a time-varying target (formation_schedule) is not supported here: " + why);
  if (const auto agents = root.find("agents"); agents && agents->is_sequence())
    for (const auto& agent : agents->items())
      if (agent.is_map())
        if (const auto waypoints = agent.find("waypoints"))
          waypoints->fail_message("a time-varying target (waypoints) is not supported here: " + why);
}

SafetySettings parse_safety(const YamlValue& value, int n, const AgentModel& model, double dt) {
  if (!value.is_map()) value.fail("a mapping {radius, gamma, boundary, margin, neighbours, deadlock}");
  value.expect_keys({"radius", "gamma", "boundary", "margin", "neighbours", "deadlock"});
  SafetySettings s;
  s.filter.radius = value.at("radius").as_number_at_least(0.0, false);
  if (const auto v = value.find("gamma")) s.filter.gamma = v->as_number_at_least(0.0, false);
  if (const auto v = value.find("neighbours")) {
    const std::int64_t k = v->as_integer();
    if (k < 1 || k > 64) v->fail("an integer in [1, 64] (the nearest others each agent constrains)");
    s.filter.neighbours = static_cast<int>(k);
  }
  if (const auto v = value.find("margin")) {
    if (v->is_scalar() && v->as_string() == "auto")
      s.margin_auto = true;  // the bound of docs/theory.md §8.3, filled in by the preparation
    else if (v->is_scalar())
      s.filter.margin = v->as_number_at_least(0.0);
    else
      v->fail("'auto' or a number of metres >= 0");
  }
  if (const auto v = value.find("boundary")) {
    if (!v->is_sequence() || v->node().size() != 2)
      v->fail("two corners [[" + std::string(n == 3 ? "x, y, z" : "x, y") + "], [...]] (lower, upper)");
    const auto corners = v->items();
    s.filter.lower = corners[0].as_vector(n);
    s.filter.upper = corners[1].as_vector(n);
  }
  if (const auto v = value.find("deadlock")) {
    if (!v->is_map()) v->fail("a mapping {time, speed, sidestep}");
    v->expect_keys({"time", "speed", "sidestep"});
    if (const auto t = v->find("time")) s.deadlock_time = t->as_number_at_least(0.0, false);
    if (const auto t = v->find("speed")) s.deadlock_speed = t->as_number_at_least(0.0);
    if (const auto t = v->find("sidestep")) s.sidestep = t->as_bool();
  }
  try {
    s.validate(model, n, dt);
  } catch (const InvalidInput& e) {
    // safety.<key>[.<key>] -> that node, else the block itself.
    std::optional<YamlValue> at = value;
    std::string rest = e.field().size() > 7 ? e.field().substr(7) : std::string();
    while (!rest.empty() && at) {
      const auto dot = rest.find('.');
      const auto next = at->find(rest.substr(0, dot));
      if (!next) break;
      at = next;
      rest = dot == std::string::npos ? std::string() : rest.substr(dot + 1);
    }
    at->fail_message(e.detail());
  }
  return s;
}

SampledControl parse_control(const YamlValue& value, double dt) {
  if (value.is_null()) return {};  // `control:` with nothing: continuous, as without it
  if (!value.is_map()) value.fail("a mapping {period, delay}");
  value.expect_keys({"period", "delay"});
  SampledControl control;
  const auto period = value.find("period");
  if (period) {
    control.period = period->as_number_at_least(0.0, false);
    const double ratio = control.period / dt;
    const double whole = std::round(ratio);
    if (whole < 1.0 || std::abs(ratio - whole) > 1e-9 * std::max(1.0, ratio))
      period->fail_message("expected a positive whole multiple of simulation.dt = " + io::format_number(dt) +
                           " (to within 1e-9: the controller runs on simulation steps), got " +
                           io::format_number(control.period) + " = " + io::format_number(ratio) + " dt");
  }
  if (const auto delay = value.find("delay")) {
    const std::int64_t d = delay->as_integer();
    if (d < 0 || d > 1'000'000) delay->fail("an integer in [0, 1e6] (whole periods)");
    if (d > 0 && !period)
      delay->fail_message(
          "a delay counts whole control periods: give control.period too (the default is every "
          "simulation step, with no delay)");
    control.delay = static_cast<int>(d);
  }
  return control;
}

namespace {
// `key` of `item` (an agent or a waypoint; the origin when absent) against diverged_above.
void refuse_far_target(const YamlValue& item, const char* key, const Eigen::VectorXd& target,
                       const Eigen::VectorXd& equilibrium, double diverged_above) {
  // An x* that is not finite (C T^T singular: no unique equilibrium) is the prediction's to say.
  const double far = equilibrium.allFinite() ? equilibrium.norm() : 0.0;
  if (!(std::max(target.norm(), far) > diverged_above)) return;
  const auto value = item.find(key);
  const YamlValue& at = value ? *value : item;
  at.fail_message("expected a target whose equilibrium x* lies within simulation.diverged_above = " +
                  io::format_number(diverged_above) +
                  " of the origin (the run would end diverged on its way), got " +
                  (far >= target.norm() ? "|x*| = " + io::format_number(far)
                                        : "|target| = " + io::format_number(target.norm())));
}
}  // namespace

Scenario parse_scenario(const YamlValue& root) {
  if (!root.is_map()) root.fail("a mapping of scenario keys (task, anchors, ...)");
  if (!root.find("task")) {  // a near miss of 'task' gets its "did you mean" first
    root.expect_keys({"task", "name", "description", "anchors", "anchor_error", "controller", "agents",
                      "formation", "formation_schedule", "start", "noise", "seed", "simulation",
                      "agent_model", "control", "safety"});
    root.at("task");
  }
  Scenario s;
  s.source = root.location().file;
  const bool homing = root.at("task").as_choice({"homing", "formation"}) == "homing";
  if (homing)
    root.expect_keys({"task", "name", "description", "anchors", "anchor_error", "controller", "agents",
                      "noise", "seed", "simulation", "agent_model", "control", "safety"});
  else
    root.expect_keys({"task", "name", "description", "formation", "formation_schedule", "start", "controller",
                      "noise", "seed", "simulation", "agent_model", "control", "safety"});
  if (auto v = root.find("seed")) s.seed = v->as_unsigned();
  if (auto v = root.find("simulation")) s.simulation = parse_simulation(*v);
  SampledControl control;
  if (auto v = root.find("control")) control = parse_control(*v, s.simulation.dt);
  if (homing) {
    std::shared_ptr<const PreparedHoming> prepared;
    const HomingScenario& h =
        s.task_.emplace<HomingScenario>(parse_homing(root, control, s.simulation.dt, prepared));
    // A start beyond diverged_above would end the run at t = 0 with overflowing ranges.
    const auto agents = root.at("agents").items();
    for (Eigen::Index k = 0; k < h.starts.cols(); ++k)
      if (!(h.starts.col(k).norm() <= s.simulation.diverged_above))
        agents[static_cast<std::size_t>(k)].at("start").fail_message(
            "expected a start within simulation.diverged_above = " +
            io::format_number(s.simulation.diverged_above) + " of the origin, got norm " +
            io::format_number(h.starts.col(k).norm()));
    // A target (or waypoint) whose equilibrium x* is beyond diverged_above: the run would end
    // `diverged` while heading correctly for it.
    if (prepared)
      for (std::size_t k = 0; k < prepared->agents.size(); ++k) {
        const HomingAgent& agent = prepared->agents[k];
        if (agent.waypoints.empty()) {
          refuse_far_target(agents[k], "target", agent.target, agent.equilibrium,
                            s.simulation.diverged_above);
          continue;
        }
        const auto items = agents[k].at("waypoints").items();
        for (std::size_t w = 0; w < agent.waypoints.size(); ++w)
          refuse_far_target(items[w], "target", agent.waypoints[w].target, agent.waypoints[w].equilibrium,
                            s.simulation.diverged_above);
      }
    s.prepared_ = std::move(prepared);
  } else {
    std::shared_ptr<const FormationProblem> prepared;
    const FormationScenario& f =
        s.task_.emplace<FormationScenario>(parse_formation(root, control, s.simulation.dt, prepared));
    s.prepared_ = std::move(prepared);
    const Eigen::MatrixXd start = formation_start(f, s.seed);
    const double largest = start.size() ? start.cwiseAbs().maxCoeff() : 0.0;
    if (!(largest <= s.simulation.diverged_above))
      root.at("start").fail_message("expected X(0) within simulation.diverged_above = " +
                                    io::format_number(s.simulation.diverged_above) +
                                    " in every coordinate, got " + io::format_number(largest));
  }
  return s;
}

std::shared_ptr<const PreparedHoming> Scenario::prepared_homing() const {
  const auto* cached = std::get_if<std::shared_ptr<const PreparedHoming>>(&prepared_);
  return cached && *cached ? *cached : std::make_shared<const PreparedHoming>(prepare_homing(homing()));
}

std::shared_ptr<const FormationProblem> Scenario::formation_problem() const {
  const auto* cached = std::get_if<std::shared_ptr<const FormationProblem>>(&prepared_);
  return cached && *cached ? *cached
                           : std::make_shared<const FormationProblem>(prepare_formation(formation()));
}

Scenario load_scenario(const std::string& path) {
  std::string text = read_yaml_source(path);
  Scenario s = parse_scenario(load_yaml_text(text, path == "-" ? "<stdin>" : path));
  s.text = std::move(text);
  return s;
}

}  // namespace dcoupling::scenario
