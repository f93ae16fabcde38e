#include "dcoupling/io/output_files.hpp"

#include <stdexcept>
#include <system_error>
#include <unistd.h>

namespace dcoupling::io {
namespace fs = std::filesystem;

namespace {
fs::path temporary_name(const fs::path& directory, const std::string& name) {
  return directory / ("." + name + ".partial-" + std::to_string(::getpid()));
}
}  // namespace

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
  }
}

std::ofstream& StagedOutput::open(const std::string& name) {
  Entry entry{name, temporary_name(directory_, name), {}};
  entry.stream.open(entry.temporary, std::ios::binary | std::ios::trunc);
  if (!entry.stream) throw std::runtime_error(entry.temporary.string() + ": cannot open for writing");
  entries_.push_back(std::move(entry));
  return entries_.back().stream;
}

void StagedOutput::write(const std::string& name, const std::string& content) { open(name) << content; }

void StagedOutput::commit() {
  for (auto& e : entries_) {
    e.stream.flush();
    if (!e.stream) throw std::runtime_error((directory_ / e.name).string() + ": write failed");
    e.stream.close();
  }
  for (auto& e : entries_) {
    std::error_code ec;
    fs::rename(e.temporary, directory_ / e.name, ec);
    if (ec) throw std::runtime_error((directory_ / e.name).string() + ": cannot rename into place (" + ec.message() + ")");
  }
  committed_ = true;
}

void write_file_atomically(const fs::path& path, const std::string& content) {
  StagedOutput out(path.has_parent_path() ? path.parent_path() : fs::path("."));
  out.write(path.filename().string(), content);
  out.commit();
}

}  // namespace dcoupling::io
