#pragma once
// Each verb registers a CLI11 subcommand and, when chosen, sets `action`.
#include <CLI/CLI.hpp>
#include <functional>
#include <string>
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

void register_run(CLI::App& app, Action& action);
void register_check(CLI::App& app, Action& action);
void register_sweep(CLI::App& app, Action& action);
void register_reproduce(CLI::App& app, Action& action);
void register_locate(CLI::App& app, Action& action);
void register_calibrate(CLI::App& app, Action& action);
void register_export(CLI::App& app, Action& action);
void register_new(CLI::App& app, Action& action);

/// One example command per verb, shown by `dcoupling --help` (and so in the man page).
struct VerbExample {
  std::string verb, example;
};
const std::vector<VerbExample>& verb_examples();
/// After every verb is registered: the help footer listing each verb with its example.
void describe_verbs(CLI::App& app);
/// -q/--quiet on every verb; apply_quiet after parsing silences all but errors.
void add_quiet_flags(CLI::App& app);
void apply_quiet(const CLI::App& app);
void register_survey(CLI::App& app, Action& action);
void register_view(CLI::App& app, Action& action);
void register_live(CLI::App& app, Action& action);
void register_plant(CLI::App& app, Action& action);
/// `check ... --json`: an option error is a JSON document on stdout too (run.cpp).
bool wants_check_json(int argc, const char* const* argv);
void print_check_json_option_error(int argc, const char* const* argv, const std::string& message);

}  // namespace dcoupling::cli
