#include "../modules/program_module.hpp"
#include "survey_solver.hpp"

namespace dcoupling::cli {

SurveyResult solve_survey(const SurveyProblem& problem, const SurveyOptions& options) {
  using Entry = decltype(&dcoupling_survey_solver_run);
  static const auto entry = reinterpret_cast<Entry>(
      program_module_entry("libdcoupling_survey_solver.so", "dcoupling_survey_solver_run", "survey solver"));
  SurveyResult result;
  entry(problem, options, result);
  return result;
}

}  // namespace dcoupling::cli
