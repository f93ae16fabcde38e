#pragma once
/// The formation laws, listed once. A law is one unit:
///  - its class in control/: an EstimateFeedbackLaw (U from the estimates X̃) or a
///    RelativeSensingLaw (U from ranges and relative positions), and `jacobian(at)`,
///    dvec(U)/dvec(X) at an equilibrium, which `check` and the predictions linearise with,
///  - its Parameters below: what a scenario's `controller:` holds, the law's name there and how
///    the law is built on a shape,
///  - its scenario keys and summary fields in src/scenario/formation_law_keys.cpp.
/// Every place that depends on the law visits these variants, so adding an alternative here
/// makes the compiler list each place that must handle it (docs/architecture.md, "Adding a
/// formation law", walks through it).
#include <Eigen/Core>
#include <concepts>
#include <string_view>
#include <type_traits>
#include <utility>
#include <variant>
#include <vector>

#include "dcoupling/control/formation_controller.hpp"
#include "dcoupling/control/gradient_formation.hpp"
#include "dcoupling/estimation/pair_set.hpp"

namespace dcoupling {

/// A law that feeds back on the distance-coupled estimates X̃ (eq:formation_position): the
/// simulator forms them through formation_estimator() (the exact fast path, measured ranges,
/// dropouts, a formation_schedule's shapes) and asks for U = command(X̃). Estimation is not the
/// law's business, so such a law is its feedback alone (the distance-coupled law: C (X̃ - X_eq)).
template <class L>
concept EstimateFeedbackLaw = L::has_estimates &&
    requires(const L& law, const Eigen::MatrixXd& estimates, Eigen::MatrixXd& command) {
  { law.formation_estimator() } -> std::same_as<const FormationEstimator&>;
  { law.command(estimates, command) }
  noexcept;
};

/// A law on ranges and relative positions, without estimates (the gradient law): command(X, U)
/// with exact ranges, agent_command(X, k, d_k, u_k) with measured ones (a lost range NaN).
template <class L>
concept RelativeSensingLaw = (!L::has_estimates) &&
                             requires(const L& law, const Eigen::MatrixXd& positions,
                                      const Eigen::VectorXd& distances, Eigen::MatrixXd& command) {
  { law.command(positions, command) }
  noexcept;
  law.agent_command(positions, 0, distances, command.col(0));
};

/// What the group simulator runs (sim/formation_loop.hpp): a law of either kind on a shape X_eq.
template <class L>
concept FormationLoopLaw = requires(const L& law) {
  { L::name } -> std::convertible_to<std::string_view>;
  { L::has_estimates } -> std::convertible_to<bool>;
  { law.target() } -> std::same_as<const Eigen::MatrixXd&>;
  { law.dimension() } -> std::same_as<int>;
  { law.agent_count() } -> std::same_as<int>;
}
&&(EstimateFeedbackLaw<L> || RelativeSensingLaw<L>);

/// A law a scenario's `controller:` can name: the simulator's, and predicted, so it gives
/// `jacobian(at)`, dvec(U)/dvec(X) at an equilibrium, which `check` and the predictions use.
template <class L>
concept FormationLawClass = FormationLoopLaw<L> && requires(const L& law, const Eigen::MatrixXd& at) {
  { law.jacobian(at) } -> std::same_as<Eigen::MatrixXd>;
};

/// A law's scenario parameters: its name and how it is built on a shape X_eq.
template <class P>
concept FormationLawParametersClass = FormationLawClass<typename P::Law> &&
    requires(const P& parameters, const Eigen::MatrixXd& shape) {
  { P::name } -> std::convertible_to<std::string_view>;
  { parameters.build(shape) } -> std::same_as<typename P::Law>;
};

/// controller: {law: distance-coupled, gain: C, pairs: I} (eq:formation_control).
struct DistanceCoupledParameters {
  using Law = DistanceCoupledFormation;
  static constexpr std::string_view name = Law::name;
  Eigen::MatrixXd gain;  ///< C, n x n (C = alpha I, alpha < 0)
  PairSet pairs = PairSet::all_pairs();

  DistanceCoupledFormation build(const Eigen::MatrixXd& shape) const { return {shape, gain, pairs}; }
};

/// controller: {law: gradient, gain: k, edges: E}, the baseline law.
struct GradientParameters {
  using Law = GradientFormation;
  static constexpr std::string_view name = Law::name;
  double gain = 0.0;                       ///< k > 0
  std::vector<std::pair<int, int>> edges;  ///< the graph E; empty = complete

  GradientFormation build(const Eigen::MatrixXd& shape) const { return {shape, gain, edges}; }
};

/// What a formation scenario says about its law (FormationScenario::law).
using FormationLawParameters = std::variant<DistanceCoupledParameters, GradientParameters>;
/// A law built on a shape (FormationProblem::controller); alternatives in the same order.
using FormationLawVariant = std::variant<DistanceCoupledFormation, GradientFormation>;

template <class... P>
constexpr bool laws_line_up(std::variant<P...>*) {
  return (FormationLawParametersClass<P> && ...) &&
         std::is_same_v<std::variant<typename P::Law...>, FormationLawVariant>;
}
static_assert(laws_line_up(static_cast<FormationLawParameters*>(nullptr)),
              "each FormationLawParameters alternative is a law's parameters, and FormationLawVariant holds "
              "their laws in the same order");

/// For std::visit with one lambda per alternative.
template <class... Visitors>
struct Overloaded : Visitors... {
  using Visitors::operator()...;
};
template <class... Visitors>
Overloaded(Visitors...) -> Overloaded<Visitors...>;  // clang 14 deduces no aggregate templates

/// The law's name in scenario files and summaries ("distance-coupled", "gradient").
std::string_view law_name(const FormationLawParameters& law);
std::string_view law_name(const FormationLawVariant& law);
/// Whether the law forms position estimates X̃ (recorded as estimate columns) or not.
bool law_has_estimates(const FormationLawVariant& law);
/// Builds the law of `parameters` on `shape` (X_eq, n x m). Throws InvalidInput.
FormationLawVariant build_law(const FormationLawParameters& parameters, const Eigen::MatrixXd& shape);
/// X_eq of the law (n x m).
const Eigen::MatrixXd& law_target(const FormationLawVariant& law);
/// The distance-coupled estimate source the law feeds back on, or nullptr (it estimates nothing).
const FormationEstimator* law_estimates(const FormationLawVariant& law);
/// The same for one law class (the simulator's template, sim/formation_loop.hpp).
template <FormationLoopLaw L>
std::string_view law_name(const L&) {
  return L::name;
}
template <FormationLoopLaw L>
bool law_has_estimates(const L&) {
  return L::has_estimates;
}
template <FormationLoopLaw L>
const Eigen::MatrixXd& law_target(const L& law) {
  return law.target();
}
template <FormationLoopLaw L>
const FormationEstimator* law_estimates(const L& law) {
  if constexpr (EstimateFeedbackLaw<L>)
    return &law.formation_estimator();
  else
    return nullptr;
}
/// Every law's name, in variant order (the choices a scenario's controller.law accepts).
std::vector<std::string_view> law_names();

}  // namespace dcoupling
