#include "dcoupling/sim/homing_scenario.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <algorithm>
#include <stdexcept>
#include <string>

#include "dcoupling/core/invalid_input.hpp"

namespace dcoupling {

PreparedHoming prepare_homing(const HomingScenario& scenario) {
  scenario.world_T_anchor.validate();
  if (scenario.world_T_anchor.dimension() != scenario.dimension())
    throw InvalidInput("anchor_error", "a " + value_text(scenario.dimension()) + "-D transform",
                       value_text(scenario.world_T_anchor.dimension()) + "-D");
  DistanceCoupledEstimator estimator(scenario.believed_anchors, scenario.pairs);
  HomingController controller{scenario.gain};
  controller.validate(scenario.dimension());
  scenario.model.validate(scenario.dimension());
  if (scenario.headings.size() > 0 && scenario.headings.size() != scenario.starts.cols())
    throw InvalidInput(
        "agents", "one heading per agent",
        value_text(scenario.headings.size()) + " for " + value_text(scenario.starts.cols()) + " agents");
  Eigen::MatrixXd true_anchors = scenario.world_T_anchor.apply(scenario.believed_anchors);
  if (scenario.control.delay < 0 || scenario.control.period < 0.0 ||
      (scenario.control.delay > 0 && !scenario.control.sampled()))
    throw InvalidInput("control", "period >= 0 and delay >= 0 (a delay needs a period)");
  HomingPrediction prediction =
      predict_homing(estimator, scenario.world_T_anchor, controller, scenario.model, scenario.control);
  std::vector<HomingAgent> agents;
  for (Eigen::Index k = 0; k < scenario.starts.cols(); ++k) {
    const Eigen::VectorXd target = scenario.targets.col(k);
    agents.push_back({scenario.starts.col(k), target,
                      predicted_equilibrium(prediction, scenario.world_T_anchor, target),
                      scenario.headings.size() > 0 ? scenario.headings[k] : 0.0});
    if (static_cast<std::size_t>(k) < scenario.waypoints.size() && !scenario.waypoints[k].empty()) {
      // The loop does not depend on the target (C T^T); each waypoint has its own equilibrium.
      auto& agent = agents.back();
      agent.waypoints = scenario.waypoints[k];
      for (auto& wp : agent.waypoints) {
        if (wp.target.size() != scenario.dimension())
          throw InvalidInput("agents", std::vector<std::size_t>{static_cast<std::size_t>(k)},
                             "waypoint targets of " + value_text(scenario.dimension()) + " coordinates");
        wp.equilibrium = predicted_equilibrium(prediction, scenario.world_T_anchor, wp.target);
      }
      agent.target = agent.waypoints.back().target;
      agent.equilibrium = agent.waypoints.back().equilibrium;
    }
  }
  HomingProblem problem{std::move(estimator), std::move(true_anchors), std::move(controller),
                        scenario.noise,       scenario.model,          scenario.control};
  problem.prepare_subset_estimator();  // dropouts: built once, not per simulate call
  if (scenario.safety) {
    problem.safety = scenario.safety;
    if (problem.safety->margin_auto) {
      // d_max: the farthest corner of the box around anchors, starts, targets (and the walls) from an anchor.
      const int n = scenario.dimension();
      Eigen::VectorXd lo = problem.true_anchors.rowwise().minCoeff(),
                      hi = problem.true_anchors.rowwise().maxCoeff();
      auto cover = [&](const Eigen::MatrixXd& P) {
        if (P.cols() == 0) return;
        lo = lo.cwiseMin(P.rowwise().minCoeff());
        hi = hi.cwiseMax(P.rowwise().maxCoeff());
      };
      cover(scenario.starts);
      cover(scenario.targets);
      if (problem.safety->filter.has_boundary()) {
        cover(problem.safety->filter.lower);
        cover(problem.safety->filter.upper);
      }
      double largest = 0.0;
      for (int corner = 0; corner < (1 << n); ++corner) {
        Eigen::VectorXd c(n);
        for (int a = 0; a < n; ++a) c[a] = corner & (1 << a) ? hi[a] : lo[a];
        largest = std::max(largest, (problem.true_anchors.colwise() - c).colwise().norm().maxCoeff());
      }
      problem.safety->filter.margin =
          auto_margin(problem.noise, problem.estimator.squared_distance_weights(), largest) +
          broadcast_delay_margin(scenario.model, scenario.control);
    }
  }
  return {std::move(problem), std::move(agents), std::move(prediction)};
}

}  // namespace dcoupling
