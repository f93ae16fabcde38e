#pragma once
/// `dcoupling reproduce`: every experiment of the paper (§ homing and formation results) and a
/// few beyond it, each written as CSV data + gnuplot script + SVG/PNG figure, then a
/// report.json with the key numbers and a report.md that shows every figure.
#include <filesystem>
#include <functional>
#include <iosfwd>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dcoupling/plot/gnuplot.hpp"
#include "dcoupling/studies/sweep.hpp"

namespace dcoupling::experiments {

/// One region-of-attraction sweep of the reproduction as data, so that it can run elsewhere
/// (the ranks of an MPI job) and its cells come back: the grid with its predictions, and a
/// trial function that owns what it simulates.
struct ReproduceSweep {
  std::string name;  ///< e.g. "6-region-of-attraction/gradient"
  SweepSpec spec;
  std::vector<SweepCell> grid;  ///< sweep_grid(spec, prediction): no outcomes yet
  TrialFunction trial;
};

struct ReproduceOptions {
  std::filesystem::path out_dir = "out/reproduce";
  bool quick = false;  ///< fewer trials (the region-of-attraction study), same experiments
  int threads = 1;     ///< experiments run side by side on these, and so do the trials inside them
  std::uint64_t seed = 1;
  /// Called (serialised) as experiments finish: (finished, total); may be empty.
  std::function<void(std::size_t, std::size_t)> progress;
  plot::FigureFormats figures;  ///< `--figures`: which images to draw (data is always written)
  /// Runs reproduce_sweeps(*this)[index] and returns its counted cells, as run_sweep would;
  /// empty: run_sweep on `threads` here. `dcoupling reproduce` under mpirun sets it.
  std::function<std::vector<SweepCell>(std::size_t index, const ReproduceSweep&)> sweep_runner;
  /// reproduce_sweeps(*this), when the caller built them already (rank 0 of an MPI job, which
  /// ran their trials); empty: built where they are needed.
  std::shared_ptr<const std::vector<ReproduceSweep>> sweeps;
};

/// The sweeps reproduce_all runs, in that order (the same for the same options, whichever
/// process builds them: every rank of a job builds its own).
std::vector<ReproduceSweep> reproduce_sweeps(const ReproduceOptions& options);

struct FigureRef {
  std::string file;     ///< relative to the output folder, e.g. "1-homing-noise/trajectories.png"
  std::string caption;  ///< one sentence: what it shows
  bool drawn = true;    ///< false when the image was not drawn (--figures none, no gnuplot)
};

struct ExperimentResult {
  std::string id;  ///< folder name, e.g. "1-homing-noise"
  std::string title;
  std::string claim;  ///< what the paper says
  bool agrees = false;
  std::string finding;                  ///< what this run found, with numbers
  std::vector<std::string> parameters;  ///< every parameter, marked where chosen here
  nlohmann::json numbers;               ///< the key numbers (also in report.json)
  std::vector<FigureRef> figures;
};

/// Runs the experiments; progress lines go to `log`.
std::vector<ExperimentResult> reproduce_all(const ReproduceOptions& options, std::ostream& log);

/// Writes report.json and report.md into the output folder (atomically).
void write_report(const std::vector<ExperimentResult>& results, const ReproduceOptions& options,
                  double elapsed_seconds);

// The experiments, each writing its folder under options.out_dir.
ExperimentResult homing_with_noise(const ReproduceOptions& options);               // 1
ExperimentResult homing_rotated_translated(const ReproduceOptions& options);       // 2
ExperimentResult homing_instability(const ReproduceOptions& options);              // 3
ExperimentResult formation_large_perturbation(const ReproduceOptions& options);    // 4
ExperimentResult formation_translated_groups(const ReproduceOptions& options);     // 5
ExperimentResult formation_region_of_attraction(const ReproduceOptions& options);  // 6 (+ gradient baseline)
ExperimentResult homing_steady_state_error(const ReproduceOptions& options);       // beyond: error vs eps
ExperimentResult homing_sampled_region(
    const ReproduceOptions& options);  // beyond: sampled data, period x delay
ExperimentResult unicycle_formation(
    const ReproduceOptions& options);  // beyond: unicycles from random headings
ExperimentResult formation_range_faults(
    const ReproduceOptions& options);                                // beyond: NLOS outliers and dropouts
ExperimentResult formation_change(const ReproduceOptions& options);  // beyond: formation_schedule, 2 shapes
ExperimentResult antipodal_swaps(const ReproduceOptions& options);   // beyond: swaps with the barrier filter

}  // namespace dcoupling::experiments
