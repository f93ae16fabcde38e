#pragma once
// A formation law written outside the library: u_k = -k (x̃_k - x*_k), proportional feedback on
// the distance-coupled estimate. It holds the formation's estimate source and says nothing of
// how the estimates are formed (exact, measured, with dropouts): the simulator does that. It is
// the distance-coupled law with C = -k I (docs/theory.md §6), which the tests use as the oracle.
#include <Eigen/Core>
#include <string_view>

#include "dcoupling/control/formation_controller.hpp"
#include "dcoupling/control/formation_laws.hpp"

namespace toy {

class ProportionalEstimateLaw {
 public:
  static constexpr std::string_view name = "proportional-estimate";
  static constexpr bool has_estimates = true;

  ProportionalEstimateLaw(Eigen::MatrixXd target, double gain) : estimates_(std::move(target)), gain_(gain) {}

  const Eigen::MatrixXd& target() const { return estimates_.target(); }
  int dimension() const { return estimates_.dimension(); }
  int agent_count() const { return estimates_.agent_count(); }
  const dcoupling::FormationEstimator& formation_estimator() const { return estimates_; }

  void command(const Eigen::MatrixXd& estimates, Eigen::MatrixXd& command_out) const noexcept {
    command_out = -gain_ * (estimates - estimates_.target());
  }

 private:
  dcoupling::FormationEstimator estimates_;
  double gain_;
};
static_assert(dcoupling::FormationLoopLaw<ProportionalEstimateLaw>);
static_assert(dcoupling::EstimateFeedbackLaw<ProportionalEstimateLaw>);

}  // namespace toy
