#pragma once
// Each verb registers a CLI11 subcommand and, when chosen, sets `action`.
#include <CLI/CLI.hpp>
#include <functional>

namespace dcoupling::cli {

enum ExitCode : int { kOk = 0, kFailure = 1, kBadInput = 2 };
using Action = std::function<int()>;

void register_run(CLI::App& app, Action& action);
void register_check(CLI::App& app, Action& action);
void register_sweep(CLI::App& app, Action& action);
void register_reproduce(CLI::App& app, Action& action);
void register_locate(CLI::App& app, Action& action);
void register_calibrate(CLI::App& app, Action& action);
void register_export(CLI::App& app, Action& action);
void register_survey(CLI::App& app, Action& action);

}  // namespace dcoupling::cli
