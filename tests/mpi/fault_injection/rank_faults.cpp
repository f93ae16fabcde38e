// rank_faults.hpp for the MPI tests' build of the program (dcoupling_fault_injection, never
// installed): DCOUPLING_TEST_FAULT=throw@R or kill@R makes rank R fail after its first
// finished range, with an exception or SIGKILL. Rank 0 then waits 10 ms after each range of
// its own, so a worker rank that starts late (a loaded machine) still gets a range to fail
// on instead of finding the sweep done.
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <stdexcept>
#include <string>
#include <thread>

#include "rank_faults.hpp"

namespace dcoupling::cli {

void after_worker_range(int rank) {
  static const char* spec = std::getenv("DCOUPLING_TEST_FAULT");
  if (!spec) return;
  const std::string s = spec;
  const std::size_t at = s.find('@');
  if (at == std::string::npos) return;
  const int failing = std::atoi(s.c_str() + at + 1);
  if (rank == 0 && failing != 0) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  if (failing != rank) return;
  if (s.compare(0, at, "kill") == 0) std::raise(SIGKILL);
  if (s.compare(0, at, "throw") == 0) throw std::runtime_error("injected fault (DCOUPLING_TEST_FAULT)");
}

}  // namespace dcoupling::cli
