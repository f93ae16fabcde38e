// The verb table (verbs.hpp). Each registration function is defined in the verb's file.
#include "verbs.hpp"

#include <algorithm>
#include <string>
#include <vector>

namespace dcoupling::cli {

void register_new(CLI::App* verb, Action& action);
void register_run(CLI::App* verb, Action& action);
void register_check(CLI::App* verb, Action& action);
void register_sweep(CLI::App* verb, Action& action);
void register_reproduce(CLI::App* verb, Action& action);
void register_locate(CLI::App* verb, Action& action);
void register_calibrate(CLI::App* verb, Action& action);
void register_export(CLI::App* verb, Action& action);
void register_survey(CLI::App* verb, Action& action);
void register_view(CLI::App* verb, Action& action);
void register_live(CLI::App* verb, Action& action);
void register_plant(CLI::App* verb, Action& action);

bool always_report(const CLI::App&) { return true; }

namespace {

// check prints its report unless --json makes standard output the document; new prints the
// scenario unless --out writes it to a file.
bool report_unless_json(const CLI::App& verb) { return verb.count("--json") == 0; }
bool report_with_out(const CLI::App& verb) { return verb.count("--out") > 0; }

constexpr Verb kVerbs[] = {
    {"new", "Write a scenario template that runs as it is, every key explained", register_new,
     "dcoupling new formation --dimension 3 --out my.yaml", report_with_out},
    {"run", "Simulate a scenario and write trajectory.csv, metrics.csv, summary.json", register_run,
     "dcoupling run examples/homing.yaml --out out/homing", always_report},
    {"check", "Validate a scenario and print the prediction without simulating", register_check,
     "dcoupling check --json examples/formation.yaml", report_unless_json},
    {"sweep",
     "Region of attraction: seeded trials over rotation angles, perturbations and/or any numeric scenario "
     "key",
     register_sweep, "dcoupling sweep examples/homing.yaml --rotations -180:180:10 --trials 20",
     always_report, true},
    {"reproduce", "Rerun every experiment of the paper: figures, report.md, report.json, report.html",
     register_reproduce, "dcoupling reproduce --quick --out out/reproduce", always_report, true},
    {"locate", "Locate tags from range CSV (streams: one row per epoch and tag)", register_locate,
     "dcoupling locate --anchors anchors.csv --ranges ranges.csv > positions.csv"},
    {"calibrate", "Per (anchor, tag) range bias: median of range - true distance", register_calibrate,
     "dcoupling calibrate --anchors anchors.csv --ranges survey.csv > bias.csv"},
    {"export", "Write the scenario's estimator and controller as a C header for firmware", register_export,
     "dcoupling export examples/homing.yaml --out dc_controller.h"},
    {"survey", "Estimate anchor positions (and the tag path) from ranges alone", register_survey,
     "dcoupling survey --ranges ranges.csv --dimension 2 --anchor-height 1.2 --tag-height 0.9 --out "
     "anchors.csv"},
    {"view", "Write an interactive HTML page (offline, one file) of a run, sweep or reproduce folder",
     register_view, "dcoupling view out/homing --out homing.html"},
    {"live", "Run the controller on streamed ranges: CSV range lines in, one JSON command line per epoch out",
     register_live, "dcoupling live examples/homing.yaml --input udp://127.0.0.1:9000 > commands.jsonl"},
    {"plant", "Simulate the bodies and the radio for a live controller: range lines out, commands in",
     register_plant, "dcoupling plant examples/homing.yaml --lockstep --spawn 'dcoupling live examples/homing.yaml'"},
};

// The footer: one example per verb, in the table's order.
std::string examples_footer() {
  std::string text = "Examples:\n";
  for (const Verb& verb : kVerbs) {
    std::string name = "  " + std::string(verb.name);
    name.resize(std::max<std::size_t>(name.size() + 2, 14), ' ');
    text += name + std::string(verb.example) + "\n";
  }
  text += "\ndcoupling VERB --help shows a verb's options; - as SCENARIO reads it from standard input.\n";
  text +=
      "Exit status: 0 the job ran, 2 bad input (FILE:LINE:COL: key: expected ..., got ...), 1 anything "
      "else.\n";
  return text;
}

}  // namespace

std::span<const Verb> verbs() { return kVerbs; }

void add_verbs(CLI::App& app, Action& action) {
  for (const Verb& verb : kVerbs) {
    CLI::App* sub = app.add_subcommand(std::string(verb.name), std::string(verb.summary));
    verb.add_options(sub, action);
    add_quiet_flag(sub);
  }
  app.footer(examples_footer());
}

std::string mpi_verb_names() {
  std::vector<std::string_view> names;
  for (const Verb& verb : kVerbs)
    if (verb.shares_mpi_ranks) names.push_back(verb.name);
  std::string text;
  for (std::size_t i = 0; i < names.size(); ++i)
    text += std::string(i == 0 ? "" : i + 1 == names.size() ? " and " : ", ") + std::string(names[i]);
  return text;
}

const Verb* chosen_verb(const CLI::App& app) {
  for (const CLI::App* sub : app.get_subcommands())
    for (const Verb& verb : kVerbs)
      if (verb.name == sub->get_name()) return &verb;
  return nullptr;
}

}  // namespace dcoupling::cli
