#include <dlfcn.h>

#include <filesystem>
#include <stdexcept>
#include <string>
#include <vector>

#include "survey_solver.hpp"

namespace dcoupling::cli {

namespace {

using Entry = decltype(&dcoupling_survey_solver_run);

Entry load_entry() {
  namespace fs = std::filesystem;
  std::error_code ec;
  const fs::path program = fs::read_symlink("/proc/self/exe", ec);
  const fs::path folder = ec ? fs::path(".") : program.parent_path();
  // Beside the program (the build tree), then where `cmake --install` puts it.
  const std::vector<fs::path> candidates = {folder / "libdcoupling_survey_solver.so",
                                            folder / DCOUPLING_SURVEY_MODULE_DIR / "libdcoupling_survey_solver.so"};
  std::string tried;
  for (const fs::path& path : candidates) {
    if (!fs::exists(path, ec)) {
      tried += (tried.empty() ? "" : ", ") + path.lexically_normal().string();
      continue;
    }
    void* module = ::dlopen(path.c_str(), RTLD_NOW | RTLD_LOCAL);  // stays loaded until exit
    if (!module) throw std::runtime_error("cannot load the survey solver " + path.string() + ": " + ::dlerror());
    const auto entry = reinterpret_cast<Entry>(::dlsym(module, "dcoupling_survey_solver_run"));
    if (!entry) throw std::runtime_error(path.string() + ": not dcoupling's survey solver (no entry point)");
    return entry;
  }
  throw std::runtime_error("the survey solver libdcoupling_survey_solver.so is not installed (looked for " +
                           tried + ")");
}

}  // namespace

SurveyResult solve_survey(const SurveyProblem& problem, const SurveyOptions& options) {
  static const Entry entry = load_entry();
  SurveyResult result;
  entry(problem, options, result);
  return result;
}

}  // namespace dcoupling::cli
