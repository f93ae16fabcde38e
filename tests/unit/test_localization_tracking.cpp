// Covariance, robust fixes, the range EKF, the RTS smoother and NLOS injection (core API,
// no files): Monte Carlo oracles for the covariances, exact recovery with and without an
// outlier, NEES consistency on simulated constant-velocity motion.
#include <gtest/gtest.h>

#include <Eigen/Cholesky>
#include <Eigen/LU>
#include <cmath>
#include <stdexcept>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/core/random.hpp"
#include "dcoupling/localization/range_localizer.hpp"
#include "dcoupling/localization/range_tracker.hpp"
#include "eigen_testing.hpp"
#include "localization_fixtures.hpp"

using namespace dcoupling;
using dcoupling::testing::square_room;

namespace {

std::vector<RangeMeasurement> exact_ranges(const Eigen::MatrixXd& anchors, const Eigen::VectorXd& x) {
  std::vector<RangeMeasurement> m;
  for (int a = 0; a < anchors.cols(); ++a) m.push_back({a, (anchors.col(a) - x).norm()});
  return m;
}

/// Empirical covariance of `samples` (n x N) about their mean.
Eigen::MatrixXd sample_covariance(const Eigen::MatrixXd& samples) {
  const Eigen::VectorXd mean = samples.rowwise().mean();
  const Eigen::MatrixXd centred = samples.colwise() - mean;
  return centred * centred.transpose() / static_cast<double>(samples.cols() - 1);
}

/// |A - B| <= tol |B| in the Frobenius norm, printing both.
::testing::AssertionResult relatively_near(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b, double tol) {
  const double gap = (a - b).norm() / b.norm();
  if (gap <= tol) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "relative gap " << gap << " > " << tol << "\nA =\n"
                                       << a << "\nB =\n"
                                       << b;
}

}  // namespace

TEST(LocalizerCovariance, LinearAndRefinedMatchMonteCarlo) {
  const Eigen::MatrixXd anchors = square_room();
  const Eigen::Vector2d truth(0.7, -1.1);
  const double sigma = 0.05;
  LocalizerOptions options;
  options.refine = true;
  options.robust = false;
  options.default_range_sigma = sigma;
  RangeLocalizer localizer(anchors, options);
  const int trials = 20000;
  Eigen::MatrixXd linear(2, trials), refined(2, trials);
  Rng rng(15, {1});
  LocateResult at_truth;
  for (int k = 0; k < trials; ++k) {
    std::vector<RangeMeasurement> m = exact_ranges(anchors, truth);
    for (auto& r : m) r.range += sigma * rng.normal();
    const LocateResult result = localizer.locate(m);
    linear.col(k) = result.linear;
    refined.col(k) = result.refined;
  }
  at_truth = localizer.locate(exact_ranges(anchors, truth));
  // First-order propagation is exact to O(sigma^2); 20000 samples: about 1 % sampling error.
  EXPECT_TRUE(relatively_near(sample_covariance(linear), at_truth.linear_covariance, 0.05));
  EXPECT_TRUE(relatively_near(sample_covariance(refined), at_truth.refined_covariance, 0.05));
  // Gauss-Newton is the efficient estimator here: its covariance is smaller.
  EXPECT_LT(at_truth.refined_covariance.trace(), at_truth.linear_covariance.trace());
}

TEST(LocalizerCovariance, PerAnchorSigmaScalesTheGaussNewtonInformation) {
  const Eigen::MatrixXd anchors = square_room();
  const Eigen::Vector2d truth(-0.4, 0.9);
  LocalizerOptions options;
  options.refine = true;
  options.range_sigma.assign(8, 0.1);
  RangeLocalizer localizer(anchors, options);
  const LocateResult r = localizer.locate(exact_ranges(anchors, truth));
  // Oracle written here: (sum u u^T / sigma^2)^-1 with u the unit vectors from the anchors.
  Eigen::Matrix2d information = Eigen::Matrix2d::Zero();
  for (int a = 0; a < 8; ++a) {
    const Eigen::Vector2d u = (truth - anchors.col(a)).normalized();
    information += u * u.transpose() / 0.01;
  }
  EXPECT_EIGEN_NEAR(Eigen::MatrixXd(r.refined_covariance), Eigen::MatrixXd(information.inverse()), 1e-9);
}

TEST(RobustFix, RejectsTheOneOutlierAndRecoversExactly) {
  const Eigen::MatrixXd anchors = square_room();
  RangeLocalizer robust(anchors);
  LocalizerOptions off;
  off.robust = false;
  RangeLocalizer plain(anchors, off);
  Rng rng(15, {2});
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Vector2d truth(rng.uniform(-3, 3), rng.uniform(-2.5, 2.5));
    std::vector<RangeMeasurement> m = exact_ranges(anchors, truth);
    EXPECT_EQ(robust.locate(m).rejected, 0) << "trial " << trial << ": exact ranges all fit";
    const int bad = static_cast<int>(rng.uniform(0, 8));
    // From 1 m: a smaller error can leave every residual of the full fit within 0.45 m, a fit
    // the test calls consistent and leaves alone (the next test checks that rule).
    m[static_cast<std::size_t>(bad)].range += rng.uniform(1.0, 3.0);
    const LocateResult r = robust.locate(m);
    ASSERT_EQ(r.status, LocateStatus::located);
    EXPECT_EQ(r.rejected, 1) << "trial " << trial;
    EXPECT_EQ(r.used_mask, 0xFFu & ~(1u << bad))
        << "trial " << trial << ": anchor " << bad << " is the outlier";
    EXPECT_EQ(r.anchors_used, 7);
    EXPECT_EIGEN_NEAR(Eigen::VectorXd(r.linear), Eigen::VectorXd(truth), 1e-9) << "trial " << trial;
    const LocateResult p = plain.locate(m);
    EXPECT_EQ(p.rejected, 0);
    EXPECT_GT((p.linear - truth).norm(), 0.01)
        << "trial " << trial << ": without the test the outlier moves the fix";
  }
}

TEST(RobustFix, TwoOutliersInOneFixAreRejectedTogether) {
  // One left-out range cannot explain two outliers (the rest stays inconsistent); the pair can.
  const Eigen::MatrixXd anchors = square_room();
  RangeLocalizer robust(anchors);
  Rng rng(16, {2});
  for (int trial = 0; trial < 50; ++trial) {
    const Eigen::Vector2d truth(rng.uniform(-3, 3), rng.uniform(-2.5, 2.5));
    std::vector<RangeMeasurement> m = exact_ranges(anchors, truth);
    const int first = static_cast<int>(rng.uniform(0, 8)),
              second = (first + 1 + static_cast<int>(rng.uniform(0, 7))) % 8;
    m[static_cast<std::size_t>(first)].range += rng.uniform(1.0, 3.0);
    m[static_cast<std::size_t>(second)].range += rng.uniform(1.0, 3.0);
    const LocateResult r = robust.locate(m);
    EXPECT_EQ(r.robust, RobustVerdict::rejected) << "trial " << trial;
    EXPECT_EQ(r.rejected, 2) << "trial " << trial;
    EXPECT_EQ(r.used_mask, 0xFFu & ~(1u << first) & ~(1u << second)) << "trial " << trial;
    EXPECT_EIGEN_NEAR(Eigen::VectorXd(r.linear), Eigen::VectorXd(truth), 1e-9) << "trial " << trial;
  }
}

TEST(RobustFix, RejectsOnlyWhenTheRestIsConsistentAndNeverFromAConsistentFit) {
  // Noisy ranges (up to +-0.6 m, some fits inconsistent, some not) with or without one
  // outlier: whatever the test does, a rejection leaves ranges that all fit within
  // robust_fit x threshold (0.45 m) and drops ranges that miss that fit by more than the
  // threshold; a fit called consistent has every residual within 0.45 m and rejects nothing.
  const Eigen::MatrixXd anchors = square_room();
  RangeLocalizer robust(anchors);
  LocalizerOptions all;
  all.robust = false;
  RangeLocalizer plain(anchors, all);
  Rng rng(17, {2});
  int verdicts[4] = {};
  for (int trial = 0; trial < 400; ++trial) {
    const Eigen::Vector2d truth(rng.uniform(-3, 3), rng.uniform(-2.5, 2.5));
    std::vector<RangeMeasurement> m = exact_ranges(anchors, truth);
    const double spread = rng.uniform(0.0, 0.6);
    for (auto& r : m) r.range += rng.uniform(-spread, spread);
    if (trial % 2) m[static_cast<std::size_t>(rng.uniform(0, 8))].range += rng.uniform(0.5, 3.0);
    const LocateResult r = robust.locate(m);
    ++verdicts[static_cast<int>(r.robust)];
    const auto residual = [&](int a) {
      return m[static_cast<std::size_t>(a)].range - (r.linear - anchors.col(a)).norm();
    };
    if (r.robust == RobustVerdict::rejected) {
      for (int a = 0; a < 8; ++a)
        if (r.used_mask >> a & 1U)
          EXPECT_LE(std::abs(residual(a)), 0.45 + 1e-12) << "trial " << trial << ": kept anchor " << a;
        else
          EXPECT_GT(std::abs(residual(a)), 0.5) << "trial " << trial << ": rejected anchor " << a;
    } else {
      EXPECT_EQ(r.rejected, 0) << "trial " << trial;
      EXPECT_EQ(r.used_mask, 0xFFu);
      EXPECT_EIGEN_NEAR(Eigen::VectorXd(r.linear), Eigen::VectorXd(plain.locate(m).linear), 0.0);
      if (r.robust == RobustVerdict::consistent) {
        for (int a = 0; a < 8; ++a) EXPECT_LE(std::abs(residual(a)), 0.45) << "trial " << trial;
      }
    }
  }
  // Every case happens in the sample, so none of the checks above is vacuous.
  EXPECT_GT(verdicts[static_cast<int>(RobustVerdict::consistent)], 20);
  EXPECT_GT(verdicts[static_cast<int>(RobustVerdict::rejected)], 20);
  EXPECT_GT(verdicts[static_cast<int>(RobustVerdict::unexplained)], 5);
}

TEST(RobustFix, NeedsTwoSpareAnchorsAndKeepsNPlusOne) {
  Eigen::MatrixXd anchors(2, 4);
  anchors << 0, 4, 4, 0, 0, 0, 4, 4;
  RangeLocalizer localizer(anchors);
  const Eigen::Vector2d truth(1, 2);
  std::vector<RangeMeasurement> m = exact_ranges(anchors, truth);
  m[0].range += 2.0;
  const LocateResult four = localizer.locate(m);
  EXPECT_EQ(four.rejected, 1);
  EXPECT_EIGEN_NEAR(Eigen::VectorXd(four.linear), Eigen::VectorXd(truth), 1e-9);
  m.pop_back();  // 3 anchors = n + 1: no redundancy, no test
  EXPECT_EQ(localizer.locate(m).rejected, 0);
  EXPECT_EQ(localizer.locate(m).anchors_used, 3);
}

TEST(RangeTracker, ExactRangesConvergeToPositionAndVelocity) {
  const Eigen::MatrixXd anchors = square_room();
  TrackerOptions options;
  options.process_noise = 1e-4;
  options.range_sigma = 0.01;
  RangeTracker tracker(anchors, options);
  TrackState state;
  const Eigen::Vector2d start(-2.0, -1.0), velocity(0.3, 0.2);
  TrackStep step;
  for (int k = 0; k <= 100; ++k) {
    const double t = 0.1 * k;
    step = tracker.update(state, t, exact_ranges(anchors, start + t * velocity));
    EXPECT_EQ(step.status, k == 0 ? TrackStatus::started : TrackStatus::updated);
    EXPECT_EQ(step.rejected, 0) << "step " << k;
  }
  EXPECT_EIGEN_NEAR(Eigen::VectorXd(step.filtered.head(2)), Eigen::VectorXd(start + 10.0 * velocity), 1e-4);
  EXPECT_EIGEN_NEAR(Eigen::VectorXd(step.filtered.tail(2)), Eigen::VectorXd(velocity), 1e-3);
}

// The predict step, written out from the model (constant velocity, white acceleration of
// density q): x- = F x, P- = F P F^T + Q, F = [I, dt I; 0, I],
// Q = q [dt^3/3 I, dt^2/2 I; dt^2/2 I, dt I] (the exact discretisation the NEES test simulates).
TEST(RangeTracker, PredictIsConstantVelocityWithWhiteAccelerationNoise) {
  const Eigen::MatrixXd anchors = square_room();
  TrackerOptions options;
  options.process_noise = 0.7;
  RangeTracker tracker(anchors, options);
  TrackState state;
  ASSERT_EQ(tracker.update(state, 1.0, exact_ranges(anchors, Eigen::Vector2d(0.4, -0.2))).status,
            TrackStatus::started);
  // A moving state with every block of P correlated, so each term of F P F^T counts.
  Eigen::Matrix4d M;
  M << 0.3, 0.1, -0.2, 0.05, 0.0, 0.25, 0.1, -0.1, 0.0, 0.0, 0.4, 0.2, 0.0, 0.0, 0.0, 0.35;
  const Eigen::Matrix4d P = M * M.transpose();
  const Eigen::Vector4d x(0.4, -0.2, 0.3, -0.5);
  state.x = x;
  state.P = P;
  const double dt = 0.25, q = options.process_noise;
  const TrackStep step = tracker.update(state, 1.0 + dt, exact_ranges(anchors, Eigen::Vector2d(0.5, -0.3)));
  ASSERT_EQ(step.status, TrackStatus::updated);
  Eigen::Matrix4d F = Eigen::Matrix4d::Identity(), Q = Eigen::Matrix4d::Zero();
  F.topRightCorner<2, 2>() = dt * Eigen::Matrix2d::Identity();
  Q.topLeftCorner<2, 2>() = q * dt * dt * dt / 3 * Eigen::Matrix2d::Identity();
  Q.topRightCorner<2, 2>() = Q.bottomLeftCorner<2, 2>() = q * dt * dt / 2 * Eigen::Matrix2d::Identity();
  Q.bottomRightCorner<2, 2>() = q * dt * Eigen::Matrix2d::Identity();
  EXPECT_EQ(step.dt, dt);
  EXPECT_EIGEN_NEAR(Eigen::VectorXd(step.predicted), Eigen::VectorXd(F * x), 1e-15);
  EXPECT_EIGEN_NEAR(Eigen::MatrixXd(step.predicted_cov), Eigen::MatrixXd(F * P * F.transpose() + Q), 1e-14);
}

TEST(RangeTracker, OneAnchorPerEpochStillUpdatesAndWaitingIsReported) {
  const Eigen::MatrixXd anchors = square_room();
  RangeTracker tracker(anchors);
  TrackState state;
  const Eigen::Vector2d x(0.5, 0.5);
  std::vector<RangeMeasurement> one = {{3, (anchors.col(3) - x).norm()}};
  const TrackStep waiting = tracker.update(state, 0.0, one);
  EXPECT_EQ(waiting.status, TrackStatus::waiting);
  EXPECT_EQ(waiting.locate_status, LocateStatus::too_few_anchors);
  EXPECT_FALSE(state.started);
  tracker.update(state, 0.1, exact_ranges(anchors, x));
  const TrackStep single = tracker.update(state, 0.2, one);
  EXPECT_EQ(single.status, TrackStatus::updated);
  EXPECT_EQ(single.used, 1);
  // One range shrinks the variance along its direction (anchor 3 is on +x) only.
  EXPECT_LT(single.filtered_cov(0, 0), single.predicted_cov(0, 0));
  EXPECT_NEAR(single.filtered_cov(1, 1), single.predicted_cov(1, 1), 0.05 * single.predicted_cov(1, 1));
}

TEST(RangeTracker, GateRejectsAnNlosRangeAndNothingElse) {
  const Eigen::MatrixXd anchors = square_room();
  // The tracker's sigma is the noise's own: at the default 0.12 m any gate keeps every good
  // range, and a sqrt(3) sigma gate (gate^2 -> gate) would pass this test.
  TrackerOptions options;
  options.range_sigma = 0.03;
  RangeTracker tracker(anchors, options);
  TrackState state;
  Rng rng(15, {3});
  const Eigen::Vector2d x0(0.2, -0.3), v(0.2, 0.1);
  int rejected_good = 0;
  for (int k = 0; k < 200; ++k) {
    const double t = 0.1 * k;
    std::vector<RangeMeasurement> m = exact_ranges(anchors, x0 + t * v);
    for (auto& r : m) r.range += 0.03 * rng.normal();
    const bool outlier = k > 20 && k % 10 == 0;
    if (outlier) m[static_cast<std::size_t>(k % 8)].range += 1.0;
    const TrackStep step = tracker.update(state, t, m);
    if (outlier) {
      EXPECT_GE(step.rejected, 1) << "step " << k;
    } else {
      rejected_good += step.rejected;
    }
    if (k > 20) {
      EXPECT_LT((step.filtered.head(2) - (x0 + t * v)).norm(), 0.1) << "step " << k;
    }
  }
  EXPECT_LE(rejected_good, 10) << "gate 3 sigma keeps about 99.7 % of good ranges";
}

// Simulated truth from the filter's own model: the NEES must follow chi-square(2).
TEST(RangeTracker, NeesIsConsistentOnItsOwnModel) {
  const Eigen::MatrixXd anchors = square_room();
  TrackerOptions options;
  options.process_noise = 0.2;
  options.range_sigma = 0.05;
  options.gate = 0;
  RangeTracker tracker(anchors, options);
  Rng rng(15, {4});
  int inside = 0, count = 0;
  std::vector<TrackStep> steps;
  std::vector<Eigen::Vector2d> truths;
  TrackState state;
  Eigen::Vector2d p(0, 0), v(0.1, 0);
  const double dt = 0.1, q = options.process_noise;
  for (int k = 0; k < 3000; ++k) {
    // Exact discretisation of white acceleration: (p, v) increments with covariance Q.
    const double w1 = rng.normal(), w2 = rng.normal();
    for (int axis = 0; axis < 2; ++axis) {
      const double a = axis == 0 ? w1 : w2, b = rng.normal();
      const double dv = std::sqrt(q * dt) * a;
      const double dp = std::sqrt(q * dt * dt * dt / 12.0) * b + 0.5 * dt * dv;
      p[axis] += v[axis] * dt + dp;
      v[axis] += dv;
    }
    p = p.cwiseMax(-2.5).cwiseMin(2.5);  // stay in the room (rarely active)
    std::vector<RangeMeasurement> m = exact_ranges(anchors, p);
    for (auto& r : m) r.range += options.range_sigma * rng.normal();
    const TrackStep step = tracker.update(state, dt * k, m);
    steps.push_back(step);
    truths.push_back(p);
    if (k < 50) continue;  // after the start transient
    const Eigen::Vector2d e = step.filtered.head(2) - p;
    const Eigen::Matrix2d P = step.filtered_cov.topLeftCorner(2, 2);
    ++count;
    if (e.dot(P.ldlt().solve(e)) <= 5.991464547107979) ++inside;
  }
  const double fraction = static_cast<double>(inside) / count;
  EXPECT_GT(fraction, 0.92);
  EXPECT_LT(fraction, 0.975);

  // RTS: smaller covariance and smaller error than the filter, equal at the last step.
  std::vector<TrackVector> smoothed;
  std::vector<TrackMatrix> smoothed_cov;
  rts_smooth(steps, smoothed, smoothed_cov);
  double filtered2 = 0, smoothed2 = 0;
  int smooth_inside = 0;
  for (std::size_t k = 50; k < steps.size(); ++k) {
    filtered2 += (steps[k].filtered.head(2) - truths[k]).squaredNorm();
    smoothed2 += (smoothed[k].head(2) - truths[k]).squaredNorm();
    EXPECT_LE(smoothed_cov[k].trace(), steps[k].filtered_cov.trace() + 1e-15) << "step " << k;
    const Eigen::Vector2d e = smoothed[k].head(2) - truths[k];
    if (e.dot(smoothed_cov[k].topLeftCorner(2, 2).ldlt().solve(e)) <= 5.991464547107979) ++smooth_inside;
  }
  EXPECT_LT(smoothed2, 0.8 * filtered2);
  EXPECT_GT(static_cast<double>(smooth_inside) / count, 0.92);
  EXPECT_EIGEN_NEAR(Eigen::VectorXd(smoothed.back()), Eigen::VectorXd(steps.back().filtered), 0.0);
}

TEST(RangeTracker, GuardsItsContractAndOptions) {
  const Eigen::MatrixXd anchors = square_room();
  RangeTracker tracker(anchors);
  TrackState state;
  tracker.update(state, 0, exact_ranges(anchors, Eigen::Vector2d(0, 0)));
  std::vector<RangeMeasurement> bad = {{9, 1.0}};
  EXPECT_THROW(tracker.update(state, 0.1, bad), std::invalid_argument);
  bad = {{1, -1.0}};
  EXPECT_THROW(tracker.update(state, 0.1, bad), std::invalid_argument);
  bad = {{1, 1.0}, {1, 1.0}};
  EXPECT_THROW(tracker.update(state, 0.1, bad), std::invalid_argument);
  TrackerOptions options;
  options.range_sigma = 0;
  try {
    options.validate(8, 2);
    ADD_FAILURE() << "range sigma 0 accepted";
  } catch (const InvalidInput& e) {
    EXPECT_EQ(e.field(), "range sigma");
    EXPECT_STREQ(e.what(), "range sigma: expected a finite number > 0, got 0");
  }
  EXPECT_THROW(RangeTracker(anchors, options), std::invalid_argument);
}

TEST(NlosInjector, SeededFractionAndRange) {
  NlosInjection injection;
  injection.fraction = 0.05;
  injection.seed = 7;
  NlosInjector a(injection), b(injection);
  std::vector<RangeMeasurement> ra(100000, {0, 1.0}), rb = ra;
  a.apply(ra);
  b.apply(rb);
  int changed = 0;
  for (std::size_t i = 0; i < ra.size(); ++i) {
    EXPECT_EQ(ra[i].range, rb[i].range);
    if (ra[i].range != 1.0) {
      ++changed;
      EXPECT_GE(ra[i].range, 1.5);
      EXPECT_LT(ra[i].range, 4.0);
    }
  }
  EXPECT_EQ(static_cast<std::uint64_t>(changed), a.injected());
  // Binomial(1e5, 0.05): mean 5000, sd 69; 5 sd either side.
  EXPECT_NEAR(changed, 5000, 345);
  injection.fraction = 1.5;
  EXPECT_THROW(NlosInjector{injection}, std::invalid_argument);
}
