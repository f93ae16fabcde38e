// locate() and calibrate(): the pipeline behind `dcoupling locate` / `calibrate` on numpy columns. The
// ranges and anchors go in as typed columns (io::RangeTable, io::anchor_table: the file readers' rules,
// errors naming `ranges['range'][17]`), the records come out as numpy columns: same rows, same numbers as
// the command line, no CSV text between. Runs without the GIL; Ctrl-C stops the read of the ranges
// (tracking and smoothing included).
#include <pybind11/stl.h>

#include <algorithm>
#include <bit>
#include <cmath>
#include <limits>
#include <unordered_map>

#include <nlohmann/json.hpp>

#include "columns.hpp"
#include "common.hpp"
#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/io/detail/localization_json.hpp"
#include "dcoupling/io/localization_pipeline.hpp"
#include "dcoupling/io/range_table.hpp"

namespace dcoupling::python {
namespace {

// The pipeline's records as columns, in the order of the positions CSV's header.
struct FixColumns {
  std::vector<double> t;
  std::vector<std::int64_t> epoch, rejected;
  std::vector<int> tag;
  std::vector<std::vector<double>> x, x_linear, velocity, cov;
  std::vector<double> err, err_linear;
  std::vector<std::string> robust, rejected_anchors;  // single-epoch robust fixes
  const io::IdIndex* anchor_ids = nullptr;

  void add(const FixRecord& r, const LocateStatistics& s) {
    const int n = s.dimension;
    if (x.empty()) {
      x.resize(static_cast<std::size_t>(n));
      if (s.refine) x_linear.resize(static_cast<std::size_t>(n));
      if (s.mode != "single") velocity.resize(static_cast<std::size_t>(n));
      cov.resize(static_cast<std::size_t>(n * (n + 1) / 2));
    }
    t.push_back(r.t);
    epoch.push_back(r.epoch);
    tag.push_back(r.tag);
    for (int k = 0; k < n; ++k) {
      x[static_cast<std::size_t>(k)].push_back(r.x[k]);
      if (!x_linear.empty()) x_linear[static_cast<std::size_t>(k)].push_back(r.x_linear[k]);
      if (!velocity.empty()) velocity[static_cast<std::size_t>(k)].push_back(r.velocity[k]);
    }
    std::size_t c = 0;
    for (int i = 0; i < n; ++i)
      for (int j = i; j < n; ++j) cov[c++].push_back(r.cov(i, j));
    rejected.push_back(r.rejected);
    if (io::has_verdict_columns(s)) {
      robust.emplace_back(to_string(r.robust));
      rejected_anchors.push_back(io::rejected_anchors_field(r, *anchor_ids));
    }
    if (s.has_error) {
      const double nan = std::numeric_limits<double>::quiet_NaN();
      err.push_back(r.has_truth ? r.err : nan);
      if (s.refine) err_linear.push_back(r.has_truth ? r.err_linear : nan);
    }
  }
};

template <class T>
py::array_t<T> column(std::vector<T>&& v) {
  const auto n = static_cast<py::ssize_t>(v.size());
  return adopt(std::move(v), {n});
}

// The records' columns as locate() returns them (the positions CSV's columns: t, epoch, tag_id,
// x.., their covariance, and what the mode adds), moved out of `c`.
py::dict positions_dict(FixColumns& c, const LocateStatistics& statistics,
                        const std::vector<std::string>& tag_ids) {
  static const char* const axes[3] = {"x", "y", "z"};
  const int n = statistics.dimension;
  if (c.x.empty()) {  // no fix: the columns still come, empty
    c.x.resize(static_cast<std::size_t>(n));
    if (statistics.refine) c.x_linear.resize(static_cast<std::size_t>(n));
    if (statistics.mode != "single") c.velocity.resize(static_cast<std::size_t>(n));
    c.cov.resize(static_cast<std::size_t>(n * (n + 1) / 2));
  }
  py::dict positions;
  positions["t"] = column(std::move(c.t));
  positions["epoch"] = column(std::move(c.epoch));
  py::list ids;
  for (const auto& id : tag_ids) ids.append(py::str(id));
  positions["tag_id"] = py::make_tuple(ids, column(std::vector<std::int64_t>(c.tag.begin(), c.tag.end())));
  for (int k = 0; k < n; ++k) positions[axes[k]] = column(std::move(c.x[static_cast<std::size_t>(k)]));
  for (std::size_t k = 0; k < c.x_linear.size(); ++k)
    positions[py::str(std::string(axes[k]) + "_linear")] = column(std::move(c.x_linear[k]));
  for (std::size_t k = 0; k < c.velocity.size(); ++k)
    positions[py::str(std::string("v") + axes[k])] = column(std::move(c.velocity[k]));
  std::size_t index = 0;
  for (int i = 0; i < n; ++i)
    for (int j = i; j < n; ++j)
      positions[py::str(std::string("cov_") + axes[i] + axes[j])] = column(std::move(c.cov[index++]));
  positions["rejected"] = column(std::move(c.rejected));
  if (io::has_verdict_columns(statistics)) {
    positions["robust"] = py::cast(c.robust);
    positions["rejected_anchors"] = py::cast(c.rejected_anchors);
  }
  if (statistics.has_error) {
    positions["err"] = column(std::move(c.err));
    if (statistics.refine) positions["err_linear"] = column(std::move(c.err_linear));
  }
  return positions;
}

// locate(): numpy columns of ranges in (a RangeTableSource: the ranges reader's rules on typed
// values), the pipeline's records out as numpy columns.
py::tuple locate(const py::dict& anchor_columns, const py::dict& range_columns,
                 const std::optional<py::dict>& bias_columns, const std::optional<py::dict>& weight_columns,
                 const std::optional<py::dict>& rigid_body_columns, const LocateRequest& request,
                 const std::string& epochs, const std::string& time, bool skip_bad) {
  struct Out {
    FixColumns columns;
    LocateStatistics statistics;
    std::vector<std::string> tag_ids;
    std::string summary;
    std::vector<std::string> warnings;
  };
  const io::AnchorTable anchors = anchors_from(anchor_columns);
  RangeColumnsIn ranges(range_columns, request.tdoa);
  std::optional<SideTableIn> weights_in, bias_in, body_in;
  if (weight_columns)
    weights_in.emplace(*weight_columns, "weights", std::vector<std::string>{"anchor_id"},
                       std::vector<std::string>{"sigma"});
  if (bias_columns)
    bias_in.emplace(*bias_columns, "bias", std::vector<std::string>{"anchor_id", "tag_id"},
                    std::vector<std::string>{"bias"});
  if (rigid_body_columns)
    body_in.emplace(*rigid_body_columns, "rigid_body", std::vector<std::string>{"tag_id"},
                    std::vector<std::string>{"x_body", "y_body"});
  Out out = run_interruptible([&](const std::atomic<bool>& cancel) {
    Out o;
    LocateRequest asked = request;
    if (weights_in)
      asked.weights =
          io::weights_table("weights", anchors, weights_in->ids.at("anchor_id"), weights_in->number("sigma"));
    io::LocateStreamSettings settings = io::locate_settings(asked, anchors, {});
    if (!epochs.empty()) io::EpochWindow::parse_epochs(epochs, settings.window);
    if (!time.empty()) io::EpochWindow::parse_times(time, settings.window);
    io::IdIndex tags;
    std::optional<RangeBias> bias;
    if (bias_in) {
      bias = io::bias_table("bias", anchors, tags, bias_in->ids.at("anchor_id"), bias_in->ids.at("tag_id"),
                            bias_in->number("bias"));
      settings.bias = &*bias;
      settings.bias_file = "bias";
    }
    std::optional<RigidBody> body;
    if (body_in) {
      body = io::rigid_body_table("rigid_body", tags, body_in->ids.at("tag_id"), body_in->number("x_body"),
                                  body_in->number("y_body"));
      settings.rigid_body = &*body;
      settings.rigid_body_file = "rigid_body";
    }
    ranges.table.poll = [&cancel] {
      if (cancel.load(std::memory_order_relaxed)) throw Cancelled();
    };
    const io::Warn warn = [&](const std::string& message) { o.warnings.push_back(message); };
    io::BadRowPolicy policy(skip_bad, warn);
    io::RangeTableSource source(ranges.table, anchors, tags, policy);
    o.columns.anchor_ids = &anchors.ids;
    const io::LocateSummary summary = io::locate_records(
        anchors, tags, settings, source, policy, warn,
        [&](const FixRecord& record, const LocateStatistics& s) { o.columns.add(record, s); });
    o.statistics = summary;
    for (int k = 0; k < tags.size(); ++k) o.tag_ids.push_back(tags.id(k));
    o.summary = io::to_json(summary).dump();
    return o;
  });
  return py::make_tuple(positions_dict(out.columns, out.statistics, out.tag_ids), out.summary, out.warnings);
}

// calibrate(): the table `dcoupling calibrate` writes (its rows and numbers) as numpy columns, and
// its summary as JSON.
py::tuple calibrate(const py::dict& anchor_columns, const py::dict& range_columns,
                    const CalibrateRequest& request, const std::string& epochs, const std::string& times,
                    bool skip_bad) {
  struct Out {
    std::vector<std::string> anchor_id, tag_id;
    std::vector<double> bias, mad;
    std::vector<std::int64_t> n;
    std::string summary;
    std::vector<std::string> warnings;
  };
  const io::AnchorTable anchors = anchors_from(anchor_columns);
  RangeColumnsIn ranges(range_columns, false);
  Out out = run_interruptible([&](const std::atomic<bool>& cancel) {
    Out o;
    io::CalibrateSettings settings = io::calibrate_settings(request, anchors.dimension(), {});
    if (!epochs.empty()) io::EpochWindow::parse_epochs(epochs, settings.window);
    if (!times.empty()) io::EpochWindow::parse_times(times, settings.window);
    io::IdIndex tags;
    ranges.table.poll = [&cancel] {
      if (cancel.load(std::memory_order_relaxed)) throw Cancelled();
    };
    const io::Warn warn = [&](const std::string& message) { o.warnings.push_back(message); };
    io::BadRowPolicy policy(skip_bad, warn);
    io::RangeTableSource source(ranges.table, anchors, tags, policy);
    const io::CalibrateResult result =
        io::calibrate_records(anchors, tags, settings, source, io::SourceLocation{"ranges", 0, 0}, policy);
    io::calibration_table(result, settings, anchors, tags, "ranges");  // its refusals; the rows follow
    for (const auto& p : result.pairs) {
      o.anchor_id.push_back(anchors.ids.id(p.anchor));
      o.tag_id.push_back(tags.id(p.tag));
      o.bias.push_back(p.bias);
      o.n.push_back(static_cast<std::int64_t>(p.samples));
      o.mad.push_back(p.spread);
    }
    for (const auto& p : result.patterns)  // format_bias_pattern_csv's rows: a term per anchor_id, no mad
      for (std::size_t k = 0; k < 4; ++k) {
        o.anchor_id.emplace_back(io::kBiasPatternTerms[k]);
        o.tag_id.push_back(tags.id(p.tag));
        o.bias.push_back(p.pattern.coefficients[k]);
        o.n.push_back(static_cast<std::int64_t>(p.samples));
        o.mad.push_back(std::numeric_limits<double>::quiet_NaN());
      }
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
  py::dict bias;
  bias["anchor_id"] = py::cast(out.anchor_id);
  bias["tag_id"] = py::cast(out.tag_id);
  bias["bias"] = column(std::move(out.bias));
  bias["n"] = column(std::move(out.n));
  bias["mad"] = column(std::move(out.mad));
  return py::make_tuple(bias, out.summary, out.warnings);
}

}  // namespace

void init_localization(py::module_& m) {
  // The request as the pipeline takes it: one attribute per option, named as the keyword.
  py::class_<LocateRequest>(m, "_LocateRequest")
      .def(py::init<>())
      .def_readwrite("tdoa", &LocateRequest::tdoa)
      .def_readwrite("bias", &LocateRequest::bias)
      .def_readwrite("rigid_body", &LocateRequest::rigid_body)
      .def_readwrite("smooth_lag", &LocateRequest::smooth_lag)
      .def_readwrite("height", &LocateRequest::height)
      .def_readwrite("dimension", &LocateRequest::dimension)
      .def_readwrite("refine", &LocateRequest::refine)
      .def_readwrite("min_flatness", &LocateRequest::min_flatness)
      .def_readwrite("robust", &LocateRequest::robust)
      .def_readwrite("robust_threshold", &LocateRequest::robust_threshold)
      .def_readwrite("range_sigma", &LocateRequest::range_sigma)
      .def_readwrite("track", &LocateRequest::track)
      .def_readwrite("smooth", &LocateRequest::smooth)
      .def_property(
          "smooth_covariance",
          [](const LocateRequest& r) -> py::object {
            return r.smooth_covariance ? py::object(py::str(to_string(*r.smooth_covariance)))
                                       : py::object(py::none());
          },
          [](LocateRequest& r, const std::optional<std::string>& v) {
            if (!v)
              r.smooth_covariance.reset();
            else if (*v == "filtered" || *v == "rts")
              r.smooth_covariance = *v == "rts" ? SmoothCovariance::rts : SmoothCovariance::filtered;
            else
              throw InvalidInput("smooth_covariance", "'filtered' or 'rts'", "'" + *v + "'");
          })
      .def_readwrite("process_noise", &LocateRequest::process_noise)
      .def_readwrite("gate", &LocateRequest::gate)
      .def_readwrite("inject_nlos", &LocateRequest::inject_nlos)
      .def_readwrite("nlos_seed", &LocateRequest::nlos_seed)
      .def_readwrite("nlos_extra", &LocateRequest::nlos_extra)
      .def_readwrite("pattern_min_speed", &LocateRequest::pattern_min_speed)
      .def_property(
          "pattern_below", [](const LocateRequest& r) { return std::string(to_string(r.pattern_below)); },
          [](LocateRequest& r, const std::string& v) {
            if (v != "hold" && v != "off")
              throw InvalidInput("pattern_below", "'hold' or 'off'", "'" + v + "'");
            r.pattern_below = v == "hold" ? PatternBelow::hold : PatternBelow::off;
          })
      .def_readwrite("pattern_jacobian", &LocateRequest::pattern_jacobian);
  m.def("_locate", &locate, py::arg("anchors"), py::arg("ranges"), py::arg("bias"), py::arg("weights"),
        py::arg("rigid_body"), py::arg("request"), py::arg("epochs"), py::arg("time"), py::arg("skip_bad"));
  py::class_<CalibrateRequest>(m, "_CalibrateRequest")
      .def(py::init<>())
      .def_readwrite("height", &CalibrateRequest::height)
      .def_readwrite("dimension", &CalibrateRequest::dimension)
      .def_readwrite("pattern", &CalibrateRequest::pattern)
      .def_readwrite("pattern_harmonics", &CalibrateRequest::pattern_harmonics)
      .def_readwrite("pattern_min_speed", &CalibrateRequest::pattern_min_speed);
  m.def("_calibrate", &calibrate, py::arg("anchors"), py::arg("ranges"), py::arg("request"),
        py::arg("epochs"), py::arg("time"), py::arg("skip_bad"));
}

}  // namespace dcoupling::python
