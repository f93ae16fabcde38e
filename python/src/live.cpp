// dcoupling.Live: the live runtime's step API (runtime/live_controller.hpp) for a Python robot
// stack: feed one agent's epoch of ranges, get its estimate, command and status, in process.
#include <pybind11/stl.h>

#include <limits>
#include <memory>
#include <optional>

#include "common.hpp"
#include "dcoupling/runtime/live_controller.hpp"
#include "dcoupling/scenario/scenario.hpp"

namespace dcoupling::python {
namespace {

using runtime::CommandStatus;
using runtime::LiveCommand;
using runtime::LiveController;

// Owns what the controller refers to (the scenario's prepared task) beside the controller.
class Live {
 public:
  Live(std::shared_ptr<scenario::Scenario> scenario, bool track, std::optional<double> range_sigma)
      : scenario_(std::move(scenario)) {
    runtime::LiveOptions options;
    options.track = track;
    options.range_sigma = range_sigma;
    options.dt = scenario_->simulation.dt;
    if (scenario_->is_formation()) {
      formation_ = scenario_->formation_problem();
      controller_.emplace(*formation_, options);
    } else {
      homing_ = scenario_->prepared_homing();
      controller_.emplace(*homing_, options);
    }
    ranges_.resize(static_cast<std::size_t>(controller_->anchor_count()));
  }

  py::dict step(int agent, double t, py::handle ranges) {
    check_agent(agent);
    const Eigen::VectorXd d = vector_from(ranges, "ranges", controller_->anchor_count());
    for (Eigen::Index i = 0; i < d.size(); ++i) ranges_[static_cast<std::size_t>(i)] = d[i];
    if (controller_->formation()) ranges_[static_cast<std::size_t>(agent)] = 0.0;  // its own: no measurement
    return record(controller_->step(agent, t, ranges_));
  }

  py::dict zero(int agent, double t, const std::string& status) {
    check_agent(agent);
    if (status != "stale" && status != "stopped")
      throw py::value_error("status: expected 'stale' or 'stopped', got '" + status + "'");
    return record(
        controller_->zero(agent, t, status == "stale" ? CommandStatus::stale : CommandStatus::stopped));
  }

  py::array_t<double> target(int agent, double t) const {
    check_agent(agent);
    return vector_to(controller_->target_at(agent, t));
  }

  const LiveController& controller() const { return *controller_; }

 private:
  void check_agent(int agent) const {
    if (agent < 0 || agent >= controller_->agent_count())
      throw py::index_error("agent: expected 0 to " + std::to_string(controller_->agent_count() - 1) +
                            ", got " + std::to_string(agent));
  }
  static py::dict record(const LiveCommand& c) {
    py::dict d;
    d["t"] = c.t;
    d["agent"] = c.agent;
    d["estimate"] = vector_to(c.estimate);
    d["command"] = vector_to(c.command);
    d["status"] = std::string(runtime::to_string(c.status));
    d["ranges"] = c.ranges;
    d["covariance"] = c.has_covariance ? py::object(matrix_to(c.covariance)) : py::object(py::none());
    return d;
  }

  std::shared_ptr<scenario::Scenario> scenario_;
  std::shared_ptr<const PreparedHoming> homing_;
  std::shared_ptr<const FormationProblem> formation_;
  std::optional<LiveController> controller_;
  std::vector<double> ranges_;
};

}  // namespace

void init_live(py::module_& m) {
  py::class_<Live>(m, "Live", R"(
The controller of `dcoupling live` in process: Live(scenario, track=False, range_sigma=None).
step(agent, t, ranges) takes one agent's completed epoch (ranges: one per anchor in the
scenario's order, NaN where none arrived; a formation's: one per agent, its own entry ignored)
and returns {"t", "agent", "estimate", "command", "status", "ranges", "covariance"}: status
"ok", or "held" (too few ranges: the last estimate held). zero(agent, t, "stale"|"stopped")
is a zero command. The same estimator, tracker and controller as `dcoupling run`.
)")
      .def(py::init<std::shared_ptr<scenario::Scenario>, bool, std::optional<double>>(), py::arg("scenario"),
           py::arg("track") = false, py::arg("range_sigma") = py::none())
      .def("step", &Live::step, py::arg("agent"), py::arg("t"), py::arg("ranges"))
      .def("zero", &Live::zero, py::arg("agent"), py::arg("t"), py::arg("status") = "stopped")
      .def("target", &Live::target, py::arg("agent"), py::arg("t"),
           "The target in force for `agent` at time t (waypoints and schedules on the step grid)")
      .def_property_readonly("dimension", [](const Live& l) { return l.controller().dimension(); })
      .def_property_readonly("agent_count", [](const Live& l) { return l.controller().agent_count(); })
      .def_property_readonly("anchor_count", [](const Live& l) { return l.controller().anchor_count(); })
      .def_property_readonly("ranges_per_epoch",
                             [](const Live& l) { return l.controller().ranges_per_epoch(); });
}

}  // namespace dcoupling::python
