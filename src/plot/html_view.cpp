// The interactive pages of run and sweep folders (dcoupling view): the data thinned to a budget,
// as base64 float32 blocks, and the scene as JSON, in one self-contained page.
#include "dcoupling/plot/html_view.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <map>
#include <nlohmann/json.hpp>
#include <optional>
#include <vector>

#include "dcoupling/io/input_error.hpp"
#include "dcoupling/io/output_files.hpp"
#include "view_assets.hpp"  // generated from viewer/ (cmake/EmbedFiles.cmake)
#include "csv_reader.hpp"
#include "view_pages.hpp"

namespace dcoupling::plot {
namespace fs = std::filesystem;
using nlohmann::json;
using namespace detail;

namespace {

constexpr float kMissing = std::numeric_limits<float>::quiet_NaN();

// ---- runs -----------------------------------------------------------------------------

/// Index of `t` among the sorted distinct times (nullopt when absent): times are written
/// with the same formatting in every file of a run, so they parse to the same doubles.
std::optional<std::size_t> time_index(const std::vector<double>& times, double t) {
  const auto it = std::lower_bound(times.begin(), times.end(), t);
  const double tolerance = 1e-9 * std::max(1.0, std::abs(t));
  if (it != times.end() && std::abs(*it - t) <= tolerance)
    return static_cast<std::size_t>(it - times.begin());
  if (it != times.begin() && std::abs(*(it - 1) - t) <= tolerance)
    return static_cast<std::size_t>(it - times.begin() - 1);
  return std::nullopt;
}

/// The frames kept: at most `limit` of the `count` recorded times, evenly spaced in index,
/// first and last included. frame_of[i] is the frame of recorded time i, or -1.
std::vector<long> choose_frames(std::size_t count, std::size_t limit) {
  std::vector<long> frame_of(count, -1);
  if (count == 0) return frame_of;
  limit = std::max<std::size_t>(2, limit);
  if (count <= limit) {
    for (std::size_t i = 0; i < count; ++i) frame_of[i] = static_cast<long>(i);
    return frame_of;
  }
  long frame = 0;
  for (std::size_t f = 0; f < limit; ++f) {
    const auto i = static_cast<std::size_t>(std::llround(
        static_cast<double>(f) * static_cast<double>(count - 1) / static_cast<double>(limit - 1)));
    if (frame_of[i] < 0) frame_of[i] = frame++;
  }
  return frame_of;
}

// Fills each agent's missing frames (an agent that stopped early has no later rows) with its
// last recorded values; frames before its first row stay missing.
void hold_last(std::vector<float>& data, std::size_t frames, std::size_t agents, std::size_t width) {
  for (std::size_t k = 0; k < agents; ++k)
    for (std::size_t f = 1; f < frames; ++f) {
      float* now = &data[(f * agents + k) * width];
      const float* before = &data[((f - 1) * agents + k) * width];
      if (std::isnan(now[0]) && !std::isnan(before[0])) std::copy_n(before, width, now);
    }
}

/// States as 16-bit codes, each (agent, channel) on its own range: value = lo + code * step,
/// step = (hi - lo) / 65534, code 65535 for a missing value. The error is at most half a step,
/// 1/131068 of the agent's own travel, however far another agent goes (a diverging one does not
/// blur the others); half the bytes of float32, so the page opens twice as fast.
struct Quantized {
  std::vector<std::uint16_t> codes;  ///< [frame][agent][channel]
  std::vector<double> scales;        ///< [agent][channel][lo, step]
};

Quantized quantize(const std::vector<float>& data, std::size_t agents, std::size_t width) {
  constexpr std::uint16_t kMissingCode = 65535;
  const std::size_t cells = agents * width;
  std::vector<double> lo(cells, std::numeric_limits<double>::infinity()),
      hi(cells, -std::numeric_limits<double>::infinity());
  for (std::size_t i = 0; i < data.size(); ++i)
    if (std::isfinite(data[i])) {
      lo[i % cells] = std::min(lo[i % cells], static_cast<double>(data[i]));
      hi[i % cells] = std::max(hi[i % cells], static_cast<double>(data[i]));
    }
  Quantized q;
  q.scales.resize(2 * cells);
  for (std::size_t c = 0; c < cells; ++c) {
    const bool any = lo[c] <= hi[c];
    q.scales[2 * c] = any ? lo[c] : 0.0;
    q.scales[2 * c + 1] = any && hi[c] > lo[c] ? (hi[c] - lo[c]) / 65534.0 : 0.0;
  }
  q.codes.resize(data.size());
  for (std::size_t i = 0; i < data.size(); ++i) {
    const std::size_t c = i % cells;
    const double step = q.scales[2 * c + 1];
    q.codes[i] =
        !std::isfinite(data[i])
            ? kMissingCode
            : static_cast<std::uint16_t>(
                  step > 0 ? std::lround((static_cast<double>(data[i]) - q.scales[2 * c]) / step) : 0);
  }
  return q;
}

json points_or_null(const json& summary, const char* key) {
  return summary.contains(key) ? summary[key] : json(nullptr);
}

struct Blob {
  std::string id, base64;
};

struct Page {
  json meta;
  std::vector<Blob> blobs;
};

/// A run's files: `run` writes trajectory.csv and metrics.csv; reproduce's experiments write
/// trajectory_<name>.csv beside metrics_<name>.csv.
struct RunFiles {
  std::string trajectory = "trajectory.csv", metrics = "metrics.csv";
};

// What a run folder is: its task and dimension.
struct RunKind {
  std::string task;
  int dimension = 0;
};

// summary.json (run) says the task and holds the scene; a reproduce experiment's folder has the
// CSVs only: the task is then read off metrics.csv (W: formation) and the dimension off the
// coordinate columns.
RunKind run_kind(const fs::path& folder, const json& summary, const RunFiles& files) {
  const fs::path summary_path = folder / "summary.json";
  std::string task = summary.value("task", "");
  int n = summary.value("dimension", 0);
  if (!summary.contains("task")) {
    task = "homing";
    if (fs::is_regular_file(folder / files.metrics) && CsvReader(folder / files.metrics).column("W"))
      task = "formation";
    const CsvReader header(folder / files.trajectory);
    for (const char* axis : {"x", "y", "z"}) n += header.column(axis).has_value();
    if (n == 0)
      while (header.column("x" + std::to_string(n + 1))) ++n;
  }
  if (task != "homing" && task != "formation")
    throw io::InputError({summary_path.string(), 0, 0}, "task", "homing or formation", "'" + task + "'");
  if (n < 1)
    throw io::InputError({summary_path.string(), 0, 0}, "dimension", "a positive integer",
                         summary.contains("dimension") ? summary["dimension"].dump() : "(missing)");
  return {task, n};
}

// Pass 1 over trajectory.csv: the channels drawn, the recorded times, the number of agents.
struct RecordedRun {
  std::vector<std::string> channels;  // x, y[, z], est_x, ...[, heading]
  std::vector<double> times;          // ascending, each once
  int agents = 0;
};

RecordedRun recorded_run(const fs::path& trajectory_path, int n) {
  RecordedRun run;
  CsvReader csv(trajectory_path);
  const std::size_t tc = csv.require("t"), ac = csv.require("agent");
  static const char* axis[] = {"x", "y", "z"};
  for (int i = 0; i < n; ++i) {
    const std::string name = n <= 3 ? axis[i] : "x" + std::to_string(i + 1);
    csv.require(name);
    run.channels.push_back(name);
  }
  const bool estimates = csv.column("est_" + run.channels[0]).has_value();
  if (estimates)
    for (int i = 0; i < n; ++i)
      run.channels.push_back("est_" + run.channels[static_cast<std::size_t>(i)]),
          csv.require(run.channels.back());
  if (csv.column("heading")) run.channels.push_back("heading");
  std::vector<double>& times = run.times;
  while (csv.next()) {
    const double t = csv.number(tc);
    const double a = csv.number(ac);
    if (!(a >= 0 && a < 1e7 && a == std::floor(a)))
      throw io::InputError({csv.path().string(), csv.line(), csv.column_of(ac)}, "agent",
                           "an agent index >= 0", "'" + std::string(csv.field(ac)) + "'");
    run.agents = std::max(run.agents, static_cast<int>(a) + 1);
    if (times.empty() || t > times.back())
      times.push_back(t);
    else if (!time_index(times, t))
      times.insert(std::lower_bound(times.begin(), times.end(), t), t);
  }
  return run;
}

// Pass 2: the kept frames' values (frames x agents x channels), a missing one held from before.
std::vector<float> frame_values(const fs::path& trajectory_path, const RecordedRun& run,
                                const std::vector<long>& frame_of, std::size_t frames) {
  const std::size_t width = run.channels.size(), m = static_cast<std::size_t>(run.agents);
  std::vector<float> data(frames * m * width, kMissing);
  CsvReader csv(trajectory_path);
  const std::size_t tc = csv.require("t"), ac = csv.require("agent");
  std::vector<std::size_t> cols;
  for (const auto& c : run.channels) cols.push_back(csv.require(c));
  while (csv.next()) {
    const auto i = time_index(run.times, csv.number(tc));
    if (!i || frame_of[*i] < 0) continue;
    const auto k = static_cast<std::size_t>(csv.number(ac));
    float* row = &data[(static_cast<std::size_t>(frame_of[*i]) * m + k) * width];
    for (std::size_t c = 0; c < width; ++c) row[c] = static_cast<float>(csv.number(cols[c]));
  }
  hold_last(data, frames, m, width);
  return data;
}

// V (homing, per agent) or W (formation) at the kept frames, from metrics.csv; false when the
// folder has none.
bool frame_metric(const fs::path& metrics_path, const std::string& metric_name, const RecordedRun& run,
                  const std::vector<long>& frame_of, std::size_t frames, std::size_t metric_width,
                  std::vector<float>& metric) {
  const bool per_agent_metric = metric_name == "V";
  const std::size_t m = static_cast<std::size_t>(run.agents);
  metric.assign(frames * metric_width, kMissing);
  bool have_metric = false;
  if (!fs::exists(metrics_path)) return false;
  CsvReader csv(metrics_path);
  const std::size_t tc = csv.require("t"), vc = csv.require(metric_name);
  const auto ac = per_agent_metric ? std::optional<std::size_t>(csv.require("agent")) : std::nullopt;
  while (csv.next()) {
    const auto i = time_index(run.times, csv.number(tc));
    if (!i || frame_of[*i] < 0) continue;
    std::size_t k = 0;
    if (ac) {
      const double a = csv.number(*ac);
      if (!(a >= 0 && a < static_cast<double>(m))) continue;
      k = static_cast<std::size_t>(a);
    }
    metric[static_cast<std::size_t>(frame_of[*i]) * metric_width + k] = static_cast<float>(csv.number(vc));
    have_metric = true;
  }
  hold_last(metric, frames, metric_width, 1);
  return have_metric;
}

// The scene from summary.json: homing's anchors, targets, equilibria and waypoints, or the
// formation's target shapes (a schedule's each from its time).
void add_scene(const json& summary, const std::string& task, json& meta) {
  if (summary.contains("law")) meta["law"] = summary["law"];
  if (summary.contains("agent_model")) meta["agent_model"] = summary["agent_model"];
  // A `safety:` block (radius between agents) is drawn when the run has one.
  if (summary.contains("safety") && summary["safety"].is_object() && summary["safety"].contains("radius"))
    meta["safety_radius"] = summary["safety"]["radius"];
  if (task == "homing") {
    meta["anchors"] = points_or_null(summary, "anchors");
    json targets = json::array(), equilibria = json::array(), waypoints = json::array();
    if (summary.contains("agents"))
      for (const auto& a : summary["agents"]) {
        targets.push_back(a.contains("target") ? a["target"] : json(nullptr));
        equilibria.push_back(a.contains("equilibrium") ? a["equilibrium"] : json(nullptr));
        waypoints.push_back(a.contains("waypoints") ? a["waypoints"] : json(nullptr));
      }
    meta["targets"] = targets;
    meta["equilibria"] = equilibria;
    meta["waypoints"] = waypoints;
  } else {
    json shapes = json::array();
    if (summary.contains("formation_schedule"))
      for (const auto& s : summary["formation_schedule"])
        shapes.push_back({{"t", s["t"]}, {"points", s["formation"]}});
    else if (summary.contains("target"))
      shapes.push_back({{"t", 0.0}, {"points", summary["target"]}});
    meta["shapes"] = shapes;
  }
}

Page run_page(const fs::path& folder, const ViewOptions& options, const RunFiles& files = {}) {
  const fs::path summary_path = folder / "summary.json";
  const json summary = fs::is_regular_file(summary_path) ? read_json_file(summary_path) : json::object();
  const auto [task, n] = run_kind(folder, summary, files);
  const fs::path trajectory_path = folder / files.trajectory;
  const RecordedRun run = recorded_run(trajectory_path, n);

  // The frames kept within the page's value budget.
  const std::size_t width = run.channels.size();
  const std::size_t m = static_cast<std::size_t>(run.agents);
  const bool per_agent_metric = task == "homing";
  const std::size_t metric_width = per_agent_metric ? m : 1;
  const std::size_t per_frame = std::max<std::size_t>(1, m * width + metric_width);
  const std::vector<long> frame_of = choose_frames(run.times.size(), options.value_budget / per_frame);
  std::size_t frames = 0;
  for (long f : frame_of) frames += f >= 0;
  std::vector<double> frame_times(frames);
  for (std::size_t i = 0; i < run.times.size(); ++i)
    if (frame_of[i] >= 0) frame_times[static_cast<std::size_t>(frame_of[i])] = run.times[i];

  const std::vector<float> data = frame_values(trajectory_path, run, frame_of, frames);
  const std::string metric_name = per_agent_metric ? "V" : "W";
  std::vector<float> metric;
  const bool have_metric =
      frame_metric(folder / files.metrics, metric_name, run, frame_of, frames, metric_width, metric);

  std::string title =
      folder.filename().empty() ? folder.parent_path().filename().string() : folder.filename().string();
  if (files.trajectory != "trajectory.csv") title += " / " + fs::path(files.trajectory).stem().string();
  json meta{{"kind", "run"},
            {"task", task},
            {"title", title},
            {"dimension", n},
            {"agents", run.agents},
            {"frames", frames},
            {"recorded_steps", run.times.size()},
            {"channels", run.channels},
            {"status", summary.value("status", "")},
            {"scenario", summary.value("scenario", "")},
            {"metric", have_metric ? json(metric_name) : json(nullptr)},
            {"metric_per_agent", per_agent_metric}};
  add_scene(summary, task, meta);
  Page page;
  page.meta = std::move(meta);
  page.blobs.push_back({"times", base64_doubles(frame_times)});
  const Quantized states = quantize(data, m, width);
  page.blobs.push_back({"states", base64(states.codes.data(), states.codes.size() * sizeof(std::uint16_t))});
  page.blobs.push_back({"scales", base64_doubles(states.scales)});
  if (have_metric) page.blobs.push_back({"metric", base64_floats(metric)});
  return page;
}

// ---- sweeps ---------------------------------------------------------------------------

Page sweep_page(const fs::path& folder) {
  const fs::path path = folder / "roa.csv";
  CsvReader csv(path);
  const auto& names = csv.names();
  json columns = json::array();
  std::vector<json> values(names.size(), json::array());
  while (csv.next())
    for (std::size_t c = 0; c < names.size(); ++c) {
      const std::string_view s = csv.field(c);
      double v = 0;
      const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
      if (!s.empty() && ec == std::errc() && ptr == s.data() + s.size())
        values[c].push_back(std::isfinite(v) ? json(v) : json(nullptr));
      else
        values[c].push_back(std::string(s));
    }
  for (std::size_t c = 0; c < names.size(); ++c)
    columns.push_back({{"name", names[c]}, {"values", values[c]}});
  Page page;
  page.meta = {{"kind", "sweep"},
               {"title", folder.filename().empty() ? folder.parent_path().filename().string()
                                                   : folder.filename().string()},
               {"columns", columns}};
  return page;
}

std::string assemble(const Page& page) {
  std::string html(view_assets::viewer_html);
  auto replace = [&html](std::string_view marker, const std::string& with) {
    const std::size_t at = html.find(marker);
    if (at == std::string::npos) throw std::logic_error("viewer template without " + std::string(marker));
    html.replace(at, marker.size(), with);
  };
  std::string data =
      "<script type=\"application/json\" id=\"dcv-meta\">" + script_json(page.meta) + "</script>\n";
  for (const auto& b : page.blobs)
    data += "<script type=\"text/plain\" id=\"dcv-" + b.id + "\">" + b.base64 + "</script>\n";
  const std::string title = page.meta.value("title", std::string("dcoupling"));
  // Order: the data first, then the code (the template's markers are each used once).
  replace("<!--DCV_TITLE-->", html_escape(title));
  replace("/*DCV_CSS*/", std::string(view_assets::viewer_css));
  replace("<!--DCV_DATA-->", data);
  replace("/*DCV_JS*/", std::string(view_assets::viewer_js));
  return html;
}

bool is_run_folder(const fs::path& folder) { return fs::is_regular_file(folder / "trajectory.csv"); }

}  // namespace

namespace detail {

bool is_sweep_folder(const fs::path& folder) { return fs::is_regular_file(folder / "roa.csv"); }

std::string run_page_html(const fs::path& folder, const ViewOptions& options, const std::string& trajectory,
                          const std::string& metrics) {
  return assemble(run_page(folder, options, RunFiles{trajectory, metrics}));
}
std::string sweep_page_html(const fs::path& folder) { return assemble(sweep_page(folder)); }

}  // namespace detail

ViewKind view_kind(const fs::path& folder) {
  if (!fs::is_directory(folder))
    throw io::InputError({folder.string(), 0, 0}, "", "an output folder of run, sweep or reproduce",
                         "no such folder");
  if (fs::is_regular_file(folder / "report.json")) return ViewKind::reproduce;
  if (is_run_folder(folder)) return ViewKind::run;  // summary.json too, unless a reproduce experiment
  if (is_sweep_folder(folder)) return ViewKind::sweep;
  throw io::InputError({folder.string(), 0, 0}, "",
                       "trajectory.csv (run), roa.csv (sweep) or report.json (reproduce)", "none of them");
}

std::string view_html(const fs::path& folder, const ViewOptions& options) {
  const ViewKind kind = view_kind(folder);
  if (kind == ViewKind::reproduce)
    throw io::InputError({folder.string(), 0, 0}, "", "a run or sweep folder (reproduce: write_report_html)",
                         "report.json");
  return assemble(kind == ViewKind::run ? run_page(folder, options) : sweep_page(folder));
}

fs::path write_view(const fs::path& folder, const fs::path& out, const ViewOptions& options) {
  if (view_kind(folder) == ViewKind::reproduce) return write_report_html(folder, out, options);
  const std::string html = view_html(folder, options);
  const fs::path path = out.empty() ? folder / "view.html" : out;
  io::write_file_atomically(path, html);
  return path;
}

}  // namespace dcoupling::plot
