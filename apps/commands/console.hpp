#pragma once
// What the verbs print besides their data: --quiet, and the progress line on a terminal.
#include <chrono>
#include <cstddef>
#include <functional>
#include <ostream>
#include <string>

namespace dcoupling::cli {

/// --quiet: only errors. Set once by main before the chosen verb runs.
bool quiet();
void set_quiet(bool quiet);

/// One self-redrawing line on stderr: "label [####....] done/total, 12 s left". Drawn only
/// when stderr is a terminal and --quiet is off (never in a pipe or a CI log), and only once
/// the job looks like taking longer than `show_after_seconds` in all (0: from the start).
class ProgressLine {
 public:
  explicit ProgressLine(std::string label, double show_after_seconds = 0);
  ~ProgressLine();
  ProgressLine(const ProgressLine&) = delete;
  ProgressLine& operator=(const ProgressLine&) = delete;

  bool enabled() const { return enabled_; }
  void update(std::size_t done, std::size_t total);
  /// Erases the line (before other output), and puts it back.
  void clear();
  void redraw();

 private:
  void draw();

  std::string label_;
  double show_after_;
  bool enabled_ = false, shown_ = false, drawn_ = false;
  std::size_t done_ = 0, total_ = 0;
  std::chrono::steady_clock::time_point start_, last_draw_;
};

/// The callback form used by `sweep` (drawn from the start) and `run`/`reproduce`.
std::function<void(std::size_t, std::size_t)> terminal_progress(const char* label);

/// The scenario's name for default output folders: the file's stem, "stdin" for "-".
std::string scenario_stem(const std::string& path);

/// "12 s", "3 min 05 s": for the time left.
std::string format_seconds(double seconds);

/// A stream that writes to `target` and clears `line` before each line of text, so log lines
/// scroll above the progress line instead of running into it.
class AboveProgress {
 public:
  AboveProgress(std::ostream& target, ProgressLine& line);
  ~AboveProgress();
  std::ostream& stream() { return stream_; }

 private:
  class Buffer : public std::streambuf {
   public:
    Buffer(std::streambuf* target, ProgressLine& line) : target_(target), line_(line) {}

   protected:
    int overflow(int c) override;
    int sync() override;

   private:
    std::streambuf* target_;
    ProgressLine& line_;
    bool at_line_start_ = true;
  };
  Buffer buffer_;
  std::ostream stream_;
};

}  // namespace dcoupling::cli
