#pragma once
/// The program's interrupt cleanup (apps/main.cpp installs it): process-wide signal handling
/// for the OutputFolder transactions of io/output_files.hpp, and the children and temporary
/// files a verb registers so that a signal removes them. An internal of the programs, not the
/// library's API: detail/ is not installed.
#include <filesystem>

namespace dcoupling::io {

/// Catches SIGINT, SIGTERM, SIGHUP and SIGPIPE: a cleanup thread then waits for a commit in
/// progress, kills registered children, rolls back every open OutputFolder, removes
/// registered temporary files and exits 128 + signal (130, 143, 129, 141). Call once at
/// program start, before any other thread.
void install_interrupt_cleanup();
/// At the end of main: when one of those signals came, cleans up as the thread does and exits
/// 128 + signal (so the exit code does not depend on which thread got there first); else
/// returns `code`.
int finish_process(int code);
/// The signal caught so far (0 when none).
int caught_signal();

/// Registers `path` for removal on those signals; returns a slot for unregister_temporary
/// (-1 when the table is full: the file is then only removed by its owner).
int register_temporary(const std::filesystem::path& path);
void unregister_temporary(int slot);

/// Registers a child process that writes staged files: cleanup kills it before removing
/// them. Returns a slot for unregister_child (-1 when the table is full).
int register_child(int pid);
void unregister_child(int slot);

}  // namespace dcoupling::io
