#pragma once
/// roa.csv, the region-of-attraction table of `dcoupling sweep` and of reproduce's
/// experiment 6: one writer, the columns chosen by the caller (docs/scenarios.md).
#include <cstddef>
#include <string>
#include <vector>

#include "dcoupling/studies/sweep.hpp"

namespace dcoupling::io {

/// One column: a field of the cells of one series (series: sweeps over the same grid, e.g.
/// one per law).
struct RoaColumn {
  enum class Field {
    rotation_deg,
    perturbation,
    trials,
    converged,
    diverged,
    undecided,
    diverged_fraction,
    predicted_stable,
    prediction,
    key_value,
    deadlock_trials,
    deadlock_rate,
    collision_trials,
    collision_rate
  };
  std::string name;
  Field field = Field::trials;
  std::size_t series = 0;
  std::size_t key = 0;  ///< Field::key_value: which SweepSpec::keys entry
};

/// The header (the column names), then one row per grid point. Every series has the cells
/// of the same grid in grid order; throws std::invalid_argument when the sizes differ or a
/// column names a series that is not there.
std::string roa_csv(const std::vector<const std::vector<SweepCell>*>& series,
                    const std::vector<RoaColumn>& columns);

/// `dcoupling sweep`'s file: [rotation_deg,][perturbation,]trials,converged,diverged,
/// undecided,diverged_fraction,predicted_stable,prediction, and when the trials kept a safety
/// record: deadlock_trials,deadlock_rate,collision_trials,collision_rate.
std::string roa_csv(const std::vector<SweepCell>& cells, bool rotations, bool perturbations);

/// The same file for any grid: one column per axis of sweep_axes(spec), in that order
/// (rotation_deg, each key by its path, perturbation), then the counts as above.
std::string roa_csv(const std::vector<SweepCell>& cells, const SweepSpec& spec);

}  // namespace dcoupling::io
