#pragma once
/// Output that never looks finished unless it is: files are written under a temporary
/// name in their final folder and renamed into place only by commit(). Temporary names
/// are also registered with a SIGINT/SIGTERM handler (install_interrupt_cleanup) that
/// removes them before the process exits 130/143.
#include <deque>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace dcoupling::io {

/// Installs the SIGINT/SIGTERM handler: it unlinks every registered temporary file and
/// exits 128 + signal. Call once at program start.
void install_interrupt_cleanup();

/// Registers `path` for removal on SIGINT/SIGTERM; returns a slot for unregister_temporary
/// (-1 when the table is full: the file is then only removed by its owner).
int register_temporary(const std::filesystem::path& path);
void unregister_temporary(int slot);

/// Registers a child process that writes staged files: the handler kills it before
/// removing them. Returns a slot for unregister_child (-1 when the table is full).
int register_child(int pid);
void unregister_child(int slot);

class StagedOutput {
 public:
  /// Creates `directory` (and parents) if needed. Throws std::runtime_error when it cannot.
  explicit StagedOutput(std::filesystem::path directory);
  ~StagedOutput();  ///< removes staged files that were never committed
  StagedOutput(const StagedOutput&) = delete;
  StagedOutput& operator=(const StagedOutput&) = delete;

  /// A stream to the temporary file for `name`; valid until commit() (later open() calls
  /// do not invalidate it).
  std::ofstream& open(const std::string& name);
  /// Writes `content` as `name`.
  void write(const std::string& name, const std::string& content);
  /// Takes over `temporary` (an already written file in directory(), e.g. a rendered
  /// image): commit() renames it to `name`, the destructor removes it.
  void adopt(const std::string& name, const std::filesystem::path& temporary);
  /// The temporary path the next staged file named `name` would get (for child processes).
  std::filesystem::path temporary_path(const std::string& name) const;
  /// Files a previous run of the same verb may have left: commit() removes those of them
  /// that this output does not replace, so the folder holds one run's outputs only.
  void replaces(std::vector<std::string> names) { stale_candidates_ = std::move(names); }
  /// Flushes, checks and renames every staged file into place (replacing older ones).
  void commit();
  const std::filesystem::path& directory() const { return directory_; }
  bool staged(const std::string& name) const;

 private:
  struct Entry {
    std::string name;
    std::filesystem::path temporary;
    std::ofstream stream;
    int slot = -1;
  };
  std::filesystem::path directory_;
  std::deque<Entry> entries_;  ///< a deque: open() hands out references that must stay valid
  std::vector<std::string> stale_candidates_;
  bool committed_ = false;
};

/// Writes one file atomically (temporary name in the same folder, then rename).
void write_file_atomically(const std::filesystem::path& path, const std::string& content);

}  // namespace dcoupling::io
