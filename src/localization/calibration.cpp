#include "dcoupling/localization/calibration.hpp"

#include <algorithm>
#include <cmath>
#include <utility>

namespace dcoupling {

Calibrator::Calibrator(Eigen::MatrixXd anchors, CalibrationOptions options)
    : anchors_(std::move(anchors)), options_(options), calibrator_(static_cast<int>(anchors_.cols())) {}

void Calibrator::add(const CompletedEpoch& epoch) {
  for (const TagFix* fix : epoch.fixes) {
    if (!fix->has_truth) {
      result_.rows_without_truth += fix->ranges.size();
      continue;
    }
    if (options_.pattern) {
      if (static_cast<std::size_t>(fix->tag) >= kept_.size())
        kept_.resize(static_cast<std::size_t>(fix->tag) + 1);
      kept_[static_cast<std::size_t>(fix->tag)].push_back(
          {fix->t, fix->truth.head<2>(), residuals_.size(), fix->ranges.size()});
    }
    for (const RangeMeasurement& m : fix->ranges) {
      const auto a = anchors_.col(m.anchor);
      double squared = (fix->truth.head<2>() - a.head<2>()).squaredNorm();
      if (options_.truth == CalibrationTruth::with_gt_z) squared += std::pow(fix->truth.z() - a[2], 2);
      if (options_.truth == CalibrationTruth::with_height)
        squared += std::pow(*options_.tag_height - a[2], 2);
      calibrator_.add(m.anchor, fix->tag, m.range - std::sqrt(squared));
      if (options_.pattern) residuals_.emplace_back(m.anchor, m.range - std::sqrt(squared));
      ++result_.rows_used;
    }
  }
}

Calibration Calibrator::finish() {
  result_.pairs = calibrator_.estimate();
  if (options_.pattern) fit_bearing_patterns(calibrator_.table());
  return std::move(result_);
}

// Fitted after the constants (the medians stay what they are without the pattern) on the
// residuals they leave: linear least squares in the pattern's terms per tag. Tags with too few
// moving fixes are listed in pattern_skipped.
void Calibrator::fit_bearing_patterns(const RangeBias& constants) {
  BearingPatternFitter fitter(options_.pattern_first_harmonic);
  for (std::size_t tag = 0; tag < kept_.size(); ++tag) {
    const std::vector<KeptFix>& path = kept_[tag];
    for (std::size_t k = 1; k + 1 < path.size(); ++k) {
      const double dt = path[k + 1].t - path[k - 1].t;
      if (!(dt > 0) || dt > options_.pattern_max_gap) continue;
      const Eigen::Vector2d velocity = (path[k + 1].truth - path[k - 1].truth) / dt;
      const double speed = velocity.norm();
      if (!(speed > options_.pattern_min_speed)) continue;
      const Eigen::Vector2d heading = velocity / speed;
      for (std::size_t r = path[k].first; r < path[k].first + path[k].count; ++r) {
        const auto [anchor, residual] = residuals_[r];
        const Eigen::Vector2d to_anchor = anchors_.col(anchor).head<2>() - path[k].truth;
        const double horizontal = to_anchor.norm();
        if (!(horizontal > 1e-9)) continue;
        double cos_b = 0, sin_b = 0;
        BearingPattern::bearing(to_anchor.x() / horizontal, to_anchor.y() / horizontal, heading.x(),
                                heading.y(), cos_b, sin_b);
        fitter.add(static_cast<int>(tag), residual - constants.get(anchor, static_cast<int>(tag)), cos_b,
                   sin_b);
      }
    }
  }
  std::vector<int>& skipped = result_.pattern_skipped;
  result_.patterns = fitter.estimate(&skipped);
  for (std::size_t tag = 0; tag < kept_.size(); ++tag) {
    const bool fitted = std::any_of(result_.patterns.begin(), result_.patterns.end(),
                                    [&](const auto& p) { return p.tag == static_cast<int>(tag); });
    const bool listed = std::find(skipped.begin(), skipped.end(), static_cast<int>(tag)) != skipped.end();
    if (!fitted && !listed && !kept_[tag].empty()) skipped.push_back(static_cast<int>(tag));
  }
  std::sort(skipped.begin(), skipped.end());
}

}  // namespace dcoupling
