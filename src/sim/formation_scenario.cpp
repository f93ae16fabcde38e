#include "dcoupling/sim/formation_scenario.hpp"

#include <algorithm>

#include <cmath>
#include <stdexcept>
#include <string>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/core/random.hpp"
#include "dcoupling/core/shape_text.hpp"

namespace dcoupling {
namespace {

void check_start(const FormationScenario& s) {
  const auto n = s.dimension(), m = s.agent_count();
  const FormationStart& start = s.start;
  if (start.positions.size() > 0) {
    if (start.positions.rows() != n || start.positions.cols() != m)
      throw InvalidInput("start.positions", value_text(m) + " agents of " + value_text(n) + " coordinates",
                         shape_text(start.positions));
    if (!start.positions.allFinite()) throw InvalidInput("start.positions", "finite coordinates");
    return;
  }
  if (!std::isfinite(start.perturbation) || start.perturbation < 0.0)
    throw InvalidInput("start.perturbation", "a finite eps >= 0", value_text(start.perturbation));
  if (start.rotation.size() > 0 && (start.rotation.rows() != n || start.rotation.cols() != n))
    throw InvalidInput("start.rotation", "a " + value_text(n) + "x" + value_text(n) + " matrix",
                       shape_text(start.rotation));
  if (start.translation.size() > 0 && start.translation.size() != n)
    throw InvalidInput("start.translation", value_text(n) + " coordinates",
                       value_text(start.translation.size()));
}

}  // namespace

Eigen::MatrixXd formation_start(const FormationScenario& s, std::uint64_t seed) {
  check_start(s);
  if (s.start.positions.size() > 0) return s.start.positions;
  const int n = s.dimension(), m = s.agent_count();
  Rng rng(seed, {kFormationStartStream});
  Eigen::MatrixXd x = s.initial_formation();
  for (int k = 0; k < m; ++k)
    for (int i = 0; i < n; ++i) x(i, k) += rng.uniform(-s.start.perturbation, s.start.perturbation);
  if (s.start.rotation.size() > 0) x = s.start.rotation * x;
  if (s.start.translation.size() > 0) x.colwise() += s.start.translation;
  return x;
}

FormationProblem prepare_formation(const FormationScenario& s) {
  check_start(s);
  s.noise.validate();
  if (s.agent_count() < s.dimension())
    throw InvalidInput("formation",
                       "at least n = " + value_text(s.dimension()) + " agents in " +
                           value_text(s.dimension()) + "-D (W needs them to fix a rotation)",
                       value_text(s.agent_count()));
  s.model.validate(s.dimension());
  if (s.control.delay < 0 || s.control.period < 0.0 || (s.control.delay > 0 && !s.control.sampled()))
    throw InvalidInput("control", "period >= 0 and delay >= 0 (a delay needs a period)");
  if (s.start.headings.size() != 0 && s.start.headings.size() != s.agent_count())
    throw InvalidInput("start.heading", value_text(s.agent_count()) + " headings",
                       value_text(s.start.headings.size()));
  auto law_for = [&](const Eigen::MatrixXd& shape) { return build_law(s.law, shape); };
  // formation_schedule: each shape's policy matrices built once, here; the last is `controller`.
  std::vector<FormationPhase> phases;
  for (std::size_t i = 0; i < s.schedule.size(); ++i) {
    const FormationShape& shape = s.schedule[i];
    if (shape.formation.rows() != s.dimension() || shape.formation.cols() != s.agent_count())
      throw InvalidInput(
          "formation_schedule", std::vector<std::size_t>{i},
          value_text(s.agent_count()) + " agents of " + value_text(s.dimension()) + " coordinates",
          shape_text(shape.formation));
    try {
      phases.push_back({shape.t, law_for(shape.formation)});
    } catch (const std::invalid_argument& e) {
      throw InvalidInput("formation_schedule", std::vector<std::size_t>{i},
                         std::string("a valid shape (") + e.what() + ")");
    }
  }
  FormationLawVariant controller = phases.empty() ? law_for(s.formation) : phases.back().controller;
  FormationProblem problem{std::move(controller), s.noise,   s.model,
                           s.start.headings,      s.control, std::move(phases)};
  problem.prepare_subset_estimators();  // dropouts: built once, not per simulate call
  if (s.safety) {
    problem.safety = s.safety;
    if (problem.safety->margin_auto) {
      // d_max: the walls' diagonal, or twice the target's diameter without walls (a bound at
      // the scenario's scale, §8.3); the gradient law senses relative positions (W empty).
      double largest = 0.0;
      const Eigen::MatrixXd& shape = s.formation;
      for (Eigen::Index i = 0; i < shape.cols(); ++i)
        for (Eigen::Index j = i + 1; j < shape.cols(); ++j)
          largest = std::max(largest, 2.0 * (shape.col(i) - shape.col(j)).norm());
      if (problem.safety->filter.has_boundary())
        largest = (problem.safety->filter.upper - problem.safety->filter.lower).norm();
      const auto* law = std::get_if<DistanceCoupledFormation>(&problem.controller);
      problem.safety->filter.margin = auto_margin(
          problem.noise, law ? law->estimator().squared_distance_weights() : Eigen::MatrixXd(), largest);
      // The distance-coupled law's rows point along L(X) e, not e (its frame, §8.3).
      if (law) problem.safety->filter.margin += frame_margin(s.model, problem.safety->filter.gamma);
    }
  }
  return problem;
}

}  // namespace dcoupling
