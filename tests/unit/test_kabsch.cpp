// Kabsch alignment and the formation error (def:formation_equivalence, eq:formation_error):
// known rotations recovered, never a reflection, the rmsd package's fixtures reproduced.
#include <gtest/gtest.h>

#include <Eigen/LU>
#include <cmath>
#include <fstream>
#include <functional>
#include <limits>
#include <map>
#include <numbers>
#include <sstream>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "dcoupling/geometry/kabsch.hpp"
#include "dcoupling/geometry/transform.hpp"
#include "eigen_testing.hpp"
#include "test_paths.hpp"

using namespace dcoupling;
using dcoupling::testing::random_matrix;
using dcoupling::testing::random_rotation;

namespace {

double sum_squared_residuals(const Eigen::MatrixXd& R, const Eigen::VectorXd& t, const Eigen::MatrixXd& P,
                             const Eigen::MatrixXd& Q) {
  return (((R * P).colwise() + t) - Q).colwise().squaredNorm().sum();
}

// Best translation for a given rotation: t = q̄ - R p̄.
double cost_for_rotation(const Eigen::MatrixXd& R, const Eigen::MatrixXd& P, const Eigen::MatrixXd& Q) {
  const Eigen::VectorXd t = Q.rowwise().mean() - R * P.rowwise().mean();
  return sum_squared_residuals(R, t, P, Q);
}

std::string expect_invalid(const std::function<void()>& f) {
  try {
    f();
  } catch (const std::invalid_argument& e) {
    return e.what();
  }
  ADD_FAILURE() << "no std::invalid_argument";
  return "";
}

// Reads `i,atom,x,y,z` rows into a 3 x count matrix.
Eigen::MatrixXd read_fixture(const std::string& name) {
  const std::string path = std::string(dcoupling::testing::test_source_dir()) + "/data/kabsch/" + name;
  std::ifstream in(path);
  if (!in) throw std::runtime_error("cannot open " + path);
  std::string line;
  std::getline(in, line);
  std::vector<Eigen::Vector3d> points;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::stringstream row(line);
    std::string field;
    std::vector<std::string> fields;
    while (std::getline(row, field, ',')) fields.push_back(field);
    if (fields.size() != 5) throw std::runtime_error(path + ": expected 5 fields, got " + line);
    points.emplace_back(std::stod(fields[2]), std::stod(fields[3]), std::stod(fields[4]));
  }
  Eigen::MatrixXd out(3, static_cast<Eigen::Index>(points.size()));
  for (std::size_t k = 0; k < points.size(); ++k) out.col(static_cast<Eigen::Index>(k)) = points[k];
  return out;
}

}  // namespace

TEST(Kabsch, RecoversAKnownRotationAndTranslationInEveryDimension) {
  for (int n : {2, 3, 4, 5}) {
    for (int trial = 0; trial < 20; ++trial) {
      Rng rng(21, {static_cast<std::uint64_t>(n), static_cast<std::uint64_t>(trial)});
      const int m = n + 1 + trial % 5;
      const Eigen::MatrixXd P = random_matrix(rng, n, m, 10.0);
      const Eigen::MatrixXd R = random_rotation(rng, n);
      const Eigen::VectorXd t = random_matrix(rng, n, 1, 50.0);
      const Eigen::MatrixXd Q = (R * P).colwise() + t;
      const RigidAlignment a = kabsch(P, Q);
      EXPECT_EIGEN_NEAR(a.rotation, R, 1e-10) << "n=" << n << " trial=" << trial;
      EXPECT_EIGEN_NEAR(a.translation, t, 1e-10) << "n=" << n << " trial=" << trial;
      EXPECT_NEAR(a.rmsd, 0.0, 1e-10);
      EXPECT_EIGEN_NEAR(a.apply(P), Q, 1e-10);
      EXPECT_NEAR(formation_error(P, Q), 0.0, 1e-9);
    }
  }
}

TEST(Kabsch, RecoversHandPickedRotations2DAnd3D) {
  const Eigen::MatrixXd square = (Eigen::MatrixXd(2, 4) << 0, 10, 10, 0, 0, 0, 10, 10).finished();
  for (double degrees : {0.0, 30.0, 90.0, 179.0, -135.0}) {
    const Eigen::MatrixXd R = rotation_2d(degrees);
    const RigidAlignment a = kabsch(square, R * square);
    EXPECT_EIGEN_NEAR(a.rotation, R, 1e-12) << degrees << " degrees";
  }
  const Eigen::MatrixXd tetra = (Eigen::MatrixXd(3, 4) << 0, 1, 0, 0, 0, 0, 1, 0, 0, 0, 0, 1).finished();
  const Eigen::MatrixXd R = rotation_3d(Eigen::Vector3d(1, 2, 3), 120.0);
  EXPECT_EIGEN_NEAR(kabsch(tetra, R * tetra).rotation, R, 1e-12);
}

TEST(Kabsch, NeverReturnsAReflection) {
  for (int n : {2, 3, 4}) {
    for (int trial = 0; trial < 30; ++trial) {
      Rng rng(22, {static_cast<std::uint64_t>(n), static_cast<std::uint64_t>(trial)});
      const int m = n + 2;
      const Eigen::MatrixXd P = random_matrix(rng, n, m, 5.0);
      // The mirror image: the unconstrained orthogonal optimum is the reflection itself.
      Eigen::MatrixXd F = Eigen::MatrixXd::Identity(n, n);
      F(0, 0) = -1.0;
      const Eigen::MatrixXd Q =
          random_rotation(rng, n) * F * P + random_matrix(rng, n, 1, 3.0).replicate(1, m);
      const RigidAlignment a = kabsch(P, Q);
      EXPECT_NEAR(a.rotation.determinant(), 1.0, 1e-12) << "n=" << n << " trial=" << trial;
      EXPECT_EIGEN_NEAR(a.rotation.transpose() * a.rotation, Eigen::MatrixXd::Identity(n, n), 1e-12);
      // A proper rotation cannot superpose a mirror image of a generic set.
      EXPECT_GT(a.rmsd, 1e-3);
      // Optimal among proper rotations: no small rotation of the answer does better.
      const double best = cost_for_rotation(a.rotation, P, Q);
      EXPECT_NEAR(best, a.rmsd * a.rmsd * m, 1e-9 * std::max(1.0, best));
      for (int probe = 0; probe < 20; ++probe) {
        Eigen::MatrixXd skew = random_matrix(rng, n, n, 1e-3);
        skew = skew - skew.transpose().eval();
        const Eigen::MatrixXd nudge =
            (Eigen::MatrixXd::Identity(n, n) + 0.5 * skew) *
            (Eigen::MatrixXd::Identity(n, n) - 0.5 * skew).inverse();  // Cayley: a rotation
        EXPECT_GE(cost_for_rotation(nudge * a.rotation, P, Q), best - 1e-9)
            << "n=" << n << " trial=" << trial;
      }
    }
  }
}

TEST(Kabsch, MirrorImageIn2DMatchesABruteForceAngleScan) {
  Rng rng(23);
  const Eigen::MatrixXd P = random_matrix(rng, 2, 6, 4.0);
  const Eigen::MatrixXd Q = (Eigen::MatrixXd(2, 2) << 1, 0, 0, -1).finished() * P;
  double best = std::numeric_limits<double>::infinity();
  double best_angle = 0.0;
  for (int i = 0; i < 360000; ++i) {
    const double degrees = i * 0.001;
    const double c = cost_for_rotation(rotation_2d(degrees), P, Q);
    if (c < best) best = c, best_angle = degrees;
  }
  const RigidAlignment a = kabsch(P, Q);
  EXPECT_NEAR(cost_for_rotation(a.rotation, P, Q), best, 1e-6 * best);
  const double angle = std::atan2(a.rotation(1, 0), a.rotation(0, 0)) * 180.0 / std::numbers::pi;
  EXPECT_NEAR(std::remainder(angle - best_angle, 360.0), 0.0, 2e-3);
}

TEST(Kabsch, FormationErrorIsASumOfNormsNotSquares) {
  // 1-D by hand: the only rotation is +1 and psi = 1 - 2 = -1; residuals -1, -1, 2.
  const Eigen::MatrixXd target = (Eigen::MatrixXd(1, 3) << 0, 1, 2).finished();
  const Eigen::MatrixXd x = (Eigen::MatrixXd(1, 3) << 0, 1, 5).finished();
  EXPECT_NEAR(formation_error(x, target), 4.0, 1e-14);

  Rng rng(24);
  for (int n : {2, 3}) {
    const Eigen::MatrixXd Xeq = random_matrix(rng, n, 6, 10.0);
    const Eigen::MatrixXd X = random_matrix(rng, n, 6, 10.0);
    const RigidAlignment a = kabsch(X, Xeq);
    const Eigen::MatrixXd residual = a.apply(X) - Xeq;
    const double W = formation_error(X, Xeq);
    EXPECT_NEAR(W, residual.colwise().norm().sum(), 1e-10);
    // Cauchy-Schwarz brackets: sqrt(m) rmsd <= W <= m rmsd.
    EXPECT_LE(std::sqrt(6.0) * a.rmsd, W + 1e-12);
    EXPECT_LE(W, 6.0 * a.rmsd + 1e-12);
    // Invariant to moving X rigidly.
    const Eigen::MatrixXd moved = (random_rotation(rng, n) * X).colwise() + Eigen::VectorXd::Constant(n, 7.0);
    EXPECT_NEAR(formation_error(moved, Xeq), W, 1e-9);
  }
}

TEST(Kabsch, AlignerReusedAcrossCallsGivesTheOneShotAnswer) {
  Rng rng(25);
  KabschAligner aligner(3, 7);
  for (int trial = 0; trial < 5; ++trial) {
    const Eigen::MatrixXd P = random_matrix(rng, 3, 7, 2.0), Q = random_matrix(rng, 3, 7, 2.0);
    aligner.align(P, Q);
    const RigidAlignment a = kabsch(P, Q);
    EXPECT_EIGEN_NEAR(aligner.rotation(), a.rotation, 1e-14);
    EXPECT_EIGEN_NEAR(aligner.translation(), a.translation, 1e-14);
    EXPECT_DOUBLE_EQ(aligner.rmsd(), a.rmsd);
  }
}

TEST(Kabsch, KeptReferenceGivesTheSameAnswerAsPassingItEachTime) {
  for (int n : {2, 3, 4}) {
    Rng rng(26, {static_cast<std::uint64_t>(n)});
    const Eigen::MatrixXd Q = random_matrix(rng, n, 9, 3.0);
    KabschAligner kept(n, 9), passed(n, 9);
    EXPECT_THROW(kept.align_to_reference(Q), std::logic_error);
    kept.set_reference(Q);
    for (int trial = 0; trial < 5; ++trial) {
      const Eigen::MatrixXd P = random_matrix(rng, n, 9, 3.0);
      const double w = kept.formation_error_to_reference(P);
      EXPECT_EQ(w, passed.formation_error(P, Q)) << "n=" << n;
      EXPECT_EQ(kept.rotation(), passed.rotation()) << "n=" << n;
      EXPECT_EQ(kept.translation(), passed.translation()) << "n=" << n;
      EXPECT_EQ(kept.rmsd(), passed.rmsd()) << "n=" << n;
    }
    Eigen::MatrixXd bad = Q;
    bad(0, 3) = std::numeric_limits<double>::quiet_NaN();
    EXPECT_THROW(kept.align_to_reference(bad), std::invalid_argument);
    EXPECT_THROW(kept.set_reference(bad), std::invalid_argument);
    EXPECT_THROW(kept.set_reference(Eigen::MatrixXd::Zero(n, 8)), std::invalid_argument);
    // The points are checked through their centroid: every kind of non-finite entry still shows.
    const double inf = std::numeric_limits<double>::infinity();
    const std::pair<double, double> non_finite[] = {{inf, 0.0}, {-inf, 0.0}, {inf, -inf}, {1e308, 1e308}};
    for (const auto& [plus, minus] : non_finite) {
      Eigen::MatrixXd odd = Q;
      odd(n - 1, 0) = plus;
      odd(n - 1, 5) = minus;
      EXPECT_NE(expect_invalid([&] { kept.align_to_reference(odd); }).find("finite"), std::string::npos)
          << "n=" << n << " entries " << plus << ", " << minus;
    }
    // A refused reference leaves the one before in force.
    const Eigen::MatrixXd P = random_matrix(rng, n, 9, 3.0);
    EXPECT_EQ(kept.formation_error_to_reference(P), passed.formation_error(P, Q)) << "n=" << n;
  }
}

TEST(Kabsch, RefusesMismatchedSizesAndTooFewPoints) {
  const Eigen::MatrixXd a = Eigen::MatrixXd::Random(2, 4), b = Eigen::MatrixXd::Random(2, 5);
  EXPECT_NE(expect_invalid([&] { kabsch(a, b); }).find("same size"), std::string::npos);
  EXPECT_NE(expect_invalid([&] { kabsch(a, Eigen::MatrixXd::Random(3, 4)); }).find("2x4 and 3x4"),
            std::string::npos);
  EXPECT_NE(expect_invalid([&] {
              kabsch(Eigen::MatrixXd::Random(3, 2), Eigen::MatrixXd::Random(3, 2));
            }).find("at least n = 3 points in 3-D"),
            std::string::npos);
  EXPECT_NE(expect_invalid([&] { formation_error(a, b); }).find("same size"), std::string::npos);
  EXPECT_NE(expect_invalid([&] { rmsd(a, b); }).find("same size"), std::string::npos);
  Eigen::MatrixXd nan = a;
  nan(1, 2) = std::numeric_limits<double>::quiet_NaN();
  EXPECT_NE(expect_invalid([&] { kabsch(nan, a); }).find("finite"), std::string::npos);
  KabschAligner aligner(2, 4);
  EXPECT_NE(expect_invalid([&] {
              aligner.align(Eigen::MatrixXd::Random(2, 6), Eigen::MatrixXd::Random(2, 6));
            }).find("2x4 point sets (this aligner was sized for them)"),
            std::string::npos);
  EXPECT_THROW(KabschAligner(3, 2), std::invalid_argument);
}

// The rmsd package's own test values (data/kabsch/expected.csv), to the decimals it asserts.
TEST(Kabsch, ReproducesTheRmsdPackageFixtures) {
  const std::string path = std::string(dcoupling::testing::test_source_dir()) + "/data/kabsch/expected.csv";
  std::ifstream in(path);
  ASSERT_TRUE(in) << "cannot open " << path;
  std::string line;
  std::getline(in, line);
  ASSERT_EQ(line, "case,P,Q,quantity,expected,decimals");
  int cases = 0;
  while (std::getline(in, line)) {
    if (line.empty()) continue;
    std::vector<std::string> f;
    std::stringstream row(line);
    std::string field;
    while (std::getline(row, field, ',')) f.push_back(field);
    ASSERT_EQ(f.size(), 6u) << line;
    const Eigen::MatrixXd P = read_fixture(f[1]), Q = read_fixture(f[2]);
    ASSERT_EQ(P.cols(), Q.cols()) << f[0];
    const bool aligned = f[3].find("no alignment") == std::string::npos;
    const double got = aligned ? kabsch(P, Q).rmsd : rmsd(P, Q);
    const double expected = std::stod(f[4]);
    const int decimals = std::stoi(f[5]);
    EXPECT_LT(std::abs(got - expected), 0.5 * std::pow(10.0, -decimals))
        << f[0] << ": got " << got << ", expected " << expected << " to " << decimals << " decimals";
    if (aligned) {
      EXPECT_NEAR(kabsch(P, Q).rotation.determinant(), 1.0, 1e-12) << f[0];
    }
    ++cases;
  }
  EXPECT_EQ(cases, 4);
}
