// Simulated measurements (`locate --simulate`): ranges or range differences from a ground-truth
// path with Gaussian arrival errors, and NLOS outliers injected into TDoA measurements.
#include <algorithm>
#include <cmath>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/core/shape_text.hpp"
#include "dcoupling/localization/tdoa_localizer.hpp"

namespace dcoupling {

TdoaNlosInjector::TdoaNlosInjector(const NlosInjection& injection)
    : injection_(injection), rng_(injection.seed, {0x54444F41}) {
  injection_.validate();
}

int TdoaNlosInjector::apply(std::span<TdoaMeasurement> measurements) {
  int changed = 0;
  for (TdoaMeasurement& m : measurements) {
    const double pick = rng_.uniform01();
    const double extra = rng_.uniform(injection_.min_extra, injection_.max_extra);
    const double side = rng_.uniform01();
    if (pick < injection_.fraction) {
      m.tdoa += side < 0.5 ? extra : -extra;
      ++changed;
    }
  }
  injected_ += static_cast<std::uint64_t>(changed);
  return changed;
}

void MeasurementSimulation::validate() const {
  if (!(sigma >= 0 && std::isfinite(sigma)))
    throw InvalidInput("sigma", "a finite number >= 0 (metres)", number_text(sigma));
  if (nlos) nlos->validate();
}

MeasurementSimulator::MeasurementSimulator(Eigen::MatrixXd anchors, MeasurementSimulation simulation)
    : anchors_(std::move(anchors)), simulation_(std::move(simulation)), rng_(simulation_.seed, {0x53494D55}) {
  simulation_.validate();
  if (simulation_.nlos) {
    range_nlos_.emplace(*simulation_.nlos);
    tdoa_nlos_.emplace(*simulation_.nlos);
  }
}

double MeasurementSimulator::distance(const Eigen::Vector3d& truth, int anchor) const {
  const auto d = anchors_.rows();
  return (truth.head(d) - anchors_.col(anchor)).norm();
}

void MeasurementSimulator::ranges(const Eigen::Vector3d& truth, std::span<const int> anchors,
                                  std::vector<RangeMeasurement>& out) {
  out.clear();
  for (int a : anchors)
    out.push_back({a, std::max(0.0, distance(truth, a) + simulation_.sigma * rng_.normal())});
  if (range_nlos_) {
    range_nlos_->apply(out);
    for (RangeMeasurement& m : out) m.range = std::max(0.0, m.range);
  }
}

void MeasurementSimulator::tdoas(const Eigen::Vector3d& truth, std::span<const int> anchors,
                                 std::vector<TdoaMeasurement>& out) {
  out.clear();
  for (std::size_t j = 1; j < anchors.size(); ++j) {
    const int a = simulation_.pairs == TdoaPairs::star ? anchors[0] : anchors[j - 1], b = anchors[j];
    const double arrival_a = distance(truth, a) + simulation_.sigma * rng_.normal();
    const double arrival_b = distance(truth, b) + simulation_.sigma * rng_.normal();
    out.push_back({a, b, arrival_b - arrival_a});
  }
  if (tdoa_nlos_) tdoa_nlos_->apply(out);
}

std::uint64_t MeasurementSimulator::outliers() const {
  return (range_nlos_ ? range_nlos_->injected() : 0) + (tdoa_nlos_ ? tdoa_nlos_->injected() : 0);
}

}  // namespace dcoupling
