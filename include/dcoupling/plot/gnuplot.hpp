#pragma once
/// Figures through gnuplot: the tool writes the data and a gnuplot script next to the
/// figure, so a user can restyle and rerun it (`gnuplot NAME.gp`), then renders SVG and/or PNG.
#include <filesystem>
#include <mutex>
#include <optional>
#include <string>
#include <vector>

#include "dcoupling/io/output_files.hpp"

namespace dcoupling::plot {

struct Series {
  std::string data_file;      ///< CSV in the figure's folder (header line skipped)
  std::string using_columns;  ///< gnuplot `using`, e.g. "1:3" or "(column('t')):(column('V'))"
  std::string title;
  std::string style = "lines";  ///< gnuplot `with`
  std::string filter;           ///< optional gnuplot condition on columns, e.g. "$2==0" (agent 0)
};

/// Inline data kept in the script (`$name << EOD`): small point sets such as anchors.
struct DataBlock {
  std::string name;  ///< without the '$'
  std::string rows;  ///< whitespace-separated rows, one per line
};

struct Figure {
  std::string name;  ///< files NAME.gp, NAME.svg, NAME.png
  std::string title, xlabel, ylabel;
  bool log_y = false;
  bool equal_axes = false;            ///< same scale on x and y (trajectories)
  bool csv_data = true;               ///< series read CSV with a header; false: whitespace .dat files
  std::vector<std::string> preamble;  ///< extra gnuplot commands (ranges, shaded bands)
  std::vector<DataBlock> data_blocks;
  std::vector<Series> series;
  /// When set, replaces the `plot` built from `series`: complete drawing commands (for
  /// multiplot figures or `for [...]` loops); `series` is then ignored.
  std::vector<std::string> commands;
  /// The key's entries when `commands` draw the figure (with `series`, their titles): they
  /// decide where the key goes (key_command).
  std::vector<std::string> key_titles;
  /// Width (pixels of the 900-wide image) already taken on the right, e.g. by a colour box.
  int right_reserved = 0;
};

/// The key may take at most this share of the image's width beside the plot.
inline constexpr double kKeyShare = 0.2;

/// Where the key goes: outside on the right when its widest entry (estimated from the title
/// lengths, plus `right_reserved`) fits in kKeyShare of the width; otherwise a compact key in
/// rows below the plot, which costs a line or two of height instead of a column of width.
std::string key_command(const std::vector<std::string>& titles, int right_reserved = 0);

/// Which images `render` draws (`--figures all|png|svg|none`).
struct FigureFormats {
  bool svg = true, png = true;
  bool any() const { return svg || png; }
  /// Parses all|png|svg|none; throws std::invalid_argument otherwise.
  static FigureFormats parse(const std::string& text);
};

/// `s` as a gnuplot single-quoted string ('' stands for one quote inside).
std::string quoted(const std::string& s);

/// The script text; it writes NAME.svg and NAME.png unless `svg_out`/`png_out` are defined
/// (an empty name skips that format).
std::string script(const Figure& figure);

/// Path of the gnuplot program, if installed.
std::optional<std::string> find_gnuplot();

/// Draws figures in the chosen formats and remembers what it could not draw. Without
/// gnuplot on PATH it warns once (one line on stderr) and draws nothing; the scripts and
/// data are still written. Thread-safe (reproduce draws from several threads).
class Renderer {
 public:
  explicit Renderer(FigureFormats formats = {});
  const FigureFormats& formats() const { return formats_; }
  /// Writes NAME.gp into `folder` and renders the images (data files must already be
  /// there), each to a temporary name renamed at the end. With formats none: writes nothing.
  /// Returns false (after one warning line) when an image was not drawn.
  bool render(const Figure& figure, const std::filesystem::path& folder);
  /// Figure names (folder/NAME) not drawn so far, and why.
  std::vector<std::string> not_drawn() const;
  bool drawn(const std::filesystem::path& folder, const std::string& name) const;
  bool gnuplot_found() const { return gnuplot_.has_value(); }

 private:
  FigureFormats formats_;
  std::optional<std::string> gnuplot_;
  mutable std::mutex mutex_;
  bool warned_missing_ = false;
  std::vector<std::string> not_drawn_;
};

/// Writes NAME.gp and renders NAME.svg and NAME.png in `folder`. Returns false (with
/// `error` set) when gnuplot is missing or fails.
bool render(const Figure& figure, const std::filesystem::path& folder, std::string* error);

/// Names a figure leaves in its folder (NAME.gp, .svg, .png, and `extra` data files).
std::vector<std::string> figure_files(const std::string& name, const std::vector<std::string>& extra = {});

}  // namespace dcoupling::plot
