#pragma once
/// `dcoupling live` without its transports: bytes of range lines in (any chunking: a pipe's
/// reads, a UDP datagram of one or more lines), command lines out through a CommandSink,
/// with the fault policy and the counters. Times are the caller's monotonic clock (seconds),
/// so tests drive the watchdog and the period without sleeping.
///
/// Epochs are per agent: a line of an epoch at or below the agent's last completed one is
/// late (dropped and counted once per epoch); see range_lines.hpp for when one completes.
///  - Without a period: one command per completed epoch, written at once.
///  - With control.period T: a completed epoch only updates the estimate (held as the last
///    one); tick() writes every agent's command at k T after the first epoch, the command
///    computed at (k - d) T with the scenario's delay d (zero before it exists), as the
///    simulator's sampled loop applies it (control/sampled_control.hpp).
///  - Watchdog: an agent with no range for `watchdog` seconds gets one zero command, status
///    stale (again only after ranges came back and stopped again).
///  - stop(): a zero command for every agent, status stopped.
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "dcoupling/io/input_error.hpp"
#include "dcoupling/runtime/live_controller.hpp"
#include "dcoupling/runtime/range_lines.hpp"

namespace dcoupling::runtime {

class CommandSink {
 public:
  virtual ~CommandSink() = default;
  /// One or more whole lines; must write them out at once (flushed).
  virtual void write(std::string_view lines) = 0;
};

/// Receives every command as the record it is (DDS topics, a log), beside the text line.
class CommandObserver {
 public:
  virtual ~CommandObserver() = default;
  virtual void on_command(const LiveCommand& command) = 0;
};

struct LiveCounters {
  std::uint64_t lines = 0, ranges = 0, epochs = 0, commands = 0;
  std::uint64_t malformed = 0;
  std::uint64_t late_epochs = 0, late_lines = 0;  ///< dropped: at or below the agent's last epoch
  std::uint64_t duplicate_ranges = 0;             ///< an anchor twice in one epoch (the first kept)
  std::uint64_t foreign_lines = 0;                ///< tags no agent has
  std::uint64_t held = 0, stale = 0, stopped = 0;
  /// "lines 10, ranges 9, ..." for the exit report.
  std::string describe() const;
};

struct LiveSessionOptions {
  std::string source = "<stdin>";  ///< the input's name in messages
  bool strict = false;             ///< a malformed line throws io::InputError (exit 2)
  double watchdog = 0.0;           ///< seconds; 0: off
  bool period = false;             ///< commands at control.period (the scenario's, with its delay)
  std::size_t max_reports = 20;    ///< malformed lines reported on stderr (the rest counted)
};

class LiveSession {
 public:
  using Report = std::function<void(const std::string&)>;
  /// `controller`, `sink` outlive the session. Throws InvalidInput for period without a
  /// control.period in the scenario.
  LiveSession(LiveController& controller, RangeLineParser parser, CommandSink& sink,
              LiveSessionOptions options, Report report);

  /// Bytes read at monotonic time `now`; a line may span calls. Never allocates once warm
  /// (the partial line's buffer grows to the longest line).
  void feed(std::string_view bytes, double now);
  /// The end of the input: the partial line and every open epoch complete.
  void finish(double now);
  /// The watchdog and the period's commands due at `now`.
  void tick(double now);
  /// The next time tick() has something to do (infinity when nothing is due).
  double next_deadline() const;
  /// Zero commands, status stopped, for every agent.
  void stop(double now);
  /// `observer` (outliving the session) gets each command after its line is written.
  void add_observer(CommandObserver& observer) { observers_.push_back(&observer); }

  const LiveCounters& counters() const { return counters_; }
  const LiveController& controller() const { return controller_; }

 private:
  struct Agent {
    bool open = false;       ///< an epoch is being assembled
    std::int64_t epoch = 0;  ///< the open one
    bool completed_any = false;
    std::int64_t completed = 0;  ///< the last completed epoch
    std::int64_t late_epoch = 0;
    bool late_any = false;
    double t = 0.0;              ///< the open epoch's t (its first line)
    std::vector<double> ranges;  ///< p, NaN where none
    int arrived = 0;
    double last_t = 0.0;      ///< data time of its last epoch
    double last_range = 0.0;  ///< monotonic time of its last range
    bool seen = false;
    bool stale = false;
    // Period mode: commands computed at samples, a ring of d + 1 (sampled_control.hpp).
    Eigen::MatrixXd issued;
  };

  void line(std::string_view text, double now);
  void complete(int agent, double now);
  void emit(const LiveCommand& command);

  LiveController& controller_;
  RangeLineParser parser_;
  CommandSink& sink_;
  LiveSessionOptions options_;
  Report report_;
  std::vector<Agent> agents_;
  std::vector<CommandObserver*> observers_;
  std::string partial_, out_;
  std::uint64_t line_number_ = 0;
  LiveCounters counters_;
  // Period mode.
  double period_ = 0.0;
  int delay_ = 0;
  bool clock_started_ = false;
  double clock_start_ = 0.0;
  std::int64_t sample_ = 0;  ///< the next sample index
  LiveCommand period_command_;
};

}  // namespace dcoupling::runtime
