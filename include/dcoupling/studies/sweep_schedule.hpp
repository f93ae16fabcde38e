#pragma once
/// Chunked, resumable execution of a region-of-attraction sweep. The trials of the grid
/// points still to run are numbered 0 .. tasks()-1 (point by point, trial by trial); a
/// scheduler hands out ranges of them on demand (guided self-scheduling: large ranges first,
/// single trials at the end), so workers that draw slow trials simply ask less often.
/// Trial t at grid point (i, j) is still seeded by (seed, i, j, t) alone, and the counts are
/// sums, so the result is the same whoever ran which range, in whatever order.
/// No threads of its own besides run_range_workers, no files, no transport: the
/// command line (or an MPI driver) supplies those.
#include <cstddef>
#include <cstdint>
#include <functional>
#include <mutex>
#include <optional>
#include <span>
#include <vector>

#include "dcoupling/studies/sweep.hpp"

namespace dcoupling {

/// Half-open range [begin, end) of pending-trial numbers.
struct TrialRange {
  std::size_t begin = 0, end = 0;
  std::size_t size() const { return end - begin; }
};

/// Outcome of one trial as a byte (RunStatus's values), the unit ranks exchange.
using TrialOutcome = std::uint8_t;

/// Which grid points still need trials, and the numbering of those trials.
class SweepLayout {
 public:
  /// `done[c]` true: cell c is already counted (a checkpoint) and gets no trials.
  SweepLayout(std::vector<SweepCell> cells, int trials, const std::vector<bool>& done);

  std::size_t tasks() const { return pending_.size() * static_cast<std::size_t>(trials_); }
  const std::vector<std::size_t>& pending_cells() const { return pending_; }
  const std::vector<SweepCell>& cells() const { return cells_; }
  int trials() const { return trials_; }
  /// Grid cell and trial number of pending trial `task`.
  std::size_t cell_of(std::size_t task) const { return pending_[task / static_cast<std::size_t>(trials_)]; }
  std::uint64_t trial_of(std::size_t task) const { return task % static_cast<std::size_t>(trials_); }

 private:
  std::vector<SweepCell> cells_;
  int trials_;
  std::vector<std::size_t> pending_;
};

/// Runs the trials of `range` on the calling thread; outcomes[k] is trial range.begin + k.
void run_trial_range(const SweepLayout& layout, std::uint64_t seed, const TrialFunction& trial,
                     TrialRange range, std::span<TrialOutcome> outcomes);

/// Hands out ranges and sums their outcomes into the cells. Thread-safe.
class SweepScheduler {
 public:
  /// `workers`: how many ask at once (all ranks' threads); sizes the ranges.
  /// `on_cell_done(index, cell)` runs (under the scheduler's lock) when a pending cell has all its trials.
  SweepScheduler(const SweepLayout& layout, int workers,
                 std::function<void(std::size_t cell, const SweepCell&)> on_cell_done = {},
                 std::function<void(std::size_t done, std::size_t total)> progress = {});

  /// The next range (nullopt: everything handed out, or stopped).
  std::optional<TrialRange> next();
  /// Adds the outcomes of a range handed out by next().
  void record(TrialRange range, std::span<const TrialOutcome> outcomes);
  /// Hands out nothing more (a worker failed).
  void stop();
  /// Every trial recorded.
  bool complete() const;
  /// The cells: done ones as given to the layout, pending ones with the recorded counts.
  std::vector<SweepCell> cells() const;

 private:
  const SweepLayout& layout_;
  std::size_t workers_;
  std::function<void(std::size_t cell, const SweepCell&)> on_cell_done_;
  std::function<void(std::size_t, std::size_t)> progress_;
  mutable std::mutex mutex_;
  std::size_t next_ = 0, recorded_ = 0;
  bool stopped_ = false;
  std::vector<SweepCell> cells_;
  std::vector<int> missing_;  ///< per cell: trials not yet recorded
};

/// Worker protocol: hand back the range just finished (with its outcomes; empty at the start)
/// and get the next one (nullopt: stop). `threads` workers call it, one call at a time.
using RangeExchange = std::function<std::optional<TrialRange>(std::optional<TrialRange> finished,
                                                              std::span<const TrialOutcome> outcomes)>;

/// Runs `threads` workers (the calling thread is one of them) that loop exchange -> run
/// until exchange says stop. A trial's exception stops every worker at its next exchange
/// (its range is not handed back) and is rethrown here.
void run_range_workers(const SweepLayout& layout, std::uint64_t seed, const TrialFunction& trial, int threads,
                       const RangeExchange& exchange);

/// Single process: the whole sweep through a scheduler on `spec.threads` threads (same
/// counts as run_sweep). `done_cells` (by grid index) are taken as they are.
std::vector<SweepCell> run_scheduled_sweep(
    const SweepSpec& spec, std::vector<SweepCell> cells, const std::vector<bool>& done,
    const TrialFunction& trial,
    const std::function<void(std::size_t cell, const SweepCell&)>& on_cell_done = {},
    const std::function<void(std::size_t, std::size_t)>& progress = {});

}  // namespace dcoupling
