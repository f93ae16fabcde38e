#include "dcoupling/analysis/stability.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace dcoupling {

std::string_view to_string(Verdict verdict) {
  switch (verdict) {
    case Verdict::stable: return "stable";
    case Verdict::marginal: return "marginal";
    case Verdict::unstable: return "unstable";
    case Verdict::unknown: return "unknown";
  }
  return "unknown";
}

std::string StabilityClassification::describe() const {
  if (verdict == Verdict::marginal && polynomial_growth) return "marginal (polynomial growth)";
  return std::string(to_string(verdict));
}

namespace {

struct Entry {
  std::complex<double> lambda;
  bool aside = false, on_axis = false;
};

// One block's eigenvalues with their flags (its copies are added by the caller). A cluster of
// eigenvalues within ctol of the axis and transitively within 2 ctol of each other is on the
// axis only when it is defective: the numerical null space of A - μI (μ the cluster's mean)
// is smaller than the cluster. Otherwise each member is judged by the simple tolerance.
std::vector<Entry> classify_block(const SpectralBlock& block, double tol, double ctol,
                                  bool& polynomial_growth) {
  const Eigen::MatrixXd& A = block.matrix;
  std::vector<Entry> out;
  if (A.size() == 0) return out;
  const Eigen::EigenSolver<Eigen::MatrixXd> solver(A, false);
  const std::size_t size = static_cast<std::size_t>(solver.eigenvalues().size());
  out.resize(size);
  for (std::size_t i = 0; i < size; ++i) out[i].lambda = solver.eigenvalues()[static_cast<Eigen::Index>(i)];

  // The invariance zeros: the eigenvalues nearest 0.
  std::vector<std::size_t> by_modulus(size);
  std::iota(by_modulus.begin(), by_modulus.end(), std::size_t{0});
  std::stable_sort(by_modulus.begin(), by_modulus.end(), [&](std::size_t a, std::size_t b) {
    return std::abs(out[a].lambda) < std::abs(out[b].lambda);
  });
  const std::size_t skip = std::min(size, static_cast<std::size_t>(std::max(0, block.invariant_zero_modes)));
  for (std::size_t k = 0; k < skip; ++k) out[by_modulus[k]].aside = true;

  for (auto& e : out) e.on_axis = std::abs(e.lambda.real()) <= tol;

  // Clusters of eigenvalues within ctol of the axis (transitively within 2 ctol).
  std::vector<int> cluster(size, -1);
  int clusters = 0;
  for (std::size_t i = 0; i < size; ++i) {
    if (std::abs(out[i].lambda.real()) > ctol || cluster[i] >= 0) continue;
    std::vector<std::size_t> stack{i};
    cluster[i] = clusters;
    while (!stack.empty()) {
      const std::size_t a = stack.back();
      stack.pop_back();
      for (std::size_t b = 0; b < size; ++b)
        if (cluster[b] < 0 && std::abs(out[b].lambda.real()) <= ctol &&
            std::abs(out[a].lambda - out[b].lambda) <= 2.0 * ctol)
          cluster[b] = clusters, stack.push_back(b);
    }
    ++clusters;
  }
  const Eigen::Index n = A.rows();
  for (int c = 0; c < clusters; ++c) {
    int members = 0;
    bool decides = false;
    std::complex<double> mean = 0.0;
    for (std::size_t i = 0; i < size; ++i)
      if (cluster[i] == c) ++members, decides = decides || !out[i].aside, mean += out[i].lambda;
    if (members < 2 || !decides) continue;
    mean /= static_cast<double>(members);
    double spread = 0.0;
    for (std::size_t i = 0; i < size; ++i)
      if (cluster[i] == c) spread = std::max(spread, std::abs(out[i].lambda - mean));
    const Eigen::MatrixXcd shifted = A.cast<std::complex<double>>() - mean * Eigen::MatrixXcd::Identity(n, n);
    const Eigen::BDCSVD<Eigen::MatrixXcd> svd(shifted);
    const auto nullity = (svd.singularValues().array() <= ctol + spread).count();
    if (nullity >= members) continue;  // as many eigenvectors as members: rounding moved each by ~eps
    polynomial_growth = true;
    for (std::size_t i = 0; i < size; ++i)
      if (cluster[i] == c) out[i].on_axis = true;
  }
  return out;
}

}  // namespace

StabilityClassification classify_blocks(const std::vector<SpectralBlock>& blocks, double scale) {
  StabilityClassification out;
  out.scale = std::max(1.0, scale);
  out.tolerance = 1e-9 * out.scale;
  out.cluster_tolerance = 10.0 * std::sqrt(std::numeric_limits<double>::epsilon()) * out.scale;
  std::vector<Entry> all;
  bool growth = false;
  for (const SpectralBlock& block : blocks) {
    const std::vector<Entry> one = classify_block(block, out.tolerance, out.cluster_tolerance, growth);
    for (int copy = 0; copy < std::max(0, block.multiplicity); ++copy)
      for (const Entry& e : one) {
        all.push_back(e);
        if (copy > 0 && e.aside) all.back().aside = false;  // only one copy's zeros are invariance zeros
      }
  }
  std::stable_sort(all.begin(), all.end(), [](const Entry& a, const Entry& b) {
    return a.lambda.real() != b.lambda.real() ? a.lambda.real() > b.lambda.real()
                                              : a.lambda.imag() > b.lambda.imag();
  });
  bool any_unstable = false, any_marginal = false, growth_decides = false;
  double largest = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < all.size(); ++i) {
    out.eigenvalues.push_back(all[i].lambda);
    out.on_axis.push_back(all[i].on_axis);
    if (all[i].aside) {
      out.set_aside.push_back(i);
      continue;
    }
    largest = std::max(largest, all[i].on_axis ? 0.0 : all[i].lambda.real());
    if (all[i].on_axis)
      any_marginal = true;
    else if (all[i].lambda.real() > 0.0)
      any_unstable = true;
  }
  growth_decides = growth;
  out.largest_real_part = std::isfinite(largest) ? largest : 0.0;
  out.verdict = any_unstable ? Verdict::unstable : any_marginal ? Verdict::marginal : Verdict::stable;
  out.polynomial_growth = out.verdict == Verdict::marginal && growth_decides;
  return out;
}

StabilityClassification classify_stability(const Eigen::MatrixXd& J, int invariant_zero_modes) {
  return classify_blocks({SpectralBlock{J, 1, invariant_zero_modes}}, J.norm());
}

double amplification(Integrator integrator, std::complex<double> z) {
  if (integrator == Integrator::euler) return std::abs(1.0 + z);
  return std::abs(1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0))));
}

double amplification_excess(Integrator integrator, std::complex<double> z) {
  // R = 1 + w: |R|² - 1 = 2 Re w + |w|², exact in sign for |z| far below 1 too.
  const std::complex<double> w =
      integrator == Integrator::euler ? z : z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0)));
  return 2.0 * w.real() + std::norm(w);
}

namespace {

// sup of dt with |R(s λ)| < 1 for every s in (0, dt].
double first_exit(Integrator integrator, std::complex<double> lambda) {
  const double modulus = std::abs(lambda);
  if (modulus == 0.0 || (lambda.real() >= 0.0 && integrator == Integrator::euler)) return 0.0;
  if (integrator == Integrator::euler) return -2.0 * lambda.real() / (modulus * modulus);
  // RK4's region lies inside |z| < 3: scan the ray, then bisect the first crossing.
  const int steps = 4096;
  const double reach = 3.5 / modulus;
  double inside = 0.0;
  for (int k = 1; k <= steps; ++k) {
    const double s = reach * k / steps;
    if (!(amplification_excess(integrator, s * lambda) < 0.0)) {
      double lo = inside, hi = s;
      for (int it = 0; it < 80; ++it) {
        const double mid = 0.5 * (lo + hi);
        (amplification_excess(integrator, mid * lambda) < 0.0 ? lo : hi) = mid;
      }
      return lo;
    }
    inside = s;
  }
  return reach;
}

}  // namespace

IntegratorCheck check_integrator(const std::vector<std::complex<double>>& eigenvalues,
                                 const std::vector<bool>& on_axis, double scale, Integrator integrator,
                                 double dt) {
  IntegratorCheck out;
  out.stable = true;
  out.largest_stable_dt = std::numeric_limits<double>::infinity();
  out.worst_excess = -std::numeric_limits<double>::infinity();
  // |R| - 1 is about dt Re(λ) for a short step: the continuous tolerance 1e-9 max(1, ‖J‖) carried over.
  const double tol = 1e-9 * std::min(1.0, dt * std::max(1.0, scale));
  bool any_unstable = false, any_marginal = false;
  std::complex<double> previous(std::numeric_limits<double>::quiet_NaN(), 0.0);
  for (std::size_t i = 0; i < eigenvalues.size(); ++i) {
    // On the axis to rounding: the loop's own verdict is marginal there; judge the exact axis.
    const std::complex<double> lambda =
        i < on_axis.size() && on_axis[i] ? std::complex<double>(0.0, eigenvalues[i].imag()) : eigenvalues[i];
    if (lambda == previous) continue;  // a repeated eigenvalue (copies of a block) is judged once
    previous = lambda;
    const double excess = amplification_excess(integrator, dt * lambda);
    const double a = amplification(integrator, dt * lambda);
    out.worst_amplification = std::max(out.worst_amplification, a);
    out.worst_excess = std::max(out.worst_excess, excess);
    if (!(excess < 0.0)) out.stable = false;
    const double above = excess / (std::sqrt(1.0 + excess) + 1.0);  // |R| - 1 without cancellation
    if (!(above <= tol))
      any_unstable = true;
    else if (above >= -tol)
      any_marginal = true;
    out.largest_stable_dt = std::min(out.largest_stable_dt, first_exit(integrator, lambda));
  }
  if (!std::isfinite(out.worst_excess)) out.worst_excess = 0.0;
  out.verdict = any_unstable ? Verdict::unstable : any_marginal ? Verdict::marginal : Verdict::stable;
  return out;
}

IntegratorCheck check_integrator(const StabilityClassification& c, Integrator integrator, double dt) {
  std::vector<std::complex<double>> lambda;
  std::vector<bool> axis;
  for (std::size_t i = 0; i < c.eigenvalues.size(); ++i) {
    if (std::binary_search(c.set_aside.begin(), c.set_aside.end(), i)) continue;
    lambda.push_back(c.eigenvalues[i]);
    axis.push_back(i < c.on_axis.size() && c.on_axis[i]);
  }
  IntegratorCheck out = check_integrator(lambda, axis, c.scale, integrator, dt);
  if (c.verdict == Verdict::unknown) out.verdict = Verdict::unknown;
  return out;
}

}  // namespace dcoupling
