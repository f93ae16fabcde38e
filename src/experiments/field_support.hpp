#pragma once
// What experiments 9 (unicycle_formation_experiment.cpp) and 10
// (range_faults_experiment.cpp) share: both compare the distance-coupled law
// (eq:formation_control) with the gradient baseline from the same starts and draws.
#include <Eigen/Core>
#include <string>
#include <vector>

#include "dcoupling/sim/formation_scenario.hpp"

namespace dcoupling::experiments::field {

constexpr double kFieldDt = 0.01;  // chosen here
inline const char* const kLawNames[2] = {"distance-coupled", "gradient"};
inline const char* const kLawFiles[2] = {"distance_coupled", "gradient"};

/// The gradient gain k whose slowest linearised rate at X_eq equals |alpha| (the rate of
/// the distance-coupled law's agent modes), so both laws are equally fast near the target.
double matched_gradient_gain(const Eigen::MatrixXd& target);
/// A formation scenario on `target` with law `law` of compared_laws, noise-free.
FormationScenario law_scenario(const Eigen::MatrixXd& target, std::size_t law, double gradient_gain);
/// The median; NaN of none.
double median(std::vector<double> v);
std::string number(double v);

}  // namespace dcoupling::experiments::field
