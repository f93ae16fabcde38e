#include "prediction_warnings.hpp"

#include <iostream>

namespace dcoupling::cli {

std::string homing_loop_name(const AgentModel& model) { return model.closed_loop_text("C T^T"); }

void warn_unstable(const HomingPrediction& prediction, const AgentModel& model) {
  if (prediction.verdict == Verdict::unstable)
    std::cerr << "warning: the closed loop " << homing_loop_name(model)
              << " is not Hurwitz (largest eigenvalue real part " << prediction.eigenvalues.front().real()
              << "); expect divergence\n";
  else if (prediction.verdict == Verdict::marginal)
    std::cerr << "warning: the closed loop " << homing_loop_name(model) << " is "
              << prediction.stability.describe()
              << " (an eigenvalue on the imaginary axis); expect no convergence\n";
}

void print_warnings(const std::vector<std::string>& warnings) {
  for (const auto& w : warnings) std::cerr << "warning: " << w << "\n";
}

void warn_formation_unstable(const std::optional<FormationPrediction>& prediction) {
  if (!prediction) return;
  const FormationLinearization& lin = prediction->deciding();
  const char* where = prediction->at_start ? "at the rotated start's equilibrium R X_eq + r" : "at X_eq";
  if (lin.verdict == Verdict::unstable)
    std::cerr << "warning: linearised " << where << " the formation loop has an eigenvalue with real part "
              << lin.largest_transverse_real_part << " > 0 (besides the rigid motions); expect divergence\n";
}

}  // namespace dcoupling::cli
