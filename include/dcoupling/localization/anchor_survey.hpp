#pragma once
/// Anchors surveyed from ranges alone: the anchor positions and the tag path estimated
/// jointly by robust nonlinear least squares (library dcoupling::survey: its own
/// Levenberg-Marquardt by default, Ceres Solver's when built with Ceres; SurveySolver).
///
/// Unknowns: every anchor a_j and every tag position p_k (one per (epoch, tag)). Residuals:
///   r_jk - sqrt(|p_k - a_j|^2 + dz^2)   for each tag range (dz = ZA - ZT in planar mode)
///   r_ij - |a_i - a_j|                  for each anchor-to-anchor range, if given
/// under a robust loss (Huber or Cauchy, scale in metres) against NLOS ranges. The tag
/// positions are eliminated by the Schur complement (each sees only anchors), so a solve
/// costs about O(ranges) per iteration.
///
/// Gauge (without a prior): anchor 0 at the origin, anchor 1 on the +x axis, anchor 2 on the
/// +y side (2-D); in 3-D also anchor 2 in the z = 0 plane and anchor 3 on the +z side.
/// With a prior the solution is moved into the prior's frame by the proper rigid motion
/// that best superposes it on the prior (Kabsch), and the prior seeds the solve.
///
/// Initialisation without a prior (several starts, the lowest final cost wins): anchor-to-
/// anchor distances from the ranges' triangle bounds |r_ik - r_jk| <= |a_i - a_j| <=
/// r_ik + r_jk over all shared tag positions (the upper bound, the lower bound and their
/// mean: three starts; measured anchor-to-anchor ranges replace them where given),
/// classical multidimensional scaling of each, then every tag position by the robust
/// single-epoch fix (RangeLocalizer) from those anchors.
#include <Eigen/Core>
#include <atomic>
#include <limits>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

namespace dcoupling {

struct SurveyRange {
  int anchor = 0;    ///< in [0, anchor_count)
  int position = 0;  ///< tag position index in [0, position_count)
  double range = 0;  ///< metres, finite, >= 0
};

struct AnchorToAnchorRange {
  int first = 0, second = 0;
  double range = 0;
};

struct SurveyProblem {
  int anchor_count = 0;
  int position_count = 0;
  int dimension = 2;  ///< 2: anchors and tags in horizontal planes; 3: free
  /// Planar mode: heights of the anchor plane ZA and the tag plane ZT (dz = ZA - ZT);
  /// both 0 when unset.
  double anchor_height = 0.0, tag_height = 0.0;
  std::vector<SurveyRange> ranges;
  std::vector<AnchorToAnchorRange> anchor_ranges;
  /// Approximate anchors (dimension x anchor_count) in the frame wanted for the output.
  std::optional<Eigen::MatrixXd> prior;
};

enum class SurveyLoss { huber, cauchy };
/// The nonlinear least-squares solver. `schur` (the default): the survey's own
/// Levenberg-Marquardt, each tag position eliminated as the pass over the positions visits it
/// (its d x d block inverted, the Schur complement onto the anchors accumulated), so a solve
/// holds the anchors' d p x d p system, two copies of the positions and nothing per range
/// beyond the input (and the by-position index, 4 bytes a range). `ceres`: Ceres'
/// Levenberg-Marquardt with DENSE_SCHUR on the same objective (a ceres::Problem: about 450
/// bytes a range), only in a build with Ceres (survey_solver_available).
enum class SurveySolver { ceres, schur };

/// Whether this build has `solver`: schur always, ceres when CMake found Ceres.
bool survey_solver_available(SurveySolver solver);

struct SurveyOptions {
  SurveyLoss loss = SurveyLoss::huber;
  double loss_scale = 0.1;  ///< metres: residuals beyond it are down-weighted
  SurveySolver solver = SurveySolver::schur;
  int max_iterations = 200;
  int start_iterations = 15;  ///< per start before the best one is run to convergence
  /// 3-D: after convergence, tag positions fixed again from the solved anchors and the
  /// solve rerun, at most this many times, while the cost falls by more than 0.1 % (escapes
  /// positions trapped in a local minimum of their own ranges, the usual 3-D failure: on
  /// exact synthetic scenes it took the bound-MDS starts from 9 to 1 failure in 30).
  int refix_rounds = 10;
  /// A tag position with fewer ranges than dimension + 1 is left out (it would float).
  bool covariance = true;  ///< per-anchor standard deviations (the information, positions eliminated)
  /// Ranges whose final |residual| exceeds this times loss_scale count as rejected.
  double reject_factor = 3.0;
  /// An anchor's tag positions flatter than this (AnchorGeometry flatness) are a
  /// collinear (3-D: coplanar) path: its position is ambiguous, the survey refuses.
  double min_path_flatness = 0.02;
  /// The solver's convergence tests (Ceres' function, gradient and parameter tolerances): a
  /// relative cost change, a gradient max-norm and a relative step below these stop a solve.
  double function_tolerance = 1e-10;
  double gradient_tolerance = 1e-12;
  double parameter_tolerance = 1e-10;
  /// Polled during the starts and every solver iteration: when set, survey_anchors returns
  /// soon with termination "cancelled" (the anchors are then not a solution).
  const std::atomic<bool>* cancel = nullptr;

  bool cancelled() const { return cancel && cancel->load(std::memory_order_relaxed); }
  /// Throws InvalidInput naming the option when out of bounds.
  void validate() const;
};

struct SurveyResult {
  Eigen::MatrixXd anchors;    ///< dimension x anchor_count (prior frame with a prior, else the gauge frame)
  Eigen::MatrixXd positions;  ///< dimension x position_count (NaN for positions left out)
  /// Per-anchor standard deviation of each coordinate (dimension x anchor_count, metres),
  /// from the solver's covariance in the gauge frame scaled by the inliers' residual variance; the
  /// gauge anchors' fixed coordinates have 0. NaN when not computed.
  Eigen::MatrixXd anchor_std;
  int ranges_used = 0;      ///< in the problem (tag and anchor-to-anchor)
  int ranges_rejected = 0;  ///< |residual| > reject_factor * loss_scale at the solution
  int ranges_left_out = 0;  ///< at positions with too few ranges
  int positions_left_out = 0;
  double residual_rms = 0;  ///< of all ranges used, metres
  double residual_rms_inliers = 0;
  int iterations = 0;  ///< of the final solve
  int starts = 0;
  int chosen_start = 0;
  int refixes = 0;  ///< refix rounds that lowered the cost
  double seconds = 0;
  bool converged = false;
  std::string termination;                                       ///< the solver's message
  double prior_rmsd = std::numeric_limits<double>::quiet_NaN();  ///< of the alignment to the prior
};

/// Throws InvalidInput for bad or insufficient data (field "anchor" with the anchor's index as
/// its entry when it is about one anchor) (an index out of range, a range
/// that is negative or not finite, an anchor seen from too few tag positions or from a
/// collinear path), and for bad options (field "solver" for ceres in a build without Ceres).
SurveyResult survey_anchors(const SurveyProblem& problem, const SurveyOptions& options = {});

}  // namespace dcoupling
