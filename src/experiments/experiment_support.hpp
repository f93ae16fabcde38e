#pragma once
// Small helpers the experiments share.
#include <array>
#include <filesystem>
#include <initializer_list>
#include <string>
#include <vector>

#include "dcoupling/control/formation_laws.hpp"
#include "dcoupling/experiments/reproduce.hpp"
#include "dcoupling/plot/gnuplot.hpp"

namespace dcoupling::experiments {

/// The paper's gain C = alpha I of every experiment.
inline constexpr double kAlpha = -5.0;

/// The two laws the formation experiments compare, in this order: the paper's distance-coupled
/// law (C = alpha I, all pairs) and the gradient baseline with gain k.
inline std::array<FormationLawParameters, 2> compared_laws(double gradient_gain) {
  return {DistanceCoupledParameters{kAlpha * Eigen::MatrixXd::Identity(2, 2), PairSet::all_pairs()},
          GradientParameters{gradient_gain, {}}};
}

/// The renderer reproduce_all uses (its formats and its record of what was not drawn);
/// experiments reach it through render_or_warn. nullptr restores the default.
void use_renderer(plot::Renderer* renderer);
plot::Renderer& renderer();

/// Renders the figure; on failure prints a warning on stderr and returns false.
bool render_or_warn(const plot::Figure& figure, const std::filesystem::path& folder);

/// An experiment's result with what it states before it runs: its id (the folder name),
/// title, the paper's claim, and its parameters (the shared ones, then its own).
ExperimentResult new_experiment(std::string id, std::string title, std::string claim,
                                std::vector<std::string> parameters, std::initializer_list<std::string> more);

}  // namespace dcoupling::experiments
