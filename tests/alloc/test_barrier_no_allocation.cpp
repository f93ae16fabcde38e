// The barrier filter's step (grid build, k nearest, rows, the active-set QP) on buffers
// sized once: no malloc in the loop (the counter of allocation_counter.hpp, as the formation test).
#include <gtest/gtest.h>

#include <cmath>

#include "allocation_counter.hpp"
#include "dcoupling/control/barrier_filter.hpp"

using namespace dcoupling;

TEST(BarrierNoAllocation, FilterStepAllocatesNothing) {
  if (!dcoupling::testing::allocation_counting())
    GTEST_SKIP() << "malloc cannot be counted in this build (sanitizer or not glibc)";
  for (int n : {2, 3}) {
    const int m = 64;
    BarrierFilterOptions o;
    o.radius = 0.2;
    o.gamma = 10.0;
    o.neighbours = 8;
    o.lower = Eigen::VectorXd::Constant(n, -6.0);
    o.upper = Eigen::VectorXd::Constant(n, 6.0);
    BarrierWorkspace ws(n, m, o);
    Eigen::MatrixXd X(n, m), U(n, m);
    for (int k = 0; k < m; ++k) {
      const double a = 6.283185307179586 * k / m;
      X.col(k).setZero();
      X(0, k) = 5 * std::cos(a);
      X(1, k) = 5 * std::sin(a);
    }
    auto relative = [](Eigen::Index, Eigen::Index, Eigen::VectorXd& e) { e *= 1.001; };
    auto hold = [](Eigen::Index, auto&& column) { column.setZero(); };
    const auto before = dcoupling::testing::allocation_count();
    int constrained = 0;
    for (int step = 0; step < 50; ++step) {
      U = -X;  // everyone to the centre: the rows bind
      constrained += filter_commands(o, ws, X, X, nullptr, relative, hold, U).constrained;
      X += 0.05 * U;
    }
    EXPECT_EQ(dcoupling::testing::allocation_count() - before, 0u) << "n = " << n;
    EXPECT_GT(constrained, 0);
  }
}
