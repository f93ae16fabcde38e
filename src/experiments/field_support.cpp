#include "field_support.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>

#include "dcoupling/analysis/formation_linearization.hpp"
#include "dcoupling/experiments/reproduce.hpp"
#include "dcoupling/io/number_format.hpp"
#include "dcoupling/io/output_files.hpp"
#include "dcoupling/plot/figures.hpp"
#include "dcoupling/scenario/formation_output.hpp"
#include "dcoupling/sim/formation_scenario.hpp"
#include "dcoupling/studies/parallel.hpp"
#include "experiment_support.hpp"

namespace dcoupling::experiments::field {

// The gradient gain k whose slowest linearised rate at X_eq equals |alpha| (the rate of
// the distance-coupled law's agent modes), so both laws are equally fast near the target.
// The gradient Jacobian -2k R^T R is linear in k.
double matched_gradient_gain(const Eigen::MatrixXd& target) {
  const FormationLinearization unit =
      linearize_formation(FormationLawVariant{GradientFormation(target, 1.0)});
  return kAlpha / unit.largest_transverse_real_part;
}

FormationScenario law_scenario(const Eigen::MatrixXd& target, std::size_t law, double gradient_gain) {
  FormationScenario s;
  s.formation = target;
  s.law = compared_laws(gradient_gain)[law];
  s.noise = NoiseModel::exact();
  return s;
}

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const std::size_t h = v.size() / 2;
  return v.size() % 2 ? v[h] : 0.5 * (v[h - 1] + v[h]);
}

std::string number(double v) { return io::format_number(v); }

}  // namespace dcoupling::experiments::field
