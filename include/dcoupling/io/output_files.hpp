#pragma once
/// Output that never looks finished unless it is: files are written under a temporary
/// name in their final folder and renamed into place only by commit().
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

namespace dcoupling::io {

class StagedOutput {
 public:
  /// Creates `directory` (and parents) if needed. Throws std::runtime_error when it cannot.
  explicit StagedOutput(std::filesystem::path directory);
  ~StagedOutput();  ///< removes staged files that were never committed
  StagedOutput(const StagedOutput&) = delete;
  StagedOutput& operator=(const StagedOutput&) = delete;

  /// A stream to the temporary file for `name`; valid until commit().
  std::ofstream& open(const std::string& name);
  /// Writes `content` as `name`.
  void write(const std::string& name, const std::string& content);
  /// Flushes, checks and renames every staged file into place (replacing older ones).
  void commit();
  const std::filesystem::path& directory() const { return directory_; }

 private:
  struct Entry {
    std::string name;
    std::filesystem::path temporary;
    std::ofstream stream;
  };
  std::filesystem::path directory_;
  std::vector<Entry> entries_;
  bool committed_ = false;
};

/// Writes one file atomically (temporary name in the same folder, then rename).
void write_file_atomically(const std::filesystem::path& path, const std::string& content);

}  // namespace dcoupling::io
