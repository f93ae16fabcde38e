// The barrier filter's QP against a brute-force oracle, its neighbour grid against a full
// scan, and the discrete-time guarantee of docs/theory.md §8 on seeded random groups.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <vector>

#include "dcoupling/control/barrier_filter.hpp"
#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/core/random.hpp"

using namespace dcoupling;

namespace {

// The oracle: every subset S of the rows (any size), u_S the projection of the nominal onto
// {A_Sᵀ u = b_S} (least squares when the rows are dependent, dropped if inconsistent); the
// optimum is the feasible u_S of least cost, since it is the projection onto its own active set.
struct OracleResult {
  bool feasible = false;
  Eigen::VectorXd u;
  double cost = std::numeric_limits<double>::infinity();
};

OracleResult oracle(const Eigen::MatrixXd& A, const Eigen::VectorXd& b, const Eigen::VectorXd& nominal) {
  const int q = static_cast<int>(A.cols());
  OracleResult best;
  for (unsigned mask = 0; mask < (1u << q); ++mask) {
    std::vector<int> S;
    for (int l = 0; l < q; ++l)
      if (mask & (1u << l)) S.push_back(l);
    Eigen::VectorXd u = nominal;
    if (!S.empty()) {
      Eigen::MatrixXd AS(A.rows(), S.size());
      Eigen::VectorXd bS(S.size());
      for (std::size_t a = 0; a < S.size(); ++a) {
        AS.col(a) = A.col(S[a]);
        bS[a] = b[S[a]];
      }
      // min |u - nominal| s.t. ASᵀ u = bS: u = nominal + AS y, (ASᵀ AS) y = bS - ASᵀ nominal.
      const Eigen::MatrixXd G = AS.transpose() * AS;
      const Eigen::VectorXd y = G.completeOrthogonalDecomposition().solve(bS - AS.transpose() * nominal);
      u = nominal + AS * y;
      if ((AS.transpose() * u - bS).cwiseAbs().maxCoeff() > 1e-9 * (1 + bS.cwiseAbs().maxCoeff())) continue;
    }
    if (((A.transpose() * u - b).array() > 1e-9 * (1 + b.cwiseAbs().maxCoeff())).any()) continue;
    const double cost = (u - nominal).squaredNorm();
    if (cost < best.cost) best = {true, u, cost};
  }
  return best;
}

}  // namespace

TEST(BarrierFilter, QpMatchesTheBruteForceOracleOverEveryActiveSet) {
  int constrained = 0, infeasible = 0;
  for (int trial = 0; trial < 400; ++trial) {
    Rng rng(29, {static_cast<std::uint64_t>(trial)});
    const int n = trial % 2 ? 3 : 2;
    const int q = 1 + static_cast<int>(rng.uniform01() * 8);
    Eigen::MatrixXd A(n, q);
    Eigen::VectorXd b(q), nominal(n);
    for (int l = 0; l < q; ++l)
      for (int c = 0; c < n; ++c) A(c, l) = rng.normal();
    for (int c = 0; c < n; ++c) nominal[c] = 3.0 * rng.normal();
    // Two thirds feasible by construction (a point z meets every row); the rest random bounds.
    Eigen::VectorXd z(n);
    for (int c = 0; c < n; ++c) z[c] = rng.normal();
    for (int l = 0; l < q; ++l) b[l] = trial % 3 ? A.col(l).dot(z) + rng.uniform(0.0, 1.0) : rng.normal();
    // Now and then a duplicated row (a degenerate active set).
    if (q >= 2 && trial % 7 == 0) {
      A.col(1) = A.col(0);
      b[1] = b[0];
    }
    const OracleResult expected = oracle(A, b, nominal);
    Eigen::VectorXd u = Eigen::VectorXd::Constant(n, 99.0);
    const BarrierQpStatus status = solve_barrier_qp(A, b, q, nominal, u);
    SCOPED_TRACE("trial " + std::to_string(trial) + " (seed 29), n = " + std::to_string(n) +
                 ", q = " + std::to_string(q));
    ASSERT_EQ(status == BarrierQpStatus::infeasible, !expected.feasible);
    if (!expected.feasible) {
      EXPECT_EQ(u, Eigen::VectorXd::Constant(n, 99.0));  // untouched
      ++infeasible;
      continue;
    }
    EXPECT_LT((u - expected.u).norm(), 1e-8 * (1 + nominal.norm()))
        << u.transpose() << " vs " << expected.u.transpose();
    EXPECT_EQ(status == BarrierQpStatus::unconstrained, expected.cost == 0.0);
    if (status == BarrierQpStatus::constrained) ++constrained;
  }
  // The cases exercise all three outcomes.
  EXPECT_GT(constrained, 120);
  EXPECT_GT(infeasible, 15);
}

TEST(BarrierFilter, QpOfOneRowIsTheProjectionOntoItsHalfSpace) {
  Eigen::MatrixXd A(2, 1);
  A << 0.0, 2.0;  // 2 u_y <= 1
  Eigen::VectorXd b(1), nominal(2), u(2);
  b << 1.0;
  nominal << 3.0, 4.0;
  ASSERT_EQ(solve_barrier_qp(A, b, 1, nominal, u), BarrierQpStatus::constrained);
  EXPECT_DOUBLE_EQ(u[0], 3.0);
  EXPECT_DOUBLE_EQ(u[1], 0.5);
  // Opposite half-spaces with a gap: infeasible.
  Eigen::MatrixXd B(2, 2);
  B << 1.0, -1.0, 0.0, 0.0;
  Eigen::VectorXd c(2);
  c << -1.0, -1.0;  // u_x <= -1 and u_x >= 1
  EXPECT_EQ(solve_barrier_qp(B, c, 2, nominal, u), BarrierQpStatus::infeasible);
}

TEST(BarrierFilter, NeighbourGridFindsTheSameNearestAsAFullScan) {
  for (int trial = 0; trial < 60; ++trial) {
    Rng rng(7, {static_cast<std::uint64_t>(trial)});
    const int n = trial % 2 ? 3 : 2;
    const int m = 2 + static_cast<int>(rng.uniform01() * 80);
    const int k = 1 + trial % 9;
    Eigen::MatrixXd X(n, m);
    for (int j = 0; j < m; ++j)
      for (int c = 0; c < n; ++c)
        // A cluster and a spread, so cells hold very different counts.
        X(c, j) = j % 3 ? 0.05 * rng.normal() : rng.uniform(-10, 10);
    NeighbourGrid grid(n, m);
    grid.build(X, Eigen::MatrixXd(n, 0));
    std::vector<int> index(k);
    std::vector<double> d2(k);
    for (int i = 0; i < m; ++i) {
      const int found = grid.nearest(X, X.col(i), i, k, index.data(), d2.data());
      std::vector<int> all(m);
      std::iota(all.begin(), all.end(), 0);
      all.erase(all.begin() + i);
      std::stable_sort(all.begin(), all.end(), [&](int a, int b) {
        return (X.col(a) - X.col(i)).squaredNorm() < (X.col(b) - X.col(i)).squaredNorm();
      });
      ASSERT_EQ(found, std::min(k, m - 1)) << "trial " << trial;
      for (int l = 0; l < found; ++l)
        EXPECT_EQ(index[l], all[l]) << "trial " << trial << " agent " << i << " rank " << l;
    }
  }
}

TEST(BarrierFilter, NeighbourGridSearchesFromAPointOutsideTheBinnedBox) {
  Eigen::MatrixXd X(2, 4);
  X << 0, 1, 2, 3, 0, 0, 0, 0;
  NeighbourGrid grid(2, 4);
  Eigen::MatrixXd from(2, 1);
  from << 10, 5;
  grid.build(X, from);
  int index[2];
  double d2[2];
  ASSERT_EQ(grid.nearest(X, from.col(0), -1, 2, index, d2), 2);
  EXPECT_EQ(index[0], 3);
  EXPECT_EQ(index[1], 2);
}

namespace {

// m single integrators swapping to antipodal points of a circle (every path through the
// centre): the nominal command is a saturated pull to the target; the filter sees the true
// relative positions, ranges off by U[-eps, eps] when eps > 0.
struct SwapCase {
  int n = 2, m = 8;
  double eps = 0.0;
  bool boundary = false;
  int steps = 200;
};

double min_pair_distance(const Eigen::MatrixXd& X) {
  double best = std::numeric_limits<double>::infinity();
  for (Eigen::Index i = 0; i < X.cols(); ++i)
    for (Eigen::Index j = i + 1; j < X.cols(); ++j) best = std::min(best, (X.col(i) - X.col(j)).norm());
  return best;
}

}  // namespace

TEST(BarrierFilter, SingleIntegratorKeepsEveryPairApartAtEveryStep) {
  int ran = 0, active = 0;
  for (int trial = 0; trial < 24; ++trial) {
    SwapCase c;
    c.n = trial % 2 ? 3 : 2;
    c.m = 4 + trial % 5 * 3;
    c.eps = trial % 3 == 0 ? 0.0 : 0.02;
    c.boundary = trial % 4 == 1;
    Rng rng(11, {static_cast<std::uint64_t>(trial)});
    const double dt = 0.05;
    BarrierFilterOptions o;
    o.radius = 0.2;
    o.gamma = trial % 2 ? 1.0 / dt : 5.0;
    o.margin = c.eps / 2.0;  // §8.2: the range error bound halved
    o.neighbours = c.m - 1;  // every pair in both agents' sets
    if (c.boundary) {
      o.lower = Eigen::VectorXd::Constant(c.n, -2.6);
      o.upper = Eigen::VectorXd::Constant(c.n, 2.6);
    }
    o.validate(c.n, dt);
    Eigen::MatrixXd X(c.n, c.m), target(c.n, c.m), U(c.n, c.m);
    for (int k = 0; k < c.m; ++k) {
      // Random points of the sphere of radius 2, redrawn while closer than D to an earlier one.
      Eigen::VectorXd dir(c.n);
      for (int attempt = 0; attempt < 200; ++attempt) {
        for (int a = 0; a < c.n; ++a) dir[a] = rng.normal();
        dir.normalize();
        X.col(k) = 2.0 * dir;
        if (k == 0 || min_pair_distance(X.leftCols(k + 1)) >= o.barrier_distance()) break;
      }
      target.col(k) = -2.0 * dir + 0.01 * Eigen::VectorXd::Ones(c.n);
    }
    if (min_pair_distance(X) < o.barrier_distance()) continue;  // a start the barrier cannot hold
    ++ran;
    BarrierWorkspace ws(c.n, c.m, o);
    Rng noise(12, {static_cast<std::uint64_t>(trial)});
    auto relative = [&](Eigen::Index, Eigen::Index, Eigen::VectorXd& e) {
      if (c.eps == 0.0) return;
      const double d = e.norm();
      e *= (d + noise.uniform(-c.eps, c.eps)) / d;
    };
    auto hold = [](Eigen::Index, auto&& column) { column.setZero(); };
    int infeasible = 0;
    for (int step = 0; step < c.steps; ++step) {
      U = target - X;
      for (int k = 0; k < c.m; ++k)
        if (U.col(k).norm() > 1.0) U.col(k).normalize();
      const BarrierStepStatistics stats = filter_commands(o, ws, X, X, nullptr, relative, hold, U);
      infeasible += stats.infeasible;
      active += stats.constrained;
      X += dt * U;
      // §8.2: true distance >= D - eps = 2 r with margin eps / 2, at every step.
      ASSERT_GE(min_pair_distance(X), 2.0 * o.radius - 1e-9) << "trial " << trial << " step " << step;
      if (c.boundary) {
        ASSERT_TRUE(((X.array() >= -2.6 + o.radius - 1e-9) && (X.array() <= 2.6 - o.radius + 1e-9)).all())
            << "trial " << trial << " step " << step;
      }
      if (c.eps == 0.0) {
        ASSERT_GE(min_pair_distance(X), o.barrier_distance() - 1e-9) << "trial " << trial << " step " << step;
      }
    }
    // Exact: h >= 0 throughout, so u = 0 always meets the rows and nothing is infeasible. Noisy
    // ranges can read h < 0 in a jam, whose separating rows may clash: held, and still apart.
    if (c.eps == 0.0) {
      EXPECT_EQ(infeasible, 0) << "trial " << trial;
    }
  }
  EXPECT_GE(ran, 20);
  EXPECT_GT(active, 1000);  // the filter did work (WithoutTheFilterTheSwapsCollide: it had to)
}

TEST(BarrierFilter, WithoutTheFilterTheSwapsCollide) {
  // The same swaps unfiltered: the test above is not vacuous.
  const double dt = 0.05;
  Eigen::MatrixXd X(2, 8), target(2, 8), U(2, 8);
  for (int k = 0; k < 8; ++k) {
    const double a = 2 * 3.14159265358979 * k / 8;
    X.col(k) << 2 * std::cos(a), 2 * std::sin(a);
    target.col(k) = -X.col(k);
  }
  double closest = min_pair_distance(X);
  for (int step = 0; step < 200; ++step) {
    U = target - X;
    X += dt * U;
    closest = std::min(closest, min_pair_distance(X));
  }
  EXPECT_LT(closest, 0.4);
}

TEST(BarrierFilter, AnOverlappingStartIsInfeasibleOnlyWhenCornered) {
  // Two agents overlapping inside a box that leaves them no room to part: infeasible, held.
  BarrierFilterOptions o;
  o.radius = 0.6;
  o.gamma = 5.0;
  o.lower = Eigen::Vector2d(-1.1, -0.7);
  o.upper = Eigen::Vector2d(1.1, 0.7);
  o.validate(2, 0.01);
  Eigen::MatrixXd X(2, 2), U(2, 2);
  X << -0.5, 0.5, 0.0, 0.0;  // 1.0 apart, D = 1.2; each touches its wall (h = 0): no room to part
  U << 1.0, -1.0, 0.0, 0.0;
  BarrierWorkspace ws(2, 2, o);
  auto none = [](Eigen::Index, Eigen::Index, Eigen::VectorXd&) {};
  auto hold = [](Eigen::Index, auto&& column) { column.setZero(); };
  const auto stats = filter_commands(o, ws, X, X, nullptr, none, hold, U);
  EXPECT_EQ(stats.infeasible, 2);
  EXPECT_EQ(U, Eigen::MatrixXd::Zero(2, 2));
  // Without walls they simply part: feasible, and moving apart.
  BarrierFilterOptions open = o;
  open.lower.resize(0);
  open.upper.resize(0);
  BarrierWorkspace ws2(2, 2, open);
  U << 1.0, -1.0, 0.0, 0.0;
  const auto parted = filter_commands(open, ws2, X, X, nullptr, none, hold, U);
  EXPECT_EQ(parted.infeasible, 0);
  EXPECT_EQ(parted.constrained, 2);
  EXPECT_LT(U(0, 0), 0.0);
  EXPECT_GT(U(0, 1), 0.0);
}

TEST(BarrierFilter, OptionsNameTheKeyAtFault) {
  BarrierFilterOptions o;
  o.radius = 0.3;
  o.gamma = 5.0;
  EXPECT_NO_THROW(o.validate(2, 0.01));
  auto field_of = [](const BarrierFilterOptions& bad, int n, double dt) {
    try {
      bad.validate(n, dt);
    } catch (const InvalidInput& e) {
      return e.field();
    }
    return std::string("no error");
  };
  BarrierFilterOptions bad = o;
  bad.radius = 0.0;
  EXPECT_EQ(field_of(bad, 2, 0.01), "safety.radius");
  bad = o;
  bad.gamma = 200.0;  // gamma dt = 2
  EXPECT_EQ(field_of(bad, 2, 0.01), "safety.gamma");
  bad = o;
  bad.neighbours = 0;
  EXPECT_EQ(field_of(bad, 2, 0.01), "safety.neighbours");
  bad = o;
  bad.lower = Eigen::Vector2d(0, 0);
  bad.upper = Eigen::Vector2d(0.5, 5);
  EXPECT_EQ(field_of(bad, 2, 0.01), "safety.boundary");
  EXPECT_EQ(field_of(o, 4, 0.01), "safety");
}
