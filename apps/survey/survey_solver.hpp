#pragma once
/// The anchor survey's solver (Ceres) is the module libdcoupling_survey_solver.so, loaded by
/// `dcoupling survey` only: linking Ceres into the program made every start of every verb load
/// its libraries (glog, SuiteSparse, LAPACK, BLAS, gfortran: about 6 ms; docs/performance.md).
#include "dcoupling/localization/anchor_survey.hpp"

namespace dcoupling::cli {

/// survey_anchors(problem, options), run by the module (beside the program in a build tree, in
/// <libdir>/dcoupling installed). Throws what survey_anchors throws, and std::runtime_error
/// naming the paths tried when the module is missing.
SurveyResult solve_survey(const SurveyProblem& problem, const SurveyOptions& options);

}  // namespace dcoupling::cli

/// The module's entry point (C linkage: found by dlsym by this name).
extern "C" void dcoupling_survey_solver_run(const dcoupling::SurveyProblem& problem,
                                            const dcoupling::SurveyOptions& options,
                                            dcoupling::SurveyResult& result);
