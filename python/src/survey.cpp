// survey(): the anchor survey behind `dcoupling survey` (library dcoupling::survey) on numpy
// columns: the ranges, the prior and the anchor-to-anchor ranges go in typed (io::RangeTable,
// io::anchor_ranges_table: the file readers' rules); the problem, the solve and the summary come
// from the same io functions as the command's, so the anchors and the statistics are the same numbers.
#include <pybind11/stl.h>

#include "columns.hpp"
#include "common.hpp"
#include "dcoupling/io/detail/localization_json.hpp"
#include "dcoupling/io/localization_survey.hpp"
#include "dcoupling/io/range_table.hpp"

namespace dcoupling::python {
namespace {

struct SurveyOut {
  std::vector<std::string> anchor_ids, tag_ids;
  Eigen::MatrixXd anchors, anchor_std, positions;
  std::vector<std::int64_t> position_epoch;
  std::vector<double> position_t;
  std::vector<int> position_tag;
  std::string summary;
  std::vector<std::string> warnings;
};

py::dict survey(const py::dict& range_columns, const std::optional<py::dict>& prior_columns,
                const std::optional<py::dict>& anchor_range_columns, int dimension,
                std::optional<double> anchor_height, std::optional<double> tag_height,
                const std::string& loss, double loss_scale, const std::string& solver,
                const std::string& epochs, const std::string& times, bool skip_bad) {
  std::optional<io::AnchorTable> prior;
  if (prior_columns) prior = anchors_from(*prior_columns, "prior");
  RangeColumnsIn ranges(range_columns, false);
  std::optional<SideTableIn> anchor_ranges_in;
  if (anchor_range_columns)
    anchor_ranges_in.emplace(*anchor_range_columns, "anchor_ranges",
                             std::vector<std::string>{"anchor_a", "anchor_b"},
                             std::vector<std::string>{"range"});
  SurveyOut out = run_interruptible([&](const std::atomic<bool>& cancel) {
    SurveyOut o;
    io::SurveySettings settings;
    settings.dimension = dimension;
    settings.anchor_height = anchor_height;
    settings.tag_height = tag_height;
    settings.loss = loss;
    settings.loss_scale = loss_scale;
    settings.solver = solver;
    settings.ranges_name = "ranges";
    settings.prior_name = "prior";
    if (!epochs.empty()) io::EpochWindow::parse_epochs(epochs, settings.window);
    if (!times.empty()) io::EpochWindow::parse_times(times, settings.window);
    ranges.table.poll = [&cancel] {
      if (cancel.load(std::memory_order_relaxed)) throw Cancelled();
    };
    io::AnchorRangesReader anchor_ranges;
    if (anchor_ranges_in)
      anchor_ranges = [&](const io::IdIndex& anchors) {
        return io::anchor_ranges_table("anchor_ranges", anchors, anchor_ranges_in->ids.at("anchor_a"),
                                       anchor_ranges_in->ids.at("anchor_b"),
                                       anchor_ranges_in->number("range"));
      };
    io::BadRowPolicy policy(skip_bad, [&](const std::string& message) { o.warnings.push_back(message); });
    io::SurveyInput input;
    io::prepare_survey(settings, ranges.table, prior ? &*prior : nullptr, anchor_ranges, policy,
                       input);  // options as Python's keywords
    SurveyOptions options = io::survey_options(settings);
    options.cancel = &cancel;
    SurveyResult result;
    try {
      result = survey_anchors(input.problem, options);
    } catch (const InvalidInput& e) {
      throw io::survey_error(e, input, settings.ranges_name, {});
    }
    if (cancel.load()) throw Cancelled();
    o.summary = io::survey_summary(settings, input, result, prior.has_value()).dump();
    for (int a = 0; a < input.anchors.size(); ++a) o.anchor_ids.push_back(input.anchors.id(a));
    for (int k = 0; k < input.tags.size(); ++k) o.tag_ids.push_back(input.tags.id(k));
    o.anchors = std::move(result.anchors);
    o.anchor_std = std::move(result.anchor_std);
    o.positions = std::move(result.positions);
    o.position_epoch = std::move(input.position_epoch);
    o.position_t = std::move(input.position_t);
    o.position_tag = std::move(input.position_tag);
    return o;
  });
  py::dict d;
  d["anchor_ids"] = out.anchor_ids;
  d["anchors"] = rows_of(out.anchors);
  d["anchor_std"] = rows_of(out.anchor_std);
  d["positions"] = rows_of(out.positions);
  py::list tags;
  for (int tag : out.position_tag) tags.append(out.tag_ids[static_cast<std::size_t>(tag)]);
  d["position_tag"] = tags;
  d["position_epoch"] =
      adopt(std::move(out.position_epoch), {static_cast<py::ssize_t>(out.positions.cols())});
  d["position_t"] = adopt(std::move(out.position_t), {static_cast<py::ssize_t>(out.positions.cols())});
  d["summary"] = out.summary;
  d["warnings"] = out.warnings;
  return d;
}

}  // namespace

void init_survey(py::module_& m) {
  m.def("_survey", &survey, py::arg("ranges"), py::arg("prior"), py::arg("anchor_ranges"),
        py::arg("dimension"), py::arg("anchor_height"), py::arg("tag_height"), py::arg("loss"),
        py::arg("loss_scale"), py::arg("solver"), py::arg("epochs"), py::arg("times"), py::arg("skip_bad"));
  m.def("_survey_solvers", [] {
    std::vector<std::string> names{"schur"};
    if (survey_solver_available(SurveySolver::ceres)) names.emplace_back("ceres");
    return names;
  });
}

}  // namespace dcoupling::python
