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

/// Largest Euclidean distance, over the CSV's data rows, between columns `a` and `b`
/// (0-based column indices, same count).
double max_line_difference(const std::string& csv, const std::vector<int>& a, const std::vector<int>& b);

/// The CSV's data rows (header dropped) with the `agent` column (index 1) set to `agent`.
std::string relabel_agent(const std::string& csv, int agent);

}  // namespace dcoupling::experiments
