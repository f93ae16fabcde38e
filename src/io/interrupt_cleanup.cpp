// The interrupt cleanup (dcoupling/io/detail/interrupt_cleanup.hpp): a signal handler that
// only writes a byte to a pipe, and a thread that then rolls back every open OutputFolder,
// kills registered children and removes registered temporary files.
#include <fcntl.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <atomic>
#include <cerrno>
#include <cstring>
#include <shared_mutex>
#include <thread>
#include <vector>

#include "dcoupling/io/detail/interrupt_cleanup.hpp"
#include "dcoupling/io/output_files.hpp"
#include "output_internals.hpp"

namespace dcoupling::io {
namespace fs = std::filesystem;

// Never destroyed: the cleanup thread may use them while static objects are torn down.
std::shared_mutex& registry_mutex() {
  static auto* m = new std::shared_mutex;
  return *m;
}
std::vector<OutputFolder*>& open_folders() {
  static auto* folders = new std::vector<OutputFolder*>;
  return *folders;
}

namespace {

// Fixed slots of C strings, claimed with an atomic flag (also read by the cleanup thread).
constexpr std::size_t kSlots = 256, kPathBytes = 4096;
struct Slot {
  std::atomic<bool> used{false};
  std::atomic<bool> ready{false};
  char path[kPathBytes]{};
};
// constinit: all zero in .bss, so the 1 MiB table costs no start-up time (a dynamic
// initialiser would touch its 256 pages on every start of every verb).
constinit std::array<Slot, kSlots> slots{};

// Children writing into staged files (gnuplot) are stopped first, so none recreates one.
constexpr std::size_t kChildren = 64;
std::array<std::atomic<pid_t>, kChildren> children{};

int signal_pipe[2] = {-1, -1};
std::atomic<int> caught{0};

extern "C" void on_signal(int signal_number) {
  const int saved = errno;  // a SIGPIPE interrupts a write whose EPIPE the writer still reads
  int expected = 0;
  caught.compare_exchange_strong(expected, signal_number);
  const unsigned char byte = static_cast<unsigned char>(signal_number);
  if (signal_pipe[1] >= 0) (void)!::write(signal_pipe[1], &byte, 1);
  errno = saved;
}

// Runs outside the signal handler (on the cleanup thread or at the end of main), so it may
// take locks and use std::filesystem. Never returns.
[[noreturn]] void clean_up_and_exit(int signal_number) {
  registry_mutex().lock();  // waits for a commit in progress to end; never released
  for (auto& c : children) {
    const pid_t pid = c.load();
    if (pid > 0) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, nullptr, 0);
    }
  }
  for (OutputFolder* folder : open_folders()) folder->rollback_locked();
  for (auto& s : slots)
    if (s.ready.load()) ::unlink(s.path);
  ::_exit(128 + signal_number);
}

void cleanup_thread() {
  unsigned char byte = 0;
  while (::read(signal_pipe[0], &byte, 1) < 0 && errno == EINTR) {
  }
  clean_up_and_exit(caught.load() ? caught.load() : byte);
}

}  // namespace

void install_interrupt_cleanup() {
  if (::pipe2(signal_pipe, O_CLOEXEC) != 0) return;
  std::thread(cleanup_thread).detach();
  struct sigaction action {};
  action.sa_handler = on_signal;
  action.sa_flags = SA_RESTART;  // the interrupted thread goes on until the cleanup exits
  sigemptyset(&action.sa_mask);
  for (const int s : {SIGINT, SIGTERM, SIGHUP, SIGPIPE}) ::sigaction(s, &action, nullptr);
}

int caught_signal() { return caught.load(); }

int finish_process(int code) {
  if (const int s = caught.load()) clean_up_and_exit(s);
  return code;
}

int register_temporary(const fs::path& path) {
  const std::string text = fs::absolute(path).string();
  if (text.size() >= kPathBytes) return -1;
  for (std::size_t i = 0; i < kSlots; ++i) {
    bool expected = false;
    if (!slots[i].used.compare_exchange_strong(expected, true)) continue;
    std::memcpy(slots[i].path, text.c_str(), text.size() + 1);
    slots[i].ready.store(true);
    return static_cast<int>(i);
  }
  return -1;
}

void unregister_temporary(int slot) {
  if (slot < 0 || slot >= static_cast<int>(kSlots)) return;
  slots[static_cast<std::size_t>(slot)].ready.store(false);
  slots[static_cast<std::size_t>(slot)].used.store(false);
}

int register_child(pid_t pid) {
  for (std::size_t i = 0; i < kChildren; ++i) {
    pid_t expected = 0;
    if (children[i].compare_exchange_strong(expected, pid)) return static_cast<int>(i);
  }
  return -1;
}

void unregister_child(int slot) {
  if (slot >= 0 && slot < static_cast<int>(kChildren)) children[static_cast<std::size_t>(slot)].store(0);
}

StagingGuard::StagingGuard() { registry_mutex().lock_shared(); }
StagingGuard::~StagingGuard() { registry_mutex().unlock_shared(); }

}  // namespace dcoupling::io
