// The survey built without Ceres (not found, or DCOUPLING_WITH_CERES=OFF): its own solver
// (SurveySolver::schur, the default) only; asking for Ceres is refused by name.
#include "anchor_survey_solve.hpp"
#include "dcoupling/core/invalid_input.hpp"

namespace dcoupling::detail {

bool survey_has_ceres() { return false; }

SurveyStartSolver make_ceres_survey_solver(const SurveyProblem&, const SurveyLayout&, double,
                                           const SurveyOptions&) {
  throw InvalidInput("solver",
                     "schur (this dcoupling was built without Ceres: CMake found no Ceres, so the survey has "
                     "no Ceres solver and libdcoupling_survey_solver.so holds schur alone; install Ceres "
                     "(libceres-dev) and configure again for ceres)",
                     "ceres");
}

}  // namespace dcoupling::detail
