// The header's arithmetic run here: src/codegen/estimator.h itself compiled per precision and
// dimension (the emitted header carries the same text), the accuracy `dcoupling export` states
// (header_accuracy) and the emulation the tests compare a compiled header with bit for bit.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <string>
#include <vector>

#include "c_header_emulation.hpp"
#include "dcoupling/codegen/c_header.hpp"
#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/core/shape_text.hpp"

namespace dcoupling::codegen {
namespace {

// Pivots of L D L^T at or below this x trace(Gram) mean a degenerate subset. In float a
// subset this ill-conditioned (cond >~ 1 / (n pivot)) would lose millimetres to rounding.
constexpr float kFloatPivot = 1e-4f;
constexpr double kDoublePivot = 1e-10;

}  // namespace
namespace estimator_kernel {
namespace float1 {
using dck_real = float;
#define DCK_DIMENSION 1
#include "../codegen/estimator.h"
#undef DCK_DIMENSION
}  // namespace float1
namespace float2 {
using dck_real = float;
#define DCK_DIMENSION 2
#include "../codegen/estimator.h"
#undef DCK_DIMENSION
}  // namespace float2
namespace float3 {
using dck_real = float;
#define DCK_DIMENSION 3
#include "../codegen/estimator.h"
#undef DCK_DIMENSION
}  // namespace float3
namespace double1 {
using dck_real = double;
#define DCK_DIMENSION 1
#include "../codegen/estimator.h"
#undef DCK_DIMENSION
}  // namespace double1
namespace double2 {
using dck_real = double;
#define DCK_DIMENSION 2
#include "../codegen/estimator.h"
#undef DCK_DIMENSION
}  // namespace double2
namespace double3 {
using dck_real = double;
#define DCK_DIMENSION 3
#include "../codegen/estimator.h"
#undef DCK_DIMENSION
}  // namespace double3
}  // namespace estimator_kernel
namespace {

// The header's tables in `Real`, as the kernel reads them.
template <class Real>
struct Tables {
  int n = 0, p = 0;
  std::vector<Real> weights;   // n x p, row-major like PREFIX_weights
  std::vector<Real> offset;    // n
  std::vector<Real> centroid;  // n
  std::vector<Real> centred;   // p x n, row-major like PREFIX_centred
  std::vector<Real> norms;     // p
  bool all_pairs = true;
  std::vector<unsigned short> pairs;  // like PREFIX_pairs
  Real pivot = 0;

  template <class KernelTables>
  KernelTables view() const {
    KernelTables k{};
    k.anchors = p;
    k.weights = weights.data();
    k.offset = offset.data();
    k.centroid = centroid.data();
    k.centred = centred.data();
    k.centred_norms = norms.data();
    k.all_pairs = all_pairs ? 1 : 0;
    k.pairs = static_cast<int>(pairs.size() / 2);
    k.pair_list = pairs.data();
    k.pivot = pivot;
    return k;
  }
};

template <class Real>
Tables<Real> make_tables(const ControllerExport& m) {
  Tables<Real> t;
  t.n = static_cast<int>(m.weights.rows());
  t.p = static_cast<int>(m.weights.cols());
  if (t.n < 1 || t.n > 3) throw InvalidInput("anchors", "1, 2 or 3 coordinates", value_text(t.n));
  for (int r = 0; r < t.n; ++r)
    for (int i = 0; i < t.p; ++i) t.weights.push_back(static_cast<Real>(m.weights(r, i)));
  for (int r = 0; r < t.n; ++r) {
    t.offset.push_back(static_cast<Real>(m.offset[r]));
    t.centroid.push_back(static_cast<Real>(m.centroid[r]));
  }
  for (int i = 0; i < t.p; ++i) {
    for (int r = 0; r < t.n; ++r) t.centred.push_back(static_cast<Real>(m.centred(r, i)));
    t.norms.push_back(static_cast<Real>(m.centred_squared_norms[i]));
  }
  t.all_pairs = m.all_pairs;
  for (const auto& [i, j] : m.pair_list) {
    t.pairs.push_back(static_cast<unsigned short>(i));
    t.pairs.push_back(static_cast<unsigned short>(j));
  }
  if constexpr (sizeof(Real) == sizeof(float))
    t.pivot = kFloatPivot;
  else
    t.pivot = kDoublePivot;
  return t;
}

// PREFIX_estimate and PREFIX_estimate_available: the kernel of the tables' precision and dimension.
#define DCOUPLING_ESTIMATOR_CALL(space, function, ...)                                    \
  do {                                                                                    \
    const auto tables = t.template view<estimator_kernel::space::dck_estimator_tables>(); \
    return estimator_kernel::space::function(&tables, __VA_ARGS__);                       \
  } while (false)
#define DCOUPLING_ESTIMATOR_DISPATCH(function, ...)                         \
  if constexpr (sizeof(Real) == sizeof(float)) {                            \
    if (t.n == 1) DCOUPLING_ESTIMATOR_CALL(float1, function, __VA_ARGS__);  \
    if (t.n == 2) DCOUPLING_ESTIMATOR_CALL(float2, function, __VA_ARGS__);  \
    DCOUPLING_ESTIMATOR_CALL(float3, function, __VA_ARGS__);                \
  } else {                                                                  \
    if (t.n == 1) DCOUPLING_ESTIMATOR_CALL(double1, function, __VA_ARGS__); \
    if (t.n == 2) DCOUPLING_ESTIMATOR_CALL(double2, function, __VA_ARGS__); \
    DCOUPLING_ESTIMATOR_CALL(double3, function, __VA_ARGS__);               \
  }

template <class Real>
void run_estimate(const Tables<Real>& t, const Real* ranges, Real* position) {
  DCOUPLING_ESTIMATOR_DISPATCH(dck_estimate_with, ranges, position)
}

// 2 x the largest error, rounded up to two significant digits (shown as printed).
double stated_bound(double largest) {
  if (!(largest > 0.0)) return 0.0;
  const double twice = 2.0 * largest;
  int exponent = static_cast<int>(std::floor(std::log10(twice)));
  double mantissa = std::ceil(twice / std::pow(10.0, exponent - 1) * (1.0 - 1e-12));
  if (mantissa >= 100.0) {
    mantissa = 10.0;
    ++exponent;
  }
  char text[32];
  std::snprintf(text, sizeof text, "%d.%de%d", static_cast<int>(mantissa) / 10,
                static_cast<int>(mantissa) % 10, exponent);
  double value = std::strtod(text, nullptr);
  if (value < twice) value = std::nextafter(value, 1e300);  // never below 2 x largest
  return value;
}

template <class Real>
int run_estimate_available(const Tables<Real>& t, const Real* ranges, const unsigned char* available,
                           Real* position) {
  DCOUPLING_ESTIMATOR_DISPATCH(dck_estimate_available_with, ranges, available, position)
}
#undef DCOUPLING_ESTIMATOR_DISPATCH
#undef DCOUPLING_ESTIMATOR_CALL

// The anchor subsets the accuracy check runs (as estimate_available's masks): every one of
// >= n + 1 anchors when `every`, else all anchors and those missing one.
std::vector<std::vector<unsigned char>> checked_subsets(int p, int n, bool every) {
  std::vector<std::vector<unsigned char>> subsets;
  if (every) {
    for (unsigned mask = 1; mask < (1u << p); ++mask)
      if (std::popcount(mask) >= n + 1) {
        std::vector<unsigned char> s(static_cast<std::size_t>(p));
        for (int i = 0; i < p; ++i) s[static_cast<std::size_t>(i)] = (mask >> i) & 1u;
        subsets.push_back(std::move(s));
      }
  } else {
    subsets.emplace_back(static_cast<std::size_t>(p), 1);
    if (p - 1 >= n + 1)
      for (int i = 0; i < p; ++i) {
        std::vector<unsigned char> s(static_cast<std::size_t>(p), 1);
        s[static_cast<std::size_t>(i)] = 0;
        subsets.push_back(std::move(s));
      }
  }
  return subsets;
}

// The grid of a's box, grid_per_axis points a side, the first axis fastest.
std::vector<Eigen::VectorXd> grid_points(const HeaderAccuracy& a, int n, long points) {
  std::vector<Eigen::VectorXd> grid;
  grid.reserve(static_cast<std::size_t>(points));
  for (long k = 0; k < points; ++k) {
    Eigen::VectorXd x(n);
    long rest = k;
    for (int r = 0; r < n; ++r) {
      const long j = rest % a.grid_per_axis;
      rest /= a.grid_per_axis;
      x[r] =
          a.grid_low[r] + (a.grid_high[r] - a.grid_low[r]) * static_cast<double>(j) / (a.grid_per_axis - 1);
    }
    grid.push_back(std::move(x));
  }
  return grid;
}

template <class Real>
HeaderAccuracy accuracy_in(const ControllerExport& m) {
  const Tables<Real> t = make_tables<Real>(m);
  const int n = t.n, p = t.p;
  HeaderAccuracy a;
  const Eigen::VectorXd lo = m.anchors.rowwise().minCoeff(), hi = m.anchors.rowwise().maxCoeff();
  const Eigen::VectorXd centre = (lo + hi) / 2, half = hi - lo;  // twice the box: half-width = width
  a.grid_low = centre - half;
  a.grid_high = centre + half;
  int per_axis = static_cast<int>(std::lround(std::pow(1e4, 1.0 / n)));
  if (per_axis % 2 == 0) ++per_axis;  // the box centre is a grid point
  a.grid_per_axis = std::max(per_axis, 3);
  long points = 1;
  for (int r = 0; r < n; ++r) points *= a.grid_per_axis;

  a.every_subset = p <= 8;
  const std::vector<std::vector<unsigned char>> subsets = checked_subsets(p, n, a.every_subset);
  const std::vector<Eigen::VectorXd> grid = grid_points(a, n, points);
  std::vector<Real> ranges(static_cast<std::size_t>(p)), estimate(static_cast<std::size_t>(n));
  auto set_ranges = [&](const Eigen::VectorXd& x) {
    for (int i = 0; i < p; ++i)
      ranges[static_cast<std::size_t>(i)] = static_cast<Real>((x - m.anchors.col(i)).norm());
  };
  auto error = [&](const Eigen::VectorXd& x) {
    double s = 0.0;
    for (int r = 0; r < n; ++r) {
      const double d = static_cast<double>(estimate[static_cast<std::size_t>(r)]) - x[r];
      s += d * d;
    }
    return std::sqrt(s);
  };
  for (const auto& x : grid) {
    set_ranges(x);
    run_estimate(t, ranges.data(), estimate.data());
    a.estimate_error = std::max(a.estimate_error, error(x));
  }
  for (const auto& subset : subsets) {
    set_ranges(grid.front());
    if (run_estimate_available(t, ranges.data(), subset.data(), estimate.data()) != 0) {
      ++a.subsets_refused;  // geometry alone decides: the same at every point
      continue;
    }
    ++a.subsets_checked;
    for (const auto& x : grid) {
      set_ranges(x);
      if (run_estimate_available(t, ranges.data(), subset.data(), estimate.data()) != 0)
        throw std::logic_error("estimate_available: a subset's verdict changed with the ranges");
      a.available_error = std::max(a.available_error, error(x));
    }
  }
  a.estimate_bound = stated_bound(a.estimate_error);
  a.available_bound = stated_bound(a.available_error);
  return a;
}

}  // namespace

double degenerate_pivot(HeaderPrecision precision) {
  return precision == HeaderPrecision::single_precision ? static_cast<double>(kFloatPivot) : kDoublePivot;
}

HeaderAccuracy header_accuracy(const ControllerExport& model, HeaderPrecision precision) {
  return precision == HeaderPrecision::single_precision ? accuracy_in<float>(model)
                                                        : accuracy_in<double>(model);
}

namespace {
template <class Real>
Eigen::VectorXd emulate_estimate_in(const ControllerExport& model, const Eigen::VectorXd& ranges) {
  const Tables<Real> t = make_tables<Real>(model);
  if (ranges.size() != t.p)
    throw InvalidInput("ranges", "one per anchor (" + value_text(t.p) + ")", value_text(ranges.size()));
  std::vector<Real> d(static_cast<std::size_t>(t.p)), x(static_cast<std::size_t>(t.n));
  for (int i = 0; i < t.p; ++i) d[static_cast<std::size_t>(i)] = static_cast<Real>(ranges[i]);
  run_estimate(t, d.data(), x.data());
  Eigen::VectorXd out(t.n);
  for (int r = 0; r < t.n; ++r) out[r] = static_cast<double>(x[static_cast<std::size_t>(r)]);
  return out;
}

template <class Real>
int emulate_available_in(const ControllerExport& model, const Eigen::VectorXd& ranges,
                         const std::vector<unsigned char>& available, Eigen::VectorXd& position) {
  const Tables<Real> t = make_tables<Real>(model);
  if (ranges.size() != t.p || available.size() != static_cast<std::size_t>(t.p))
    throw InvalidInput("ranges, available", "one per anchor (" + value_text(t.p) + ") each",
                       value_text(ranges.size()) + " and " + value_text(available.size()));
  std::vector<Real> d(static_cast<std::size_t>(t.p)), x(static_cast<std::size_t>(t.n));
  for (int i = 0; i < t.p; ++i) d[static_cast<std::size_t>(i)] = static_cast<Real>(ranges[i]);
  const int code = run_estimate_available(t, d.data(), available.data(), x.data());
  if (code == 0) {
    position.resize(t.n);
    for (int r = 0; r < t.n; ++r) position[r] = static_cast<double>(x[static_cast<std::size_t>(r)]);
  }
  return code;
}
}  // namespace

Eigen::VectorXd emulate_header_estimate(const ControllerExport& model, HeaderPrecision precision,
                                        const Eigen::VectorXd& ranges) {
  return precision == HeaderPrecision::single_precision ? emulate_estimate_in<float>(model, ranges)
                                                        : emulate_estimate_in<double>(model, ranges);
}

int emulate_header_estimate_available(const ControllerExport& model, HeaderPrecision precision,
                                      const Eigen::VectorXd& ranges,
                                      const std::vector<unsigned char>& available,
                                      Eigen::VectorXd& position) {
  return precision == HeaderPrecision::single_precision
             ? emulate_available_in<float>(model, ranges, available, position)
             : emulate_available_in<double>(model, ranges, available, position);
}

}  // namespace dcoupling::codegen
