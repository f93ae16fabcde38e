#include "dcoupling/io/output_files.hpp"

#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cstring>
#include <stdexcept>
#include <system_error>

namespace dcoupling::io {
namespace fs = std::filesystem;

namespace {

// The handler may only read plain memory: fixed slots of C strings, claimed with an atomic flag.
constexpr std::size_t kSlots = 256, kPathBytes = 4096;
struct Slot {
  std::atomic<bool> used{false};
  std::atomic<bool> ready{false};
  char path[kPathBytes];
};
std::array<Slot, kSlots> slots;

// Children writing into staged files (gnuplot) are stopped first, so none recreates one.
constexpr std::size_t kChildren = 64;
std::array<std::atomic<pid_t>, kChildren> children{};

extern "C" void remove_temporaries_and_exit(int signal_number) {
  for (auto& c : children) {
    const pid_t pid = c.load();
    if (pid > 0) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, nullptr, 0);
    }
  }
  for (auto& s : slots)
    if (s.ready.load()) ::unlink(s.path);
  ::_exit(128 + signal_number);
}

fs::path temporary_name(const fs::path& directory, const std::string& name) {
  return directory / ("." + name + ".partial-" + std::to_string(::getpid()));
}

}  // namespace

void install_interrupt_cleanup() {
  struct sigaction action {};
  action.sa_handler = remove_temporaries_and_exit;
  sigemptyset(&action.sa_mask);
  ::sigaction(SIGINT, &action, nullptr);
  ::sigaction(SIGTERM, &action, nullptr);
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

void unregister_temporary(int slot) {
  if (slot < 0 || slot >= static_cast<int>(kSlots)) return;
  slots[static_cast<std::size_t>(slot)].ready.store(false);
  slots[static_cast<std::size_t>(slot)].used.store(false);
}

StagedOutput::StagedOutput(fs::path directory) : directory_(std::move(directory)) {
  std::error_code ec;
  if (directory_.empty()) directory_ = ".";
  fs::create_directories(directory_, ec);
  if (ec || !fs::is_directory(directory_))
    throw std::runtime_error(directory_.string() + ": cannot create the output folder" +
                             (ec ? " (" + ec.message() + ")" : std::string()));
}

StagedOutput::~StagedOutput() {
  if (committed_) return;
  for (auto& e : entries_) {
    e.stream.close();
    std::error_code ec;
    fs::remove(e.temporary, ec);
    unregister_temporary(e.slot);
  }
}

fs::path StagedOutput::temporary_path(const std::string& name) const {
  return temporary_name(directory_, name);
}

bool StagedOutput::staged(const std::string& name) const {
  return std::any_of(entries_.begin(), entries_.end(), [&](const Entry& e) { return e.name == name; });
}

std::ofstream& StagedOutput::open(const std::string& name) {
  Entry entry{name, temporary_name(directory_, name), {}, -1};
  entry.slot = register_temporary(entry.temporary);
  entry.stream.open(entry.temporary, std::ios::binary | std::ios::trunc);
  if (!entry.stream) {
    unregister_temporary(entry.slot);
    throw std::runtime_error(entry.temporary.string() + ": cannot open for writing");
  }
  entries_.push_back(std::move(entry));
  return entries_.back().stream;
}

void StagedOutput::adopt(const std::string& name, const fs::path& temporary) {
  Entry entry{name, temporary, {}, register_temporary(temporary)};
  entries_.push_back(std::move(entry));
}

void StagedOutput::write(const std::string& name, const std::string& content) { open(name) << content; }

void StagedOutput::commit() {
  for (auto& e : entries_) {
    if (!e.stream.is_open()) continue;  // adopted
    e.stream.flush();
    if (!e.stream) throw std::runtime_error((directory_ / e.name).string() + ": write failed");
    e.stream.close();
    if (!e.stream) throw std::runtime_error((directory_ / e.name).string() + ": write failed");
  }
  for (const auto& stale : stale_candidates_) {
    if (staged(stale)) continue;
    std::error_code ec;
    fs::remove(directory_ / stale, ec);
  }
  for (auto& e : entries_) {
    std::error_code ec;
    fs::rename(e.temporary, directory_ / e.name, ec);
    if (ec)
      throw std::runtime_error((directory_ / e.name).string() + ": cannot rename into place (" +
                               ec.message() + ")");
    unregister_temporary(e.slot);
  }
  committed_ = true;
}

void write_file_atomically(const fs::path& path, const std::string& content) {
  StagedOutput out(path.has_parent_path() ? path.parent_path() : fs::path("."));
  out.write(path.filename().string(), content);
  out.commit();
}

}  // namespace dcoupling::io
