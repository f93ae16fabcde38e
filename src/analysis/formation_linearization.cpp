#include "dcoupling/analysis/formation_linearization.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>
#include <variant>

namespace dcoupling {
namespace {

// With exact distances the distance-coupled X̃(X) is quadratic in X (L(Y) Y + W q(Y) + c),
// so U is too and a central difference is its exact derivative, up to rounding.
Eigen::MatrixXd distance_coupled_jacobian(const DistanceCoupledFormation& law) {
  const Eigen::MatrixXd& target = law.target();
  const Eigen::Index n = target.rows(), m = target.cols(), size = n * m;
  const double h = 1e-3 * std::max(1.0, target.cwiseAbs().maxCoeff());
  FormationWorkspace ws(static_cast<int>(n), static_cast<int>(m));
  Eigen::MatrixXd estimates(n, m), plus(n, m), minus(n, m), X(n, m);
  Eigen::MatrixXd jacobian(size, size);
  for (Eigen::Index c = 0; c < size; ++c) {
    X = target;
    X(c % n, c / n) += h;
    law.estimate_exact(X, ws, estimates);
    law.command(estimates, plus);
    X(c % n, c / n) -= 2.0 * h;
    law.estimate_exact(X, ws, estimates);
    law.command(estimates, minus);
    jacobian.col(c) = Eigen::Map<const Eigen::VectorXd>(plus.data(), size) / (2.0 * h) -
                      Eigen::Map<const Eigen::VectorXd>(minus.data(), size) / (2.0 * h);
  }
  return jacobian;
}

// u = -grad V with V = k/4 sum_E (|e|^2 - d*^2)^2; at X_eq the Hessian is 2k R^T R.
Eigen::MatrixXd gradient_jacobian(const GradientFormation& law) {
  const Eigen::MatrixXd& target = law.target();
  const Eigen::Index n = target.rows(), m = target.cols();
  Eigen::MatrixXd jacobian = Eigen::MatrixXd::Zero(n * m, n * m);
  for (const auto& [i, j] : law.edges()) {
    const Eigen::VectorXd e = target.col(i) - target.col(j);
    const Eigen::MatrixXd block = -2.0 * law.gain() * e * e.transpose();
    jacobian.block(n * i, n * i, n, n) += block;
    jacobian.block(n * j, n * j, n, n) += block;
    jacobian.block(n * i, n * j, n, n) -= block;
    jacobian.block(n * j, n * i, n, n) -= block;
  }
  return jacobian;
}

}  // namespace

FormationLinearization linearize_formation(const FormationProblem& problem) {
  FormationLinearization out;
  out.jacobian = std::visit(
      [](const auto& law) {
        if constexpr (std::is_same_v<std::decay_t<decltype(law)>, DistanceCoupledFormation>)
          return distance_coupled_jacobian(law);
        else
          return gradient_jacobian(law);
      },
      problem.controller);
  const int n = problem.dimension();
  out.rigid_modes = n * (n + 1) / 2;

  const Eigen::EigenSolver<Eigen::MatrixXd> solver(out.jacobian, false);
  std::vector<std::complex<double>> eigenvalues(solver.eigenvalues().begin(), solver.eigenvalues().end());
  double scale = 1.0;
  for (const auto& z : eigenvalues) scale = std::max(scale, std::abs(z));

  // Set aside the rigid_modes eigenvalues nearest 0; the rest decide.
  std::vector<std::complex<double>> by_modulus = eigenvalues;
  std::sort(by_modulus.begin(), by_modulus.end(),
            [](const auto& a, const auto& b) { return std::abs(a) < std::abs(b); });
  const auto skip = std::min<std::size_t>(static_cast<std::size_t>(out.rigid_modes), by_modulus.size());
  double largest = -std::numeric_limits<double>::infinity();
  for (std::size_t i = skip; i < by_modulus.size(); ++i) largest = std::max(largest, by_modulus[i].real());
  if (skip == by_modulus.size()) largest = 0.0;
  const double tolerance = 1e-8 * scale;
  out.largest_transverse_real_part = std::abs(largest) <= tolerance ? 0.0 : largest;
  out.marginal = std::abs(largest) <= tolerance;
  out.locally_stable = largest < -tolerance;

  std::sort(eigenvalues.begin(), eigenvalues.end(), [](const auto& a, const auto& b) { return a.real() > b.real(); });
  out.eigenvalues = std::move(eigenvalues);
  return out;
}

}  // namespace dcoupling
