// task: formation — the keys are documented in docs/scenarios.md.
#include <stdexcept>
#include <string>

#include "dcoupling/core/shape_text.hpp"
#include "dcoupling/io/number_format.hpp"
#include "dcoupling/scenario/scenario.hpp"
#include "formation_law_keys.hpp"
#include "scenario_fields.hpp"

namespace dcoupling::scenario {
namespace {

// The distance-coupled model is O(m n) (its all-pairs set is generated on demand), but its set-up
// checks every pair of agents for repeats once: O(m^2) time. (Each law's own limits: formation_law_keys.cpp.)
constexpr std::int64_t kMaxDistanceCoupledAgents = 10'000;

// start.heading: one number for every agent or a list of m (degrees).
Eigen::VectorXd parse_start_headings(const YamlValue& start, int m, const AgentModel& model) {
  const auto value = start.find("heading");
  if (!value) return {};
  if (value->is_sequence()) {
    const auto items = value->items();
    if (static_cast<int>(items.size()) != m)
      value->fail("one heading for every agent or a list of " + value_text(m) + " headings (degrees)");
    Eigen::VectorXd out(m);
    for (int k = 0; k < m; ++k) out[k] = *parse_heading(items[static_cast<std::size_t>(k)], model);
    return out;
  }
  return Eigen::VectorXd::Constant(m, *parse_heading(value, model));
}

FormationStart parse_start(const YamlValue& value, int n, int m, const AgentModel& model) {
  if (!value.is_map())
    value.fail("a mapping with 'positions', or 'perturbation' / 'rotation' / 'translation'");
  value.expect_keys({"positions", "perturbation", "rotation", "translation", "heading"});
  FormationStart start;
  start.headings = parse_start_headings(value, m, model);
  if (const auto positions = value.find("positions")) {
    for (const char* other : {"perturbation", "rotation", "translation"})
      if (const auto v = value.find(other))
        v->fail_message("give either 'positions' or 'perturbation'/'rotation'/'translation', not both");
    start.positions = positions->as_points(n, 1);
    if (start.positions.cols() != m)
      positions->fail("a list of " + value_text(m) + " points, one per agent of 'formation'");
    return start;
  }
  if (const auto v = value.find("perturbation")) start.perturbation = v->as_number_at_least(0.0);
  if (const auto v = value.find("rotation")) start.rotation = parse_rotation(*v, n);
  if (const auto v = value.find("translation")) start.translation = v->as_vector(n);
  return start;
}

// The scenario key of each field the formation's core types name in their errors.
[[noreturn]] void locate_formation_error(const InvalidInput& e, const YamlValue& root) {
  const std::string& field = e.field();
  const YamlValue controller = root.at("controller");
  if (field == "gain") fail_at(controller.at("gain"), e);
  if (field == "pairs" || field == "edges")
    if (const auto v = controller.find(field)) fail_at(*v, e);
  if (field.starts_with("start")) root.at("start").fail_message(e.what());
  if (field == "noise")
    if (const auto v = root.find("noise")) fail_at(*v, e);
  if (const auto schedule = root.find("formation_schedule")) {
    if (field == "formation_schedule") fail_at(*schedule, e);
    schedule->fail_message(e.what());
  }
  if (field == "formation") fail_at(root.at("formation"), e);
  root.at("formation").fail_message(e.what());
}

// formation_schedule: [{t, formation}, ...] replacing `formation`; every shape m agents in n-D.
std::vector<FormationShape> parse_schedule(const YamlValue& value) {
  if (!value.is_sequence() || value.node().size() == 0)
    value.fail("a non-empty list of shapes {t: seconds, formation: [[x, y], ...]}");
  std::vector<FormationShape> out;
  const auto items = value.items();
  for (std::size_t i = 0; i < items.size(); ++i) {
    const YamlValue& item = items[i];
    if (!item.is_map()) item.fail("a shape {t: seconds, formation: [[x, y], ...]}");
    item.expect_keys({"t", "formation"});
    FormationShape shape;
    shape.t = parse_schedule_time(item, i, i == 0 ? 0.0 : out.back().t);
    const YamlValue points = item.at("formation");
    shape.formation = points.as_points(i == 0 ? -1 : static_cast<int>(out.front().formation.rows()), 2);
    if (i > 0 && shape.formation.cols() != out.front().formation.cols())
      throw io::InputError(points.location(), points.key_path(),
                           value_text(out.front().formation.cols()) + " agents, as in formation_schedule[0]",
                           value_text(shape.formation.cols()) + " agents");
    out.push_back(std::move(shape));
  }
  return out;
}

}  // namespace

FormationScenario parse_formation(const YamlValue& root, const SampledControl& control, double dt,
                                  std::shared_ptr<const FormationProblem>& prepared) {
  FormationScenario s;
  const auto schedule = root.find("formation_schedule");
  if (schedule && root.find("formation"))
    root.at("formation")
        .fail_message("give either 'formation' or 'formation_schedule' (shapes over time), not both");
  const YamlValue formation = schedule ? *schedule : root.at("formation");
  if (schedule) {
    s.schedule = parse_schedule(*schedule);
    s.formation = s.schedule.back().formation;  // the prediction's X_eq
  } else {
    s.formation = formation.as_points(-1, 2);
  }
  const int n = s.dimension(), m = s.agent_count();
  if (m > kMaxDistanceCoupledAgents)
    formation.fail("at most " + value_text(kMaxDistanceCoupledAgents) + " agents");

  const YamlValue controller = root.at("controller");
  controller.expect_keys({"law", "gain", "pairs", "edges"});
  s.law = parse_law_keys(controller, formation, n, m);

  if (const auto model = root.find("agent_model")) s.model = parse_agent_model(*model, n);
  s.start = parse_start(root.at("start"), n, m, s.model);
  s.noise = NoiseModel::exact();
  if (const auto noise = root.find("noise")) s.noise = parse_noise(*noise);
  s.control = control;
  if (const auto safety = root.find("safety")) s.safety = parse_safety(*safety, n, s.model, dt);

  try {
    prepared = std::make_shared<const FormationProblem>(prepare_formation(s));
  } catch (const InvalidInput& e) {
    locate_formation_error(e, root);
  } catch (const std::invalid_argument& e) {  // not a field of the scenario: say it at the formation
    root.at("formation").fail_message(e.what());
  }
  return s;
}

}  // namespace dcoupling::scenario
