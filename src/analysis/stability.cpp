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
  }
  return "unstable";
}

std::string StabilityClassification::describe() const {
  if (verdict == Verdict::marginal && polynomial_growth) return "marginal (polynomial growth)";
  return std::string(to_string(verdict));
}

StabilityClassification classify_stability(const Eigen::MatrixXd& J, int invariant_zero_modes) {
  StabilityClassification out;
  out.scale = std::max(1.0, J.norm());
  out.tolerance = 1e-9 * out.scale;
  out.cluster_tolerance = 10.0 * std::sqrt(std::numeric_limits<double>::epsilon()) * out.scale;
  if (J.size() == 0) {
    out.verdict = Verdict::stable;
    return out;
  }
  const Eigen::EigenSolver<Eigen::MatrixXd> solver(J, false);
  auto& lambda = out.eigenvalues;
  lambda.assign(solver.eigenvalues().begin(), solver.eigenvalues().end());
  std::sort(lambda.begin(), lambda.end(), [](const auto& a, const auto& b) {
    return a.real() != b.real() ? a.real() > b.real() : a.imag() > b.imag();
  });
  const std::size_t size = lambda.size();

  // The invariance zeros: the eigenvalues nearest 0.
  std::vector<std::size_t> by_modulus(size);
  std::iota(by_modulus.begin(), by_modulus.end(), std::size_t{0});
  std::stable_sort(by_modulus.begin(), by_modulus.end(),
                   [&](std::size_t a, std::size_t b) { return std::abs(lambda[a]) < std::abs(lambda[b]); });
  const std::size_t skip = std::min(size, static_cast<std::size_t>(std::max(0, invariant_zero_modes)));
  out.set_aside.assign(by_modulus.begin(), by_modulus.begin() + static_cast<std::ptrdiff_t>(skip));
  std::sort(out.set_aside.begin(), out.set_aside.end());
  std::vector<bool> deciding(size, true);
  for (std::size_t i : out.set_aside) deciding[i] = false;

  const double tol = out.tolerance, ctol = out.cluster_tolerance;
  // On the axis to rounding: a simple eigenvalue within tol, or one of a cluster within ctol
  // (the splitting of a defective eigenvalue).
  std::vector<bool> near_axis(size, false);
  for (std::size_t i = 0; i < size; ++i) {
    const double re = std::abs(lambda[i].real());
    if (re <= tol) near_axis[i] = true;
    if (re > ctol) continue;
    for (std::size_t j = 0; j < size && !near_axis[i]; ++j)
      if (j != i && std::abs(lambda[i] - lambda[j]) <= 2.0 * ctol) near_axis[i] = true;
  }

  out.on_axis = near_axis;
  bool any_unstable = false, any_marginal = false;
  double largest = -std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < size; ++i) {
    if (!deciding[i]) continue;
    largest = std::max(largest, near_axis[i] ? 0.0 : lambda[i].real());
    if (near_axis[i])
      any_marginal = true;
    else if (lambda[i].real() > 0.0)
      any_unstable = true;
  }
  out.largest_real_part = std::isfinite(largest) ? largest : 0.0;
  out.verdict = any_unstable ? Verdict::unstable : any_marginal ? Verdict::marginal : Verdict::stable;
  if (out.verdict != Verdict::marginal) return out;

  // Clusters of near-axis eigenvalues (transitively within 2 ctol); a cluster with fewer
  // independent eigenvectors than members is defective: polynomial growth.
  std::vector<int> cluster(size, -1);
  int clusters = 0;
  for (std::size_t i = 0; i < size; ++i) {
    if (!near_axis[i] || cluster[i] >= 0) continue;
    std::vector<std::size_t> stack{i};
    cluster[i] = clusters;
    while (!stack.empty()) {
      const std::size_t a = stack.back();
      stack.pop_back();
      for (std::size_t b = 0; b < size; ++b)
        if (near_axis[b] && cluster[b] < 0 && std::abs(lambda[a] - lambda[b]) <= 2.0 * ctol)
          cluster[b] = clusters, stack.push_back(b);
    }
    ++clusters;
  }
  const Eigen::Index n = J.rows();
  for (int c = 0; c < clusters; ++c) {
    int members = 0;
    bool decides = false;
    double imag = 0.0;
    for (std::size_t i = 0; i < size; ++i)
      if (cluster[i] == c) ++members, decides = decides || deciding[i], imag += lambda[i].imag();
    if (members < 2 || !decides) continue;
    const std::complex<double> mu(0.0, imag / members);
    const Eigen::MatrixXcd shifted = J.cast<std::complex<double>>() - mu * Eigen::MatrixXcd::Identity(n, n);
    const Eigen::JacobiSVD<Eigen::MatrixXcd> svd(shifted);
    const auto nullity = (svd.singularValues().array() <= ctol).count();
    if (nullity < members) out.polynomial_growth = true;
  }
  return out;
}

double amplification(Integrator integrator, std::complex<double> z) {
  if (integrator == Integrator::euler) return std::abs(1.0 + z);
  return std::abs(1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0))));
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
    if (amplification(integrator, s * lambda) >= 1.0) {
      double lo = inside, hi = s;
      for (int it = 0; it < 80; ++it) {
        const double mid = 0.5 * (lo + hi);
        (amplification(integrator, mid * lambda) < 1.0 ? lo : hi) = mid;
      }
      return lo;
    }
    inside = s;
  }
  return reach;
}

}  // namespace

IntegratorCheck check_integrator(const StabilityClassification& c, Integrator integrator, double dt) {
  IntegratorCheck out;
  out.stable = true;
  out.largest_stable_dt = std::numeric_limits<double>::infinity();
  for (std::size_t i = 0; i < c.eigenvalues.size(); ++i) {
    if (std::binary_search(c.set_aside.begin(), c.set_aside.end(), i)) continue;
    // On the axis to rounding: the loop's own verdict is marginal there; judge the exact axis.
    const std::complex<double> lambda = i < c.on_axis.size() && c.on_axis[i]
                                            ? std::complex<double>(0.0, c.eigenvalues[i].imag())
                                            : c.eigenvalues[i];
    const double a = amplification(integrator, dt * lambda);
    out.worst_amplification = std::max(out.worst_amplification, a);
    if (!(a < 1.0)) out.stable = false;
    out.largest_stable_dt = std::min(out.largest_stable_dt, first_exit(integrator, lambda));
  }
  return out;
}

}  // namespace dcoupling
