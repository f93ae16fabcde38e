#pragma once
// A sweep spread over the ranks of an MPI job (through the Cluster interface; no MPI here).
// Rank 0 validates the input, hands out ranges of trials on demand (and runs its own share
// on its threads), records finished grid points, and alone writes outputs; the other ranks
// only run the trials they are handed.
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "../mpi/cluster.hpp"
#include "dcoupling/studies/sweep_schedule.hpp"

namespace dcoupling::cli {

/// What every rank needs besides the command line: the scenario file's bytes as rank 0 read
/// them, and the grid points a checkpoint already holds (from rank 0).
struct SweepInput {
  std::string scenario_text;
  std::vector<bool> done;
};

/// Rank 0 calls `validate` (bad input throws: rank 0 alone reports it, then rethrows) and
/// shares the result; every rank gets it, the other ranks nullopt when rank 0 failed.
std::optional<SweepInput> share_sweep_input(Cluster& cluster, const std::function<SweepInput()>& validate);

/// Runs the pending trials of `layout` on every rank, `threads` threads each. Rank 0 returns
/// the cells (calling on_cell_done / progress as points finish); the others return nullopt.
/// A rank's failure (exception) ends the run on every rank; rank 0 then throws one error
/// naming the rank. A rank killed by a signal is the launcher's to report (it ends the job).
/// rank_stats (`sweep --rank-stats`): rank 0 prints each rank's trials and CPU seconds to
/// standard error at the end (the split of the work, whatever the machine's load).
std::optional<std::vector<SweepCell>> run_sweep_on_ranks(
    Cluster& cluster, const SweepLayout& layout, std::uint64_t seed, const TrialFunction& trial, int threads,
    const std::function<void(std::size_t, const SweepCell&)>& on_cell_done,
    const std::function<void(std::size_t, std::size_t)>& progress, bool rank_stats = false);

/// Threads per rank when --threads is not given: the node's cores shared among its ranks.
int default_rank_threads(const Cluster& cluster);

}  // namespace dcoupling::cli
