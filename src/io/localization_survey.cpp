#include "dcoupling/io/localization_survey.hpp"

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/core/shape_text.hpp"
#include "dcoupling/io/detail/localization_json.hpp"

#include <cmath>
#include <map>
#include <sstream>
#include <stdexcept>

#include "dcoupling/io/number_format.hpp"

namespace dcoupling::io {

void read_survey_ranges(CsvScanner& ranges, const AnchorTable* prior, BadRowPolicy& policy,
                        const EpochWindow& window, SurveyInput& input) {
  if (prior) input.anchors = prior->ids;
  std::optional<RangesReader> reader;
  if (prior)
    reader.emplace(ranges, *prior, input.tags, policy);
  else
    reader.emplace(ranges, input.anchors, input.tags, policy);
  read_survey_rows(*reader, policy, window, input);
}

void read_survey_rows(RangeSource& source, BadRowPolicy& policy, const EpochWindow& window,
                      SurveyInput& input) {
  RangeSource* const reader = &source;
  const bool epoch_column = reader->columns().epoch;
  // Position = (epoch, tag); without an epoch column, rows with equal t share an epoch.
  std::map<std::pair<double, int>, int> position_of;
  std::map<double, std::int64_t> epoch_of_t;
  RangeRow row;
  while (reader->next(row)) {
    const std::int64_t epoch =
        epoch_column ? row.epoch
                     : epoch_of_t.emplace(row.t, static_cast<std::int64_t>(epoch_of_t.size())).first->second;
    if (!window.contains(epoch, row.t)) {
      ++input.rows_outside_window;
      continue;
    }
    const auto key = std::make_pair(static_cast<double>(epoch), row.tag);
    const auto [it, fresh] = position_of.emplace(key, static_cast<int>(position_of.size()));
    if (fresh) {
      input.position_epoch.push_back(epoch);
      input.position_tag.push_back(row.tag);
      input.position_t.push_back(row.t);
    }
    input.problem.ranges.push_back({row.anchor, it->second, row.range});
  }
  input.problem.anchor_count = input.anchors.size();
  input.problem.position_count = static_cast<int>(position_of.size());
  input.rows_read = reader->rows_read();
  input.bad_rows = policy.skipped();
}

std::string format_anchors_csv(const IdIndex& ids, const Eigen::MatrixXd& anchors,
                               std::optional<double> height) {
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

namespace {

// The settings' rules, the rows (`read`), then the rest of the problem.
template <class ReadRows>
void prepare(const SurveySettings& settings, const AnchorTable* prior,
             const AnchorRangesReader& anchor_ranges, SurveyInput& input, const OptionSpelling& spell,
             ReadRows read) {
  const auto name = [&](std::string_view option) { return spelled(spell, option); };
  if (settings.dimension != 2 && settings.dimension != 3)
    throw InvalidInput(name("dimension"), "2 or 3", value_text(settings.dimension));
  if (settings.dimension == 3 && (settings.anchor_height || settings.tag_height))
    throw InvalidInput(name(settings.anchor_height ? "anchor_height" : "tag_height"),
                       "only with " + name("dimension") + " 2 (planar)", name("dimension") + " 3");
  if (settings.tag_height && !settings.anchor_height)
    throw InvalidInput(name("tag_height"), "together with " + name("anchor_height"), "it alone");
  if (!(settings.loss == "huber" || settings.loss == "cauchy"))
    throw InvalidInput(name("loss"), "huber or cauchy", "'" + settings.loss + "'");
  if (!(settings.solver == "schur" || settings.solver == "ceres"))
    throw InvalidInput(name("solver"), "schur or ceres", "'" + settings.solver + "'");
  if (!(settings.loss_scale > 0) || !std::isfinite(settings.loss_scale))
    throw InvalidInput(name("loss_scale"), "a positive number of metres", number_text(settings.loss_scale));
  if (prior && prior->dimension() < settings.dimension)
    throw InvalidInput(settings.prior_name,
                       "anchors with " + value_text(settings.dimension) + " coordinates for a " +
                           value_text(settings.dimension) + "-D survey",
                       value_text(prior->dimension()));
  read();
  SurveyProblem& problem = input.problem;
  problem.dimension = settings.dimension;
  problem.anchor_height = settings.anchor_height.value_or(0.0);
  problem.tag_height = settings.tag_height.value_or(settings.anchor_height.value_or(0.0));
  if (prior) problem.prior = Eigen::MatrixXd(prior->positions.topRows(settings.dimension));
  if (anchor_ranges) problem.anchor_ranges = anchor_ranges(input.anchors);
}

}  // namespace

void prepare_survey(const SurveySettings& settings, CsvScanner& ranges, const AnchorTable* prior,
                    const AnchorRangesReader& anchor_ranges, BadRowPolicy& policy, SurveyInput& input,
                    const OptionSpelling& spell) {
  prepare(settings, prior, anchor_ranges, input, spell,
          [&] { read_survey_ranges(ranges, prior, policy, settings.window, input); });
}

void prepare_survey(const SurveySettings& settings, const RangeTable& ranges, const AnchorTable* prior,
                    const AnchorRangesReader& anchor_ranges, BadRowPolicy& policy, SurveyInput& input,
                    const OptionSpelling& spell) {
  prepare(settings, prior, anchor_ranges, input, spell, [&] {
    if (prior) {
      input.anchors = prior->ids;
      RangeTableSource source(ranges, *prior, input.tags, policy);
      read_survey_rows(source, policy, settings.window, input);
    } else {
      RangeTableSource source(ranges, input.anchors, input.tags, policy);
      read_survey_rows(source, policy, settings.window, input);
    }
  });
}

SurveyOptions survey_options(const SurveySettings& settings) {
  SurveyOptions options;
  options.loss = settings.loss == "cauchy" ? SurveyLoss::cauchy : SurveyLoss::huber;
  options.loss_scale = settings.loss_scale;
  options.solver = settings.solver == "ceres" ? SurveySolver::ceres : SurveySolver::schur;
  return options;
}

InvalidInput survey_error(const InvalidInput& error, const SurveyInput& input, const std::string& ranges_name,
                          const OptionSpelling& spell) {
  // The core names an anchor by its index (the error's entry); say the id from the file.
  const auto& entries = error.entries();
  if (error.field() == "solver") return error.renamed(spelled(spell, "solver"));  // an option, not the data
  if (error.field() == "anchor" && entries.size() == 1 &&
      entries[0] < static_cast<std::size_t>(input.anchors.size()))
    return InvalidInput(ranges_name + ": anchor '" + input.anchors.id(static_cast<int>(entries[0])) + "'",
                        error.expected(), error.got());
  return error.renamed(ranges_name + ": " + error.field());
}

nlohmann::json survey_summary(const SurveySettings& settings, const SurveyInput& input,
                              const SurveyResult& result, bool has_prior) {
  const SurveyProblem& problem = input.problem;
  nlohmann::json j;
  j["ranges"] = settings.ranges_name;
  j["dimension"] = settings.dimension;
  j["anchors"] = input.anchors.size();
  j["positions"] = problem.position_count;
  j["rows"] = {{"read", input.rows_read},
               {"bad_skipped", input.bad_rows},
               {"outside_window", input.rows_outside_window}};
  j["ranges_used"] = result.ranges_used;
  j["ranges_rejected"] = result.ranges_rejected;
  j["ranges_left_out"] = result.ranges_left_out;
  j["positions_left_out"] = result.positions_left_out;
  j["residual_rms"] = result.residual_rms;
  j["residual_rms_inliers"] = result.residual_rms_inliers;
  j["iterations"] = result.iterations;
  j["starts"] = result.starts;
  j["chosen_start"] = result.chosen_start;
  j["refixes"] = result.refixes;
  j["converged"] = result.converged;
  j["termination"] = result.termination;
  j["seconds"] = result.seconds;
  j["loss"] = {{"type", settings.loss}, {"scale", settings.loss_scale}};
  j["solver"] = settings.solver;
  j["frame"] = has_prior
                   ? "prior " + settings.prior_name
                   : std::string("gauge: first anchor at the origin, second on +x, third on the +y side");
  if (has_prior) j["prior_rmsd"] = result.prior_rmsd;
  nlohmann::json per_anchor = nlohmann::json::array();
  static const char* const names[3] = {"x", "y", "z"};
  for (int a = 0; a < input.anchors.size(); ++a) {
    nlohmann::json e{{"anchor_id", input.anchors.id(a)}};
    for (int k = 0; k < settings.dimension; ++k) {
      e[names[k]] = result.anchors(k, a);
      const double s = result.anchor_std(k, a);
      e[std::string("std_") + names[k]] = std::isfinite(s) ? nlohmann::json(s) : nlohmann::json(nullptr);
    }
    per_anchor.push_back(e);
  }
  j["anchor_estimates"] = per_anchor;
  return j;
}

std::string format_survey_summary(const SurveySettings& settings, const SurveyInput& input,
                                  const SurveyResult& result, const SurveyOptions& options, bool has_prior) {
  const SurveyProblem& problem = input.problem;
  std::ostringstream os;
  os.precision(4);
  os << "survey: " << input.anchors.size() << " anchors and "
     << problem.position_count - result.positions_left_out << " tag positions from " << result.ranges_used
     << " ranges of " << settings.ranges_name << " (" << settings.dimension << "-D, " << settings.loss
     << " loss " << settings.loss_scale << " m) in " << result.seconds << " s, " << result.iterations
     << " iterations, start " << result.chosen_start + 1 << " of " << result.starts << ": "
     << result.termination << "\n";
  os << "  residual RMS " << result.residual_rms << " m (inliers " << result.residual_rms_inliers
     << " m); rejected " << result.ranges_rejected << " ranges (|residual| > "
     << options.reject_factor * options.loss_scale << " m)";
  if (result.positions_left_out)
    os << "; left out " << result.positions_left_out << " positions with too few anchors ("
       << result.ranges_left_out << " ranges)";
  os << "\n";
  if (has_prior)
    os << "  aligned to " << settings.prior_name << ": RMS anchor distance " << result.prior_rmsd << " m\n";
  os << "  anchor std (m, " << (has_prior ? "prior frame" : "gauge frame") << "):";
  for (int a = 0; a < input.anchors.size(); ++a) {
    os << " " << input.anchors.id(a) << " (";
    for (int k = 0; k < settings.dimension; ++k) os << (k ? ", " : "") << result.anchor_std(k, a);
    os << ")";
  }
  os << "\n";
  return os.str();
}

}  // namespace dcoupling::io
