// What the io writers only write, each computed in its own layer (so other callers get it): the frame-free
// distance error (geometry), the rigidity policy (predictions) and the one roa.csv writer.
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <cmath>
#include <stdexcept>

#include "dcoupling/analysis/formation_linearization.hpp"
#include "dcoupling/analysis/homing_prediction.hpp"
#include "dcoupling/estimation/pair_set.hpp"
#include "dcoupling/geometry/distance_error.hpp"
#include "dcoupling/io/roa_output.hpp"
#include "dcoupling/scenario/homing_output.hpp"

namespace dcoupling {
namespace {

TEST(MaxDistanceError, ZeroForCongruentSetsAndTheWorstPairOtherwise) {
  const Eigen::MatrixXd square = (Eigen::MatrixXd(2, 4) << 0, 10, 10, 0, 0, 0, 10, 10).finished();
  // A rotation by 30 degrees, a reflection and a translation keep every distance.
  const double c = std::cos(M_PI / 6), s = std::sin(M_PI / 6);
  const Eigen::Matrix2d R = (Eigen::Matrix2d() << c, s, s, -c).finished();
  const Eigen::MatrixXd moved = (R * square).colwise() + Eigen::Vector2d(3, -7);
  EXPECT_LT(max_distance_error(moved, square), 1e-13);
  // Agent 2 moved 1 along x: pair (2, 3) grows from 10 to 11, pair (1, 2) to sqrt(101),
  // pair (0, 2) to sqrt(221) - sqrt(200); the largest is 1.
  Eigen::MatrixXd stretched = square;
  stretched(0, 2) += 1.0;
  EXPECT_DOUBLE_EQ(max_distance_error(stretched, square), 1.0);
}

TEST(FrameworkRigidity, RanksForSmallGroupsNothingBeyondTheLinearisationLimit) {
  const Eigen::MatrixXd square = (Eigen::MatrixXd(2, 4) << 0, 10, 10, 0, 0, 0, 10, 10).finished();
  const auto ring = framework_rigidity(GradientFormation(square, 1.0, {{0, 1}, {1, 2}, {2, 3}, {3, 0}}));
  ASSERT_TRUE(ring.has_value());
  EXPECT_EQ(ring->rank, 4);
  EXPECT_EQ(ring->rigid_rank, 5);
  EXPECT_FALSE(ring->rigid());
  EXPECT_TRUE(framework_rigidity(GradientFormation(square, 1.0))->rigid());
  // n m = 2 x 201 > kMaxLinearizedCoordinates: the SVD is not computed.
  Eigen::MatrixXd line(2, 201);
  for (int k = 0; k < 201; ++k) line.col(k) << k, (k * k) % 7;
  EXPECT_FALSE(framework_rigidity(GradientFormation(line, 1.0, {{0, 1}})).has_value());
  EXPECT_FALSE(linearization_affordable(FormationLawVariant(GradientFormation(line, 1.0, {{0, 1}}))));
  EXPECT_TRUE(linearization_affordable(FormationLawVariant(GradientFormation(square, 1.0))));
}

std::vector<SweepCell> two_cells() {
  SweepCell a, b;
  a.point = {0, 0, -45.0, 0.0};
  a.trials = 4, a.converged = 3, a.diverged = 1, a.undecided = 0;
  a.prediction = Verdict::stable, a.predicted_stable = true;
  b.point = {1, 0, 90.0, 0.0};
  b.trials = 4, b.converged = 0, b.diverged = 3, b.undecided = 1;
  b.prediction = Verdict::marginal, b.predicted_stable = false;
  return {a, b};
}

TEST(RoaCsv, SweepColumnsWrittenExactly) {
  EXPECT_EQ(io::roa_csv(two_cells(), true, false),
            "rotation_deg,trials,converged,diverged,undecided,diverged_fraction,predicted_stable,prediction\n"
            "-45,4,3,1,0,0.25,1,stable\n"
            "90,4,0,3,1,0.75,0,marginal\n");
  EXPECT_EQ(io::roa_csv(two_cells(), true, true).substr(0, 26), "rotation_deg,perturbation,");
}

TEST(RoaCsv, ColumnsFromSeveralSeriesAndRefusesMismatchedGrids) {
  std::vector<SweepCell> a = two_cells(), b = two_cells();
  b[0].diverged = 4;
  using Field = io::RoaColumn::Field;
  EXPECT_EQ(io::roa_csv({&a, &b}, {{"deg", Field::rotation_deg, 0},
                                   {"a_div", Field::diverged, 0},
                                   {"b_div", Field::diverged, 1},
                                   {"b_fraction", Field::diverged_fraction, 1}}),
            "deg,a_div,b_div,b_fraction\n-45,1,4,1\n90,3,3,0.75\n");
  b.pop_back();
  EXPECT_THROW(io::roa_csv({&a, &b}, {{"deg", Field::rotation_deg, 0}}), std::invalid_argument);
  EXPECT_THROW(io::roa_csv({&a}, {{"deg", Field::rotation_deg, 1}}), std::invalid_argument);
}

std::string refusal(const std::vector<std::pair<int, int>>& pairs, int count) {
  try {
    check_index_pairs(pairs, count, "pairs", "anchor", "pair");
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  return "";
}

// One check for the estimator's pairs and the gradient law's edges (the edges' messages are
// in test_gradient_formation.cpp).
TEST(CheckIndexPairs, OutOfRangeSameAndRepeatedPairs) {
  EXPECT_EQ(refusal({{0, 1}, {2, 0}, {1, 2}}, 3), "");
  EXPECT_EQ(refusal({{0, 1}, {0, 3}}, 3), "pairs[1]: expected anchor indices in [0, 2], got [0, 3]");
  EXPECT_EQ(refusal({{-1, 1}}, 3), "pairs[0]: expected anchor indices in [0, 2], got [-1, 1]");
  EXPECT_EQ(refusal({{1, 1}}, 3), "pairs[0]: expected two different anchors, got [1, 1]");
  EXPECT_EQ(refusal({{0, 2}, {1, 2}, {2, 0}}, 3), "pairs[2]: expected each pair once, got [2, 0] again");
  EXPECT_THROW(
      DistanceCoupledEstimator(Eigen::MatrixXd::Identity(2, 3), PairSet::from_list({{0, 1}, {1, 0}})),
      std::invalid_argument);
}

// The homing loop's one Hurwitz test: C R(theta)^T with C = -5 I is stable iff cos(theta) > 0.
TEST(ClassifyHomingLoop, RotatedAnchorsCrossTheImaginaryAxisAtNinetyDegrees) {
  const Eigen::MatrixXd C = -5.0 * Eigen::MatrixXd::Identity(2, 2);
  const auto rotation = [](double deg) {
    const double t = deg * M_PI / 180;
    return (Eigen::MatrixXd(2, 2) << std::cos(t), -std::sin(t), std::sin(t), std::cos(t)).finished();
  };
  EXPECT_EQ(classify_homing_loop(C, rotation(45)).verdict, Verdict::stable);
  EXPECT_EQ(classify_homing_loop(C, rotation(90)).verdict, Verdict::marginal);
  EXPECT_EQ(classify_homing_loop(C, rotation(135)).verdict, Verdict::unstable);
  // Eigenvalues -5 e^{±i theta}: real part -5 cos(theta).
  EXPECT_NEAR(classify_homing_loop(C, rotation(60)).largest_real_part, -2.5, 1e-12);
  // C T^T, not C T: with C = [[0, 1], [-1, 0]] and T = [[1, 2], [0, 1]], C T^T =
  // [[2, 1], [-1, 0]] (double eigenvalue 1: unstable) but C T = [[0, 1], [-1, -2]] (double
  // eigenvalue -1: stable).
  const Eigen::MatrixXd skew = (Eigen::MatrixXd(2, 2) << 0, 1, -1, 0).finished();
  const Eigen::MatrixXd shear = (Eigen::MatrixXd(2, 2) << 1, 2, 0, 1).finished();
  EXPECT_EQ(classify_homing_loop(skew, shear).verdict, Verdict::unstable);
  EXPECT_EQ(classify_homing_loop(skew, shear.transpose()).verdict, Verdict::stable);
}

// The experiments compute from the recorder's numbers; its text is written from the same numbers.
TEST(HomingCsvRecorder, SamplesAsNumbersAndRowsRelabelled) {
  scenario::HomingCsvRecorder recorder(2);
  recorder.on_sample(0.0, 1, Eigen::Vector2d(1.5, -2), Eigen::Vector2d(1, 0), 0.25);
  recorder.on_sample(0.0, 0, Eigen::Vector2d(3, 4), Eigen::Vector2d(0, 0), 25);
  recorder.on_sample(0.1 + 0.2, 0, Eigen::Vector2d(3, 3), Eigen::Vector2d(3, 3), 1e-300);
  ASSERT_EQ(recorder.samples().size(), 2u);
  ASSERT_EQ(recorder.samples()[0].size(), 2u);
  EXPECT_EQ(recorder.samples()[0][1].t, 0.1 + 0.2);  // kept exactly; the text rounds it
  EXPECT_EQ(recorder.samples()[1][0].position, Eigen::Vector2d(1.5, -2));
  EXPECT_EQ(recorder.samples()[0][0].V, 25.0);
  EXPECT_EQ(recorder.trajectory_csv(),
            "t,agent,x,y,est_x,est_y\n0,0,3,4,0,0\n0.3,0,3,3,3,3\n0,1,1.5,-2,1,0\n");
  EXPECT_EQ(recorder.trajectory_rows(7), "0,7,3,4,0,0\n0.3,7,3,3,3,3\n0,7,1.5,-2,1,0\n");
  EXPECT_EQ(recorder.metrics_csv(), "t,agent,V\n0,0,25\n0.3,0,1e-300\n0,1,0.25\n");
}

}  // namespace
}  // namespace dcoupling
