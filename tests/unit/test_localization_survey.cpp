// The anchor survey (core API, dcoupling::survey): exact recovery up to a rigid motion from
// exact ranges in 2-D (planar, with heights) and 3-D, the gauge, the prior's frame,
// robustness to NLOS ranges, anchor-to-anchor ranges, covariance scaling, bad data.
#include <gtest/gtest.h>

#include <cmath>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/core/random.hpp"
#include "dcoupling/geometry/kabsch.hpp"
#include "dcoupling/localization/anchor_survey.hpp"
#include "eigen_testing.hpp"

using namespace dcoupling;

namespace {

struct Scene {
  Eigen::MatrixXd anchors;  // d x p
  Eigen::MatrixXd path;     // d x m
  SurveyProblem problem;
};

/// Anchors around a room, a random walk inside it, ranges from every position to every
/// anchor (planar: anchors at za, tags at zt).
Scene make_scene(std::uint64_t seed, int d, int p, int m, double noise, double za = 1.0, double zt = 0.9) {
  Rng rng(seed);
  Scene s;
  s.anchors.resize(d, p);
  for (int j = 0; j < p; ++j) {
    const double angle = 2 * 3.141592653589793 * j / p + rng.uniform(-0.2, 0.2);
    s.anchors(0, j) = 4 * std::cos(angle);
    s.anchors(1, j) = 3 * std::sin(angle);
    if (d == 3) s.anchors(2, j) = rng.uniform(0, 3);
  }
  s.path.resize(d, m);
  Eigen::VectorXd x = Eigen::VectorXd::Zero(d);
  for (int k = 0; k < m; ++k) {
    for (int c = 0; c < d; ++c)
      x[c] = std::clamp(x[c] + rng.uniform(-0.3, 0.3), c == 2 ? 0.2 : -2.5, c == 2 ? 2.8 : 2.5);
    s.path.col(k) = x;
  }
  s.problem.anchor_count = p;
  s.problem.position_count = m;
  s.problem.dimension = d;
  if (d == 2) {
    s.problem.anchor_height = za;
    s.problem.tag_height = zt;
  }
  const double dz = d == 2 ? za - zt : 0;
  for (int k = 0; k < m; ++k)
    for (int j = 0; j < p; ++j) {
      const double r = std::sqrt((s.path.col(k) - s.anchors.col(j)).squaredNorm() + dz * dz);
      s.problem.ranges.push_back({j, k, r + noise * rng.normal()});
    }
  return s;
}

double aligned_rmsd(const Eigen::MatrixXd& estimate, const Eigen::MatrixXd& truth) {
  KabschAligner aligner(static_cast<int>(truth.rows()), static_cast<int>(truth.cols()));
  aligner.align(estimate, truth);
  return aligner.rmsd();
}

}  // namespace

TEST(AnchorSurvey, ExactPlanarRangesRecoverAnchorsUpToARigidMotionInTheGauge) {
  for (std::uint64_t seed : {1u, 2u, 3u}) {
    const Scene s = make_scene(seed, 2, 6, 300, 0.0);
    const SurveyResult r = survey_anchors(s.problem);
    EXPECT_LT(aligned_rmsd(r.anchors, s.anchors), 1e-6) << "seed " << seed;
    EXPECT_LT(aligned_rmsd(r.positions, s.path), 1e-6) << "seed " << seed;
    EXPECT_EQ(r.anchors.col(0).norm(), 0.0) << "anchor 0 is the origin";
    EXPECT_EQ(r.anchors(1, 1), 0.0) << "anchor 1 on the x axis";
    EXPECT_GT(r.anchors(0, 1), 0.0) << "on +x";
    EXPECT_GT(r.anchors(1, 2), 0.0) << "anchor 2 on the +y side";
    EXPECT_EQ(r.ranges_rejected, 0);
    EXPECT_EQ(r.ranges_used, 6 * 300);
    EXPECT_LT(r.residual_rms, 1e-6);
    EXPECT_EQ(r.starts, 3);
  }
}

/// Largest difference between the two anchor sets' pairwise distances: zero exactly when
/// they agree up to a rotation, translation or reflection (ranges cannot tell handedness).
double distance_mismatch(const Eigen::MatrixXd& a, const Eigen::MatrixXd& b) {
  double worst = 0;
  for (Eigen::Index i = 0; i < a.cols(); ++i)
    for (Eigen::Index j = i + 1; j < a.cols(); ++j)
      worst = std::max(worst, std::abs((a.col(i) - a.col(j)).norm() - (b.col(i) - b.col(j)).norm()));
  return worst;
}

// 3-D without a prior: the bound-MDS starts alone leave tag positions trapped in local
// minima of their own ranges on many scenes (seed 4 among them); refixing them from the
// solved anchors recovers these scenes exactly (docs/localization.md).
TEST(AnchorSurvey, Exact3DRangesRecoverAnchorsWithoutAPrior) {
  for (std::uint64_t seed : {4u, 5u, 6u}) {
    const Scene s = make_scene(seed, 3, 7, 300, 0.0);
    const SurveyResult r = survey_anchors(s.problem);
    EXPECT_LT(r.residual_rms, 1e-6) << "seed " << seed;
    EXPECT_LT(distance_mismatch(r.anchors, s.anchors), 1e-6) << "seed " << seed;
    if (seed != 4) continue;
    EXPECT_GE(r.refixes, 1);
    SurveyOptions without;
    without.refix_rounds = 0;
    EXPECT_GT(survey_anchors(s.problem, without).residual_rms, 1e-3) << "the local minimum refixing escapes";
  }
}

// The gauge without a prior; recovery in the truth's frame with a rough prior (0.3 m).
TEST(AnchorSurvey, Exact3DRangesRecoverAnchors) {
  Scene s = make_scene(4, 3, 7, 300, 0.0);
  const SurveyResult r = survey_anchors(s.problem);
  EXPECT_EQ(r.anchors.col(0).norm(), 0.0);
  EXPECT_EQ(r.anchors(1, 1), 0.0);
  EXPECT_EQ(r.anchors(2, 1), 0.0);
  EXPECT_EQ(r.anchors(2, 2), 0.0) << "anchor 2 in the z = 0 plane";
  EXPECT_GT(r.anchors(1, 2), 0.0);
  EXPECT_GT(r.anchors(2, 3), 0.0) << "anchor 3 on the +z side";
  Rng rng(4, {1});
  Eigen::MatrixXd prior = s.anchors;
  for (Eigen::Index i = 0; i < prior.size(); ++i) prior.data()[i] += rng.uniform(-0.3, 0.3);
  s.problem.prior = prior;
  const SurveyResult seeded = survey_anchors(s.problem);
  EXPECT_LT(aligned_rmsd(seeded.anchors, s.anchors), 1e-6);
  EXPECT_LT(seeded.residual_rms, 1e-6);
}

TEST(AnchorSurvey, PriorGivesItsFrameWhicheverItsHandedness) {
  for (const bool mirrored : {false, true}) {
    Scene s = make_scene(5, 2, 6, 300, 0.0);
    if (mirrored) s.anchors.row(1) *= -1.0;  // clockwise anchors: the ranges are the mirrored scene's
    if (mirrored) s.path.row(1) *= -1.0;
    Rng rng(5, {1});
    Eigen::MatrixXd prior = s.anchors;
    for (Eigen::Index i = 0; i < prior.size(); ++i) prior.data()[i] += rng.uniform(-0.1, 0.1);
    s.problem.prior = prior;
    const SurveyResult r = survey_anchors(s.problem);
    EXPECT_EQ(r.starts, 1);
    // The exact anchors, moved by the best superposition onto the noisy prior: within the
    // prior's noise of the truth, and exactly congruent to it.
    EXPECT_LT(aligned_rmsd(r.anchors, s.anchors), 1e-6);
    EXPECT_LT((r.anchors - s.anchors).colwise().norm().maxCoeff(), 0.15);
    KabschAligner aligner(2, 6);
    aligner.align(r.anchors, prior);
    EXPECT_LT((aligner.rotation() - Eigen::MatrixXd::Identity(2, 2)).norm(), 1e-9) << "already aligned";
    EXPECT_NEAR(r.prior_rmsd, aligner.rmsd(), 1e-9);
  }
}

TEST(AnchorSurvey, HuberLossSurvivesNlosRanges) {
  Scene s = make_scene(6, 2, 8, 400, 0.02);
  const SurveyResult clean = survey_anchors(s.problem);
  Rng rng(6, {2});
  int injected = 0;
  for (SurveyRange& r : s.problem.ranges)
    if (rng.uniform01() < 0.05) {
      r.range += rng.uniform(0.5, 3.0);
      ++injected;
    }
  const SurveyResult robust = survey_anchors(s.problem);
  EXPECT_LT(aligned_rmsd(robust.anchors, s.anchors), 0.02);
  EXPECT_NEAR(robust.ranges_rejected, injected, 0.1 * injected);
  // The deviations come from the inliers: about what the clean ranges give (the outliers'
  // squares in the scale made them several times larger), and about the actual errors.
  const double ratio = robust.anchor_std.norm() / clean.anchor_std.norm();
  EXPECT_GT(ratio, 0.8);
  EXPECT_LT(ratio, 1.5);
  SurveyOptions plain;
  plain.loss_scale = 100;  // Huber with a huge scale: plain least squares
  const SurveyResult squared = survey_anchors(s.problem, plain);
  EXPECT_GT(aligned_rmsd(squared.anchors, s.anchors), 3 * aligned_rmsd(robust.anchors, s.anchors));
}

TEST(AnchorSurvey, AnchorRangesJoinTheProblem) {
  Scene s = make_scene(7, 2, 5, 200, 0.0);
  for (int a = 0; a < 5; ++a)
    for (int b = a + 1; b < 5; ++b)
      s.problem.anchor_ranges.push_back({a, b, (s.anchors.col(a) - s.anchors.col(b)).norm()});
  const SurveyResult r = survey_anchors(s.problem);
  EXPECT_EQ(r.ranges_used, 5 * 200 + 10);
  EXPECT_LT(aligned_rmsd(r.anchors, s.anchors), 1e-6);
}

TEST(AnchorSurvey, StandardDeviationsScaleWithTheNoise) {
  const SurveyResult low = survey_anchors(make_scene(8, 2, 6, 300, 0.01).problem);
  const SurveyResult high = survey_anchors(make_scene(8, 2, 6, 300, 0.03).problem);
  EXPECT_EQ(low.anchor_std.col(0).norm(), 0.0) << "the origin anchor is fixed by the gauge";
  EXPECT_EQ(low.anchor_std(1, 1), 0.0) << "anchor 1's y is fixed by the gauge";
  for (int j = 1; j < 6; ++j) {
    EXPECT_GT(low.anchor_std(0, j), 0.0);
    EXPECT_NEAR(high.anchor_std(0, j) / low.anchor_std(0, j), 3.0, 0.5) << "anchor " << j;
  }
}

TEST(AnchorSurvey, BadDataNamesTheAnchor) {
  Scene s = make_scene(9, 2, 5, 100, 0.0);
  // Anchor 4 heard from two positions only.
  std::erase_if(s.problem.ranges, [](const SurveyRange& r) { return r.anchor == 4 && r.position >= 2; });
  try {
    survey_anchors(s.problem);
    FAIL() << "expected an InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_EQ(e.field(), "anchor");
    EXPECT_EQ(e.entries(), std::vector<std::size_t>{4});
    EXPECT_STREQ(
        e.what(),
        "anchor[4]: expected ranges from at least 3 tag positions (each with 3 or more anchors), got 2");
  }
  // A straight path: every anchor's mirror image fits too.
  Scene line = make_scene(10, 2, 5, 100, 0.0);
  for (int k = 0; k < 100; ++k) line.path.col(k) << -2.0 + 0.04 * k, 0.3;
  line.problem.ranges.clear();
  for (int k = 0; k < 100; ++k)
    for (int j = 0; j < 5; ++j)
      line.problem.ranges.push_back(
          {j, k, std::sqrt((line.path.col(k) - line.anchors.col(j)).squaredNorm() + 0.01)});
  try {
    survey_anchors(line.problem);
    FAIL() << "expected an InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_EQ(e.entries(), std::vector<std::size_t>{0});
    EXPECT_NE(std::string(e.what()).find("collinear path"), std::string::npos) << e.what();
  }
  SurveyProblem bad = s.problem;
  bad.ranges[3].range = -1;
  EXPECT_THROW(survey_anchors(bad), InvalidInput);
  SurveyOptions options;
  options.loss_scale = 0;
  EXPECT_THROW(survey_anchors(s.problem, options), std::invalid_argument);
}

// SurveyOptions::cancel (the Python package's Ctrl-C): a set flag stops the solve at its
// first iteration and the result says so; a clear flag changes nothing.
TEST(AnchorSurvey, CancelFlagStopsTheSolve) {
  const Scene s = make_scene(4, 2, 6, 300, 0.05);
  const SurveyResult plain = survey_anchors(s.problem);
  std::atomic<bool> cancel{false};
  SurveyOptions options;
  options.cancel = &cancel;
  const SurveyResult clear = survey_anchors(s.problem, options);
  EXPECT_EQ(clear.anchors, plain.anchors);
  EXPECT_EQ(clear.termination, plain.termination);
  cancel = true;
  const SurveyResult stopped = survey_anchors(s.problem, options);
  EXPECT_EQ(stopped.termination, "cancelled");
  EXPECT_FALSE(stopped.converged);
  EXPECT_NE(plain.termination, "cancelled");
}

// The reported deviations against Monte Carlo: the same anchors and path, fresh range noise per
// trial; each estimate moved into the gauge frame (anchor 0 at the origin, anchor 1 on +x) where
// the deviations are stated. The deviations come from the information matrix with the positions
// eliminated (a Schur complement per position), so this checks that elimination too.
TEST(AnchorSurvey, StandardDeviationsMatchTheSpreadOverNoiseDraws) {
  const double noise = 0.02;
  Scene scene = make_scene(21, 2, 6, 150, 0.0);
  // The truth in its own gauge frame, as the prior (so the prior frame is the gauge frame).
  Eigen::MatrixXd truth = scene.anchors.colwise() - scene.anchors.col(0);
  const double angle = std::atan2(truth(1, 1), truth(0, 1));
  Eigen::Matrix2d to_x;
  to_x << std::cos(angle), std::sin(angle), -std::sin(angle), std::cos(angle);
  truth = to_x * truth;
  scene.problem.prior = truth;
  const std::vector<SurveyRange> exact = scene.problem.ranges;
  Rng rng(21, {1});
  const int trials = 60;
  Eigen::MatrixXd sum = Eigen::MatrixXd::Zero(2, 6), sum2 = sum, reported = sum;
  for (int t = 0; t < trials; ++t) {
    for (std::size_t i = 0; i < exact.size(); ++i)
      scene.problem.ranges[i].range = exact[i].range + noise * rng.normal();
    const SurveyResult r = survey_anchors(scene.problem);
    Eigen::MatrixXd a = r.anchors.colwise() - r.anchors.col(0);
    const double theta = std::atan2(a(1, 1), a(0, 1));
    Eigen::Matrix2d rot;
    rot << std::cos(theta), std::sin(theta), -std::sin(theta), std::cos(theta);
    a = rot * a;
    sum += a;
    sum2 += a.cwiseProduct(a);
    reported += r.anchor_std;
  }
  const Eigen::MatrixXd mean = sum / trials;
  const Eigen::MatrixXd spread = ((sum2 / trials - mean.cwiseProduct(mean)) * trials / (trials - 1.0)).cwiseSqrt();
  reported /= trials;
  double spread_total = 0, reported_total = 0;
  for (int j = 1; j < 6; ++j)
    for (int c = 0; c < 2; ++c) {
      if (j == 1 && c == 1) continue;  // held by the gauge
      SCOPED_TRACE("anchor " + std::to_string(j) + " coordinate " + std::to_string(c));
      EXPECT_GT(reported(c, j) / spread(c, j), 0.7);
      EXPECT_LT(reported(c, j) / spread(c, j), 1.4);
      spread_total += spread(c, j), reported_total += reported(c, j);
    }
  EXPECT_NEAR(reported_total / spread_total, 1.0, 0.15) << reported << "\nvs\n" << spread;
}

TEST(AnchorSurvey, ToleranceOptionsReachTheSolver) {
  Scene scene = make_scene(9, 2, 6, 200, 0.02);
  // A rough prior: one start, so the final solve does all the iterations.
  Eigen::MatrixXd prior = scene.anchors;
  prior.row(0).array() += 0.3;
  prior(1, 2) -= 0.4;
  scene.problem.prior = prior;
  SurveyOptions tight, loose;
  loose.function_tolerance = 1e-3;
  loose.parameter_tolerance = 1e-3;
  const SurveyResult t = survey_anchors(scene.problem, tight), l = survey_anchors(scene.problem, loose);
  EXPECT_LT(l.iterations, t.iterations) << l.termination << " / " << t.termination;
  EXPECT_LT(aligned_rmsd(l.anchors, scene.anchors), 0.05);
  SurveyOptions bad;
  bad.gradient_tolerance = 0;
  try {
    survey_anchors(scene.problem, bad);
    ADD_FAILURE() << "a zero tolerance was accepted";
  } catch (const InvalidInput& e) {
    EXPECT_EQ(e.field(), "gradient tolerance");
  }
}

// The survey's own Levenberg-Marquardt (SurveySolver::schur, the default: positions eliminated
// one at a time, nothing stored per range) against Ceres on the same problems: the same anchors
// to 1e-6 m (the solvers' tolerances, not the data, set the gap), the same residuals, and about
// as many iterations (an exact Schur step is the Gauss-Newton step of the whole problem).
TEST(AnchorSurvey, SchurSolverMatchesCeres) {
  if (!DCOUPLING_TEST_CERES) GTEST_SKIP() << "built without Ceres (DCOUPLING_WITH_CERES=OFF or not found)";
  struct Case {
    const char* name;
    Scene scene;
    SurveyOptions options;
  };
  std::vector<Case> cases;
  cases.push_back({"planar, noisy", make_scene(11, 2, 8, 120, 0.03), {}});
  {
    Scene s = make_scene(12, 2, 7, 150, 0.02);
    Rng rng(12, {5});
    for (SurveyRange& r : s.problem.ranges)
      if (rng.uniform01() < 0.05) r.range += rng.uniform(0.5, 3.0);
    cases.push_back({"planar, 5 % NLOS, Huber", s, {}});
    SurveyOptions cauchy;
    cauchy.loss = SurveyLoss::cauchy;
    cases.push_back({"planar, 5 % NLOS, Cauchy", s, cauchy});
  }
  {
    Scene s = make_scene(13, 2, 6, 100, 0.02);
    s.problem.prior = s.anchors + Eigen::MatrixXd::Constant(2, 6, 0.1);
    cases.push_back({"planar, prior", s, {}});
  }
  {
    Scene s = make_scene(14, 2, 5, 100, 0.01);
    for (int a = 0; a < 5; ++a)
      for (int b = a + 1; b < 5; ++b)
        s.problem.anchor_ranges.push_back({a, b, (s.anchors.col(a) - s.anchors.col(b)).norm() + 0.01});
    cases.push_back({"planar, anchor ranges", s, {}});
  }
  cases.push_back({"3-D, noisy, no prior", make_scene(15, 3, 7, 120, 0.02), {}});
  for (const Case& c : cases) {
    const SurveyResult schur = survey_anchors(c.scene.problem, c.options);  // the default
    SurveyOptions with_ceres = c.options;
    with_ceres.solver = SurveySolver::ceres;
    const SurveyResult ceres = survey_anchors(c.scene.problem, with_ceres);
    EXPECT_TRUE(ceres.converged) << c.name << ": " << ceres.termination;
    EXPECT_TRUE(schur.converged) << c.name << ": " << schur.termination;
    EXPECT_LT((schur.anchors - ceres.anchors).cwiseAbs().maxCoeff(), 1e-6) << c.name;
    EXPECT_NEAR(schur.residual_rms, ceres.residual_rms, 1e-6 * ceres.residual_rms) << c.name;
    EXPECT_EQ(schur.ranges_rejected, ceres.ranges_rejected) << c.name;
    EXPECT_LT((schur.anchor_std - ceres.anchor_std).cwiseAbs().maxCoeff(), 1e-6) << c.name;
    EXPECT_EQ(schur.chosen_start, ceres.chosen_start) << c.name;
    EXPECT_LE(schur.iterations, ceres.iterations + 5) << c.name;
    // Each solver's own termination text ("function tolerance reached (...)" against Ceres'
    // "Function tolerance reached. ..."): both solvers ran.
    EXPECT_NE(schur.termination, ceres.termination) << c.name;
    // And against the truth: as close as Ceres is.
    EXPECT_LT(aligned_rmsd(schur.anchors, c.scene.anchors),
              aligned_rmsd(ceres.anchors, c.scene.anchors) + 1e-6)
        << c.name;
  }
  // Exact ranges: the truth up to the gauge's rigid motion, to the tolerances.
  const Scene exact = make_scene(16, 2, 6, 100, 0.0);
  EXPECT_LT(aligned_rmsd(survey_anchors(exact.problem).anchors, exact.anchors), 1e-6);
}

// The default needs no Ceres; Ceres is there exactly when the build found it (CMake tells the
// test, the library tells the caller), and a build without it refuses the ceres solver by name.
TEST(AnchorSurvey, DefaultIsTheOwnSolverAndCeresIsThereWhenBuiltWithIt) {
  EXPECT_EQ(SurveyOptions{}.solver, SurveySolver::schur);
  EXPECT_TRUE(survey_solver_available(SurveySolver::schur));
  EXPECT_EQ(survey_solver_available(SurveySolver::ceres), static_cast<bool>(DCOUPLING_TEST_CERES));
  const Scene s = make_scene(17, 2, 5, 40, 0.01);
  SurveyOptions with_ceres;
  with_ceres.solver = SurveySolver::ceres;
  if (DCOUPLING_TEST_CERES) {
    EXPECT_TRUE(survey_anchors(s.problem, with_ceres).converged);
    return;
  }
  try {
    survey_anchors(s.problem, with_ceres);
    ADD_FAILURE() << "a build without Ceres ran the ceres solver";
  } catch (const InvalidInput& e) {
    EXPECT_EQ(e.field(), "solver");
    EXPECT_EQ(e.got(), "ceres");
    EXPECT_NE(e.expected().find("built without Ceres"), std::string::npos) << e.what();
  }
}
