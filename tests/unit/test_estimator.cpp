// Distance-coupled position (eq:distance-coupled_position): exact recovery, closed form vs
// matrix form, refusal of degenerate anchors.
#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <Eigen/LU>
#include <Eigen/QR>
#include <stdexcept>

#include "dcoupling/estimation/distance_coupled_estimator.hpp"
#include "eigen_testing.hpp"
#include "oracles/matrix_form_estimator.hpp"

using namespace dcoupling;
using dcoupling::testing::exact_distances;
using dcoupling::testing::random_matrix;

namespace {

std::vector<PairSet> pair_sets_for(int p) {
  // A connected explicit list: a path through all anchors plus one chord.
  std::vector<std::pair<int, int>> path;
  for (int i = 0; i + 1 < p; ++i) path.emplace_back(i, i + 1);
  if (p > 2) path.emplace_back(0, p - 1);
  return {PairSet::all_pairs(), PairSet::reference_to(0), PairSet::reference_to(p - 1),
          PairSet::from_list(path)};
}

std::string expect_refused(const Eigen::MatrixXd& anchors, PairSet pairs = PairSet::all_pairs()) {
  try {
    DistanceCoupledEstimator estimator(anchors, std::move(pairs));
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  ADD_FAILURE() << "anchors were accepted:\n" << anchors;
  return "";
}

}  // namespace

TEST(Estimator, ExactDistancesRecoverPositionForEveryPairSetAndDimension) {
  for (int n : {1, 2, 3, 4}) {
    for (int trial = 0; trial < 25; ++trial) {
      Rng rng(7, {static_cast<std::uint64_t>(n), static_cast<std::uint64_t>(trial)});
      const int p = n + 1 + trial % 6;
      const Eigen::MatrixXd anchors = random_matrix(rng, n, p, 10.0);
      for (const PairSet& pairs : pair_sets_for(p)) {
        const DistanceCoupledEstimator estimator(anchors, pairs);
        const Eigen::VectorXd x = random_matrix(rng, n, 1, 20.0);
        EXPECT_EIGEN_NEAR(estimator.estimate(exact_distances(anchors, x)), x, 1e-9)
            << "n=" << n << " p=" << p << " trial=" << trial << " pairs=" << pairs.describe();
      }
    }
  }
}

TEST(Estimator, ClosedFormEqualsLiteralMatrixFormToRounding) {
  for (int n : {2, 3}) {
    for (int trial = 0; trial < 40; ++trial) {
      Rng rng(11, {static_cast<std::uint64_t>(n), static_cast<std::uint64_t>(trial)});
      const int p = n + 1 + trial;
      const Eigen::MatrixXd anchors = random_matrix(rng, n, p, 5.0);
      for (const PairSet& pairs : pair_sets_for(p)) {
        const DistanceCoupledEstimator estimator(anchors, pairs);
        const oracles::MatrixFormEstimator literal(estimator);
        // Noisy distances: the two forms must agree off the exact manifold too.
        Eigen::VectorXd d = exact_distances(anchors, random_matrix(rng, n, 1, 8.0));
        for (Eigen::Index i = 0; i < d.size(); ++i) d[i] += rng.uniform(-1.0, 1.0);
        EXPECT_EIGEN_NEAR(estimator.estimate(d), literal.estimate(d), 1e-10)
            << "n=" << n << " p=" << p << " pairs=" << pairs.describe();
      }
    }
  }
}

TEST(Estimator, AllPairsWeightsMatchKTimesIncidence) {
  Rng rng(3);
  const Eigen::MatrixXd anchors = random_matrix(rng, 2, 6, 4.0);
  const DistanceCoupledEstimator estimator(anchors);
  const Eigen::MatrixXd K = estimator.matrix_K();
  Eigen::MatrixXd incidence = Eigen::MatrixXd::Zero(K.cols(), anchors.cols());
  for (std::size_t r = 0; r < estimator.pairs().size(); ++r) {
    incidence(static_cast<Eigen::Index>(r), estimator.pairs()[r].first) = 1.0;
    incidence(static_cast<Eigen::Index>(r), estimator.pairs()[r].second) = -1.0;
  }
  EXPECT_EIGEN_NEAR(estimator.squared_distance_weights(), K * incidence, 1e-12);
  EXPECT_EIGEN_NEAR(estimator.offset(), -K * estimator.vector_b(), 1e-12);
  EXPECT_EQ(estimator.pairs().size(), 15u);
}

TEST(Estimator, PaperMatricesHaveTheirDefiningEntries) {
  Eigen::MatrixXd anchors(2, 3);
  anchors << -5, 5, 0, -5, -5, 5;
  const DistanceCoupledEstimator estimator(anchors);
  const Eigen::MatrixXd A = estimator.matrix_A();
  ASSERT_EQ(A.rows(), 3);
  // Row (0,1): -2 (a_0 - a_1)^T = -2 [-10, 0] = [20, 0]; b = |a0|^2 - |a1|^2 = 0.
  EXPECT_DOUBLE_EQ(A(0, 0), 20.0);
  EXPECT_DOUBLE_EQ(A(0, 1), 0.0);
  EXPECT_DOUBLE_EQ(estimator.vector_b()[0], 0.0);
  // Row (0,2): -2 [-5, -10] = [10, 20]; b = 50 - 25 = 25.
  EXPECT_DOUBLE_EQ(A(1, 0), 10.0);
  EXPECT_DOUBLE_EQ(A(1, 1), 20.0);
  EXPECT_DOUBLE_EQ(estimator.vector_b()[1], 25.0);
  // K is a left inverse of A.
  EXPECT_EIGEN_NEAR(Eigen::MatrixXd(estimator.matrix_K() * A), Eigen::MatrixXd::Identity(2, 2), 1e-14);
}

TEST(Estimator, ConditionNumberIsThatOfGram) {
  Rng rng(5);
  const Eigen::MatrixXd anchors = random_matrix(rng, 3, 7, 2.0);
  for (const PairSet& pairs : pair_sets_for(7)) {
    const DistanceCoupledEstimator estimator(anchors, pairs);
    const Eigen::MatrixXd A = estimator.matrix_A();
    const Eigen::MatrixXd gram = A.transpose() * A;
    const Eigen::VectorXd eig = Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd>(gram).eigenvalues();
    EXPECT_NEAR(estimator.gram_condition_number(), eig.maxCoeff() / eig.minCoeff(),
                1e-9 * estimator.gram_condition_number());
  }
}

TEST(Estimator, RefusesDegenerateAnchors) {
  Eigen::MatrixXd collinear(2, 4);
  collinear << 0, 1, 2, 3, 0, 2, 4, 6;
  EXPECT_NE(expect_refused(collinear).find("collinear"), std::string::npos);

  Eigen::MatrixXd coplanar(3, 5);
  coplanar << 0, 1, 0, 1, 3, 0, 0, 1, 1, -2, 2, 2, 2, 2, 2;
  EXPECT_NE(expect_refused(coplanar).find("coplanar"), std::string::npos);

  // Coplanar after a random rotation: the test is frame-free.
  Rng rng(9);
  const Eigen::MatrixXd rotated = dcoupling::testing::random_rotation(rng, 3) * coplanar;
  EXPECT_NE(expect_refused(rotated).find("coplanar"), std::string::npos);

  Eigen::MatrixXd too_few(2, 2);
  too_few << 0, 1, 0, 1;
  EXPECT_NE(expect_refused(too_few).find("at least n + 1 = 3"), std::string::npos);

  Eigen::MatrixXd repeated(2, 4);
  repeated << 0, 1, 0, 1, 0, 0, 1, 0;
  const std::string msg = expect_refused(repeated);
  EXPECT_NE(msg.find("anchors[1] and anchors[3]"), std::string::npos) << msg;

  Eigen::MatrixXd with_nan(2, 3);
  with_nan << 0, 1, std::nan(""), 0, 0, 1;
  EXPECT_NE(expect_refused(with_nan).find("anchors[2]"), std::string::npos);
}

TEST(Estimator, RefusesPairListsThatLeaveARankDeficient) {
  Eigen::MatrixXd square(2, 4);
  square << 0, 1, 1, 0, 0, 0, 1, 1;
  // (0,1) and (3,2) are parallel edges: A has rank 1.
  const std::string msg = expect_refused(square, PairSet::from_list({{0, 1}, {3, 2}}));
  EXPECT_NE(msg.find("rank-deficient"), std::string::npos) << msg;
  EXPECT_NE(expect_refused(square, PairSet::from_list({{0, 1}, {1, 1}})).find("two different"),
            std::string::npos);
  EXPECT_NE(expect_refused(square, PairSet::from_list({{0, 1}, {0, 9}})).find("[0, 3]"), std::string::npos);
  EXPECT_NE(expect_refused(square, PairSet::from_list({{0, 1}, {1, 2}, {1, 0}})).find("once"),
            std::string::npos);
  EXPECT_NE(expect_refused(square, PairSet::reference_to(4)).find("reference anchor"), std::string::npos);
  // A list that spans the plane is accepted.
  EXPECT_NO_THROW(DistanceCoupledEstimator(square, PairSet::from_list({{0, 1}, {1, 2}})));
}

TEST(Estimator, NearlyCollinearAnchorsAreAcceptedButIllConditioned) {
  Eigen::MatrixXd anchors(2, 3);
  anchors << 0, 1, 2, 0, 1e-4, 0;
  const DistanceCoupledEstimator estimator(anchors);
  EXPECT_GT(estimator.gram_condition_number(), 1e7);
  const Eigen::Vector2d x(0.3, 0.7);
  EXPECT_EIGEN_NEAR(estimator.estimate(exact_distances(anchors, x)), x, 1e-6);
}

TEST(Estimator, WrongDistanceCountIsRefused) {
  Eigen::MatrixXd anchors(2, 3);
  anchors << 0, 1, 0, 0, 0, 1;
  const DistanceCoupledEstimator estimator(anchors);
  EXPECT_THROW(estimator.estimate(Eigen::VectorXd::Ones(4)), std::invalid_argument);
}

// The weights are formed from the pseudo-inverse solved in blocks of identity columns; Eigen's
// pseudoInverse() (the whole identity at once) must give the same bits, for widths that are and are
// not multiples of the block, for all pairs (W = -1/2 (M^T)^+, centred) and a pair list (W = -1/2 B^+ P).
TEST(Estimator, WeightsAreBitForBitThoseOfEigensWholePseudoInverse) {
  for (int n : {1, 2, 3}) {
    for (int p : {4, 9, 18, 31, 32, 33, 65, 70, 131}) {
      Rng rng(19, {static_cast<std::uint64_t>(n), static_cast<std::uint64_t>(p)});
      const Eigen::MatrixXd anchors = random_matrix(rng, n, p, 7.0);
      const Eigen::MatrixXd centred = anchors.colwise() - anchors.rowwise().mean();
      Eigen::MatrixXd all =
          -0.5 * Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd>(centred.transpose()).pseudoInverse();
      all.colwise() -= all.rowwise().mean();
      const Eigen::MatrixXd blocked = DistanceCoupledEstimator(anchors).squared_distance_weights();
      ASSERT_EQ(blocked.rows(), all.rows());
      ASSERT_EQ(blocked.cols(), all.cols());
      EXPECT_TRUE((blocked.array() == all.array()).all()) << "all pairs, n=" << n << " p=" << p;

      // Every anchor to anchor 0 and a path: |I| = 2 p - 2 rows of B.
      std::vector<std::pair<int, int>> list;
      for (int i = 1; i < p; ++i) list.emplace_back(0, i);
      for (int i = 1; i + 1 < p; ++i) list.emplace_back(i, i + 1);
      Eigen::MatrixXd b(static_cast<Eigen::Index>(list.size()), n);
      for (std::size_t r = 0; r < list.size(); ++r)
        b.row(static_cast<Eigen::Index>(r)) =
            (anchors.col(list[r].first) - anchors.col(list[r].second)).transpose();
      const Eigen::MatrixXd b_plus =
          Eigen::CompleteOrthogonalDecomposition<Eigen::MatrixXd>(b).pseudoInverse();
      Eigen::MatrixXd listed = Eigen::MatrixXd::Zero(n, p);
      for (std::size_t r = 0; r < list.size(); ++r) {
        listed.col(list[r].first) -= 0.5 * b_plus.col(static_cast<Eigen::Index>(r));
        listed.col(list[r].second) += 0.5 * b_plus.col(static_cast<Eigen::Index>(r));
      }
      const Eigen::MatrixXd from_list =
          DistanceCoupledEstimator(anchors, PairSet::from_list(list)).squared_distance_weights();
      EXPECT_TRUE((from_list.array() == listed.array()).all()) << "pair list, n=" << n << " p=" << p;
    }
  }
}
