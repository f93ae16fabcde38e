#pragma once
/// The input side of `dcoupling survey`: a ranges CSV (the format `locate` reads; ground
/// truth ignored) turned into a SurveyProblem, one tag position per (epoch, tag), and the
/// anchors CSV written from the result. The solve itself is dcoupling::survey.
#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/io/localization_csv.hpp"
#include "dcoupling/io/localization_pipeline.hpp"
#include "dcoupling/io/range_table.hpp"
#include "dcoupling/localization/anchor_survey.hpp"

namespace dcoupling::io {

struct SurveyInput {
  IdIndex anchors;  ///< the prior's ids, or the ranges' in order of first appearance
  IdIndex tags;
  SurveyProblem problem;  ///< dimension, heights and prior left for the caller
  std::uint64_t rows_read = 0, bad_rows = 0, rows_outside_window = 0;
  /// Per tag position (problem index): its epoch, tag index and the t of its first row.
  std::vector<std::int64_t> position_epoch;
  std::vector<int> position_tag;
  std::vector<double> position_t;
};

/// What `dcoupling survey` was asked for (its options), shared by the command line and the
/// Python package so both build the same problem and the same summary.
struct SurveySettings {
  int dimension = 2;
  std::optional<double> anchor_height, tag_height;
  std::string loss = "huber";  ///< "huber" or "cauchy"
  double loss_scale = SurveyOptions{}.loss_scale;
  std::string solver = "schur";  ///< "schur" (the default) or "ceres" (SurveySolver)
  EpochWindow window;
  std::string ranges_name;  ///< for messages and the summary
  std::string prior_name;   ///< with a prior
};

/// Reads the anchor-to-anchor ranges once the ranges have named the anchors (a file:
/// parse_anchor_ranges_csv; columns: anchor_ranges_table). Empty: none.
using AnchorRangesReader = std::function<std::vector<AnchorToAnchorRange>(const IdIndex& anchors)>;

/// Checks the settings, reads the ranges (and the anchor-to-anchor ranges when given) and
/// completes the problem: dimension, heights (ZT defaults to ZA) and the prior. Throws
/// InputError for bad rows and InvalidInput for bad settings, the option as `spell` writes it.
void prepare_survey(const SurveySettings& settings, CsvScanner& ranges, const AnchorTable* prior,
                    const AnchorRangesReader& anchor_ranges, BadRowPolicy& policy, SurveyInput& input,
                    const OptionSpelling& spell = {});
/// The same with the ranges as columns in memory (Python): InvalidInput for bad values.
void prepare_survey(const SurveySettings& settings, const RangeTable& ranges, const AnchorTable* prior,
                    const AnchorRangesReader& anchor_ranges, BadRowPolicy& policy, SurveyInput& input,
                    const OptionSpelling& spell = {});

SurveyOptions survey_options(const SurveySettings& settings);

/// A survey's InvalidInput as its caller reports it: field "RANGES: anchor 'ID'" when it is
/// about one anchor (field "anchor", its index the entry), the solver option as `spell` writes
/// it (ceres in a build without it), else "RANGES: field" (entries kept).
InvalidInput survey_error(const InvalidInput& error, const SurveyInput& input, const std::string& ranges_name,
                          const OptionSpelling& spell = {});

/// The lines `dcoupling survey` prints on stderr.
std::string format_survey_summary(const SurveySettings& settings, const SurveyInput& input,
                                  const SurveyResult& result, const SurveyOptions& options, bool has_prior);

/// Reads every row into `input.problem.ranges`. With `prior`, an anchor id not in it is bad
/// input (as for locate); without, ids are collected. Throws InputError.
void read_survey_ranges(CsvScanner& ranges, const AnchorTable* prior, BadRowPolicy& policy,
                        const EpochWindow& window, SurveyInput& input);
/// The rows of any source (made on `input`'s id tables: the prior's ids or open ones).
void read_survey_rows(RangeSource& ranges, BadRowPolicy& policy, const EpochWindow& window,
                      SurveyInput& input);

/// `anchor_id,x,y[,z]`: z = `height` for 2-D coordinates when given.
std::string format_anchors_csv(const IdIndex& ids, const Eigen::MatrixXd& anchors,
                               std::optional<double> height);

}  // namespace dcoupling::io
