#include "dcoupling/analysis/sampled_loop.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <Eigen/Eigenvalues>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <stdexcept>
#include <string>

#include "dcoupling/core/invalid_input.hpp"

namespace dcoupling {
namespace {

// The body's sampled loop per eigenvalue lambda of J: first order, p' = u (the single
// integrator; the unicycle's ranging point), or second, x'' = u - D x' (the double integrator's
// damping D). One overload per body (control/agent_model.hpp).
const Eigen::MatrixXd* second_order_damping(const SingleIntegratorBody&) { return nullptr; }
const Eigen::MatrixXd* second_order_damping(const DoubleIntegratorBody& body) { return &body.damping; }
const Eigen::MatrixXd* second_order_damping(const UnicycleBody&) { return nullptr; }

// A first guess of the largest stable period of one mode, for the scan's reach: the single
// integrator's |1 + T λ| < 1 needs T < 2 / |λ|; a damped double integrator behaves like a
// first-order loop of gain λ / δ at small |λ|, and like an oscillator of frequency sqrt|λ|.
double reach_of(double modulus, bool second_order, double damping) {
  if (modulus == 0.0) return 0.0;
  return second_order ? 2.0 * std::abs(damping) / modulus + 4.0 / std::sqrt(modulus) + 2.0 / modulus
                      : 2.0 / modulus;
}

// One mode's lifted matrix L and its roots (eigenvalues), each set aside or not, and on the
// unit circle or not (mark_on_circle).
struct LiftedRoot {
  std::complex<double> z;
  bool aside = false, on_circle = false;
};
struct LiftedRoots {
  Eigen::MatrixXcd L;
  std::vector<LiftedRoot> roots;
};

// The roots of L; the whole-lifted case (`aside_near_one` > 0) sets aside the rigid motions'
// roots, the ones nearest z = 1.
LiftedRoots lifted_roots(Eigen::MatrixXcd L, bool set_aside, int aside_near_one) {
  LiftedRoots r{std::move(L), {}};
  const Eigen::ComplexEigenSolver<Eigen::MatrixXcd> solver(r.L, false);
  for (Eigen::Index i = 0; i < solver.eigenvalues().size(); ++i)
    r.roots.push_back({solver.eigenvalues()[i], set_aside, false});
  if (aside_near_one > 0) {
    std::vector<std::size_t> order(r.roots.size());
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::stable_sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      return std::abs(r.roots[a].z - 1.0) < std::abs(r.roots[b].z - 1.0);
    });
    for (std::size_t i = 0; i < order.size() && i < static_cast<std::size_t>(aside_near_one); ++i)
      r.roots[order[i]].aside = true;
  }
  return r;
}

// A root within `tolerance` of the circle is on it; so is a cluster of the mode's roots within
// `ctol` (10 sqrt(eps) scale) of it and of each other, when L is defective there (a defective
// root splits by about sqrt(eps)). Copies of a mode are decoupled, so equal roots of two copies
// are not a cluster: this sees one mode at a time.
void mark_on_circle(LiftedRoots& r, double tolerance, double ctol) {
  const std::size_t size = r.roots.size();
  const auto off = [&](std::size_t i) { return std::abs(std::abs(r.roots[i].z) - 1.0); };
  for (auto& root : r.roots) root.on_circle = std::abs(std::abs(root.z) - 1.0) <= tolerance;
  std::vector<int> cluster(size, -1);
  for (std::size_t i = 0, clusters = 0; i < size; ++i) {
    if (off(i) > ctol || cluster[i] >= 0) continue;
    std::vector<std::size_t> members{i}, stack{i};
    cluster[i] = static_cast<int>(clusters);
    while (!stack.empty()) {
      const std::size_t a = stack.back();
      stack.pop_back();
      for (std::size_t b = 0; b < size; ++b)
        if (cluster[b] < 0 && off(b) <= ctol && std::abs(r.roots[a].z - r.roots[b].z) <= 2.0 * ctol)
          cluster[b] = static_cast<int>(clusters), stack.push_back(b), members.push_back(b);
    }
    ++clusters;
    bool decides = false;
    std::complex<double> mean = 0.0;
    for (std::size_t k : members) decides = decides || !r.roots[k].aside, mean += r.roots[k].z;
    if (members.size() < 2 || !decides) continue;
    mean /= static_cast<double>(members.size());
    double spread = 0.0;
    for (std::size_t k : members) spread = std::max(spread, std::abs(r.roots[k].z - mean));
    const Eigen::Index s = r.L.rows();
    const Eigen::BDCSVD<Eigen::MatrixXcd> svd(r.L - mean * Eigen::MatrixXcd::Identity(s, s));
    const auto nullity = (svd.singularValues().array() <= ctol + spread).count();
    if (nullity < static_cast<Eigen::Index>(members.size()))
      for (std::size_t k : members) r.roots[k].on_circle = true;
  }
}

// The roots largest modulus first, the spectral radius of those not set aside, and the verdict:
// unstable with one outside the circle, marginal with one on it, else stable.
void classify(std::vector<LiftedRoot>& roots, SampledLoopPrediction& out) {
  std::stable_sort(roots.begin(), roots.end(),
                   [](const LiftedRoot& a, const LiftedRoot& b) { return std::abs(a.z) > std::abs(b.z); });
  bool any_unstable = false, any_marginal = false;
  for (const LiftedRoot& root : roots) {
    out.eigenvalues.push_back(root.z);
    out.set_aside.push_back(root.aside);
    if (root.aside) continue;
    const double modulus = std::abs(root.z);
    out.spectral_radius = std::max(out.spectral_radius, modulus);
    if (root.on_circle)
      any_marginal = true;
    else if (modulus > 1.0)
      any_unstable = true;
  }
  out.verdict = any_unstable ? Verdict::unstable : any_marginal ? Verdict::marginal : Verdict::stable;
}

}  // namespace

Eigen::MatrixXd SampledLoop::exponential(const Eigen::MatrixXd& A) {
  // Scale to norm <= 1/2, Taylor to degree 18 (error below 2^-18 / 18! relative), square back.
  const double norm = A.cwiseAbs().rowwise().sum().maxCoeff();
  int squarings = 0;
  if (norm > 0.5) squarings = static_cast<int>(std::ceil(std::log2(norm / 0.5)));
  const Eigen::MatrixXd scaled = A / std::ldexp(1.0, squarings);
  const Eigen::Index n = A.rows();
  Eigen::MatrixXd out = Eigen::MatrixXd::Identity(n, n), term = Eigen::MatrixXd::Identity(n, n);
  for (int k = 1; k <= 18; ++k) {
    term = term * scaled / static_cast<double>(k);
    out += term;
  }
  for (int i = 0; i < squarings; ++i) out = out * out;
  return out;
}

Eigen::MatrixXcd SampledLoop::lifted_matrix(const Eigen::MatrixXd& F, const Eigen::MatrixXd& G,
                                            const Eigen::MatrixXcd& K, double period, int delay) {
  const Eigen::Index s = F.rows(), q = G.cols();
  // Exact zero-order hold: e^{[[F, G], [0, 0]] T} = [[Φ, Γ], [0, I]].
  Eigen::MatrixXd augmented = Eigen::MatrixXd::Zero(s + q, s + q);
  augmented.topLeftCorner(s, s) = F;
  augmented.topRightCorner(s, q) = G;
  const Eigen::MatrixXd hold = exponential(augmented * period);
  const Eigen::MatrixXcd Phi = hold.topLeftCorner(s, s).cast<std::complex<double>>();
  const Eigen::MatrixXcd Gamma = hold.topRightCorner(s, q).cast<std::complex<double>>();
  if (delay == 0) return Phi + Gamma * K;
  // w_k = (z_k, c_{k-1}, ..., c_{k-d}), c_j = K z_j: z_{k+1} = Φ z_k + Γ c_{k-d}.
  const Eigen::Index size = s + q * delay;
  Eigen::MatrixXcd L = Eigen::MatrixXcd::Zero(size, size);
  L.topLeftCorner(s, s) = Phi;
  L.block(0, s + q * (delay - 1), s, q) = Gamma;
  L.block(s, 0, q, s) = K;
  for (int i = 1; i < delay; ++i) L.block(s + q * i, s + q * (i - 1), q, q).setIdentity();
  return L;
}

SampledLoop::SampledLoop(const Eigen::MatrixXd& J, const AgentModel& model, int n, int invariant_zero_modes)
    : SampledLoop(
          [&] {
            if (J.rows() != J.cols() || n <= 0 || J.rows() % n != 0)
              throw InvalidInput("position loop", "a square matrix of n m rows",
                                 value_text(J.rows()) + "x" + value_text(J.cols()));
            return std::vector<SpectralBlock>{SpectralBlock{J, 1, invariant_zero_modes}};
          }(),
          J.norm(), model, n) {}

SampledLoop::SampledLoop(const std::vector<SpectralBlock>& blocks, double scale, const AgentModel& model,
                         int n) {
  for (const SpectralBlock& b : blocks)
    if (b.matrix.rows() != b.matrix.cols() || n <= 0 || b.matrix.rows() % n != 0)
      throw InvalidInput("position loop", "square blocks of k n rows",
                         value_text(b.matrix.rows()) + "x" + value_text(b.matrix.cols()));
  const StabilityClassification c = classify_blocks(blocks, scale);
  const Eigen::MatrixXd* damping =
      std::visit([](const auto& b) { return second_order_damping(b); }, model.body);
  const bool second = damping != nullptr;
  double delta = 0.0;
  bool modal = true;
  if (second) {
    delta = (*damping)(0, 0);
    modal =
        (*damping - delta * Eigen::MatrixXd::Identity(n, n)).norm() <= 1e-14 * std::max(1.0, std::abs(delta));
  }
  double reach = std::numeric_limits<double>::infinity();
  const double same = 1e-12 * c.scale;
  for (std::size_t i = 0; i < c.eigenvalues.size(); ++i) {
    const bool aside = std::binary_search(c.set_aside.begin(), c.set_aside.end(), i);
    if (!aside && std::abs(c.eigenvalues[i]) > c.tolerance)
      reach = std::min(reach, reach_of(std::abs(c.eigenvalues[i]), second, delta));
    if (!modal) continue;
    const std::complex<double> lambda = c.eigenvalues[i];
    // Repeated eigenvalues (C = alpha I gives few distinct ones): one mode, its multiplicity.
    auto same_mode = [&](const Mode& m) {
      return m.set_aside == aside && std::abs(m.K(0, 0) - lambda) <= same;
    };
    if (auto it = std::find_if(modes_.begin(), modes_.end(), same_mode); it != modes_.end()) {
      ++it->multiplicity;
      continue;
    }
    Mode m;
    m.set_aside = aside;
    if (second) {
      m.F = (Eigen::MatrixXd(2, 2) << 0.0, 1.0, 0.0, -delta).finished();
      m.G = (Eigen::MatrixXd(2, 1) << 0.0, 1.0).finished();
      m.K = Eigen::MatrixXcd::Zero(1, 2);
    } else {
      m.F = Eigen::MatrixXd::Zero(1, 1);
      m.G = Eigen::MatrixXd::Ones(1, 1);
      m.K = Eigen::MatrixXcd::Zero(1, 1);
    }
    m.K(0, 0) = lambda;
    modes_.push_back(std::move(m));
  }
  reach_ = std::isfinite(reach) ? reach : 1.0;
  loop_scale_ = c.scale;
  if (modal) {
    note_ =
        second
            ? "double integrator, D = delta I: exact zero-order hold of [[0, 1], [0, -delta]] per eigenvalue "
              "lambda of J, lifted over the delay"
            : "single integrator (a unicycle: its ranging point): the companion form of "
              "x_{k+1} = x_k + T J (x_{k-d} - x_eq) per eigenvalue lambda of J, z^d (z - 1) = T lambda";
    return;
  }
  // A general D: each block's whole loop [[0, I], [0, -I (x) D]], G = [[0], [I]], K = [J_b, 0].
  for (const SpectralBlock& b : blocks) {
    const Eigen::Index size = b.matrix.rows();
    Mode whole;
    whole.F = Eigen::MatrixXd::Zero(2 * size, 2 * size);
    whole.F.topRightCorner(size, size).setIdentity();
    for (Eigen::Index k = 0; k < size / n; ++k) whole.F.block(size + k * n, size + k * n, n, n) = -*damping;
    whole.G = Eigen::MatrixXd::Zero(2 * size, size);
    whole.G.bottomRows(size).setIdentity();
    whole.K = Eigen::MatrixXcd::Zero(size, 2 * size);
    whole.K.leftCols(size) = b.matrix.cast<std::complex<double>>();
    whole.multiplicity = b.multiplicity;
    whole.roots_set_aside_near_one = b.invariant_zero_modes;
    modes_.push_back(std::move(whole));
  }
  note_ =
      "double integrator, general D: exact zero-order hold of [[0, I], [0, -D]] for the whole loop, lifted "
      "over "
      "the delay";
}

SampledLoopPrediction SampledLoop::evaluate(double period, int delay) const {
  if (!(period > 0.0) || delay < 0) throw InvalidInput("sampled loop", "a period > 0 and a delay >= 0");
  SampledLoopPrediction out;
  out.period = period;
  out.delay = delay;
  out.note = note_;
  for (const Mode& m : modes_) {
    const Eigen::Index size = m.F.rows() + m.G.cols() * delay;
    if (size > kMaxLiftedSize) {
      out.verdict = Verdict::unknown;
      out.note += "; not computed: the lifted loop would be " + value_text(size) + " x " + value_text(size) +
                  ", above the limit of " + value_text(kMaxLiftedSize) + " (delay " + value_text(delay) +
                  " periods)";
      out.spectral_radius = std::numeric_limits<double>::quiet_NaN();
      return out;
    }
  }
  std::vector<LiftedRoots> per_mode;
  double scale = 1.0;
  for (const Mode& m : modes_) {
    per_mode.push_back(
        lifted_roots(lifted_matrix(m.F, m.G, m.K, period, delay), m.set_aside, m.roots_set_aside_near_one));
    scale = std::max(scale, per_mode.back().L.norm());
  }
  // As the continuous classifier: a root within 1e-9 scale of the circle is on it; |z| - 1 is
  // about T Re(lambda) for a short period, so the tolerance shrinks with T max(1, |J|) below 1:
  // the continuous convention |Re lambda| <= 1e-9 max(1, |J|) carried over.
  out.tolerance = 1e-9 * scale * std::max(1e-6, std::min(1.0, period * loop_scale_));
  const double ctol = 10.0 * std::sqrt(std::numeric_limits<double>::epsilon()) * scale;
  for (LiftedRoots& r : per_mode) mark_on_circle(r, out.tolerance, ctol);
  std::vector<LiftedRoot> roots;
  for (std::size_t k = 0; k < per_mode.size(); ++k)
    for (int copy = 0; copy < modes_[k].multiplicity; ++copy)
      for (const LiftedRoot& root : per_mode[k].roots) roots.push_back(root);
  classify(roots, out);
  return out;
}

bool SampledLoop::stable_at(double period, int delay) const {
  return evaluate(period, delay).verdict == Verdict::stable;
}

SampledLoopPrediction SampledLoop::predict(const SampledControl& control) const {
  SampledLoopPrediction out = evaluate(control.period, control.delay);
  const double T = control.period;
  const int d = control.delay;
  Eigen::Index largest_mode = 0;
  for (const Mode& m : modes_)
    largest_mode = std::max(largest_mode, m.F.rows() + m.G.cols() * std::max(d, 1));
  if (largest_mode > kMaxSearchedLiftedSize || !std::isfinite(out.spectral_radius)) return out;
  out.margins_computed = true;

  // Largest stable period at this delay: scan (0, R] for the first unstable period, then
  // bisect; R grows 4x (up to 6 times) while no period scanned is unstable.
  const int scan = 200;
  double inside = 0.0, reach = 2.5 * reach_, found = -1.0;
  if (stable_at(1e-3 * reach / scan, d)) {
    inside = 1e-3 * reach / scan;
    for (int grow = 0; grow <= 6 && found < 0.0; ++grow, reach *= 4.0) {
      const double from = inside;
      for (int k = 1; k <= scan; ++k) {
        const double s = from + (reach - from) * k / scan;
        if (!stable_at(s, d)) {
          found = s;
          break;
        }
        inside = s;
      }
    }
    if (found < 0.0) {
      out.largest_stable_period = std::numeric_limits<double>::infinity();
      out.period_search_limit = inside;
    } else {
      double lo = inside, hi = found;
      for (int it = 0; it < 60 && hi - lo > 1e-14 * hi; ++it) {
        const double mid = 0.5 * (lo + hi);
        (stable_at(mid, d) ? lo : hi) = mid;
      }
      // `stable` ends where the deciding root enters the tolerance band below |z| = 1; the
      // boundary itself is where the spectral radius crosses 1: one Newton step from there.
      const double rho = evaluate(lo, d).spectral_radius, h = 1e-7 * lo;
      const double slope = (rho - evaluate(lo - h, d).spectral_radius) / h;
      if (slope > 0.0 && rho < 1.0) {
        const double boundary = lo + (1.0 - rho) / slope;
        if (boundary - lo <= 1e-6 * lo) lo = boundary;
      }
      out.largest_stable_period = lo;
      out.period_search_limit = found;
    }
  }

  // Largest stable delay at this period: doubling, then bisection (stability is taken to be
  // lost once as the delay grows, as it is for real lambda: T |lambda| < 2 sin(pi / (2 (2 d + 1)))).
  int limit = kMaxSearchedDelay;
  for (const Mode& m : modes_)
    if (m.G.cols() > 0)
      limit = std::min<int>(limit, static_cast<int>((kMaxSearchedLiftedSize - m.F.rows()) / m.G.cols()));
  out.delay_search_limit = limit;
  if (!stable_at(T, 0)) return out;
  int lo = 0, hi = -1;
  for (int probe = 1; probe <= limit; probe *= 2) {
    if (!stable_at(T, probe)) {
      hi = probe;
      break;
    }
    lo = probe;
  }
  if (hi < 0) {
    if (stable_at(T, limit)) {
      out.largest_stable_delay = limit;
      out.delay_search_capped = true;
      return out;
    }
    hi = limit;
  }
  while (hi - lo > 1) {
    const int mid = lo + (hi - lo) / 2;
    (stable_at(T, mid) ? lo : hi) = mid;
  }
  out.largest_stable_delay = lo;
  return out;
}

}  // namespace dcoupling
