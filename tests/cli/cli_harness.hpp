#pragma once
// Runs the real `dcoupling` binary for end-to-end tests.
#include <filesystem>
#include <string>
#include <vector>

namespace dcoupling::testing {

struct CommandResult {
  int exit_code = -1;
  std::string out, err;
};

/// Runs `dcoupling <args>` (each arg shell-quoted) with optional stdin text.
CommandResult run_dcoupling(const std::vector<std::string>& args, const std::string& stdin_text = "");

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
void write_file(const std::filesystem::path& path, const std::string& content);
/// Files in a folder (names only, sorted), hidden ones included.
std::vector<std::string> list_files(const std::filesystem::path& dir);
std::filesystem::path source_dir();

}  // namespace dcoupling::testing
