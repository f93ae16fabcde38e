#pragma once
// The verb table: every `dcoupling` verb, once. main registers the verbs from it; the help
// (and so the man page, which help2man makes from --help, and both completions, which read
// --help) lists them from it. A new verb is its file in apps/commands/ and one line in
// verbs.cpp (docs/architecture.md, "Adding a verb").
#include <CLI/CLI.hpp>
#include <span>
#include <string>
#include <string_view>

#include "command.hpp"

namespace dcoupling::cli {

/// What `--quiet` does to a verb's standard output: kept when it is the verb's data (export's
/// header, locate's rows), dropped when it is a report of what the verb wrote elsewhere.
using PrintsReport = bool (*)(const CLI::App& verb);
bool always_report(const CLI::App& verb);

struct Verb {
  std::string_view name;
  std::string_view summary;  // the one line under "Subcommands:" in --help
  /// Adds the verb's options to `verb` (the subcommand made from name and summary) and, for
  /// when it is chosen, the callback that sets `action`; defined in the verb's own file.
  void (*add_options)(CLI::App* verb, Action& action);
  std::string_view example;              // one command line, under "Examples:" in --help
  PrintsReport prints_report = nullptr;  // nullptr: standard output is data, --quiet keeps it
  bool shares_mpi_ranks =
      false;  // under mpirun the ranks share its work; any other verb runs on rank 0 alone
};

/// In --help order.
std::span<const Verb> verbs();

/// Every verb as a subcommand of `app`, each with -q/--quiet, and the help footer of examples.
void add_verbs(CLI::App& app, Action& action);
/// The verbs whose ranks share work, for messages: "sweep and reproduce".
std::string mpi_verb_names();
/// The table's line of the verb parsed on the command line, or nullptr before parsing.
const Verb* chosen_verb(const CLI::App& app);

}  // namespace dcoupling::cli
