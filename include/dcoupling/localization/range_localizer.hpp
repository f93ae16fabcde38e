#pragma once
/// Range-only localization: one tag's position per epoch from whichever anchors reported.
///
/// Linear step: the all-pairs distance-coupled position (eq:distance-coupled_position,
/// closed form x = W d^2 + c) over the anchors present in that epoch; the estimator of each
/// anchor subset is built once and cached by the subset's bitmask. Optional refinement:
/// Gauss-Newton on the range residuals r_i - |x - a_i| from the linear start.
///
/// Planar solve with known height Z (anchors 3-D, dimension 2): the horizontal position is
/// solved from squared horizontal ranges r_i^2 - (z_i - Z)^2. When r_i < |z_i - Z| that
/// number is negative; it is used as is, because the estimate is linear in squared ranges
/// (clamping would bias it), and counted in `short_ranges`. The refinement fits the full
/// 3-D range sqrt(|x - a_i,xy|^2 + (z_i - Z)^2), which needs no horizontal range.
///
/// Robust fix (on by default): with at least n + 2 anchors, the ranges that do not fit are
/// found by a residual test over the leave-one-out subsets (each an estimator from the same
/// cache) and dropped before the estimate; see LocalizerOptions::robust.
///
/// Covariance: the linear estimate's from first-order propagation of the range sigma
/// through x = c + W s, s_j = r_j^2 - dz_j^2 (so d x / d r_j = 2 r_j W_j); the refined
/// one's is the Gauss-Newton (J^T Sigma^-1 J)^-1 at the solution.
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "dcoupling/localization/anchor_geometry.hpp"

namespace dcoupling {

/// Subsets are keyed by a 64-bit mask, so at most this many anchors.
inline constexpr int kMaxLocalizerAnchors = 64;

/// A solved position: 2 or 3 coordinates stored inline (no heap).
using SolvedPosition = Eigen::Matrix<double, Eigen::Dynamic, 1, 0, 3, 1>;
/// Its covariance (n x n, m^2), inline.
using PositionCovariance = Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, 0, 3, 3>;

struct RangeMeasurement {
  int anchor = 0;      ///< column of the localizer's anchors
  double range = 0.0;  ///< metres; finite and >= 0
};

/// The set of anchors an epoch measured, as a bit mask; throws std::invalid_argument for an
/// anchor index outside [0, anchor_count), a range that is not finite and >= 0, or an anchor
/// measured twice. Shared by the single-epoch localizer and the tracker.
std::uint64_t measured_anchor_mask(std::span<const RangeMeasurement> measurements, int anchor_count);

struct LocalizerOptions {
  /// Coordinates solved for. 0: the anchors' dimension (a free solve). 2 with 3-D anchors:
  /// x, y in the plane, the tag at `tag_height` (or, if unset, ranges taken as horizontal).
  int dimension = 0;
  /// Known tag height Z; needs 3-D anchors and dimension 2.
  std::optional<double> tag_height;
  /// Gauss-Newton on the range residuals after the linear estimate.
  bool refine = false;
  int max_iterations = 20;
  /// Converged when a step is below this times (1 + |x|).
  double step_tolerance = 1e-12;
  /// Per-anchor range standard deviations (metres), weights 1 / sigma^2 for the refinement.
  /// Empty: equal weights.
  std::vector<double> range_sigma;
  /// An anchor set (whole, or one epoch's subset) whose flatness (AnchorGeometry) is below
  /// this is degenerate: refused for the whole set, the epoch skipped for a subset.
  double min_flatness = 0.05;
  /// Range standard deviation (metres) for the reported covariance when `range_sigma` is
  /// empty. Default tuned on data/uwb-planar (docs/localization.md).
  double default_range_sigma = 0.09;
  /// Robust fix: with >= n + 2 anchors. A fit is consistent when every residual at its
  /// estimate is within robust_fit x robust_threshold. A consistent full fit rejects nothing;
  /// else the one range (then the two) whose removal leaves the lowest-cost consistent fit is
  /// rejected, when each misses that fit by more than robust_threshold; when no such range
  /// or pair exists, nothing is rejected (RobustVerdict says which case a fix was).
  bool robust = true;
  double robust_threshold = 0.5;  ///< metres
  /// Chosen on a tuning window of data/uwb-planar (raw epochs 0:645, calibrated 430:645): the
  /// largest NLOS gain whose clean fixes stay within 2 mm of --robust off (docs/localization.md).
  double robust_fit = 0.9;

  /// Throws InvalidInput naming the option for inconsistent options, given anchors of `anchor_dimension`.
  void validate(int anchor_count, int anchor_dimension) const;
};

enum class LocateStatus { located, too_few_anchors, degenerate_anchors };
enum class RefineStatus { not_run, converged, max_iterations, failed };
/// What the robust test found: not run (off, or fewer than n + 2 ranges), the full fit
/// consistent, ranges rejected (the rest consistent, each of them not), or an inconsistent
/// fit that no rejection of one or two ranges explains (all kept).
enum class RobustVerdict { not_tested, consistent, rejected, unexplained };
const char* to_string(RobustVerdict verdict);
const char* to_string(LocateStatus status);
const char* to_string(RefineStatus status);

struct LocateResult {
  LocateStatus status = LocateStatus::too_few_anchors;
  int anchors_used = 0;         ///< ranges used by the estimate (after any rejection)
  int rejected = 0;             ///< ranges the robust test rejected
  RobustVerdict robust = RobustVerdict::not_tested;
  std::uint64_t used_mask = 0;  ///< bit a set: anchor a's range was used
  int short_ranges = 0;         ///< ranges with r < |z_a - Z| (see the file comment)
  SolvedPosition linear;        ///< distance-coupled position
  SolvedPosition refined;       ///< after Gauss-Newton; equals `linear` when not run or failed
  RefineStatus refine_status = RefineStatus::not_run;
  int iterations = 0;
  double linear_rms_residual = 0.0;       ///< weighted RMS of r - |x - a| at `linear`
  double refined_rms_residual = 0.0;      ///< same at `refined`
  PositionCovariance linear_covariance;   ///< of `linear` (see the file comment)
  PositionCovariance refined_covariance;  ///< of `refined`; equals linear_covariance when not run
  /// For degenerate_anchors: why; points into the localizer's cache (lives as long as it).
  std::string_view reason;
};

/// Holds the anchors, the options, the per-subset estimators and a workspace: one per
/// thread. locate() never allocates once its subset has been seen.
class RangeLocalizer {
 public:
  /// anchors: d x p, d = 2 or 3, 1 <= p <= 64, one anchor per column (metres).
  /// Throws std::invalid_argument for invalid options or when the whole anchor set is
  /// degenerate in the solved coordinates (the message says which coordinate is not
  /// observable).
  explicit RangeLocalizer(Eigen::MatrixXd anchors, LocalizerOptions options = {});

  int solve_dimension() const { return solve_dimension_; }
  int anchor_count() const { return static_cast<int>(anchors_.cols()); }
  const Eigen::MatrixXd& anchors() const { return anchors_; }
  const LocalizerOptions& options() const { return options_; }
  /// Geometry of the anchors in the solved coordinates.
  const AnchorGeometry& geometry() const { return geometry_; }

  /// One epoch's ranges from one tag, each anchor at most once, any order. Throws
  /// std::invalid_argument for an anchor index out of range, a repeated anchor, or a range
  /// that is negative or not finite (callers validate input first; this guards the contract).
  LocateResult locate(std::span<const RangeMeasurement> measurements);

  /// Number of distinct anchor subsets seen so far (each built its estimator once).
  std::size_t cached_subsets() const { return cache_.size(); }

 private:
  struct Subset {
    std::vector<int> anchors;       // increasing indices
    Eigen::MatrixXd weights;        // W, solve_dimension x k
    Eigen::VectorXd offset;         // c
    std::string degenerate_reason;  // non-empty: cannot locate from this subset
  };
  const Subset& subset_for(std::uint64_t mask);
  double weighted_cost(const Subset& subset, const SolvedPosition& x) const;
  void linear_estimate(const Subset& subset, SolvedPosition& x) const;
  /// The robust test (LocalizerOptions::robust) from `mask`; returns the kept mask.
  std::uint64_t reject_outliers(std::uint64_t mask, int& rejected, RobustVerdict& verdict);
  void linear_covariance(const Subset& subset, PositionCovariance& cov) const;
  /// (J^T Sigma^-1 J)^-1 at x; false when singular.
  bool gauss_newton_covariance(const Subset& subset, const SolvedPosition& x, PositionCovariance& cov) const;
  /// Gauss-Newton from result.linear; sets refined, status, iterations; returns the final cost.
  double refine(const Subset& subset, double linear_cost, LocateResult& result) const;

  Eigen::MatrixXd anchors_;
  LocalizerOptions options_;
  int solve_dimension_ = 0;
  Eigen::MatrixXd solve_anchors_;  // solve_dimension x p
  Eigen::VectorXd height_offset_;  // z_a - Z (0 without a known height)
  Eigen::VectorXd weight_;         // 1 / sigma^2 (ones without range_sigma: the refinement's weights)
  Eigen::VectorXd variance_;       // sigma^2 for the covariance
  AnchorGeometry geometry_;
  std::unordered_map<std::uint64_t, Subset> cache_;
  // Workspace, indexed by anchor: this epoch's ranges.
  std::vector<double> range_;
  std::vector<int> robust_anchors_;
};

}  // namespace dcoupling
