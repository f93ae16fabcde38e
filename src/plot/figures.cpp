#include "dcoupling/plot/figures.hpp"

#include <algorithm>
#include <cmath>

#include "dcoupling/io/number_format.hpp"

namespace dcoupling::plot {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr int kShapeAgents = 30;  // polygons through more agents are unreadable

std::string num(double v) { return io::format_number(v); }

// Rows "coords... agent" (agent = column index), optionally closed into a polygon.
std::string point_rows(const Eigen::MatrixXd& points, bool with_index, bool closed) {
  std::string rows;
  auto row = [&](Eigen::Index k) {
    for (Eigen::Index i = 0; i < points.rows(); ++i) {
      if (i) rows += ' ';
      io::append_number(rows, points(i, k));
    }
    if (with_index) rows += ' ' + std::to_string(k);
    rows += '\n';
  };
  for (Eigen::Index k = 0; k < points.cols(); ++k) row(k);
  if (closed && points.cols() > 2) row(0);
  return rows;
}

struct Bounds {
  double lo = kInf, hi = -kInf;
  void add(double v) {
    if (!std::isfinite(v)) return;
    lo = std::min(lo, v);
    hi = std::max(hi, v);
  }
  // Padded so markers at the extremes are not clipped; a point or nothing gets a unit box.
  std::string range() const {
    if (!(lo <= hi)) return "[-1:1]";
    const double span = hi - lo;
    const double pad = span > 0 ? 0.06 * span : std::max(1.0, std::abs(lo) * 0.1);
    return "[" + num(lo - pad) + ":" + num(hi + pad) + "]";
  }
};

// 1, 2 or 5 times a power of ten, at least `raw`.
double nice_step(double raw) {
  const double power = std::pow(10.0, std::floor(std::log10(raw)));
  for (double m : {1.0, 2.0, 5.0, 10.0})
    if (m * power >= raw) return m * power;
  return 10 * power;
}

void add_points(Bounds& b, const Eigen::MatrixXd& points, int row) {
  if (points.size() == 0 || row >= points.rows()) return;
  for (Eigen::Index k = 0; k < points.cols(); ++k) b.add(points(row, k));
}

}  // namespace

std::string colour(int index) {
  static const char* palette[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728",
                                  "#9467bd", "#8c564b", "#e377c2", "#17becf"};
  return palette[((index % 8) + 8) % 8];
}

DecimatedBlocks::DecimatedBlocks(int blocks, int width, std::size_t value_budget)
    : width_(width),
      lo_(static_cast<std::size_t>(width), kInf),
      hi_(static_cast<std::size_t>(width), -kInf),
      lo_positive_(static_cast<std::size_t>(width), kInf) {
  const std::size_t per_block = value_budget / static_cast<std::size_t>(std::max(1, blocks * width));
  capacity_ = std::clamp<std::size_t>(per_block, 16, 20000) & ~std::size_t{1};  // even, see add()
  blocks_.resize(static_cast<std::size_t>(std::max(0, blocks)));
}

void DecimatedBlocks::add(int block, const double* row) {
  for (int i = 0; i < width_; ++i)
    if (!std::isfinite(row[i])) return;
  for (int i = 0; i < width_; ++i) {
    const auto c = static_cast<std::size_t>(i);
    lo_[c] = std::min(lo_[c], row[i]);
    hi_[c] = std::max(hi_[c], row[i]);
    if (row[i] > 0) lo_positive_[c] = std::min(lo_positive_[c], row[i]);
  }
  Block& b = blocks_.at(static_cast<std::size_t>(block));
  b.last.assign(row, row + width_);
  b.last_kept = b.offered % b.stride == 0;
  if (b.last_kept) {
    b.rows.insert(b.rows.end(), row, row + width_);
    // Kept rows are offered rows 0, s, 2s, ...; with an even count, keeping every second
    // leaves 0, 2s, 4s, ... and the next one due is again a multiple of 2s.
    if (b.rows.size() / static_cast<std::size_t>(width_) == capacity_) {
      std::size_t out = 0;
      for (std::size_t r = 0; r < capacity_; r += 2, ++out)
        std::copy_n(b.rows.begin() + static_cast<std::ptrdiff_t>(r * width_), width_,
                    b.rows.begin() + static_cast<std::ptrdiff_t>(out * width_));
      b.rows.resize(out * static_cast<std::size_t>(width_));
      b.stride *= 2;
    }
  }
  ++b.offered;
}

bool DecimatedBlocks::empty() const {
  return std::all_of(blocks_.begin(), blocks_.end(), [](const Block& b) { return b.offered == 0; });
}

std::string DecimatedBlocks::text() const {
  std::string out;
  auto row = [&](const double* r, std::size_t block) {
    for (int i = 0; i < width_; ++i) io::append_number(out, r[i]), out += ' ';
    out += std::to_string(block);
    out += '\n';
  };
  for (std::size_t k = 0; k < blocks_.size(); ++k) {
    const Block& b = blocks_[k];
    if (b.offered == 0) continue;
    for (std::size_t r = 0; r < b.rows.size(); r += static_cast<std::size_t>(width_))
      row(b.rows.data() + r, k);
    if (!b.last_kept) row(b.last.data(), k);
    out += "\n\n";
  }
  return out;
}

namespace {

// How a path figure draws its agents (shared by its data blocks, plot lines and key).
struct PathStyle {
  int n = 0, m = 0;              // dimension, agents
  bool per_agent = false;        // one colour and key entry each (else a palette by index)
  bool closed_shapes = false;    // polygons through the agents
  bool show_equilibria = false;  // predicted equilibria that differ from the targets
  std::string ag, colour_using, colour_spec, estimates_title, file;
};

PathStyle path_style(const PathFigureSpec& spec, const DecimatedBlocks& paths) {
  PathStyle s;
  s.n = spec.dimension;
  s.m = paths.blocks();
  s.per_agent = s.m <= kLegendAgents;
  const int agent_column = paths.width() + 1;
  s.ag = "$" + std::to_string(agent_column);
  s.colour_using = s.per_agent ? "(" + s.ag + "+1)" : "(" + s.ag + ")";
  s.colour_spec = s.per_agent ? "lc variable" : "lc palette";
  s.closed_shapes = s.m <= kShapeAgents;
  // Homing estimates are in the anchor frame the controller believes in (not the world's).
  s.estimates_title = spec.anchors.size() ? "estimates (anchor frame)" : "estimates";
  s.show_equilibria =
      spec.equilibria.size() && spec.targets.size() && !spec.equilibria.isApprox(spec.targets, 1e-9);
  s.file = quoted(spec.data_file);
  return s;
}

void add_path_preamble(Figure& f, const PathStyle& s) {
  for (int k = 0; k < 8; ++k)
    f.preamble.push_back("set linetype " + std::to_string(k + 1) + " lc rgb '" + colour(k) + "' lw 2");
  f.preamble.push_back("set linetype cycle 8");
  f.preamble.push_back("set size ratio -1");
  if (!s.per_agent) {
    f.preamble.push_back("set palette rgbformulae 33,13,10");
    f.preamble.push_back("set cbrange [0:" + std::to_string(std::max(1, s.m - 1)) + "]");
    f.preamble.push_back("set cblabel 'agent index' noenhanced");
  }
}

void add_path_data_blocks(Figure& f, const PathFigureSpec& spec, const PathStyle& s) {
  if (spec.anchors.size()) f.data_blocks.push_back({"anchors", point_rows(spec.anchors, false, false)});
  if (spec.targets.size()) f.data_blocks.push_back({"targets", point_rows(spec.targets, true, false)});
  if (s.show_equilibria) f.data_blocks.push_back({"equilibria", point_rows(spec.equilibria, true, false)});
  if (spec.final_positions.size()) {
    f.data_blocks.push_back({"final", point_rows(spec.final_positions, true, false)});
    if (spec.target_outline.size() && s.closed_shapes)
      f.data_blocks.push_back({"final_shape", point_rows(spec.final_positions, false, true)});
  }
  if (spec.target_outline.size())
    f.data_blocks.push_back({"outline", point_rows(spec.target_outline, false, s.closed_shapes)});
}

// The plot command of the projection onto coordinates a, b: paths, estimates, starts, the
// target outline and final shape, ends, anchors, targets, predicted equilibria.
std::string projection_plot(const PathFigureSpec& spec, const DecimatedBlocks& paths, const PathStyle& s,
                            int a, int b) {
  const int n = s.n, m = s.m;
  const bool per_agent = s.per_agent, closed_shapes = s.closed_shapes;
  const std::string &ag = s.ag, &colour_using = s.colour_using, &colour_spec = s.colour_spec, &file = s.file;
  const std::string A = std::to_string(a + 1), B = std::to_string(b + 1);
  std::vector<std::string> parts;
  if (paths.empty()) {
    parts.push_back("NaN notitle");  // nothing recorded: empty axes, not an error
  } else if (per_agent) {
    parts.push_back("for [k=0:" + std::to_string(m - 1) + "] " + file + " using " + A + ":(" + ag +
                    "==k ? $" + B + " : NaN) with lines lw 2 lt (k+1) title sprintf('agent %d', k)");
  } else {
    parts.push_back(file + " using " + A + ":" + B + ":" + colour_using + " with lines lw 1 " + colour_spec +
                    " title 'paths (" + std::to_string(m) + " agents)'");
  }
  if (!paths.empty() && spec.with_estimates)
    parts.push_back(file + " using " + std::to_string(n + a + 1) + ":" + std::to_string(n + b + 1) + ":" +
                    colour_using + " with points pt 7 ps 0.3 " + colour_spec + " title '" +
                    s.estimates_title + "'");
  if (!paths.empty())
    parts.push_back(file + " every ::0::0 using " + A + ":" + B + ":" + colour_using +
                    " with points pt 4 ps " + (per_agent ? "1.6" : "0.7") + " lw 2 " + colour_spec +
                    " title 'start'");
  if (spec.target_outline.size())
    parts.push_back(std::string("$outline using ") + A + ":" + B + " with " +
                    (closed_shapes ? "linespoints dt 2 lw 1.5" : "points") +
                    " pt 6 ps 1.4 lc rgb '#555555' title 'target formation'");
  if (spec.final_positions.size() && spec.target_outline.size() && closed_shapes)
    parts.push_back("$final_shape using " + A + ":" + B +
                    " with lines lw 1.5 lc rgb 'black' title 'final shape'");
  if (spec.final_positions.size())
    parts.push_back("$final using " + A + ":" + B + ":(" + "$" + std::to_string(n + 1) +
                    (per_agent ? "+1" : "") + ") with points pt 7 ps " + (per_agent ? "1.2" : "0.5") + " " +
                    colour_spec + " title 'end'");
  if (spec.anchors.size())
    parts.push_back("$anchors using " + A + ":" + B +
                    " with points pt 9 ps 2 lc rgb 'black' title 'anchors'");
  if (spec.targets.size())
    parts.push_back("$targets using " + A + ":" + B + ":(" + "$" + std::to_string(n + 1) +
                    (per_agent ? "+1" : "") + ") with points pt 2 ps 2 lw 2 " + colour_spec +
                    " title 'targets x_eq'");
  if (s.show_equilibria)
    parts.push_back("$equilibria using " + A + ":" + B + ":(" + "$" + std::to_string(n + 1) +
                    (per_agent ? "+1" : "") + ") with points pt 6 ps 2 lw 2 " + colour_spec +
                    " title 'predicted x*'");
  std::string plot = "plot ";
  for (std::size_t i = 0; i < parts.size(); ++i) plot += (i ? ", \\\n       " : "") + parts[i];
  return plot;
}

// The projection onto coordinates a, b: its axes (labels, formats, ranges over everything
// drawn, ticks) and its plot command.
std::vector<std::string> projection(const PathFigureSpec& spec, const DecimatedBlocks& paths,
                                    const PathStyle& s, int a, int b) {
  const int n = s.n;
  const std::string plot = projection_plot(spec, paths, s, a, b);
  Bounds bx, by;
  for (int column : {a, b}) {
    Bounds& bounds = column == a ? bx : by;
    if (!paths.empty()) {
      bounds.add(paths.min(column)), bounds.add(paths.max(column));
      if (spec.with_estimates) bounds.add(paths.min(n + column)), bounds.add(paths.max(n + column));
    }
    for (const Eigen::MatrixXd* points :
         {&spec.anchors, &spec.targets, &spec.equilibria, &spec.final_positions, &spec.target_outline})
      add_points(bounds, *points, column);
  }
  // Diverging runs reach 1e6 and beyond: SI prefixes ("500k", "1M") keep tick labels short.
  auto format = [](const Bounds& bounds) {
    const double big = std::max(std::abs(bounds.lo), std::abs(bounds.hi));
    return std::isfinite(big) && big >= 1e4 ? std::string("'%.0s%c'") : std::string("'%.3g'");
  };
  static const char* names[] = {"x", "y", "z"};
  const std::string xl = n <= 3 ? names[a] : "x" + std::to_string(a + 1);
  const std::string yl = n <= 3 ? names[b] : "x" + std::to_string(b + 1);
  std::vector<std::string> lines{"set xlabel '" + xl + "' noenhanced", "set ylabel '" + yl + "' noenhanced",
                                 "set format x " + format(bx),         "set format y " + format(by),
                                 "set xrange " + bx.range(),           "set yrange " + by.range()};
  // Wide labels on a narrow equal-scale axis: at most four ticks, slanted.
  if (format(bx) != "'%.3g'" && bx.lo < bx.hi)
    lines.push_back("set xtics " + num(nice_step((bx.hi - bx.lo) / 3)) + " rotate by -30");
  else
    lines.push_back("set xtics autofreq norotate");
  lines.push_back(plot);
  return lines;
}

// The key's entries, for its placement (key_command): a colour box takes 80 pixels too.
void add_path_key_titles(Figure& f, const PathFigureSpec& spec, const DecimatedBlocks& paths,
                         const PathStyle& s) {
  if (paths.empty()) {
  } else if (s.per_agent) {
    for (int k = 0; k < s.m; ++k) f.key_titles.push_back("agent " + std::to_string(k));
  } else {
    f.key_titles.push_back("paths (" + std::to_string(s.m) + " agents)");
    f.right_reserved = 80;
  }
  if (!paths.empty() && spec.with_estimates) f.key_titles.push_back(s.estimates_title);
  if (spec.target_outline.size()) f.key_titles.push_back("target formation");
  if (spec.final_positions.size() && spec.target_outline.size() && s.closed_shapes)
    f.key_titles.push_back("final shape");
  if (spec.anchors.size()) f.key_titles.push_back("anchors");
  if (spec.targets.size()) f.key_titles.push_back("targets x_eq");
  if (s.show_equilibria) f.key_titles.push_back("predicted x*");
}

}  // namespace

Figure path_figure(const PathFigureSpec& spec, const DecimatedBlocks& paths) {
  Figure f;
  f.name = spec.name;
  f.title = spec.title;
  f.csv_data = false;
  const PathStyle s = path_style(spec, paths);
  const int n = s.n;
  add_path_preamble(f, s);
  add_path_data_blocks(f, spec, s);
  add_path_key_titles(f, spec, paths, s);
  if (n == 2 || n < 2) {
    f.xlabel = "x";
    f.ylabel = "y";
    for (auto& c : projection(spec, paths, s, 0, std::min(1, n - 1))) f.commands.push_back(c);
  } else {
    // 3-D (or more): the x-y and x-z projections side by side.
    // Fixed margins give both panels the same size; the legend goes below them, at page
    // coordinates, where it covers no axis.
    f.commands.push_back("set multiplot layout 1,2 title " + quoted(spec.title) +
                         " noenhanced margins 0.08,0.97,0.3,0.9 spacing 0.1");
    f.commands.push_back("set title 'x-y projection' noenhanced");
    f.commands.push_back("unset key");
    for (auto& c : projection(spec, paths, s, 0, 1)) f.commands.push_back(c);
    f.commands.push_back("set title 'x-z projection' noenhanced");
    f.commands.push_back("set key at screen 0.5,0.12 center center horizontal maxrows 3 box noenhanced");
    if (!s.per_agent) f.commands.push_back("set colorbox user origin screen 0.92,0.3 size screen 0.015,0.6");
    for (auto& c : projection(spec, paths, s, 0, 2)) f.commands.push_back(c);
    f.commands.push_back("unset multiplot");
    f.commands.push_back("set title " + quoted(spec.title) + " noenhanced");
  }
  return f;
}

Figure value_figure(const std::string& name, const std::string& title, const std::string& ylabel,
                    const std::string& data_file, const std::string& series_title,
                    const DecimatedBlocks& values) {
  Figure f;
  f.name = name;
  f.title = title;
  f.xlabel = "t";
  f.ylabel = ylabel;
  f.csv_data = false;
  const int m = values.blocks();
  const std::string file = quoted(data_file);
  for (int k = 0; k < 8; ++k)
    f.preamble.push_back("set linetype " + std::to_string(k + 1) + " lc rgb '" + colour(k) + "' lw 2");
  f.preamble.push_back("set linetype cycle 8");
  f.preamble.push_back("set format x '%g'");
  Bounds bt;
  bt.add(values.min(0)), bt.add(values.max(0));
  if (bt.lo < bt.hi)
    f.preamble.push_back("set xrange [" + num(bt.lo) + ":" + num(bt.hi) + "]");
  else
    f.preamble.push_back("set xrange " + bt.range());
  const double lo_pos = values.min_positive(1), hi = values.max(1);
  if (std::isfinite(lo_pos)) {
    // Log scale over the positive values (zeros, e.g. an exact start, are left out).
    f.log_y = true;
    const double top = hi > lo_pos ? hi * 2 : lo_pos * 10, bottom = hi > lo_pos ? lo_pos / 2 : lo_pos / 10;
    f.preamble.push_back("set yrange [" + num(bottom) + ":" + num(top) + "]");
  } else {
    Bounds bv;
    bv.add(values.min(1)), bv.add(values.max(1));
    f.preamble.push_back("set yrange " + bv.range());
  }
  if (!values.empty() && m > kLegendAgents) {
    f.preamble.push_back("set palette rgbformulae 33,13,10");
    f.preamble.push_back("set cbrange [0:" + std::to_string(m - 1) + "]");
    f.preamble.push_back("set cblabel 'agent index' noenhanced");
  }
  if (values.empty()) {
  } else if (m == 1) {
    f.key_titles = {series_title};
  } else if (m <= kLegendAgents) {
    for (int k = 0; k < m; ++k) f.key_titles.push_back("agent " + std::to_string(k));
  } else {
    f.key_titles = {series_title + " (" + std::to_string(m) + " agents)"};
    f.right_reserved = 80;
  }
  std::string plot;
  if (values.empty())
    plot = "plot NaN notitle";
  else if (m == 1)
    plot = "plot " + file + " using 1:2 with lines lw 2 lt 1 title " + quoted(series_title);
  else if (m <= kLegendAgents)
    plot = "plot for [k=0:" + std::to_string(m - 1) + "] " + file +
           " using 1:($3==k ? $2 : NaN) with lines lw 2 lt (k+1) title sprintf('agent %d', k)";
  else
    plot = "plot " + file + " using 1:2:3 with lines lw 1 lc palette title " +
           quoted(series_title + " (" + std::to_string(m) + " agents)");
  f.commands.push_back(plot);
  return f;
}
Figure trajectory_figure(const std::string& name, const std::string& title, const std::string& csv,
                         int agents, bool with_estimates) {
  Figure f;
  f.name = name;
  f.title = title;
  f.xlabel = "x";
  f.ylabel = "y";
  f.equal_axes = true;
  for (int k = 0; k < agents; ++k) {
    const std::string lc = " lc rgb '" + colour(k) + "'";
    const std::string filter = "column('agent')==" + std::to_string(k);
    f.series.push_back(
        {csv, "(column('x')):(column('y'))", "agent " + std::to_string(k), "lines lw 2" + lc, filter});
    if (with_estimates)
      f.series.push_back({csv, "(column('est_x')):(column('est_y'))",
                          k == 0 ? "estimates (anchor frame)" : "", "points pt 7 ps 0.25" + lc, filter});
    f.series.push_back({csv, "(column('x')):(column('y'))", k == 0 ? "start" : "", "points pt 4 ps 1.5" + lc,
                        filter + " && column('t')==0"});
  }
  return f;
}

Eigen::MatrixXd fitted_target(const Eigen::MatrixXd& target, const Eigen::MatrixXd& rotation,
                              const Eigen::VectorXd& translation) {
  if (rotation.size() == 0) return {};
  return rotation.transpose() * (target.colwise() - translation);
}

void add_formation_outline(Figure& f, const Eigen::MatrixXd& final_positions,
                           const Eigen::MatrixXd& target_outline, bool in_key) {
  if (final_positions.rows() < 2 || final_positions.cols() < 2) return;
  const bool closed = final_positions.cols() <= kShapeAgents;
  // A CSV figure reads its inline blocks as CSV too (separator ',', a header line).
  auto block = [&](const std::string& name, const Eigen::MatrixXd& points) {
    std::string rows = f.csv_data ? "x,y\n" : "";
    auto row = [&](Eigen::Index k) {
      io::append_number(rows, points(0, k));
      rows += f.csv_data ? ',' : ' ';
      io::append_number(rows, points(1, k));
      rows += '\n';
    };
    for (Eigen::Index k = 0; k < points.cols(); ++k) row(k);
    if (closed && points.cols() > 2) row(0);
    f.data_blocks.push_back({name, rows});
    return "$" + name;
  };
  const std::string suffix = std::to_string(f.data_blocks.size());
  if (target_outline.cols() == final_positions.cols())
    f.series.push_back(
        {block("outline" + suffix, target_outline), "1:2", in_key ? "target formation" : "",
         std::string(closed ? "linespoints dt 2 lw 1.5" : "points") + " pt 6 ps 1.4 lc rgb '#555555'", ""});
  if (closed)
    f.series.push_back({block("final_shape" + suffix, final_positions), "1:2", in_key ? "final shape" : "",
                        "lines lw 1.5 lc rgb 'black'", ""});
}

void add_error_series(Figure& f, const std::string& csv, const std::string& value_column, int agents,
                      const std::string& label, const std::string& line_colour) {
  const std::string using_columns = "(column('t')):(column('" + value_column + "'))";
  const std::string style = "lines lw 2 lc rgb '" + line_colour + "'";
  if (agents <= 0) {
    f.series.push_back({csv, using_columns, label, style, ""});
    return;
  }
  for (int k = 0; k < agents; ++k)
    f.series.push_back(
        {csv, using_columns, k == 0 ? label : "", style, "column('agent')==" + std::to_string(k)});
}

Figure error_figure(const std::string& name, const std::string& title, const std::string& csv,
                    const std::string& value_column, int agents, bool log_y) {
  Figure f;
  f.name = name;
  f.title = title;
  f.xlabel = "t";
  f.ylabel = value_column;
  f.log_y = log_y;
  if (agents <= 0) {
    add_error_series(f, csv, value_column, 0, value_column, colour(0));
  } else {
    for (int k = 0; k < agents; ++k)
      f.series.push_back({csv, "(column('t')):(column('" + value_column + "'))", "agent " + std::to_string(k),
                          "lines lw 2 lc rgb '" + colour(k) + "'", "column('agent')==" + std::to_string(k)});
  }
  return f;
}

}  // namespace dcoupling::plot
