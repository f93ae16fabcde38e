#pragma once
// What survey_anchors (anchor_survey.cpp) shares with its optional Ceres back end
// (anchor_survey_ceres.cpp, built only when Ceres is found; anchor_survey_no_ceres.cpp
// otherwise): private to src/localization, so only the back end's file sees Ceres.
#include <functional>
#include <limits>
#include <string>
#include <vector>

#include "dcoupling/localization/anchor_survey.hpp"

namespace dcoupling::detail {

/// The ranges grouped by tag position (CSR), and which positions are in the solve.
struct SurveyLayout {
  int d = 2;
  std::vector<int> position_begin;  // CSR over ranges by position
  std::vector<int> by_position;     // indices into problem.ranges
  std::vector<char> included;       // position has >= d + 1 ranges
};

/// One start's unknowns (anchors then positions, d doubles each, gauge frame) and how its
/// last solve ended.
struct SurveyStart {
  std::vector<double> anchors, positions;
  double cost = std::numeric_limits<double>::infinity();
  int iterations = 0;
  bool converged = false;
  std::string message;
};

/// solve(start, max_iterations, anchors_held): runs the solver from `start`'s unknowns and
/// leaves the solution and its summary there (anchors_held: only the positions move).
using SurveyStartSolver = std::function<void(SurveyStart&, int, bool)>;

/// Whether this build has the Ceres back end.
bool survey_has_ceres();

/// Ceres' Levenberg-Marquardt with DENSE_SCHUR on the survey's objective, the residuals built
/// once for every start. Throws InvalidInput (field "solver") when built without Ceres.
SurveyStartSolver make_ceres_survey_solver(const SurveyProblem& problem, const SurveyLayout& layout,
                                           double dz, const SurveyOptions& options);

}  // namespace dcoupling::detail
