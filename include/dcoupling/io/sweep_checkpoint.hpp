#pragma once
/// `sweep --checkpoint FILE`: finished grid points, one line each, appended (and synced) as
/// they complete, so a killed job loses only the points in flight. The header carries a
/// fingerprint of everything that decides the counts (scenario bytes, seed, grid with its
/// --vary keys, trials, program version); a checkpoint of another sweep is refused, never mixed in.
///
///   # dcoupling sweep checkpoint: finished grid points (cell INDEX CONVERGED DIVERGED UNDECIDED)
///   version 1
///   fingerprint 0123456789abcdef
///   cells 75
///   cell 3 6 0 0
///
/// A safety scenario's lines add three numbers: the trials with a record, with a deadlock, with
/// a collision (cell 3 6 0 0 6 2 0).
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "dcoupling/studies/sweep.hpp"

namespace dcoupling::io {

struct SweepIdentity {
  std::string scenario_bytes;  ///< the scenario file as read
  std::uint64_t seed = 0;
  int trials = 0;
  bool rotations = false, perturbations = false;  ///< which axes are swept
  std::vector<double> rotation_values, perturbation_values;
  std::string version;             ///< program version: other code may count differently
  std::vector<SweepKeyAxis> keys;  ///< `--vary` axes (paths and values), in their order
};

/// 16 hex digits (FNV-1a 64 of a canonical serialisation; exact bits of every grid value).
std::string sweep_fingerprint(const SweepIdentity& identity);

class SweepCheckpoint {
 public:
  /// Opens `path`: missing or empty -> a new checkpoint (header written atomically);
  /// otherwise its header must match and its lines are read (a torn last line, left by a
  /// kill mid-write, is dropped). Throws InputError (FILE:LINE:COL) for another sweep's
  /// checkpoint, a file that is no checkpoint, or a malformed line.
  SweepCheckpoint(std::filesystem::path path, const std::string& fingerprint, std::size_t cells, int trials);
  ~SweepCheckpoint();
  SweepCheckpoint(const SweepCheckpoint&) = delete;
  SweepCheckpoint& operator=(const SweepCheckpoint&) = delete;

  /// done()[c]: grid point c was finished by an earlier run.
  const std::vector<bool>& done() const { return done_; }
  std::size_t done_count() const;
  /// Copies the stored counts into the finished cells (grid order, as sweep_grid gives).
  void fill(std::vector<SweepCell>& cells) const;
  /// Appends one finished grid point and syncs it to disk. Throws std::runtime_error.
  void append(std::size_t index, const SweepCell& cell);
  const std::filesystem::path& path() const { return path_; }

 private:
  struct Counts {
    int converged = 0, diverged = 0, undecided = 0;
    int safety = 0, deadlocked = 0, collided = 0;  ///< the optional three numbers (safety: sweeps)
  };
  /// Reads the "cell" lines of `text` from `pos` (after the header's line_no lines) into
  /// done_ and counts_; returns the bytes of whole lines to keep (a torn last line is not).
  std::size_t read_cells(const std::string& text, std::size_t pos, int line_no, const std::string& file);

  std::filesystem::path path_;
  int trials_;
  std::vector<bool> done_;
  std::vector<Counts> counts_;
  int fd_ = -1;
};

}  // namespace dcoupling::io
