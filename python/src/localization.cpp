// locate() and calibrate(): the streams behind `dcoupling locate` / `calibrate`, fed from memory. The package
// turns numpy columns into the CSV text the command reads (shortest round-trip numbers, so no value changes)
// and parses the positions it writes back into columns: same rows, same numbers, same validation and messages
// as the command line. Runs without the GIL; Ctrl-C stops the read of the ranges (tracking and smoothing
// included).
#include <pybind11/stl.h>

#include <algorithm>
#include <cmath>

#include <nlohmann/json.hpp>

#include "common.hpp"
#include "dcoupling/io/detail/localization_json.hpp"
#include "dcoupling/io/localization_pipeline.hpp"
#include "dcoupling/io/number_format.hpp"

namespace dcoupling::python {
namespace {

// The ranges from memory in 64 KiB reads, each a look at the cancel flag (Ctrl-C).
class CancellableSource final : public io::ByteSource {
 public:
  CancellableSource(std::string_view data, const std::atomic<bool>& cancel)
      : source_(data, 1 << 16), cancel_(cancel) {}
  std::size_t read(char* buffer, std::size_t capacity) override {
    if (cancel_.load(std::memory_order_relaxed)) throw Cancelled();
    return source_.read(buffer, capacity);
  }

 private:
  io::MemorySource source_;
  const std::atomic<bool>& cancel_;
};

struct LocateOut {
  std::string text, summary;
  std::vector<std::string> warnings;
};

// The options of `dcoupling locate`, set exactly as apps/commands/locate.cpp sets them.
struct LocateArgs {
  std::optional<double> height;
  int dimension = 0;
  bool refine = false;
  double min_flatness = LocalizerOptions{}.min_flatness;
  bool robust = true;
  double robust_threshold = LocalizerOptions{}.robust_threshold;
  std::optional<double> range_sigma;
  bool track = false, smooth = false;
  std::string smooth_covariance = "filtered";
  double process_noise = TrackerOptions{}.process_noise;
  double gate = TrackerOptions{}.gate;
  std::optional<double> inject_nlos;
  std::uint64_t nlos_seed = 1;
  double nlos_min_extra = NlosInjection{}.min_extra, nlos_max_extra = NlosInjection{}.max_extra;
  double pattern_min_speed = TrackerOptions{}.pattern_min_speed;
  std::string pattern_below = "hold";  // hold or off, as --pattern-below
  bool pattern_jacobian = TrackerOptions{}.pattern_jacobian;
  std::string epochs, times;
  bool skip_bad = false;
};

py::tuple locate_csv(const std::string& anchors_csv, const std::string& ranges_csv,
                     const std::optional<std::string>& bias_csv,
                     const std::optional<std::string>& weights_csv, const LocateArgs& args) {
  LocateOut out = run_interruptible([&](const std::atomic<bool>& cancel) {
    LocateOut o;
    io::MemorySource anchor_source(anchors_csv);
    const io::AnchorTable anchors = io::parse_anchors_csv(anchor_source, "anchors");
    io::LocateRequest request;
    request.height = args.height;
    request.dimension = args.dimension;
    request.refine = args.refine;
    request.min_flatness = args.min_flatness;
    request.robust = args.robust;
    request.robust_threshold = args.robust_threshold;
    request.range_sigma = args.range_sigma;
    request.track = args.track;
    request.smooth = args.smooth;
    request.smoothed_covariance =
        args.smooth_covariance == "rts" ? io::SmoothedCovariance::rts : io::SmoothedCovariance::filtered;
    request.process_noise = args.process_noise;
    request.gate = args.gate;
    request.pattern_min_speed = args.pattern_min_speed;
    request.pattern_hold_heading = args.pattern_below == "hold";
    request.pattern_jacobian = args.pattern_jacobian;
    if (args.inject_nlos) {
      NlosInjection nlos;
      nlos.fraction = *args.inject_nlos;
      nlos.seed = args.nlos_seed;
      nlos.min_extra = args.nlos_min_extra;
      nlos.max_extra = args.nlos_max_extra;
      request.nlos = nlos;
    }
    io::LocateSettings settings = io::locate_settings(request, anchors, io::LocateOptionNames::python());
    if (weights_csv) {
      io::MemorySource source(*weights_csv);
      settings.localizer.range_sigma = io::parse_weights_csv(source, "weights", anchors);
    }
    if (!args.epochs.empty()) io::EpochWindow::parse_epochs(args.epochs, settings.window);
    if (!args.times.empty()) io::EpochWindow::parse_times(args.times, settings.window);
    io::IdIndex tags;
    std::optional<RangeBias> bias;
    if (bias_csv) {
      io::MemorySource source(*bias_csv);
      bias = io::parse_bias_csv(source, "bias", anchors, tags);
      settings.bias = &*bias;
      settings.bias_file = "bias";
    }
    CancellableSource range_source(ranges_csv, cancel);
    io::CsvScanner scanner(range_source, "ranges");
    io::StringSink sink;
    const io::Warn warn = [&](const std::string& message) { o.warnings.push_back(message); };
    io::BadRowPolicy policy(args.skip_bad, warn);
    const io::LocateSummary summary = io::locate_stream(anchors, tags, settings, scanner, sink, policy, warn);
    o.text = std::move(sink.text);
    o.summary = io::to_json(summary).dump();
    return o;
  });
  return py::make_tuple(out.text, out.summary, out.warnings);
}

// The options of `dcoupling calibrate`, set as apps/commands/locate.cpp sets them.
struct CalibrateArgs {
  std::optional<double> height;
  int dimension = 0;
  std::string epochs, times;
  bool skip_bad = false;
  bool pattern = false, pattern_first_harmonic = false;
  double pattern_min_speed = TrackerOptions{}.pattern_min_speed;
};

// calibrate(): the bias file `dcoupling calibrate` writes (the same text) and its summary as
// JSON; the pandas-free columns are parsed back in the package.
py::tuple calibrate_csv(const std::string& anchors_csv, const std::string& ranges_csv,
                        const CalibrateArgs& args) {
  LocateOut out = run_interruptible([&](const std::atomic<bool>& cancel) {
    LocateOut o;
    io::MemorySource anchor_source(anchors_csv);
    const io::AnchorTable anchors = io::parse_anchors_csv(anchor_source, "anchors");
    io::CalibrateSettings settings;
    settings.dimension = args.dimension;
    settings.tag_height = args.height;
    if (!args.epochs.empty()) io::EpochWindow::parse_epochs(args.epochs, settings.window);
    if (!args.times.empty()) io::EpochWindow::parse_times(args.times, settings.window);
    settings.pattern = args.pattern;
    settings.pattern_first_harmonic = args.pattern_first_harmonic;
    settings.pattern_min_speed = args.pattern_min_speed;
    io::IdIndex tags;
    CancellableSource range_source(ranges_csv, cancel);
    io::CsvScanner scanner(range_source, "ranges");
    const io::Warn warn = [&](const std::string& message) { o.warnings.push_back(message); };
    io::BadRowPolicy policy(args.skip_bad, warn);
    const io::CalibrateResult result = io::calibrate_stream(anchors, tags, settings, scanner, policy);
    o.text = io::calibration_table(result, settings, anchors, tags, "ranges");
    nlohmann::json summary = {{"pairs", result.pairs.size()},
                              {"rows_read", result.rows_read},
                              {"rows_used", result.rows_used},
                              {"rows_without_truth", result.rows_without_truth},
                              {"bad_rows", result.bad_rows},
                              {"epochs", result.epochs},
                              {"epochs_outside_window", result.epochs_outside_window},
                              {"truth_model", result.truth_model}};
    nlohmann::json patterns = nlohmann::json::array(), skipped = nlohmann::json::array();
    for (const auto& p : result.patterns)
      patterns.push_back({{"tag_id", tags.id(p.tag)},
                          {"samples", p.samples},
                          {"rms_before", p.rms_before},
                          {"rms_after", p.rms_after}});
    for (int tag : result.pattern_skipped) skipped.push_back(tags.id(tag));
    summary["patterns"] = patterns;
    summary["pattern_skipped"] = skipped;
    o.summary = summary.dump();
    return o;
  });
  return py::make_tuple(out.text, out.summary, out.warnings);
}

// Columns -> CSV text, as the package's inputs to the readers: float64 columns in shortest
// round-trip form (NaN: an empty cell), int64 columns as integers, anything else as str().
// About 50 times faster than formatting with repr() in Python.
std::string csv_text(const std::vector<std::string>& names, const py::list& columns) {
  const std::size_t count = names.size();
  if (py::len(columns) != count) throw std::invalid_argument("csv_text: expected one column per name");
  std::vector<DoubleArray> floats(count);
  std::vector<py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>> ints(count);
  std::vector<std::vector<std::string>> texts(count);
  std::vector<int> kind(count);
  py::ssize_t rows = -1;
  for (std::size_t c = 0; c < count; ++c) {
    const py::array column = py::array::ensure(columns[c]);
    const char k = column.dtype().kind();
    py::ssize_t n = 0;
    if (k == 'f') {
      floats[c] = DoubleArray::ensure(column);
      kind[c] = 0, n = floats[c].size();
    } else if (k == 'i' || k == 'u' || k == 'b') {
      ints[c] = py::array_t<std::int64_t, py::array::c_style | py::array::forcecast>::ensure(column);
      kind[c] = 1, n = ints[c].size();
    } else {
      for (const py::handle item : column) texts[c].push_back(py::str(item));
      kind[c] = 2, n = static_cast<py::ssize_t>(texts[c].size());
    }
    if (rows >= 0 && n != rows) throw std::invalid_argument("csv_text: expected columns of one length");
    rows = n;
  }
  std::string out;
  for (std::size_t c = 0; c < count; ++c) out += (c ? "," : "") + names[c];
  out += '\n';
  out.reserve(out.size() + static_cast<std::size_t>(std::max<py::ssize_t>(rows, 0)) * count * 12);
  for (py::ssize_t r = 0; r < rows; ++r) {
    for (std::size_t c = 0; c < count; ++c) {
      if (c) out += ',';
      if (kind[c] == 0) {
        const double v = floats[c].data()[r];
        if (!std::isnan(v)) io::append_number(out, v);
      } else if (kind[c] == 1) {
        out += std::to_string(ints[c].data()[r]);
      } else {
        out += texts[c][static_cast<std::size_t>(r)];
      }
    }
    out += '\n';
  }
  return out;
}

}  // namespace

void init_localization(py::module_& m) {
  m.def("_csv_text", &csv_text, py::arg("names"), py::arg("columns"));
  py::class_<LocateArgs>(m, "_LocateArgs")
      .def(py::init<>())
      .def_readwrite("height", &LocateArgs::height)
      .def_readwrite("dimension", &LocateArgs::dimension)
      .def_readwrite("refine", &LocateArgs::refine)
      .def_readwrite("min_flatness", &LocateArgs::min_flatness)
      .def_readwrite("robust", &LocateArgs::robust)
      .def_readwrite("robust_threshold", &LocateArgs::robust_threshold)
      .def_readwrite("range_sigma", &LocateArgs::range_sigma)
      .def_readwrite("track", &LocateArgs::track)
      .def_readwrite("smooth", &LocateArgs::smooth)
      .def_readwrite("smooth_covariance", &LocateArgs::smooth_covariance)
      .def_readwrite("process_noise", &LocateArgs::process_noise)
      .def_readwrite("gate", &LocateArgs::gate)
      .def_readwrite("inject_nlos", &LocateArgs::inject_nlos)
      .def_readwrite("nlos_seed", &LocateArgs::nlos_seed)
      .def_readwrite("nlos_min_extra", &LocateArgs::nlos_min_extra)
      .def_readwrite("nlos_max_extra", &LocateArgs::nlos_max_extra)
      .def_readwrite("pattern_min_speed", &LocateArgs::pattern_min_speed)
      .def_readwrite("pattern_below", &LocateArgs::pattern_below)
      .def_readwrite("pattern_jacobian", &LocateArgs::pattern_jacobian)
      .def_readwrite("epochs", &LocateArgs::epochs)
      .def_readwrite("times", &LocateArgs::times)
      .def_readwrite("skip_bad", &LocateArgs::skip_bad);
  m.def("_locate_csv", &locate_csv, py::arg("anchors_csv"), py::arg("ranges_csv"), py::arg("bias_csv"),
        py::arg("weights_csv"), py::arg("args"));
  py::class_<CalibrateArgs>(m, "_CalibrateArgs")
      .def(py::init<>())
      .def_readwrite("height", &CalibrateArgs::height)
      .def_readwrite("dimension", &CalibrateArgs::dimension)
      .def_readwrite("epochs", &CalibrateArgs::epochs)
      .def_readwrite("times", &CalibrateArgs::times)
      .def_readwrite("skip_bad", &CalibrateArgs::skip_bad)
      .def_readwrite("pattern", &CalibrateArgs::pattern)
      .def_readwrite("pattern_first_harmonic", &CalibrateArgs::pattern_first_harmonic)
      .def_readwrite("pattern_min_speed", &CalibrateArgs::pattern_min_speed);
  m.def("_calibrate_csv", &calibrate_csv, py::arg("anchors_csv"), py::arg("ranges_csv"), py::arg("args"));
}

}  // namespace dcoupling::python
