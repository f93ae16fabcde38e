#pragma once
/// Time-difference-of-arrival localization (the mode of Bitcraze's Loco Positioning System,
/// TDoA2/TDoA3): a tag hears range differences between anchor pairs,
///   m = d_b - d_a  (metres; d_i = |p - a_i|, or sqrt(|p - a_i|^2 + (z_i - Z)^2) with a known
///                   tag height Z, as for ranges),
/// the sign convention of Bitcraze's distanceDiff (anchor B's distance minus anchor A's).
///
/// Single-epoch fix (docs/localization.md, "TDoA"):
/// 1. Reference differences: on the largest connected set of anchors in the pair graph, the
///    potentials phi_i = d_i - d_r (r the anchor with most pairs) by least squares over the
///    pairs (exact path sums on a tree).
/// 2. The distance-coupled estimate fed by them: d_i = d_r + phi_i, and because W 1 = 0
///    (docs/theory.md §2.1) the d_r^2 term of d_i^2 cancels, so eq:distance-coupled_position is
///    affine in the one unknown reference range:
///      x(d_r) = c + W (phi^2 - dz^2) + 2 d_r W phi.
///    The constraint |x(d_r) - a_r|^2 + dz_r^2 = d_r^2 is a quadratic in d_r; its non-negative
///    root with the lower TDoA cost is the linear estimate (the squared-difference trick).
/// 3. Gauss-Newton on the differences m - (d_b - d_a) from it, with step halving; covariance
///    sigma^2 (J^T J)^-1, J's rows (u_b - u_a)^T, u_i = d d_i / dp.
/// A single-epoch fix needs n + 2 anchors connected by pairs (with n + 1 the quadratic's two
/// roots both fit exactly: the hyperbolae cross twice). The tracker (TdoaTracker) takes any
/// number of differences.
///
/// Robust fix (on by default, as for ranges): a fit is consistent when every difference's
/// residual is within robust_fit x robust_threshold; a consistent fit rejects nothing; else
/// the one difference whose removal leaves the lowest-cost consistent fit, and which misses
/// that fit by more than robust_threshold, is rejected; else nothing (unexplained).
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "dcoupling/core/random.hpp"
#include "dcoupling/localization/range_localizer.hpp"
#include "dcoupling/localization/range_tracker.hpp"

namespace dcoupling {

/// One range difference heard by a tag: tdoa = d(anchor_b) - d(anchor_a), metres.
struct TdoaMeasurement {
  int anchor_a = 0;  ///< column of the anchors
  int anchor_b = 0;
  double tdoa = 0.0;
};

/// The anchors the differences involve, as a bit mask; throws std::invalid_argument for an
/// anchor index outside [0, anchor_count), anchor_a == anchor_b, a difference that is not
/// finite, or a pair given twice (in either order).
std::uint64_t tdoa_anchor_mask(std::span<const TdoaMeasurement> measurements, int anchor_count);

struct TdoaOptions {
  /// As LocalizerOptions: 0 = the anchors' dimension; 2 with 3-D anchors = planar, the tag at
  /// tag_height.
  int dimension = 0;
  std::optional<double> tag_height;
  /// Standard deviation of one difference (metres): the covariance and the robust cost.
  double sigma = 0.09;
  double min_flatness = 0.05;
  int max_iterations = 20;
  double step_tolerance = 1e-12;  ///< converged when a step is below this times (1 + |x|)
  bool robust = true;
  double robust_threshold = 0.5;  ///< metres
  double robust_fit = LocalizerOptions{}.robust_fit;

  /// Throws InvalidInput naming the option.
  void validate(int anchor_count, int anchor_dimension) const;
};

struct TdoaFix {
  LocateStatus status = LocateStatus::too_few_anchors;
  int anchors = 0;          ///< distinct anchors in the differences used
  int used = 0;             ///< differences used
  int rejected = 0;         ///< differences the robust test rejected (0 or 1)
  int rejected_index = -1;  ///< which (index into the measurements), or -1
  RobustVerdict robust = RobustVerdict::not_tested;
  std::uint64_t used_mask = 0;    ///< anchors of the differences used
  SolvedPosition linear;          ///< the distance-coupled estimate from the reference range
  SolvedPosition refined;         ///< after Gauss-Newton (the fix)
  PositionCovariance covariance;  ///< of refined: sigma^2 (J^T J)^-1
  RefineStatus refine_status = RefineStatus::not_run;
  int iterations = 0;
  int reference_anchor = -1;
  double reference_range = 0.0;  ///< d_r of the linear estimate
  double rms_residual = 0.0;     ///< of the differences used, at refined
  /// For degenerate_anchors / too_few_anchors: why (points into the localizer; lives as long as it).
  std::string_view reason;
};

/// Holds the anchors, the options, the per-subset estimators (cached by anchor mask, as
/// RangeLocalizer) and a workspace: one per thread.
class TdoaLocalizer {
 public:
  /// anchors: d x p, d = 2 or 3, 1 <= p <= 64 (metres). Throws std::invalid_argument for bad
  /// options or degenerate anchors (RangeLocalizer's checks).
  explicit TdoaLocalizer(Eigen::MatrixXd anchors, TdoaOptions options = {});

  int solve_dimension() const { return solve_dimension_; }
  int anchor_count() const { return static_cast<int>(anchors_.cols()); }
  const TdoaOptions& options() const { return options_; }

  /// One epoch's differences from one tag, any order (tdoa_anchor_mask's contract).
  TdoaFix locate(std::span<const TdoaMeasurement> measurements);

  /// d_b(p) - d_a(p) at a solved position p.
  double predicted(const TdoaMeasurement& m, const SolvedPosition& p) const;
  /// h = d_b(p) - d_a(p) and u = dh/dp = u_b - u_a; false at an anchor (no direction).
  bool gradient(const TdoaMeasurement& m, const SolvedPosition& p, SolvedPosition& u, double& h) const;

 private:
  struct Subset {
    Eigen::MatrixXd weights;  // W, n x k
    Eigen::VectorXd offset;   // c
    std::string degenerate_reason;
  };
  const Subset& subset_for(std::uint64_t mask);
  /// Linear estimate and Gauss-Newton over the measurements with active_[j] set; false with
  /// fix.status / fix.reason set when they cannot locate.
  bool fit(std::span<const TdoaMeasurement> measurements, TdoaFix& fix);
  // fit's steps (tdoa_localizer.cpp): the largest set of anchors the differences connect; the
  // potentials phi_i = d_i - d_r on it (returns r's index in order_); the linear estimate from
  // the reference range (returns its cost); Gauss-Newton and the covariance.
  std::uint64_t largest_connected_anchors(std::span<const TdoaMeasurement> measurements, TdoaFix& fix);
  Eigen::Index potentials(std::span<const TdoaMeasurement> measurements, std::uint64_t set,
                          Eigen::VectorXd& phi);
  double linear_estimate(std::span<const TdoaMeasurement> measurements, const Subset& subset,
                         const Eigen::VectorXd& phi, Eigen::Index r, TdoaFix& fix) const;
  bool refine(std::span<const TdoaMeasurement> measurements, double c, TdoaFix& fix) const;
  void accumulate_normal(std::span<const TdoaMeasurement> measurements, const SolvedPosition& at,
                         PositionCovariance& normal, SolvedPosition& gradient, SolvedPosition& u) const;
  double cost(std::span<const TdoaMeasurement> measurements, const SolvedPosition& x) const;

  Eigen::MatrixXd anchors_;
  TdoaOptions options_;
  int solve_dimension_ = 0;
  Eigen::MatrixXd solve_anchors_;
  Eigen::VectorXd height_offset_;
  std::unordered_map<std::uint64_t, Subset> cache_;
  std::string too_few_reason_;
  // Workspace.
  std::vector<char> active_;
  std::vector<int> component_, order_;
  std::vector<double> potential_;
};

/// The tracking filter of RangeTracker (state [p; v], constant velocity, the same options)
/// with TDoA updates: each difference a scalar measurement h(p) = d_b(p) - d_a(p),
/// H = [(u_b - u_a)^T, 0], variance range_sigma^2 (the difference's), gated at
/// nu^2 / S <= gate^2 and applied most consistent first. Starts (and restarts after
/// restart_after lost epochs) from a robust single-epoch TdoaLocalizer fix.
class TdoaTracker {
 public:
  TdoaTracker(Eigen::MatrixXd anchors, TrackerOptions options = {});

  int solve_dimension() const { return localizer_.solve_dimension(); }
  const TrackerOptions& options() const { return options_; }

  /// One epoch of one tag at time t (not before state.t; an earlier t is taken as dt = 0).
  TrackStep update(TrackState& state, double t, std::span<const TdoaMeasurement> measurements);
  /// The starting fix of the last update that started or restarted the track (or tried to).
  const TdoaFix& last_fix() const { return fix_; }

 private:
  void start(TrackState& state, double t, TrackStep& step) const;

  TrackerOptions options_;
  TdoaLocalizer localizer_;
  TdoaFix fix_;
  std::vector<std::pair<double, int>> order_;
};

/// Seeded NLOS on differences (NlosInjection's fraction, extra range and seed): a chosen
/// difference gets the extra length on one of its two arrivals, B's (tdoa += extra) or A's
/// (tdoa -= extra), each with probability 1/2. Three draws per difference whatever the outcome.
class TdoaNlosInjector {
 public:
  explicit TdoaNlosInjector(const NlosInjection& injection);
  int apply(std::span<TdoaMeasurement> measurements);
  std::uint64_t injected() const { return injected_; }

 private:
  NlosInjection injection_;
  Rng rng_;
  std::uint64_t injected_ = 0;
};

/// Which pairs a simulated tag hears in an epoch, from the anchors that reported (increasing
/// index): `chain` consecutive ones (a_0, a_1), (a_1, a_2), ... like TDoA2's slots; `star`
/// every one against the first, (a_0, a_j).
enum class TdoaPairs { chain, star };
const char* to_string(TdoaPairs pairs);

/// Simulated measurements from a true position: ranges d + e, differences d_b - d_a + e_b - e_a
/// with independent arrival errors e ~ N(0, sigma^2) per measurement (so a difference has
/// standard deviation sqrt(2) sigma; the arrivals of two differences are drawn apart, as
/// TDoA3's packets), then optional NLOS outliers (NlosInjector / TdoaNlosInjector).
struct MeasurementSimulation {
  double sigma = 0.05;  ///< per arrival (a range's), metres
  std::uint64_t seed = 1;
  TdoaPairs pairs = TdoaPairs::chain;
  std::optional<NlosInjection> nlos;
  /// Throws InvalidInput ("sigma") for a negative or non-finite sigma, and NlosInjection's.
  void validate() const;
};

class MeasurementSimulator {
 public:
  /// anchors d x p (metres); true distances are |truth - a| in the anchors' d coordinates.
  MeasurementSimulator(Eigen::MatrixXd anchors, MeasurementSimulation simulation);
  /// Ranges from `truth` (d coordinates used) to `anchors` (indices); a range is at least 0.
  void ranges(const Eigen::Vector3d& truth, std::span<const int> anchors, std::vector<RangeMeasurement>& out);
  /// Differences between the pairs of `anchors` (increasing) the simulation's TdoaPairs names.
  void tdoas(const Eigen::Vector3d& truth, std::span<const int> anchors, std::vector<TdoaMeasurement>& out);
  std::uint64_t outliers() const;

 private:
  double distance(const Eigen::Vector3d& truth, int anchor) const;
  Eigen::MatrixXd anchors_;
  MeasurementSimulation simulation_;
  Rng rng_;
  std::optional<NlosInjector> range_nlos_;
  std::optional<TdoaNlosInjector> tdoa_nlos_;
};

}  // namespace dcoupling
