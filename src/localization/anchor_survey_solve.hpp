#pragma once
// What survey_anchors (anchor_survey.cpp) shares with its starts (anchor_survey_starts.cpp),
// its own solver (anchor_survey_schur.cpp) and its optional Ceres back end (anchor_survey_ceres.cpp, built
// only when Ceres is found; anchor_survey_no_ceres.cpp otherwise): private to src/localization, so only the
// back end's file sees Ceres.
#include <Eigen/Core>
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

/// What every step of one survey reads: the problem, its settings, its ranges grouped by
/// position, and the anchors' height above the tag (2-D; 0 in 3-D).
struct SurveyContext {
  const SurveyProblem& problem;
  const SurveyOptions& options;
  SurveyLayout layout;
  double dz = 0;
  int d = 0, p = 0, m = 0;
};

/// The candidate starting anchors (anchor_survey_starts.cpp): the prior, or classical MDS on
/// three guesses of the anchor-to-anchor distances.
std::vector<Eigen::MatrixXd> candidate_starts(const SurveyContext& s);

/// Every tag position by the robust single-epoch fix from `anchors`; where there is none,
/// `positions` keeps what it held.
void fix_positions(const SurveyContext& s, const Eigen::MatrixXd& anchors, Eigen::MatrixXd& positions);

/// Each candidate's anchors with the positions fixed from them, in the gauge frame: the
/// solver's starts.
std::vector<SurveyStart> gauged_starts(const SurveyContext& s, const std::vector<Eigen::MatrixXd>& starts);

/// How a run of the survey's own solver ended.
struct SchurOutcome {
  double cost = 0;
  int iterations = 0;
  bool converged = false;
  std::string message;
};

/// The survey's own Levenberg-Marquardt (SurveySolver::schur, anchor_survey_schur.cpp) from
/// the unknowns in anchor_data, position_data (gauge frame), which it leaves at the solution;
/// anchors_held: only the positions move.
SchurOutcome schur_levenberg_marquardt(const SurveyProblem& problem, const SurveyLayout& layout, double dz,
                                       const SurveyOptions& options, int max_iterations, bool anchors_held,
                                       std::vector<double>& anchor_data, std::vector<double>& position_data);

/// Per-anchor covariance blocks (gauge frame, unscaled) of the robustified Gauss-Newton
/// information J^T W J at the solution, the tag positions eliminated by their Schur complement
/// one at a time: O(ranges) time and O((d p)^2) memory, where ceres::Covariance factorised the
/// whole Jacobian (SPARSE_QR over every position: most of the survey's memory at 10^6 ranges).
/// The gauge's fixed coordinates (anchor 0; anchor 1 off x; 3-D anchor 2's z) are left out of
/// the inverse and get 0. False when the information is singular (as Covariance::Compute).
bool schur_anchor_covariance(const SurveyProblem& problem, const SurveyLayout& layout,
                             const double* anchor_data, const double* position_data, double dz,
                             const SurveyOptions& options, std::vector<Eigen::MatrixXd>& cov);

/// Whether this build has the Ceres back end.
bool survey_has_ceres();

/// Ceres' Levenberg-Marquardt with DENSE_SCHUR on the survey's objective, the residuals built
/// once for every start. Throws InvalidInput (field "solver") when built without Ceres.
SurveyStartSolver make_ceres_survey_solver(const SurveyProblem& problem, const SurveyLayout& layout,
                                           double dz, const SurveyOptions& options);

}  // namespace dcoupling::detail
