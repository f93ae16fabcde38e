#pragma once
/// The figures the tool draws from its own CSV files.
#include <string>

#include "dcoupling/plot/gnuplot.hpp"

namespace dcoupling::plot {

/// Palette shared by every figure (agent k gets colour k mod 8).
std::string colour(int index);

/// x-y paths from a `t,agent,x,y[,est_x,est_y]` CSV: solid true path per agent, its
/// estimate as dots when `with_estimates`, start marked.
Figure trajectory_figure(const std::string& name, const std::string& title, const std::string& csv, int agents,
                         bool with_estimates);

/// An error value over time from a CSV with columns `t[,agent],<value>`; one line per agent
/// when `agents` > 0 (an `agent` column), else a single line. Log scale on y when `log_y`.
Figure error_figure(const std::string& name, const std::string& title, const std::string& csv,
                    const std::string& value_column, int agents, bool log_y);

/// Adds `csv`'s series to `figure` with a given label and colour (one series per agent).
void add_error_series(Figure& figure, const std::string& csv, const std::string& value_column, int agents,
                      const std::string& label, const std::string& line_colour);

}  // namespace dcoupling::plot
