#include "dcoupling/plot/gnuplot.hpp"

#include <fcntl.h>
#include <signal.h>
#ifdef __linux__
#include <sys/prctl.h>
#endif
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <sstream>
#include <stdexcept>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/io/detail/interrupt_cleanup.hpp"

namespace dcoupling::plot {
namespace fs = std::filesystem;

std::string quoted(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("''") : std::string(1, c);
  return out + "'";
}

namespace {

std::string series_plot(const Figure& f) {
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
    // `$name` is an inline data block (DataBlock), not a file.
    const std::string source =
        !s.data_file.empty() && s.data_file[0] == '$' ? s.data_file : quoted(s.data_file);
    plot << (i ? ", \\\n     " : "") << source << " using " << columns << " with " << s.style << " title "
         << quoted(s.title) << " noenhanced";
  }
  return plot.str();
}

// Runs gnuplot in `folder` with stderr to `log`; returns its exit status (-1: not run).
int run_gnuplot(const std::string& gnuplot, const fs::path& folder, const std::string& variables,
                const std::string& script_name, const fs::path& log) {
  const char* log_path = log.c_str();
  const char* folder_path = folder.c_str();
  pid_t pid = -1;
  int child_slot = -1;
  {
    // The child is registered before an interrupt cleanup can run, so it is killed first.
    io::StagingGuard guard;
    pid = ::fork();
    if (pid == 0) {
      for (const int s : {SIGINT, SIGTERM, SIGHUP, SIGPIPE}) ::signal(s, SIG_DFL);
#ifdef __linux__
      ::prctl(PR_SET_PDEATHSIG, SIGKILL);  // never outlives a killed dcoupling
#endif
      const int in = ::open("/dev/null", O_RDONLY);
      const int out = ::open("/dev/null", O_WRONLY);
      const int err = ::open(log_path, O_WRONLY | O_CREAT | O_TRUNC, 0644);
      if (in >= 0) ::dup2(in, 0);
      if (out >= 0) ::dup2(out, 1);
      if (err >= 0) ::dup2(err, 2);
      if (::chdir(folder_path) != 0) ::_exit(127);
      ::execl(gnuplot.c_str(), gnuplot.c_str(), "-e", variables.c_str(), script_name.c_str(),
              static_cast<char*>(nullptr));
      ::_exit(127);
    }
    if (pid < 0) return -1;
    child_slot = io::register_child(pid);
  }
  int status = 0;
  while (::waitpid(pid, &status, 0) < 0) {
    if (errno != EINTR) {
      io::unregister_child(child_slot);
      return -1;
    }
  }
  io::unregister_child(child_slot);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + (WIFSIGNALED(status) ? WTERMSIG(status) : 0);
}

std::string read_text(const fs::path& path) {
  std::ifstream in(path);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// First line of gnuplot's complaint, without control bytes.
std::string first_error_line(const std::string& log) {
  std::string line;
  std::istringstream lines(log);
  for (std::string l; std::getline(lines, l);) {
    if (l.find_first_not_of(" \t^") == std::string::npos) continue;
    line = l;
    if (l.find("error") != std::string::npos || l.find("rror") != std::string::npos) break;
  }
  std::string clean;
  for (char c : line) clean += (static_cast<unsigned char>(c) < 0x20 && c != '\t') ? ' ' : c;
  return clean.substr(0, 300);
}

// NAME.gp with the figure's data files (staged with them in an output folder transaction).
void write_script(const Figure& f, const fs::path& folder) {
  io::StagedOutput out(folder);
  out.write(f.name + ".gp", script(f));
  out.commit();
}

// Renders in `folder` (its staging folder in a transaction); on failure sets `error` (one line).
bool render_images(const Figure& f, const fs::path& folder, const std::string& gnuplot,
                   const FigureFormats& formats, std::string* error) {
  io::StagedOutput images(folder);
  const fs::path svg_tmp = images.temporary_path(f.name + ".svg"),
                 png_tmp = images.temporary_path(f.name + ".png");
  const fs::path log = images.temporary_path(f.name + ".log");
  const int log_slot = io::register_temporary(log);
  if (formats.svg) images.adopt(f.name + ".svg", svg_tmp);
  if (formats.png) images.adopt(f.name + ".png", png_tmp);
  const std::string variables = "svg_out=" + quoted(formats.svg ? svg_tmp.filename().string() : "") +
                                "; png_out=" + quoted(formats.png ? png_tmp.filename().string() : "");
  const int status = run_gnuplot(gnuplot, images.directory(), variables, f.name + ".gp", log);
  const std::string log_text = read_text(log);
  std::error_code ec;
  fs::remove(log, ec);
  io::unregister_temporary(log_slot);
  if (status != 0 || (formats.svg && !fs::exists(svg_tmp)) || (formats.png && !fs::exists(png_tmp))) {
    if (error)
      *error =
          "gnuplot failed on " + (folder / (f.name + ".gp")).string() + ": " + first_error_line(log_text);
    return false;
  }
  try {
    images.commit();
  } catch (const std::exception& e) {
    if (error) *error = e.what();
    return false;
  }
  return true;
}

}  // namespace

FigureFormats FigureFormats::parse(const std::string& text) {
  if (text == "all") return {true, true};
  if (text == "png") return {false, true};
  if (text == "svg") return {true, false};
  if (text == "none") return {false, false};
  throw InvalidInput("figures", "all, png, svg or none", "'" + text + "'");
}

std::string script(const Figure& f) {
  std::ostringstream gp;
  gp << "# " << f.title << "\n# Written by dcoupling; rerun with: gnuplot " << f.name << ".gp\n"
     << "if (!exists('svg_out')) svg_out = " << quoted(f.name + ".svg") << "\n"
     << "if (!exists('png_out')) png_out = " << quoted(f.name + ".png") << "\n";
  if (f.csv_data) gp << "set datafile separator ','\nset datafile columnheaders\n";
  for (const auto& block : f.data_blocks) gp << "$" << block.name << " << EOD\n" << block.rows << "EOD\n";
  std::vector<std::string> titles = f.key_titles;
  if (f.commands.empty())
    for (const auto& series : f.series)
      if (!series.title.empty()) titles.push_back(series.title);
  gp << key_command(titles, f.right_reserved) << "\n"
     << "set grid lc rgb '#dddddd'\n"
     << "set title " << quoted(f.title) << " noenhanced\n"
     << "set xlabel " << quoted(f.xlabel) << " noenhanced\n"
     << "set ylabel " << quoted(f.ylabel) << " noenhanced\n";
  if (f.log_y) gp << "set logscale y\nset format y '10^{%L}'\n";
  if (f.equal_axes) gp << "set size ratio -1\n";
  for (const auto& line : f.preamble) gp << line << "\n";
  std::string body;
  if (!f.commands.empty()) {
    for (const auto& c : f.commands) body += "  " + c + "\n";
  } else {
    body = "  " + series_plot(f) + "\n";
  }
  gp << "if (svg_out ne '') {\n"
     << "  set terminal svg size 900,600 dynamic font 'Sans,12' background rgb 'white'\n"
     << "  set output svg_out\n"
     << body << "  unset output\n}\n"
     << "if (png_out ne '') {\n"
     << "  set terminal pngcairo size 900,600 font 'Sans,10' background rgb 'white'\n"
     << "  set output png_out\n"
     << body << "  unset output\n}\n";
  return gp.str();
}

std::string key_command(const std::vector<std::string>& titles, int right_reserved) {
  // About 7 pixels a character at the figures' fonts, 50 for the sample line and the box.
  std::size_t widest = 0;
  for (const auto& t : titles) widest = std::max(widest, t.size());
  const double width = 50.0 + 7.0 * static_cast<double>(widest) + right_reserved;
  if (width <= kKeyShare * 900.0) return "set key outside right top vertical box noenhanced";
  // gnuplot's automatic bottom margin does not count a key below: give it its rows (entries per
  // row as its widest fits in the image) beside the tic labels and the x label.
  const std::size_t per_row =
      std::max<std::size_t>(1, static_cast<std::size_t>(860.0 / (width - right_reserved + 10.0)));
  const std::size_t rows = (std::max<std::size_t>(1, titles.size()) + per_row - 1) / per_row;
  return "set key outside bottom center horizontal box noenhanced samplen 2 spacing 1.1 width 1\nset "
         "bmargin " +
         std::to_string(4 + (13 * rows + 9) / 10);
}

std::optional<std::string> find_gnuplot() {
  const char* path = std::getenv("PATH");
  std::stringstream dirs(path ? path : "/usr/bin:/bin");
  for (std::string dir; std::getline(dirs, dir, ':');) {
    if (dir.empty()) continue;
    const fs::path candidate = fs::path(dir) / "gnuplot";
    if (::access(candidate.c_str(), X_OK) == 0 && !fs::is_directory(candidate)) return candidate.string();
  }
  return std::nullopt;
}

std::vector<std::string> figure_files(const std::string& name, const std::vector<std::string>& extra) {
  std::vector<std::string> files{name + ".gp", name + ".svg", name + ".png"};
  files.insert(files.end(), extra.begin(), extra.end());
  return files;
}

Renderer::Renderer(FigureFormats formats)
    : formats_(formats), gnuplot_(formats.any() ? find_gnuplot() : std::nullopt) {}

bool Renderer::render(const Figure& f, const fs::path& folder) {
  // Images not drawn now are not removed by name: the output folder's manifest does that.
  if (!formats_.any()) return true;
  write_script(f, folder);
  if (!gnuplot_) {
    std::lock_guard lock(mutex_);
    not_drawn_.push_back((folder / f.name).string());
    if (!warned_missing_)
      std::cerr
          << "warning: gnuplot not found on PATH (install gnuplot-nox): figures not drawn; their data and "
             ".gp scripts are written\n";
    warned_missing_ = true;
    return false;
  }
  std::string error;
  if (render_images(f, folder, *gnuplot_, formats_, &error)) return true;
  if (io::caught_signal()) return false;  // gnuplot was killed by the interrupt cleanup: no warning
  std::lock_guard lock(mutex_);
  not_drawn_.push_back((folder / f.name).string());
  std::cerr << "warning: " << error << "\n";
  return false;
}

std::vector<std::string> Renderer::not_drawn() const {
  std::lock_guard lock(mutex_);
  return not_drawn_;
}

bool Renderer::drawn(const fs::path& folder, const std::string& name) const {
  if (!formats_.any()) return false;
  std::lock_guard lock(mutex_);
  for (const auto& n : not_drawn_)
    if (n == (folder / name).string()) return false;
  return true;
}

bool render(const Figure& f, const fs::path& folder, std::string* error) {
  write_script(f, folder);
  const auto gnuplot = find_gnuplot();
  if (!gnuplot) {
    if (error) *error = "gnuplot not found (install gnuplot-nox); wrote " + f.name + ".gp only";
    return false;
  }
  return render_images(f, folder, *gnuplot, FigureFormats{}, error);
}

}  // namespace dcoupling::plot
