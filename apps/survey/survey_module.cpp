// The module libdcoupling_survey_solver.so: the one function the program calls through dlsym.
#include "survey_solver.hpp"

extern "C" __attribute__((visibility("default"))) void dcoupling_survey_solver_run(
    const dcoupling::SurveyProblem& problem, const dcoupling::SurveyOptions& options,
    dcoupling::SurveyResult& result) {
  result = dcoupling::survey_anchors(problem, options);
}
