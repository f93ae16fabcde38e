#pragma once
// What src/io's output files share: output_files.cpp (folders and staged groups),
// atomic_file.cpp (single files) and interrupt_cleanup.cpp (the signal cleanup). Internal.
#include <filesystem>
#include <shared_mutex>
#include <string>
#include <vector>

namespace dcoupling::io {

class OutputFolder;

/// DIRECTORY/.NAME.partial-PID: a temporary beside its file, this process's own.
std::filesystem::path temporary_name(const std::filesystem::path& directory, const std::string& name);
/// strerror(error).
std::string reason(int error);

/// The interrupt cleanup's registry: a commit holds the lock exclusively (the cleanup waits
/// for it), staging holds it shared; the open folders are what the cleanup rolls back.
std::shared_mutex& registry_mutex();
std::vector<OutputFolder*>& open_folders();

}  // namespace dcoupling::io
