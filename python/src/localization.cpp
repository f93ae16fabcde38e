// locate(): the stream behind `dcoupling locate`, fed from memory. The package turns numpy
// columns into the CSV text the command reads (shortest round-trip numbers, so no value
// changes) and parses the positions it writes back into columns: same rows, same numbers,
// same validation and messages as the command line.
#include <pybind11/stl.h>

#include "common.hpp"
#include "dcoupling/io/localization_pipeline.hpp"

namespace dcoupling::python {
namespace {

py::tuple locate_csv(const std::string& anchors_csv, const std::string& ranges_csv,
                     const std::optional<std::string>& bias_csv, const std::optional<std::string>& weights_csv,
                     std::optional<double> height, int dimension, bool refine, double min_flatness,
                     const std::string& epochs, const std::string& times, bool skip_bad) {
  std::vector<std::string> warnings;
  io::StringSink out;
  io::LocateSummary summary;
  {
    py::gil_scoped_release release;
    io::MemorySource anchor_source(anchors_csv);
    const io::AnchorTable anchors = io::parse_anchors_csv(anchor_source, "anchors");
    io::LocateSettings settings;
    settings.localizer.dimension = height && dimension == 0 ? 2 : dimension;
    settings.localizer.tag_height = height;
    settings.localizer.refine = refine;
    settings.localizer.min_flatness = min_flatness;
    if (weights_csv) {
      io::MemorySource source(*weights_csv);
      settings.localizer.range_sigma = io::parse_weights_csv(source, "weights", anchors);
    }
    if (!epochs.empty()) io::EpochWindow::parse_epochs(epochs, settings.window);
    if (!times.empty()) io::EpochWindow::parse_times(times, settings.window);
    io::IdIndex tags;
    std::optional<RangeBias> bias;
    if (bias_csv) {
      io::MemorySource source(*bias_csv);
      bias = io::parse_bias_csv(source, "bias", anchors, tags);
      settings.bias = &*bias;
      settings.bias_file = "bias";
    }
    io::MemorySource range_source(ranges_csv);
    io::CsvScanner scanner(range_source, "ranges");
    const io::Warn warn = [&](const std::string& message) { warnings.push_back(message); };
    io::BadRowPolicy policy(skip_bad, warn);
    summary = io::locate_stream(anchors, tags, settings, scanner, out, policy, warn);
  }
  return py::make_tuple(out.text, io::to_json(summary).dump(), warnings);
}

}  // namespace

void init_localization(py::module_& m) {
  m.def("_locate_csv", &locate_csv, py::arg("anchors_csv"), py::arg("ranges_csv"), py::arg("bias_csv"),
        py::arg("weights_csv"), py::arg("height"), py::arg("dimension"), py::arg("refine"), py::arg("min_flatness"),
        py::arg("epochs"), py::arg("times"), py::arg("skip_bad"));
}

}  // namespace dcoupling::python
