#include "dcoupling/plot/gnuplot.hpp"

#include <cstdlib>
#include <fstream>
#include <sstream>
#include <unistd.h>

#include "dcoupling/io/output_files.hpp"

namespace dcoupling::plot {
namespace fs = std::filesystem;

namespace {
std::string quoted(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("''") : std::string(1, c);
  return out + "'";
}

std::string shell_quoted(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}
}  // namespace

std::string script(const Figure& f) {
  std::ostringstream gp;
  gp << "# " << f.title << "\n# Written by dcoupling; rerun with: gnuplot " << f.name << ".gp\n"
     << "if (!exists('svg_out')) svg_out = " << quoted(f.name + ".svg") << "\n"
     << "if (!exists('png_out')) png_out = " << quoted(f.name + ".png") << "\n"
     << "set datafile separator ','\nset datafile columnheaders\n"
     << "set key below box\n"
     << "set grid lc rgb '#dddddd'\n"
     << "set title " << quoted(f.title) << " noenhanced\n"
     << "set xlabel " << quoted(f.xlabel) << "\n"
     << "set ylabel " << quoted(f.ylabel) << "\n";
  if (f.log_y) gp << "set logscale y\nset format y '10^{%L}'\n";
  if (f.equal_axes) gp << "set size ratio -1\n";
  for (const auto& line : f.preamble) gp << line << "\n";
  std::ostringstream plot;
  plot << "plot ";
  for (std::size_t i = 0; i < f.series.size(); ++i) {
    const auto& s = f.series[i];
    std::string columns = s.using_columns;
    if (!s.filter.empty()) {
      // Rows failing the filter become NaN, which gnuplot skips.
      const auto colon = columns.find(':');
      const std::string x = columns.substr(0, colon), y = columns.substr(colon + 1);
      auto wrap = [&](const std::string& c) {
        const std::string expr = c.front() == '(' ? c : "$" + c;
        return "(" + s.filter + " ? " + expr + " : NaN)";
      };
      columns = wrap(x) + ":" + wrap(y);
    }
    plot << (i ? ", \\\n     " : "") << quoted(s.data_file) << " using " << columns << " with " << s.style
         << " title " << quoted(s.title) << " noenhanced";
  }
  gp << "set terminal svg size 900,600 dynamic font 'Sans,12' background rgb 'white'\n"
     << "set output svg_out\n"
     << plot.str() << "\n"
     << "set terminal pngcairo size 900,600 font 'Sans,10' background rgb 'white'\n"
     << "set output png_out\n"
     << "replot\nunset output\n";
  return gp.str();
}

std::optional<std::string> find_gnuplot() {
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path ? path : "/usr/bin:/bin");
  for (std::string dir; std::getline(dirs, dir, ':');) {
    const fs::path candidate = fs::path(dir) / "gnuplot";
    if (::access(candidate.c_str(), X_OK) == 0) return candidate.string();
  }
  return std::nullopt;
}

bool render(const Figure& f, const fs::path& folder, std::string* error) {
  io::write_file_atomically(folder / (f.name + ".gp"), script(f));
  const auto gnuplot = find_gnuplot();
  if (!gnuplot) {
    if (error) *error = "gnuplot not found (install gnuplot-nox); wrote " + f.name + ".gp only";
    return false;
  }
  const std::string pid = std::to_string(::getpid());
  const std::string svg_tmp = "." + f.name + ".svg.partial-" + pid, png_tmp = "." + f.name + ".png.partial-" + pid;
  const std::string command = "cd " + shell_quoted(folder.string()) + " && " + shell_quoted(*gnuplot) + " -e " +
                              shell_quoted("svg_out=" + quoted(svg_tmp) + "; png_out=" + quoted(png_tmp)) + " " +
                              shell_quoted(f.name + ".gp") + " 2>" + shell_quoted("." + f.name + ".log-" + pid);
  const int status = std::system(command.c_str());
  std::error_code ec;
  const fs::path log = folder / ("." + f.name + ".log-" + pid);
  std::string log_text;
  {
    std::ifstream in(log);
    std::ostringstream s;
    s << in.rdbuf();
    log_text = s.str();
  }
  fs::remove(log, ec);
  if (status != 0 || !fs::exists(folder / svg_tmp) || !fs::exists(folder / png_tmp)) {
    fs::remove(folder / svg_tmp, ec);
    fs::remove(folder / png_tmp, ec);
    if (error) *error = "gnuplot failed on " + f.name + ".gp: " + log_text.substr(0, 500);
    return false;
  }
  fs::rename(folder / svg_tmp, folder / (f.name + ".svg"), ec);
  if (!ec) fs::rename(folder / png_tmp, folder / (f.name + ".png"), ec);
  if (ec) {
    if (error) *error = "cannot rename " + f.name + " images into place: " + ec.message();
    return false;
  }
  return true;
}

}  // namespace dcoupling::plot
