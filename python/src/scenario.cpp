// Scenarios: the same loader and validation as the YAML files, read-only attributes in
// numpy's rows-as-points layout.
#include <pybind11/stl.h>

#include <memory>
#include <type_traits>

#include "common.hpp"
#include "dcoupling/scenario/detail/summary_json.hpp"
#include "dcoupling/scenario/scenario.hpp"
#include "dcoupling/scenario/yaml_reader.hpp"

namespace dcoupling::python {

namespace {

using scenario::Scenario;

py::dict simulation_dict(const SimulationOptions& o) {
  py::dict d;
  d["integrator"] = std::string(to_string(o.integrator));
  d["dt"] = o.dt;
  d["duration"] = o.duration;
  d["converged_below"] = o.converged_below;
  d["diverged_above"] = o.diverged_above;
  d["record_every"] = o.record_every;
  d["max_steps"] = o.max_steps;
  d["steps"] = o.step_count();
  return d;
}

py::dict noise_dict(const NoiseModel& noise) {
  py::dict d;
  d["model"] = noise.name();
  d["magnitude"] = noise.magnitude;
  // The range faults as the scenario spells them, when it has them.
  if (noise.dropout > 0.0) d["dropout"] = noise.dropout;
  if (noise.outlier_probability > 0.0) {
    py::dict outliers;
    outliers["probability"] = noise.outlier_probability;
    outliers["magnitude"] = py::make_tuple(noise.outlier_low, noise.outlier_high);
    d["outliers"] = outliers;
  }
  return d;
}

bool homing(const Scenario& s) { return s.is_homing(); }

// `controller:` as the scenario spells it, read and checked: a formation's law writes its own
// keys (scenario::law_parameters_json), so a new law's keys come here with nothing named.
py::dict controller_dict(const Scenario& s) {
  const nlohmann::json controller = homing(s)
                                        ? nlohmann::json{{"gain", scenario::matrix_rows(s.homing().gain)},
                                                         {"pairs", scenario::pair_set_json(s.homing().pairs)}}
                                        : scenario::law_parameters_json(s.formation().law);
  py::dict d;  // "law" first, as a scenario file writes it (JSON objects sort their keys)
  if (controller.contains("law")) d["law"] = json_value_to_python(controller["law"]);
  for (const auto& [key, value] : controller.items())
    if (key != "law") d[py::str(key)] = json_value_to_python(value);
  return d;
}

// One key of controller_dict; None when the law has no such key.
py::object controller_key(const Scenario& s, const char* key) {
  py::dict controller = controller_dict(s);
  return controller.contains(key) ? py::object(controller[key]) : py::none();
}

// A task-specific attribute: None for the other task (Task: HomingScenario or FormationScenario).
template <class Task, class F>
auto for_task(F f) {
  return [f](const Scenario& s) -> py::object {
    if (!std::holds_alternative<Task>(s.task())) return py::none();
    auto value = f(s);
    if constexpr (std::is_base_of_v<py::handle, decltype(value)>)
      return py::reinterpret_borrow<py::object>(value);
    else
      return py::cast(std::move(value));
  };
}

using ScenarioClass = py::class_<Scenario, std::shared_ptr<Scenario>>;

// The attributes of both tasks.
void bind_common_attributes(ScenarioClass& scenario) {
  scenario.def_property_readonly("task", [](const Scenario& s) { return homing(s) ? "homing" : "formation"; })
      .def_property_readonly("source", [](const Scenario& s) { return s.source; })
      .def_property_readonly("seed", [](const Scenario& s) { return s.seed; })
      .def_property_readonly(
          "dimension",
          [](const Scenario& s) { return homing(s) ? s.homing().dimension() : s.formation().dimension(); })
      .def_property_readonly("agent_count",
                             [](const Scenario& s) {
                               return homing(s) ? static_cast<int>(s.homing().starts.cols())
                                                : s.formation().agent_count();
                             })
      .def_property_readonly("simulation", [](const Scenario& s) { return simulation_dict(s.simulation); })
      .def_property_readonly("agent_model",
                             [](const Scenario& s) {
                               return json_to_python(scenario::agent_model_json(
                                   homing(s) ? s.homing().model : s.formation().model));
                             })
      .def_property_readonly(
          "noise",
          [](const Scenario& s) { return noise_dict(homing(s) ? s.homing().noise : s.formation().noise); })
      .def_property_readonly("controller", controller_dict)
      .def_property_readonly("pairs", [](const Scenario& s) { return controller_key(s, "pairs"); })
      .def_property_readonly("gain", [](const Scenario& s) { return controller_key(s, "gain"); });
}

// task: homing (None for a formation).
void bind_homing_attributes(ScenarioClass& scenario) {
  scenario
      .def_property_readonly("anchors", for_task<HomingScenario>([](const Scenario& s) {
                               return rows_of(s.homing().believed_anchors);
                             }))
      .def_property_readonly("true_anchors", for_task<HomingScenario>([](const Scenario& s) {
                               return rows_of(s.homing().world_T_anchor.apply(s.homing().believed_anchors));
                             }))
      .def_property_readonly("anchor_error", for_task<HomingScenario>([](const Scenario& s) {
                               py::dict d;
                               d["matrix"] = matrix_to(s.homing().world_T_anchor.linear);
                               d["translation"] = vector_to(s.homing().world_T_anchor.translation);
                               return d;
                             }))
      .def_property_readonly(
          "starts", for_task<HomingScenario>([](const Scenario& s) { return rows_of(s.homing().starts); }))
      .def_property_readonly(
          "targets", for_task<HomingScenario>([](const Scenario& s) { return rows_of(s.homing().targets); }));
}

// task: formation (None for homing).
void bind_formation_attributes(ScenarioClass& scenario) {
  scenario
      .def_property_readonly("formation", for_task<FormationScenario>([](const Scenario& s) {
                               return rows_of(s.formation().formation);
                             }))
      .def_property_readonly("law", for_task<FormationScenario>([](const Scenario& s) {
                               return std::string(law_name(s.formation().law));
                             }))
      .def_property_readonly(
          "edges", for_task<FormationScenario>([](const Scenario& s) { return controller_key(s, "edges"); }))
      .def_property_readonly(
          "start", for_task<FormationScenario>([](const Scenario& s) {
            const FormationStart& st = s.formation().start;
            const int n = s.formation().dimension();
            py::dict d;
            d["positions"] = st.positions.size() ? py::object(rows_of(st.positions)) : py::none();
            d["perturbation"] = st.perturbation;
            d["rotation"] = matrix_to(st.rotation.size() ? st.rotation : Eigen::MatrixXd::Identity(n, n));
            d["translation"] = vector_to(st.translation.size() ? st.translation : Eigen::VectorXd::Zero(n));
            return d;
          }))
      .def_property_readonly("start_positions", for_task<FormationScenario>([](const Scenario& s) {
                               return rows_of(formation_start(s.formation(), s.seed));
                             }));
}

}  // namespace

void init_scenario(py::module_& m) {
  m.def("_agent_bodies", [] {
    std::vector<std::string> names;
    for (const std::string_view name : body_names()) names.emplace_back(name);
    return names;
  });
  m.def("_formation_laws", [] {
    std::vector<std::string> names;
    for (const std::string_view name : law_names()) names.emplace_back(name);
    return names;
  });
  ScenarioClass scenario(m, "Scenario", R"(
A validated scenario (dcoupling.load_scenario / scenario_from_dict), read-only. Points as
rows. Common: task, source, seed, dimension, agent_count, simulation (dict), noise (dict),
controller (dict: the scenario's controller keys, read and checked; a formation's law names
its own), gain and pairs (its keys; None for a law without them), agent_model (dict, as
summary.json's). Homing: anchors (p, n) (believed), true_anchors (p, n), anchor_error,
starts / targets (agents, n). Formation: formation (m, n) X_eq, law, edges, start (dict),
start_positions (m, n) X(0). Attributes of the other task are None.
)");
  bind_common_attributes(scenario);
  bind_homing_attributes(scenario);
  bind_formation_attributes(scenario);
  scenario.def(
      "__repr__", [](const Scenario& s) {
        const int agents =
            homing(s) ? static_cast<int>(s.homing().starts.cols()) : s.formation().agent_count();
        const int n = homing(s) ? s.homing().dimension() : s.formation().dimension();
        return "<dcoupling.Scenario " + std::string(homing(s) ? "homing" : "formation") + " from '" +
               s.source + "': " + std::to_string(n) + "-D, " + std::to_string(agents) + " agent(s), seed " +
               std::to_string(s.seed) + ">";
      });

  m.def(
      "load_scenario",
      [](const std::string& path) { return std::make_shared<Scenario>(scenario::load_scenario(path)); },
      py::arg("path"));
  m.def(
      "_scenario_from_text",
      [](const std::string& text, const std::string& name) {
        auto s = std::make_shared<Scenario>(scenario::parse_scenario(scenario::load_yaml_text(text, name)));
        s->text = text;
        return s;
      },
      py::arg("text"), py::arg("name"));
}

}  // namespace dcoupling::python
