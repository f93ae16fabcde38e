#include "dcoupling/plot/figures.hpp"

namespace dcoupling::plot {

std::string colour(int index) {
  static const char* palette[] = {"#1f77b4", "#ff7f0e", "#2ca02c", "#d62728",
                                  "#9467bd", "#8c564b", "#e377c2", "#17becf"};
  return palette[((index % 8) + 8) % 8];
}

Figure trajectory_figure(const std::string& name, const std::string& title, const std::string& csv, int agents,
                         bool with_estimates) {
  Figure f;
  f.name = name;
  f.title = title;
  f.xlabel = "x";
  f.ylabel = "y";
  f.equal_axes = true;
  for (int k = 0; k < agents; ++k) {
    const std::string lc = " lc rgb '" + colour(k) + "'";
    const std::string filter = "column('agent')==" + std::to_string(k);
    f.series.push_back({csv, "(column('x')):(column('y'))", "agent " + std::to_string(k), "lines lw 2" + lc, filter});
    if (with_estimates)
      f.series.push_back({csv, "(column('est_x')):(column('est_y'))", k == 0 ? "estimates (anchor frame)" : "",
                          "points pt 7 ps 0.25" + lc, filter});
    f.series.push_back({csv, "(column('x')):(column('y'))", k == 0 ? "start" : "", "points pt 4 ps 1.5" + lc,
                        filter + " && column('t')==0"});
  }
  return f;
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
    f.series.push_back({csv, using_columns, k == 0 ? label : "", style, "column('agent')==" + std::to_string(k)});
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
