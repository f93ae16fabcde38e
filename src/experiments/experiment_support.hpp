#pragma once
// Small helpers the experiments share.
#include <filesystem>
#include <string>
#include <vector>

#include "dcoupling/plot/gnuplot.hpp"

namespace dcoupling::experiments {

/// The renderer reproduce_all uses (its formats and its record of what was not drawn);
/// experiments reach it through render_or_warn. nullptr restores the default.
void use_renderer(plot::Renderer* renderer);
plot::Renderer& renderer();

/// Renders the figure; on failure prints a warning on stderr and returns false.
bool render_or_warn(const plot::Figure& figure, const std::filesystem::path& folder);

}  // namespace dcoupling::experiments
