#pragma once
// Runs the real `dcoupling` binary for end-to-end tests.
#include <filesystem>
#include <string>
#include <vector>

#include "test_paths.hpp"

namespace dcoupling::testing {

struct CommandResult {
  int exit_code = -1;
  std::string out, err;
};

/// Runs `dcoupling <args>` (each arg shell-quoted) with optional stdin text.
CommandResult run_dcoupling(const std::vector<std::string>& args, const std::string& stdin_text = "");

/// Like run_dcoupling, with `env` ("NAME=value" entries) set for the binary and stdout sent
/// to `stdout_path` when given (e.g. "/dev/full"; CommandResult::out is then empty).
CommandResult run_dcoupling_with(const std::vector<std::string>& args, const std::vector<std::string>& env,
                                 const std::string& stdout_path = "");

/// Starts the binary in the background (stdout/stderr to files in `dir`), returns its pid.
int spawn_dcoupling(const std::vector<std::string>& args, const std::filesystem::path& dir);
/// Waits for a spawned binary; returns its exit code (128 + signal when killed).
int wait_dcoupling(int pid);

/// A fresh empty folder under the build tree, removed by the destructor.
class TempDir {
 public:
  explicit TempDir(const std::string& tag);
  ~TempDir();
  const std::filesystem::path& path() const { return path_; }
  std::filesystem::path operator/(const std::string& name) const { return path_ / name; }

 private:
  std::filesystem::path path_;
};

std::string read_file(const std::filesystem::path& path);
/// A CSV text split into rows of cells at commas (no quoting: what dcoupling writes).
std::vector<std::vector<std::string>> csv_rows(const std::string& csv);
void write_file(const std::filesystem::path& path, const std::string& content);
/// Files in a folder (names only, sorted), hidden ones included but for the output folder's
/// own `.dcoupling` (its lock and manifest; test_interrupts_cli.cpp checks what it holds).
std::vector<std::string> list_files(const std::filesystem::path& dir);
std::filesystem::path source_dir();

}  // namespace dcoupling::testing
