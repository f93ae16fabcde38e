// The --quiet flag every verb takes: only errors on standard error, and standard output
// dropped when the verb prints a report there (the verb table's prints_report).
#include <iostream>
#include <streambuf>

#include "command.hpp"
#include "console.hpp"
#include "verbs.hpp"

namespace dcoupling::cli {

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

void add_quiet_flag(CLI::App* verb) {
  verb->add_flag("-q,--quiet", quiet_requested, "Print only errors (no report, warnings or progress)");
}

void apply_quiet(const CLI::App& app) {
  if (!quiet_requested) return;
  set_quiet(true);
  static ErrorsOnly errors_only(std::cerr.rdbuf());
  std::cerr.rdbuf(&errors_only);
  const Verb* verb = chosen_verb(app);
  const bool report = verb && verb->prints_report && verb->prints_report(*app.get_subcommands().front());
  static Discard discard;
  if (report) std::cout.rdbuf(&discard);
}

}  // namespace dcoupling::cli
