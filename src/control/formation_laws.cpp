#include "dcoupling/control/formation_laws.hpp"

#include <utility>

namespace dcoupling {
namespace {

template <std::size_t... I>
std::vector<std::string_view> variant_law_names(std::index_sequence<I...>) {
  return {std::variant_alternative_t<I, FormationLawParameters>::name...};
}

}  // namespace

std::string_view law_name(const FormationLawParameters& law) {
  return std::visit([](const auto& parameters) { return std::decay_t<decltype(parameters)>::name; }, law);
}

std::string_view law_name(const FormationLawVariant& law) {
  return std::visit([](const auto& built) { return std::decay_t<decltype(built)>::name; }, law);
}

bool law_has_estimates(const FormationLawVariant& law) {
  return std::visit([](const auto& built) { return std::decay_t<decltype(built)>::has_estimates; }, law);
}

FormationLawVariant build_law(const FormationLawParameters& parameters, const Eigen::MatrixXd& shape) {
  return std::visit([&shape](const auto& p) -> FormationLawVariant { return p.build(shape); }, parameters);
}

const Eigen::MatrixXd& law_target(const FormationLawVariant& law) {
  return std::visit([](const auto& built) -> const Eigen::MatrixXd& { return built.target(); }, law);
}

const FormationEstimator* law_estimates(const FormationLawVariant& law) {
  return std::visit([](const auto& built) { return law_estimates(built); }, law);
}

std::vector<std::string_view> law_names() {
  return variant_law_names(std::make_index_sequence<std::variant_size_v<FormationLawParameters>>{});
}

}  // namespace dcoupling
