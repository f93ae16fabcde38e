#pragma once
/// The input side of `dcoupling survey`: a ranges CSV (the format `locate` reads; ground
/// truth ignored) turned into a SurveyProblem, one tag position per (epoch, tag), and the
/// anchors CSV written from the result. The solve itself is dcoupling::survey.
#include <Eigen/Core>
#include <cstdint>
#include <optional>
#include <string>

#include "dcoupling/io/localization_csv.hpp"
#include "dcoupling/localization/anchor_survey.hpp"

namespace dcoupling::io {

struct SurveyInput {
  IdIndex anchors;  ///< the prior's ids, or the ranges' in order of first appearance
  IdIndex tags;
  SurveyProblem problem;  ///< dimension, heights and prior left for the caller
  std::uint64_t rows_read = 0, bad_rows = 0, rows_outside_window = 0;
};

/// Reads every row into `input.problem.ranges`. With `prior`, an anchor id not in it is bad
/// input (as for locate); without, ids are collected. Throws InputError.
void read_survey_ranges(CsvScanner& ranges, const AnchorTable* prior, BadRowPolicy& policy, const EpochWindow& window,
                        SurveyInput& input);

/// `anchor_id,x,y[,z]`: z = `height` for 2-D coordinates when given.
std::string format_anchors_csv(const IdIndex& ids, const Eigen::MatrixXd& anchors, std::optional<double> height);

}  // namespace dcoupling::io
