#include "dcoupling/studies/sweep_schedule.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <algorithm>
#include <atomic>
#include <exception>
#include <stdexcept>
#include <string>
#include <thread>

#include "dcoupling/core/invalid_input.hpp"

namespace dcoupling {

SweepLayout::SweepLayout(std::vector<SweepCell> cells, int trials, const std::vector<bool>& done)
    : cells_(std::move(cells)), trials_(trials) {
  if (trials_ < 1) throw InvalidInput("trials", "at least 1", value_text(trials_));
  if (!done.empty() && done.size() != cells_.size())
    throw InvalidInput("sweep layout", value_text(cells_.size()) + " done flags", value_text(done.size()));
  for (std::size_t c = 0; c < cells_.size(); ++c)
    if (done.empty() || !done[c]) pending_.push_back(c);
}

void run_trial_range(const SweepLayout& layout, std::uint64_t seed, const TrialFunction& trial,
                     TrialRange range, std::span<TrialOutcome> outcomes) {
  if (range.end > layout.tasks() || range.begin > range.end || outcomes.size() != range.size())
    throw InvalidInput("trial range", "a range within the " + value_text(layout.tasks()) + " pending trials",
                       "[" + value_text(range.begin) + ", " + value_text(range.end) + ")");
  for (std::size_t task = range.begin; task < range.end; ++task) {
    const SweepPoint& p = layout.cells()[layout.cell_of(task)].point;
    outcomes[task - range.begin] = encode_trial(trial(p, sweep_trial_seed(seed, p, layout.trial_of(task))));
  }
}

SweepScheduler::SweepScheduler(const SweepLayout& layout, int workers,
                               std::function<void(std::size_t, const SweepCell&)> on_cell_done,
                               std::function<void(std::size_t, std::size_t)> progress)
    : layout_(layout),
      workers_(static_cast<std::size_t>(std::max(1, workers))),
      on_cell_done_(std::move(on_cell_done)),
      progress_(std::move(progress)),
      cells_(layout.cells()),
      missing_(layout.cells().size(), 0) {
  for (std::size_t c : layout.pending_cells()) {
    SweepCell& cell = cells_[c];
    cell.trials = layout.trials();
    cell.converged = cell.diverged = cell.undecided = 0;
    cell.safety_trials = cell.deadlock_trials = cell.collision_trials = 0;
    missing_[c] = layout.trials();
  }
}

std::optional<TrialRange> SweepScheduler::next() {
  std::lock_guard lock(mutex_);
  const std::size_t total = layout_.tasks();
  if (stopped_ || next_ >= total) return std::nullopt;
  // Guided self-scheduling: an eighth of each worker's share of what is left, at most one
  // grid point's trials (one slow point then never holds a worker for long), at least one.
  const std::size_t left = total - next_;
  const std::size_t size = std::clamp<std::size_t>((left + 8 * workers_ - 1) / (8 * workers_), 1,
                                                   static_cast<std::size_t>(layout_.trials()));
  const TrialRange range{next_, next_ + std::min(size, left)};
  next_ = range.end;
  return range;
}

void SweepScheduler::record(TrialRange range, std::span<const TrialOutcome> outcomes) {
  std::lock_guard lock(mutex_);
  if (range.end > layout_.tasks() || range.begin > range.end || outcomes.size() != range.size())
    throw InvalidInput("trial range", "a range within the " + value_text(layout_.tasks()) + " pending trials",
                       "[" + value_text(range.begin) + ", " + value_text(range.end) + ") with " +
                           value_text(outcomes.size()) + " outcomes");
  for (std::size_t task = range.begin; task < range.end; ++task) {
    const std::size_t c = layout_.cell_of(task);
    SweepCell& cell = cells_[c];
    TrialResult result;
    try {
      result = decode_trial(outcomes[task - range.begin]);
    } catch (const InvalidInput&) {
      throw InvalidInput("trial outcome", {task}, "converged, diverged or max_time (and the safety bits)",
                         value_text(outcomes[task - range.begin]));
    }
    count_trial(cell, result);
    if (--missing_[c] == 0 && on_cell_done_) on_cell_done_(c, cell);
  }
  recorded_ += range.size();
  if (progress_) progress_(recorded_, layout_.tasks());
}

void SweepScheduler::stop() {
  std::lock_guard lock(mutex_);
  stopped_ = true;
}

bool SweepScheduler::complete() const {
  std::lock_guard lock(mutex_);
  return recorded_ == layout_.tasks();
}

std::vector<SweepCell> SweepScheduler::cells() const {
  std::lock_guard lock(mutex_);
  return cells_;
}

void run_range_workers(const SweepLayout& layout, std::uint64_t seed, const TrialFunction& trial, int threads,
                       const RangeExchange& exchange) {
  threads = std::max(1, threads);
  std::mutex exchange_mutex;
  std::atomic<bool> failed{false};
  std::exception_ptr error;
  auto worker = [&] {
    std::optional<TrialRange> finished;
    std::vector<TrialOutcome> outcomes;
    try {
      for (;;) {
        std::optional<TrialRange> range;
        {
          std::lock_guard lock(exchange_mutex);
          if (failed.load()) return;
          range = exchange(finished, outcomes);
        }
        if (!range) return;
        outcomes.assign(range->size(), 0);
        run_trial_range(layout, seed, trial, *range, outcomes);
        finished = range;
      }
    } catch (...) {
      std::lock_guard lock(exchange_mutex);
      if (!error) error = std::current_exception();
      failed = true;
    }
  };
  std::vector<std::thread> pool;
  pool.reserve(static_cast<std::size_t>(threads - 1));
  try {
    for (int t = 1; t < threads; ++t) pool.emplace_back(worker);
  } catch (...) {
    failed = true;
    for (auto& t : pool) t.join();
    throw;
  }
  worker();
  for (auto& t : pool) t.join();
  if (error) std::rethrow_exception(error);
}

std::vector<SweepCell> run_scheduled_sweep(
    const SweepSpec& spec, std::vector<SweepCell> cells, const std::vector<bool>& done,
    const TrialFunction& trial, const std::function<void(std::size_t, const SweepCell&)>& on_cell_done,
    const std::function<void(std::size_t, std::size_t)>& progress) {
  const SweepLayout layout(std::move(cells), spec.trials, done);
  SweepScheduler scheduler(layout, spec.threads, on_cell_done, progress);
  run_range_workers(layout, spec.seed, trial, spec.threads,
                    [&](std::optional<TrialRange> finished, std::span<const TrialOutcome> outcomes) {
                      if (finished) scheduler.record(*finished, outcomes);
                      return scheduler.next();
                    });
  return scheduler.cells();
}

}  // namespace dcoupling
