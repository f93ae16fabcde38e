#pragma once
/// Figures through gnuplot: the tool writes the data (CSV) and a gnuplot script next to the
/// figure, so a user can restyle and rerun it (`gnuplot NAME.gp`), then renders SVG and PNG.
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace dcoupling::plot {

struct Series {
  std::string data_file;      ///< CSV in the figure's folder (header line skipped)
  std::string using_columns;  ///< gnuplot `using`, e.g. "1:3" or "(column('t')):(column('V'))"
  std::string title;
  std::string style = "lines";  ///< gnuplot `with`
  std::string filter;           ///< optional gnuplot condition on columns, e.g. "$2==0" (agent 0)
};

struct Figure {
  std::string name;  ///< files NAME.gp, NAME.svg, NAME.png
  std::string title, xlabel, ylabel;
  bool log_y = false;
  bool equal_axes = false;              ///< same scale on x and y (trajectories)
  std::vector<std::string> preamble;   ///< extra gnuplot commands (ranges, shaded bands)
  std::vector<Series> series;
};

/// The script text; it writes NAME.svg and NAME.png unless `svg_out`/`png_out` are defined.
std::string script(const Figure& figure);

/// Path of the gnuplot program, if installed.
std::optional<std::string> find_gnuplot();

/// Writes NAME.gp and renders NAME.svg and NAME.png in `folder` (data files must already be
/// there). Images are rendered to temporary names and renamed, so a failure leaves none
/// half-written. Returns false (with `error` set) when gnuplot is missing or fails.
bool render(const Figure& figure, const std::filesystem::path& folder, std::string* error);

}  // namespace dcoupling::plot
