// Chunked sweeps: every pending trial handed out exactly once, counts equal to run_sweep's
// whatever the threads, the order ranges come back in, or the points a checkpoint holds.
#include <gtest/gtest.h>

#include <algorithm>
#include <random>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/studies/sweep_schedule.hpp"

using namespace dcoupling;

namespace {

// A cheap deterministic "trial": outcome from the trial seed alone (the oracle is run_sweep).
RunStatus hashed_trial(const SweepPoint& p, std::uint64_t seed) {
  const std::uint64_t h = seed ^ (static_cast<std::uint64_t>(p.rotation_index) * 0x9e3779b97f4a7c15ull);
  switch ((h >> 17) % 3) {
    case 0: return RunStatus::converged;
    case 1: return RunStatus::diverged;
    default: return RunStatus::max_time;
  }
}

SweepSpec spec(int threads) {
  SweepSpec s;
  s.rotations_deg = inclusive_range(-90, 90, 15);  // 13
  s.perturbations = {0.0, 0.5, 1.0};               // x 3
  s.trials = 7;
  s.threads = threads;
  s.seed = 42;
  return s;
}

Verdict predicted(const SweepPoint& p) { return p.rotation_deg > 0 ? Verdict::stable : Verdict::unstable; }

void expect_same(const std::vector<SweepCell>& a, const std::vector<SweepCell>& b) {
  ASSERT_EQ(a.size(), b.size());
  for (std::size_t i = 0; i < a.size(); ++i) {
    EXPECT_EQ(a[i].trials, b[i].trials) << i;
    EXPECT_EQ(a[i].converged, b[i].converged) << i;
    EXPECT_EQ(a[i].diverged, b[i].diverged) << i;
    EXPECT_EQ(a[i].undecided, b[i].undecided) << i;
    EXPECT_EQ(a[i].predicted_stable, b[i].predicted_stable) << i;
    EXPECT_EQ(a[i].point.rotation_index, b[i].point.rotation_index) << i;
    EXPECT_EQ(a[i].point.perturbation_index, b[i].point.perturbation_index) << i;
  }
}

}  // namespace

TEST(SweepSchedule, ScheduledCountsEqualRunSweepForOneAndThreeThreads) {
  const auto oracle = run_sweep(spec(1), hashed_trial, predicted);
  for (int threads : {1, 3}) {
    const SweepSpec s = spec(threads);
    expect_same(run_scheduled_sweep(s, sweep_grid(s, predicted), {}, hashed_trial), oracle);
  }
}

TEST(SweepSchedule, RangesCoverEveryPendingTrialOnceAndNeverSpanMoreThanAPointsTrials) {
  const SweepSpec s = spec(1);
  std::vector<bool> done(39, false);
  done[0] = done[5] = done[38] = true;
  const SweepLayout layout(sweep_grid(s, predicted), s.trials, done);
  ASSERT_EQ(layout.tasks(), 36u * 7u);
  SweepScheduler scheduler(layout, 4);
  std::vector<int> hits(layout.tasks(), 0);
  std::size_t first = 0, last = 0, count = 0;
  while (const auto r = scheduler.next()) {
    ASSERT_GE(r->size(), 1u);
    ASSERT_LE(r->size(), 7u);
    if (count == 0) first = r->size();
    last = r->size();
    ++count;
    for (std::size_t t = r->begin; t < r->end; ++t) ++hits[t];
  }
  for (int h : hits) ASSERT_EQ(h, 1);
  EXPECT_GT(first, last);  // guided: large first, small at the end
  EXPECT_EQ(last, 1u);
  for (std::size_t t = 0; t < layout.tasks(); ++t) ASSERT_FALSE(done[layout.cell_of(t)]);
}

TEST(SweepSchedule, ResultsRecordedInAnyOrderWithCheckpointedCellsGiveTheSameCountsAndReportEachCellOnce) {
  const SweepSpec s = spec(1);
  const auto oracle = run_sweep(s, hashed_trial, predicted);
  std::vector<bool> done(oracle.size(), false);
  std::vector<SweepCell> cells = sweep_grid(s, predicted);
  for (std::size_t c : {1u, 2u, 20u}) done[c] = true, cells[c] = oracle[c];  // as a checkpoint would
  const SweepLayout layout(cells, s.trials, done);
  std::vector<int> reported(cells.size(), 0);
  SweepScheduler scheduler(layout, 2, [&](std::size_t c, const SweepCell& cell) {
    ++reported[c];
    EXPECT_EQ(cell.converged + cell.diverged + cell.undecided, s.trials);
  });
  std::vector<TrialRange> ranges;
  while (const auto r = scheduler.next()) ranges.push_back(*r);
  std::mt19937 shuffle(7);
  std::shuffle(ranges.begin(), ranges.end(), shuffle);
  for (const TrialRange& r : ranges) {
    EXPECT_FALSE(scheduler.complete());
    std::vector<TrialOutcome> out(r.size());
    run_trial_range(layout, s.seed, hashed_trial, r, out);
    scheduler.record(r, out);
  }
  EXPECT_TRUE(scheduler.complete());
  expect_same(scheduler.cells(), oracle);
  for (std::size_t c = 0; c < cells.size(); ++c) EXPECT_EQ(reported[c], done[c] ? 0 : 1) << c;
}

TEST(SweepSchedule, ATrialExceptionStopsTheWorkersAndIsRethrown) {
  const SweepSpec s = spec(3);
  int calls = 0;
  EXPECT_THROW(run_scheduled_sweep(s, sweep_grid(s, predicted), {},
                                   [&](const SweepPoint& p, std::uint64_t seed) {
                                     if (p.rotation_index == 4) throw std::runtime_error("trial failed");
                                     ++calls;
                                     return hashed_trial(p, seed);
                                   }),
               std::runtime_error);
}

TEST(SweepSchedule, StoppedSchedulerHandsOutNothing) {
  const SweepSpec s = spec(1);
  const SweepLayout layout(sweep_grid(s, predicted), s.trials, {});
  SweepScheduler scheduler(layout, 1);
  ASSERT_TRUE(scheduler.next());
  scheduler.stop();
  EXPECT_FALSE(scheduler.next());
  EXPECT_FALSE(scheduler.complete());
}

TEST(SweepSchedule, TrialOutcomeBytesCarryTheSafetyRecordAndRoundTrip) {
  // The byte ranks exchange: the status, then whether a safety record was kept, some agent
  // deadlocked, some pair collided.
  for (const RunStatus status : {RunStatus::converged, RunStatus::max_time, RunStatus::diverged})
    for (int flags = 0; flags < 8; ++flags) {
      TrialResult r(status);
      r.safety = flags & 1;
      r.deadlocked = r.safety && (flags & 2);
      r.collided = r.safety && (flags & 4);
      const TrialResult back = decode_trial(encode_trial(r));
      EXPECT_EQ(back.status, status);
      EXPECT_EQ(back.safety, r.safety);
      EXPECT_EQ(back.deadlocked, r.deadlocked);
      EXPECT_EQ(back.collided, r.collided);
    }
  EXPECT_EQ(encode_trial(TrialResult(RunStatus::diverged)), static_cast<std::uint8_t>(RunStatus::diverged));
  for (const int bad : {3, 8, 16, 32, 255})
    EXPECT_THROW(decode_trial(static_cast<std::uint8_t>(bad)), InvalidInput) << bad;
  SweepCell cell;
  TrialResult a(RunStatus::max_time), b(RunStatus::converged);
  a.safety = b.safety = true;
  a.deadlocked = true;
  b.collided = true;
  count_trial(cell, a);
  count_trial(cell, b);
  count_trial(cell, a);
  EXPECT_EQ(cell.undecided, 2);
  EXPECT_EQ(cell.converged, 1);
  EXPECT_EQ(cell.safety_trials, 3);
  EXPECT_EQ(cell.deadlock_trials, 2);
  EXPECT_EQ(cell.collision_trials, 1);
  EXPECT_DOUBLE_EQ(cell.deadlock_rate(), 2.0 / 3.0);
  EXPECT_DOUBLE_EQ(cell.collision_rate(), 1.0 / 3.0);
}
