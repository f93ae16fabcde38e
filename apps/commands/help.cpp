// The top-level help: each verb with one line and one example (also the man page's text,
// which help2man makes from `dcoupling --help`), and the --quiet flag every verb takes.
#include <iostream>
#include <streambuf>

#include "command.hpp"
#include "console.hpp"

namespace dcoupling::cli {

const std::vector<VerbExample>& verb_examples() {
  static const std::vector<VerbExample> examples = {
      {"new", "dcoupling new formation --dimension 3 --out my.yaml"},
      {"run", "dcoupling run examples/homing.yaml --out out/homing"},
      {"check", "dcoupling check --json examples/formation.yaml"},
      {"sweep", "dcoupling sweep examples/homing.yaml --rotations -180:180:10 --trials 20"},
      {"reproduce", "dcoupling reproduce --quick --out out/reproduce"},
      {"locate", "dcoupling locate --anchors anchors.csv --ranges ranges.csv > positions.csv"},
      {"calibrate", "dcoupling calibrate --anchors anchors.csv --ranges survey.csv > bias.csv"},
      {"export", "dcoupling export examples/homing.yaml --out dc_controller.h"},
      {"survey",
       "dcoupling survey --ranges ranges.csv --dimension 2 --anchor-height 1.2 --tag-height 0.9 --out "
       "anchors.csv"},
      {"view", "dcoupling view out/homing --out homing.html"},
      {"live", "dcoupling live examples/homing.yaml --input udp://127.0.0.1:9000 > commands.jsonl"},
      {"plant",
       "dcoupling plant examples/homing.yaml --lockstep --spawn 'dcoupling live examples/homing.yaml'"},
  };
  return examples;
}

void describe_verbs(CLI::App& app) {
  // CLI11 lists each verb with its one line under "Subcommands:"; the footer adds one
  // example per verb, in the same order.
  std::string text = "Examples:\n";
  for (const CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; }))
    for (const auto& e : verb_examples())
      if (e.verb == sub->get_name()) {
        std::string verb = "  " + e.verb;
        verb.resize(std::max<std::size_t>(verb.size() + 2, 14), ' ');
        text += verb + e.example + "\n";
      }
  text += "\ndcoupling VERB --help shows a verb's options; - as SCENARIO reads it from standard input.\n";
  text +=
      "Exit status: 0 the job ran, 2 bad input (FILE:LINE:COL: key: expected ..., got ...), 1 anything "
      "else.\n";
  app.footer(text);
}

namespace {

// Drops every line that does not start with "error", so --quiet keeps only errors on stderr.
class ErrorsOnly : public std::streambuf {
 public:
  explicit ErrorsOnly(std::streambuf* target) : target_(target) {}

 protected:
  int overflow(int c) override {
    if (c == traits_type::eof()) return traits_type::not_eof(c);
    line_.push_back(static_cast<char>(c));
    if (c == '\n') emit();
    return c;
  }
  int sync() override { return target_->pubsync(); }

 private:
  void emit() {
    if (line_.rfind("error", 0) == 0)
      target_->sputn(line_.data(), static_cast<std::streamsize>(line_.size()));
    line_.clear();
  }
  std::streambuf* target_;
  std::string line_;
};

// Discards everything (--quiet for the verbs whose standard output is a report, not data).
class Discard : public std::streambuf {
 protected:
  int overflow(int c) override { return traits_type::not_eof(c); }
};

bool quiet_requested = false;

}  // namespace

void add_quiet_flags(CLI::App& app) {
  for (CLI::App* sub : app.get_subcommands([](CLI::App*) { return true; }))
    sub->add_flag("-q,--quiet", quiet_requested, "Print only errors (no report, warnings or progress)");
}

void apply_quiet(const CLI::App& app) {
  if (!quiet_requested) return;
  set_quiet(true);
  static ErrorsOnly errors_only(std::cerr.rdbuf());
  std::cerr.rdbuf(&errors_only);
  // Standard output stays when it is the verb's data (export's header, check --json, new's
  // scenario, locate's rows); it goes when it is a report.
  const auto chosen = [&app](const char* verb) {
    for (const CLI::App* sub : app.get_subcommands())
      if (sub->get_name() == verb) return sub;
    return static_cast<const CLI::App*>(nullptr);
  };
  const CLI::App* check = chosen("check");
  const CLI::App* make = chosen("new");
  const bool report = chosen("run") || chosen("sweep") || chosen("reproduce") ||
                      (check && check->count("--json") == 0) || (make && make->count("--out") > 0);
  static Discard discard;
  if (report) std::cout.rdbuf(&discard);
}

}  // namespace dcoupling::cli
