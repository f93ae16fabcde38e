#pragma once
/// Internals of `dcoupling locate` / `survey` and the Python bindings: their `--summary`
/// documents as nlohmann::json. Not installed and not API (docs/architecture.md "Installed API").
#include <nlohmann/json.hpp>

#include "dcoupling/io/localization_pipeline.hpp"
#include "dcoupling/io/localization_survey.hpp"

namespace dcoupling::io {

/// The `--summary` JSON of `dcoupling locate` (src/io/localization_pipeline.cpp).
nlohmann::json to_json(const LocateSummary& summary);

/// The `--summary` JSON of `dcoupling survey` (src/io/localization_survey.cpp).
nlohmann::json survey_summary(const SurveySettings& settings, const SurveyInput& input,
                              const SurveyResult& result, bool has_prior);

}  // namespace dcoupling::io
