#include "dcoupling/io/localization_survey.hpp"

#include <map>

#include "dcoupling/io/number_format.hpp"

namespace dcoupling::io {

void read_survey_ranges(CsvScanner& ranges, const AnchorTable* prior, BadRowPolicy& policy, const EpochWindow& window,
                        SurveyInput& input) {
  if (prior) input.anchors = prior->ids;
  std::optional<RangesReader> reader;
  if (prior)
    reader.emplace(ranges, *prior, input.tags, policy);
  else
    reader.emplace(ranges, input.anchors, input.tags, policy);
  const bool epoch_column = reader->columns().epoch;
  // Position = (epoch, tag); without an epoch column, rows with equal t share an epoch.
  std::map<std::pair<double, int>, int> position_of;
  std::map<double, std::int64_t> epoch_of_t;
  RangeRow row;
  while (reader->next(row)) {
    const std::int64_t epoch = epoch_column ? row.epoch
                                            : epoch_of_t.emplace(row.t, static_cast<std::int64_t>(epoch_of_t.size()))
                                                  .first->second;
    if (!window.contains(epoch, row.t)) {
      ++input.rows_outside_window;
      continue;
    }
    const auto key = std::make_pair(static_cast<double>(epoch), row.tag);
    const auto [it, fresh] = position_of.emplace(key, static_cast<int>(position_of.size()));
    (void)fresh;
    input.problem.ranges.push_back({row.anchor, it->second, row.range});
  }
  input.problem.anchor_count = input.anchors.size();
  input.problem.position_count = static_cast<int>(position_of.size());
  input.rows_read = reader->rows_read();
  input.bad_rows = policy.skipped();
}

std::string format_anchors_csv(const IdIndex& ids, const Eigen::MatrixXd& anchors, std::optional<double> height) {
  const bool z = anchors.rows() == 3 || height;
  std::string out = z ? "anchor_id,x,y,z\n" : "anchor_id,x,y\n";
  for (int j = 0; j < ids.size(); ++j) {
    out += ids.id(j);
    for (Eigen::Index k = 0; k < anchors.rows(); ++k) {
      out += ',';
      append_number(out, anchors(k, j));
    }
    if (anchors.rows() == 2 && height) {
      out += ',';
      append_number(out, *height);
    }
    out += '\n';
  }
  return out;
}

}  // namespace dcoupling::io
