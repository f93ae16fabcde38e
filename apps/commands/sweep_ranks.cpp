#include "sweep_ranks.hpp"

#include <chrono>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <exception>
#include <iostream>
#include <stdexcept>
#include <thread>

#include "dcoupling/studies/parallel.hpp"
#include "rank_faults.hpp"

namespace dcoupling::cli {
namespace {

enum Tag : int { kRequest = 1, kReply = 2, kDone = 3, kFail = 4 };

void put_u64(std::string& s, std::uint64_t v) {
  for (int k = 0; k < 8; ++k) s.push_back(static_cast<char>((v >> (8 * k)) & 0xff));
}
std::uint64_t get_u64(const std::string& s, std::size_t at) {
  if (at + 8 > s.size()) throw std::runtime_error("sweep: a truncated message between ranks");
  std::uint64_t v = 0;
  for (int k = 0; k < 8; ++k)
    v |= static_cast<std::uint64_t>(static_cast<unsigned char>(s[at + k])) << (8 * k);
  return v;
}

std::string encode_range(std::optional<TrialRange> range) {
  std::string s;
  put_u64(s, range ? 1 : 0);
  put_u64(s, range ? range->begin : 0);
  put_u64(s, range ? range->end : 0);
  return s;
}
std::optional<TrialRange> decode_range(const std::string& s) {
  if (get_u64(s, 0) == 0) return std::nullopt;
  const TrialRange r{get_u64(s, 8), get_u64(s, 16)};
  if (r.end < r.begin) throw std::runtime_error("sweep: a malformed range between ranks");
  return r;
}

std::string describe(const std::exception_ptr& error) {
  try {
    std::rethrow_exception(error);
  } catch (const std::exception& e) {
    return e.what();
  } catch (...) {
    return "unknown exception";
  }
}

// CPU time of this process (all its threads), for --rank-stats.
double cpu_seconds() { return static_cast<double>(std::clock()) / CLOCKS_PER_SEC; }

}  // namespace

int default_rank_threads(const Cluster& cluster) {
  return std::max(1, hardware_threads() / std::max(1, cluster.local_size()));
}

std::optional<SweepInput> share_sweep_input(Cluster& cluster, const std::function<SweepInput()>& validate) {
  cluster.set_orderly(false);
  std::string payload;
  std::exception_ptr error;
  if (cluster.rank() == 0) {
    try {
      const SweepInput input = validate();
      payload = "1";
      put_u64(payload, input.scenario_text.size());
      payload += input.scenario_text;
      for (bool d : input.done) payload.push_back(d ? '1' : '0');
    } catch (...) {
      error = std::current_exception();
      payload = "0";
    }
  }
  payload = cluster.broadcast(payload);
  cluster.set_orderly(true);
  if (error) std::rethrow_exception(error);
  if (payload.empty() || payload[0] != '1') return std::nullopt;
  SweepInput input;
  const std::uint64_t length = get_u64(payload, 1);
  if (9 + length > payload.size()) throw std::runtime_error("sweep: a truncated input from rank 0");
  input.scenario_text = payload.substr(9, length);
  for (std::size_t k = 9 + length; k < payload.size(); ++k) input.done.push_back(payload[k] == '1');
  return input;
}

namespace {

// A worker rank: every range comes from rank 0, and goes back with its outcomes. A failure
// is sent to rank 0, which reports it (and exits non-zero) for the whole job.
void run_worker_rank(Cluster& cluster, const SweepLayout& layout, std::uint64_t seed,
                     const TrialFunction& trial, int threads) {
  const int rank = cluster.rank();
  std::exception_ptr error;
  std::size_t ran = 0;
  try {
    run_range_workers(layout, seed, trial, threads,
                      [&](std::optional<TrialRange> finished, std::span<const TrialOutcome> outcomes) {
                        if (finished) {
                          after_worker_range(rank);
                          ran += finished->size();
                        }
                        std::string request = encode_range(finished);
                        request.append(reinterpret_cast<const char*>(outcomes.data()), outcomes.size());
                        cluster.send(0, kRequest, request);
                        const ClusterMessage reply = cluster.receive(0);
                        if (reply.tag != kReply)
                          throw std::runtime_error("sweep: unexpected message from rank 0");
                        return decode_range(reply.bytes);
                      });
  } catch (...) {
    error = std::current_exception();
  }
  if (error)
    cluster.send(0, kFail, describe(error));
  else
    cluster.send(0, kDone, std::to_string(ran) + " " + std::to_string(cpu_seconds()));
}

// Rank 0's serving thread: answers the other ranks' requests from the scheduler until each
// has said it is done or failed. Returns the first failure ("rank R failed: ..."), or empty;
// each rank's "trials cpu_seconds" goes into stats.
std::string serve_worker_ranks(Cluster& cluster, SweepScheduler& scheduler, std::vector<std::string>& stats) {
  std::string remote_error;
  int remaining = cluster.size() - 1;
  // Polling backs off from 50 us to 1 ms while no message comes: a worker asks again only
  // when it has run a whole range, and a tight poll would take a share of the cores the
  // trials need (at 1 rank it made the sweep 1.6x slower than without mpirun).
  constexpr std::chrono::microseconds kFirstPoll{50}, kLongestPoll{1000};
  std::chrono::microseconds poll = kFirstPoll;
  while (remaining > 0) {
    auto message = cluster.try_receive();
    if (!message) {
      std::this_thread::sleep_for(poll);
      poll = std::min(poll * 2, kLongestPoll);
      continue;
    }
    poll = kFirstPoll;
    switch (message->tag) {
      case kRequest: {
        if (const auto finished = decode_range(message->bytes)) {
          const std::string& b = message->bytes;
          const auto* data = reinterpret_cast<const TrialOutcome*>(b.data() + 24);
          scheduler.record(*finished, std::span<const TrialOutcome>(data, b.size() - 24));
        }
        cluster.send(message->source, kReply, encode_range(scheduler.next()));
        break;
      }
      case kDone:
        --remaining;
        stats[static_cast<std::size_t>(message->source)] = message->bytes;
        break;
      case kFail:
        --remaining;
        if (remote_error.empty())
          remote_error = "rank " + std::to_string(message->source) + " failed: " + message->bytes;
        scheduler.stop();
        break;
      default: throw std::runtime_error("sweep: unexpected message tag " + std::to_string(message->tag));
    }
  }
  return remote_error;
}

}  // namespace

std::optional<std::vector<SweepCell>> run_sweep_on_ranks(
    Cluster& cluster, const SweepLayout& layout, std::uint64_t seed, const TrialFunction& trial, int threads,
    const std::function<void(std::size_t, const SweepCell&)>& on_cell_done,
    const std::function<void(std::size_t, std::size_t)>& progress, bool rank_stats) {
  threads = std::max(1, threads);
  if (threads > 1 && !cluster.serialized_threads())
    throw std::runtime_error("sweep: this MPI library allows calls from one thread only; use --threads 1");
  cluster.set_orderly(false);

  if (cluster.rank() != 0) {
    run_worker_rank(cluster, layout, seed, trial, threads);
    cluster.set_orderly(true);
    return std::nullopt;
  }

  // Rank 0: its own threads take ranges straight from the scheduler; this thread serves the
  // other ranks (MPI is called from this thread only).
  SweepScheduler scheduler(layout, cluster.size() * threads, on_cell_done, progress);
  std::exception_ptr local_error;
  std::size_t local_trials = 0;  // under run_range_workers' exchange lock
  std::vector<std::string> stats(static_cast<std::size_t>(cluster.size()));
  std::thread local([&] {
    try {
      run_range_workers(layout, seed, trial, threads,
                        [&](std::optional<TrialRange> finished, std::span<const TrialOutcome> outcomes) {
                          if (finished) {
                            after_worker_range(0);
                            local_trials += finished->size();
                            scheduler.record(*finished, outcomes);
                          }
                          return scheduler.next();
                        });
    } catch (...) {
      local_error = std::current_exception();
      scheduler.stop();
    }
  });
  std::string remote_error;
  try {
    remote_error = serve_worker_ranks(cluster, scheduler, stats);
  } catch (...) {
    scheduler.stop();
    local.join();
    throw;  // not orderly: the job is aborted
  }
  local.join();
  cluster.set_orderly(true);
  stats[0] = std::to_string(local_trials) + " " + std::to_string(cpu_seconds());
  if (rank_stats)
    for (std::size_t r = 0; r < stats.size(); ++r)
      std::cerr << "rank " << r << " trials,cpu_seconds: " << stats[r] << "\n";
  if (local_error) throw std::runtime_error("rank 0 failed: " + describe(local_error));
  if (!remote_error.empty()) throw std::runtime_error(remote_error);
  if (!scheduler.complete()) throw std::runtime_error("sweep: some trials never came back");
  return scheduler.cells();
}

}  // namespace dcoupling::cli
