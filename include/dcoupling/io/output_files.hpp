#pragma once
/// Outputs that never lose a user's data, whatever stops the program (README "What a folder
/// holds after an interrupt").
///
/// A verb's output folder is one transaction, an OutputFolder: it locks the folder, the
/// verb writes the whole set (CSVs, JSON, figure data, scripts, images, report) into
/// FOLDER/.dcoupling/staging, and commit() moves the set into place under a journal. At
/// every instant a signal is handled the folder holds the complete previous set or the
/// complete new set; a SIGKILL or crash inside the few-millisecond commit leaves the journal,
/// and the next OutputFolder on that folder finishes the commit before it starts.
/// FOLDER/.dcoupling/manifest lists what the last commit wrote: the next commit removes
/// exactly those of its files it does not write again, and never touches any other file.
///
/// StagedOutput writes a group of files: into the staging folder of the open OutputFolder
/// whose folder holds its directory, else under temporary names renamed into place by
/// commit(). write_file_atomically is the single-file output (`--out FILE`, `--summary`).
#include <deque>
#include <filesystem>
#include <fstream>
#include <mutex>
#include <set>
#include <stdexcept>
#include <string>
#include <vector>

namespace dcoupling::io {

// The process-wide interrupt cleanup that rolls these back on a signal (the program's, not
// the library's API): detail/interrupt_cleanup.hpp, not installed.

/// Another process holds the folder's lock (exit 1).
class FolderBusy : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

/// One verb's output folder as a transaction (see the file comment).
class OutputFolder {
 public:
  /// Creates `folder` if needed and locks it (flock on FOLDER/.dcoupling/lock, released by the
  /// kernel when the holder dies). A held lock throws FolderBusy naming the holder's pid, or
  /// with `wait` blocks until it is free. Then finishes a commit a killed process left, removes
  /// its staging folder and opens a fresh one. Throws std::invalid_argument when `folder` is
  /// not a folder and std::runtime_error when it cannot be written.
  explicit OutputFolder(std::filesystem::path folder, bool wait = false);
  ~OutputFolder();  ///< rolls back unless committed: the folder is as it was
  OutputFolder(const OutputFolder&) = delete;
  OutputFolder& operator=(const OutputFolder&) = delete;

  /// Throws std::runtime_error when the file system holding the folder has fewer than `bytes`
  /// free (the new set is written beside the old one until commit).
  void require_space(double bytes, const std::string& what) const;
  /// Moves the staged set into place, removes the previous manifest's files this set does not
  /// hold, writes the new manifest and releases the lock.
  void commit();
  const std::filesystem::path& folder() const { return folder_; }
  const std::filesystem::path& staging() const { return staging_; }

  /// For StagedOutput and the figure renderer: the staging folder standing for `directory` and
  /// the directory's path relative to the folder, when `directory` is an open OutputFolder's
  /// folder or under it (`*owner` is then that folder); else false.
  static bool stage(const std::filesystem::path& directory, OutputFolder** owner,
                    std::filesystem::path* staged_directory, std::filesystem::path* relative);
  /// Adds a staged file (a path relative to folder()) to the set commit() moves.
  void add(const std::filesystem::path& relative);

  /// Internal: removes the staging folder (and what a first run created). Caller holds the
  /// registry lock.
  void rollback_locked();

 private:
  void lock(bool wait);
  std::filesystem::path folder_, absolute_, meta_, staging_;
  std::set<std::string> files_;
  std::mutex files_mutex_;
  int lock_fd_ = -1;
  bool locked_ = false, committed_ = false, created_folder_ = false;
};

/// Holds off the interrupt cleanup while a staged file or child process is created (so none
/// appears in a staging folder after cleanup removed it). Held briefly; never across a wait.
class StagingGuard {
 public:
  StagingGuard();
  ~StagingGuard();
  StagingGuard(const StagingGuard&) = delete;
  StagingGuard& operator=(const StagingGuard&) = delete;
};

class StagedOutput {
 public:
  /// Creates `directory` (and parents) if needed: in the staging folder when an open
  /// OutputFolder holds it. Throws std::runtime_error when it cannot.
  explicit StagedOutput(std::filesystem::path directory);
  ~StagedOutput();  ///< removes staged files that were never committed
  StagedOutput(const StagedOutput&) = delete;
  StagedOutput& operator=(const StagedOutput&) = delete;

  /// A stream to the temporary file for `name`; valid until commit() (later open() calls
  /// do not invalidate it).
  std::ofstream& open(const std::string& name);
  /// Writes `content` as `name`.
  void write(const std::string& name, const std::string& content);
  /// Takes over `temporary` (an already written file, e.g. a rendered image, at
  /// temporary_path(name)): commit() keeps it as `name`, the destructor removes it.
  void adopt(const std::string& name, const std::filesystem::path& temporary);
  /// The temporary path the next staged file named `name` would get (for child processes).
  std::filesystem::path temporary_path(const std::string& name) const;
  /// Throws std::runtime_error when a write to an open stream has failed (a full disk is
  /// then noticed at the first failed write, not at the end of the run).
  void check_writes() const;
  /// Flushes and checks every staged file; adds it to the open OutputFolder's set, or
  /// renames it into place (replacing an older one) when there is none.
  void commit();
  /// Where the files are written: the staging folder's directory when staged.
  const std::filesystem::path& directory() const { return directory_; }
  bool staged(const std::string& name) const;

 private:
  struct Entry {
    std::string name;
    std::filesystem::path temporary;
    std::ofstream stream;
    int slot = -1;
  };
  std::filesystem::path target_;     ///< the directory as named by the caller
  std::filesystem::path directory_;  ///< where the files are written
  std::filesystem::path relative_;   ///< directory relative to the owning folder
  OutputFolder* owner_ = nullptr;
  std::deque<Entry> entries_;  ///< a deque: open() hands out references that must stay valid
  bool committed_ = false;
};

/// Writes one file (`--out FILE`, `--summary FILE`, a figure's script): a regular file (or a
/// new one) is replaced atomically (an unnamed temporary in its folder, then a rename); a
/// symlink leading to a regular file replaces that file and keeps the link; a character or
/// block device, a FIFO or a socket (or a symlink leading to one, such as /dev/stdout) is
/// written straight through, never replaced. A directory throws std::invalid_argument ("is a
/// directory", exit 2); a failed write throws std::runtime_error naming the file and the reason.
void write_file_atomically(const std::filesystem::path& path, const std::string& content);

}  // namespace dcoupling::io
