// OutputFolder (a verb's folder as a transaction: lock, staging, manifest, commit) and
// StagedOutput (a group of files replaced together); dcoupling/io/output_files.hpp.
#include "dcoupling/io/output_files.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <fcntl.h>
#include <sys/file.h>
#include <sys/stat.h>
#include <sys/statvfs.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <iostream>
#include <shared_mutex>
#include <sstream>
#include <thread>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/io/detail/interrupt_cleanup.hpp"
#include "output_internals.hpp"

namespace dcoupling::io {
namespace fs = std::filesystem;

namespace {

std::runtime_error cannot_write_in(const fs::path& folder, int error) {
  return std::runtime_error(folder.string() + ": cannot write in this folder (" + reason(error) + ")");
}

// Why a stream failed, when errno says so (a full disk is the case worth naming).
std::string stream_failure() {
  return errno == ENOSPC || errno == EDQUOT ? " (" + reason(errno) + ")" : std::string();
}

fs::path normal_absolute(const fs::path& p) {
  fs::path a = fs::absolute(p).lexically_normal();
  if (!a.has_filename() && a.has_parent_path() && a != a.root_path()) a = a.parent_path();
  return a;
}

// ---------- manifest and journal ----------
//
// FOLDER/.dcoupling/ holds `lock`, `manifest` (the files of the last commit, one relative
// path a line), during a run `staging/` (the new set, mirroring the folder), and during a
// commit `manifest.new`: its rename into place is the commit point; roll_forward then moves
// the set, removes the old manifest's files the new one does not hold, and renames it to
// `manifest`. Every step can be repeated, so a next run finishes a killed commit.

const char* const kMeta = ".dcoupling";

bool safe_relative(const std::string& name) {
  const fs::path p(name);
  if (name.empty() || p.is_absolute()) return false;
  for (const auto& part : p)
    if (part == ".." || part == "." || part == kMeta || part.empty()) return false;
  return true;
}

std::vector<std::string> read_manifest(const fs::path& file) {
  std::vector<std::string> names;
  std::ifstream in(file);
  for (std::string line; std::getline(in, line);)
    if (!line.empty() && line[0] != '#' && safe_relative(line)) names.push_back(line);
  return names;
}

bool present(const fs::path& p) {
  std::error_code ec;
  return fs::exists(fs::symlink_status(p, ec));
}

// remove_all gives up when an entry vanishes under it (a render that failed as its gnuplot was
// killed removes its own files meanwhile): try again until the tree is gone.
void remove_tree(const fs::path& p) {
  std::error_code ec;
  for (int attempt = 0; attempt < 20 && present(p); ++attempt) fs::remove_all(p, ec);
}

void roll_forward(const fs::path& folder, const fs::path& meta, const fs::path& staging) {
  const auto fresh = read_manifest(meta / "manifest.new");
  const auto previous = read_manifest(meta / "manifest");
  std::error_code ec;
  for (const auto& name : fresh) {
    const fs::path from = staging / name, to = folder / name;
    if (!present(from)) continue;  // moved before a kill
    fs::create_directories(to.parent_path(), ec);
    if (::rename(from.c_str(), to.c_str()) != 0)
      throw std::runtime_error(to.string() + ": cannot move into place (" + reason(errno) +
                               "); the next run into " + folder.string() + " finishes this commit");
  }
  const std::set<std::string> kept(fresh.begin(), fresh.end());
  for (const auto& name : previous) {
    if (kept.count(name)) continue;
    const fs::path old = folder / name;
    const auto status = fs::symlink_status(old, ec);
    if (fs::exists(status) && !fs::is_directory(status)) fs::remove(old, ec);
    // Folders emptied by the removal (reproduce's experiment folders); rmdir keeps any other.
    for (fs::path sub = fs::path(name).parent_path(); !sub.empty(); sub = sub.parent_path())
      if (::rmdir((folder / sub).c_str()) != 0) break;
  }
  if (::rename((meta / "manifest.new").c_str(), (meta / "manifest").c_str()) != 0)
    throw std::runtime_error((meta / "manifest").string() + ": cannot write (" + reason(errno) + ")");
  remove_tree(staging);
}

// "pid N" from the lock file (written by its holder just after it locked).
std::string lock_holder(int fd) {
  for (int attempt = 0; attempt < 20; ++attempt) {
    char text[32] = {};
    const ssize_t n = ::pread(fd, text, sizeof text - 1, 0);
    if (n > 0) {
      std::string pid(text, static_cast<std::size_t>(n));
      while (!pid.empty() && (pid.back() == '\n' || pid.back() == ' ')) pid.pop_back();
      if (!pid.empty()) return "pid " + pid;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return "a process that did not record its pid";
}

}  // namespace

// ---------- output folders ----------

OutputFolder::OutputFolder(fs::path folder, bool wait) : folder_(folder.empty() ? fs::path(".") : folder) {
  absolute_ = normal_absolute(folder_);
  meta_ = folder_ / kMeta;
  staging_ = meta_ / "staging";
  std::error_code ec;
  const auto status = fs::status(folder_, ec);
  if (fs::exists(status) && !fs::is_directory(status))
    throw InvalidInput(folder_.string(), "an output folder", "a file that is not a folder");
  {
    std::unique_lock registry(registry_mutex());
    open_folders().push_back(this);
  }
  try {
    if (!fs::exists(status)) {
      fs::create_directories(folder_, ec);
      if (ec)
        throw std::runtime_error(folder_.string() + ": cannot create the output folder (" + ec.message() +
                                 ")");
      created_folder_ = true;
    }
    if (::mkdir(meta_.c_str(), 0755) != 0 && errno != EEXIST) throw cannot_write_in(folder_, errno);
    if (!fs::is_directory(fs::symlink_status(meta_, ec)))
      throw std::runtime_error(meta_.string() +
                               ": is not a folder (dcoupling keeps its lock and manifest there)");
    lock(wait);
    if (present(meta_ / "manifest.new")) roll_forward(folder_, meta_, staging_);  // a killed commit
    remove_tree(staging_);                                                        // a killed run
    fs::remove(meta_ / "manifest.tmp", ec);
    if (::mkdir(staging_.c_str(), 0755) != 0) throw cannot_write_in(folder_, errno);
  } catch (...) {
    std::unique_lock registry(registry_mutex());
    auto& open = open_folders();
    open.erase(std::remove(open.begin(), open.end(), this), open.end());
    rollback_locked();
    throw;
  }
}

void OutputFolder::lock(bool wait) {
  const fs::path path = meta_ / "lock";
  for (int attempt = 0; attempt < 100; ++attempt) {
    const int fd = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd < 0) throw cannot_write_in(folder_, errno);
    lock_fd_ = fd;
    if (::flock(fd, LOCK_EX | LOCK_NB) != 0) {
      if (errno != EWOULDBLOCK)
        throw std::runtime_error(folder_.string() + ": cannot lock this folder (" + reason(errno) + ")");
      const std::string holder = lock_holder(fd);
      if (!wait)
        throw FolderBusy(folder_.string() + ": another dcoupling (" + holder +
                         ") is writing this folder; run again when it ends, or pass --wait");
      std::cerr << "waiting for " << holder << " to finish writing " << folder_.string() << "\n";
      while (::flock(fd, LOCK_EX) != 0)
        if (errno != EINTR)
          throw std::runtime_error(folder_.string() + ": cannot lock this folder (" + reason(errno) + ")");
    }
    // The previous holder may have removed the file (a first run rolled back): lock the new one.
    struct stat held {
    }, named{};
    if (::fstat(fd, &held) == 0 && ::stat(path.c_str(), &named) == 0 && held.st_dev == named.st_dev &&
        held.st_ino == named.st_ino) {
      locked_ = true;
      const std::string pid = value_text(::getpid()) + "\n";
      if (::ftruncate(fd, 0) != 0 || ::pwrite(fd, pid.data(), pid.size(), 0) < 0) {
        // the lock holds without the pid; a second writer then names no pid
      }
      return;
    }
    ::close(fd);
    lock_fd_ = -1;
  }
  throw std::runtime_error(folder_.string() + ": cannot lock this folder (its lock file keeps changing)");
}

OutputFolder::~OutputFolder() {
  std::unique_lock registry(registry_mutex());
  auto& open = open_folders();
  open.erase(std::remove(open.begin(), open.end(), this), open.end());
  rollback_locked();
}

void OutputFolder::rollback_locked() {
  if (committed_) return;
  committed_ = true;  // once
  std::error_code ec;
  if (locked_) {
    if (!present(meta_ / "manifest.new")) {  // past the commit point the next run rolls forward
      remove_tree(staging_);
      fs::remove(meta_ / "manifest.tmp", ec);
      if (!present(meta_ / "manifest")) {  // nothing was ever committed here: leave no trace
        fs::remove(meta_ / "lock", ec);
        ::rmdir(meta_.c_str());
      }
    }
    locked_ = false;
  }
  if (lock_fd_ >= 0) ::close(lock_fd_);
  lock_fd_ = -1;
  if (created_folder_) ::rmdir(folder_.c_str());  // only when empty
}

void OutputFolder::require_space(double bytes, const std::string& what) const {
  struct statvfs fs_info {};
  if (::statvfs(staging_.c_str(), &fs_info) != 0) return;
  const double free_bytes = static_cast<double>(fs_info.f_bavail) * static_cast<double>(fs_info.f_frsize);
  if (bytes <= free_bytes) return;
  auto megabytes = [](double b) {
    const char* unit = b >= 1e12 ? "TB" : b >= 1e9 ? "GB" : b >= 1e6 ? "MB" : "kB";
    const double scale = b >= 1e12 ? 1e12 : b >= 1e9 ? 1e9 : b >= 1e6 ? 1e6 : 1e3;
    std::ostringstream s;
    s.precision(b / scale >= 100 ? 0 : 1);
    s << std::fixed << b / scale << " " << unit;
    return s.str();
  };
  throw std::runtime_error(folder_.string() + ": " + what + " needs about " + megabytes(bytes) +
                           " but its file system has " + megabytes(free_bytes) +
                           " free (nothing was written; the folder is unchanged)");
}

void OutputFolder::add(const fs::path& relative) {
  std::lock_guard guard(files_mutex_);  // experiments stage files from several threads
  files_.insert(relative.lexically_normal().generic_string());
}

bool OutputFolder::stage(const fs::path& directory, OutputFolder** owner, fs::path* staged_directory,
                         fs::path* relative) {
  const fs::path absolute = normal_absolute(directory);
  for (OutputFolder* f : open_folders()) {
    if (!f->locked_ || f->committed_) continue;
    const fs::path rel = absolute.lexically_relative(f->absolute_);
    if (rel.empty() || *rel.begin() == "..") continue;
    *owner = f;
    *relative = rel == "." ? fs::path() : rel;
    *staged_directory = relative->empty() ? f->staging_ : f->staging_ / *relative;
    return true;
  }
  return false;
}

void OutputFolder::commit() {
  std::unique_lock registry(registry_mutex());  // the interrupt cleanup waits until the end
  std::error_code ec;
  // Before the commit point nothing in the folder has changed: a refusal leaves it as it was.
  for (const auto& name : files_) {
    if (!fs::is_regular_file(fs::symlink_status(staging_ / name, ec)))
      throw std::runtime_error((folder_ / name).string() + ": was not written (internal error)");
    if (fs::is_directory(fs::symlink_status(folder_ / name, ec)))
      throw std::runtime_error(
          (folder_ / name).string() +
          ": is a folder, where dcoupling writes a file; the output folder is unchanged");
    for (fs::path sub = fs::path(name).parent_path(); !sub.empty(); sub = sub.parent_path()) {
      const auto status = fs::status(folder_ / sub, ec);
      if (fs::exists(status) && !fs::is_directory(status))
        throw std::runtime_error(
            (folder_ / sub).string() +
            ": is a file, where dcoupling writes a folder; the output folder is unchanged");
    }
  }
  {
    std::ofstream manifest(meta_ / "manifest.tmp", std::ios::binary | std::ios::trunc);
    manifest << "# dcoupling: the files the last run wrote in this folder; the next run removes those it "
                "does not write again\n";
    for (const auto& name : files_) manifest << name << "\n";
    manifest.close();
    if (!manifest) throw std::runtime_error(folder_.string() + ": write failed" + stream_failure());
  }
  if (::rename((meta_ / "manifest.tmp").c_str(), (meta_ / "manifest.new").c_str()) != 0)
    throw cannot_write_in(meta_, errno);
  roll_forward(folder_, meta_, staging_);  // the commit point is passed
  committed_ = true;
  auto& open = open_folders();
  open.erase(std::remove(open.begin(), open.end(), this), open.end());
  if (::ftruncate(lock_fd_, 0) != 0) {
    // a stale pid in an unlocked file misleads no one: a writer names the pid only when locked
  }
  ::close(lock_fd_);
  lock_fd_ = -1;
  locked_ = false;
}

// ---------- staged groups ----------

StagedOutput::StagedOutput(fs::path directory) : target_(directory.empty() ? fs::path(".") : directory) {
  StagingGuard guard;
  if (!OutputFolder::stage(target_, &owner_, &directory_, &relative_)) directory_ = target_;
  std::error_code ec;
  fs::create_directories(directory_, ec);
  if (ec || !fs::is_directory(directory_))
    throw std::runtime_error(target_.string() + ": cannot create the output folder" +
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
  // In a staging folder the file is written under its own name: the folder is the temporary.
  return owner_ ? directory_ / name : temporary_name(directory_, name);
}

bool StagedOutput::staged(const std::string& name) const {
  return std::any_of(entries_.begin(), entries_.end(), [&](const Entry& e) { return e.name == name; });
}

std::ofstream& StagedOutput::open(const std::string& name) {
  StagingGuard guard;
  Entry entry{name, temporary_path(name), {}, -1};
  if (!owner_) entry.slot = register_temporary(entry.temporary);
  errno = 0;
  entry.stream.open(entry.temporary, std::ios::binary | std::ios::trunc);
  if (!entry.stream) {
    const int error = errno;
    unregister_temporary(entry.slot);
    throw std::runtime_error((target_ / name).string() + ": cannot write" +
                             (error ? " (" + reason(error) + ")" : std::string()));
  }
  entries_.push_back(std::move(entry));
  return entries_.back().stream;
}

void StagedOutput::adopt(const std::string& name, const fs::path& temporary) {
  Entry entry{name, temporary, {}, owner_ ? -1 : register_temporary(temporary)};
  entries_.push_back(std::move(entry));
}

void StagedOutput::write(const std::string& name, const std::string& content) {
  std::ofstream& out = open(name);
  out << content;
  if (!out) throw std::runtime_error((target_ / name).string() + ": write failed" + stream_failure());
}

void StagedOutput::check_writes() const {
  for (const auto& e : entries_)
    if (e.stream.is_open() && !e.stream)
      throw std::runtime_error((target_ / e.name).string() + ": write failed" + stream_failure());
}

void StagedOutput::commit() {
  for (auto& e : entries_) {
    if (!e.stream.is_open()) continue;  // adopted
    e.stream.flush();
    if (!e.stream)
      throw std::runtime_error((target_ / e.name).string() + ": write failed" + stream_failure());
    e.stream.close();
    if (!e.stream)
      throw std::runtime_error((target_ / e.name).string() + ": write failed" + stream_failure());
  }
  if (owner_) {
    for (auto& e : entries_) owner_->add(relative_ / e.name);
  } else {
    for (auto& e : entries_) {
      if (::rename(e.temporary.c_str(), (directory_ / e.name).c_str()) != 0)
        throw std::runtime_error((directory_ / e.name).string() + ": cannot rename into place (" +
                                 reason(errno) + ")");
      unregister_temporary(e.slot);
    }
  }
  committed_ = true;
}

}  // namespace dcoupling::io
