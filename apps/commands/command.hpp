#pragma once
// What the verbs share: exit codes, the action a chosen verb sets, common options. The verbs
// themselves are listed in verbs.hpp.
#include <CLI/CLI.hpp>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

namespace dcoupling::cli {

enum ExitCode : int { kOk = 0, kFailure = 1, kBadInput = 2 };
using Action = std::function<int()>;

/// `--figures all|png|svg|none` on run, sweep and reproduce (default all).
inline CLI::Option* add_figures_option(CLI::App* cmd, std::string& value) {
  return cmd
      ->add_option("--figures", value, "Images to draw: all (SVG and PNG), png, svg, or none (data only)")
      ->check(CLI::IsMember({"all", "png", "svg", "none"}))
      ->capture_default_str();
}

/// `--wait` on the verbs that write an output folder: wait for another dcoupling writing the
/// same folder instead of failing at once (exit 1).
inline CLI::Option* add_wait_flag(CLI::App* cmd, bool& value) {
  return cmd->add_flag("--wait", value,
                       "When another dcoupling is writing the output folder, wait for it instead of failing");
}

/// How the command line spells a library option (an OptionSpelling): "--smooth-covariance" for
/// smooth_covariance. The library's messages name the option so; Python's keep its keyword.
inline std::string cli_spelling(std::string_view option) {
  std::string flag = "--";
  for (char c : option) flag += c == '_' ? '-' : c;
  return flag;
}

/// -q/--quiet on a verb; apply_quiet after parsing silences all but errors, and drops standard
/// output when the chosen verb prints a report there (verbs.hpp).
void add_quiet_flag(CLI::App* verb);
void apply_quiet(const CLI::App& app);
/// `check ... --json`: an option error is a JSON document on stdout too (run.cpp).
bool wants_check_json(int argc, const char* const* argv);
void print_check_json_option_error(int argc, const char* const* argv, const std::string& message);

}  // namespace dcoupling::cli
