#pragma once
/// `dcoupling reproduce`: every experiment of the paper (§ homing and formation results) and a
/// few beyond it, each written as CSV data + gnuplot script + SVG/PNG figure, then a
/// report.json with the key numbers and a report.md that shows every figure.
#include <filesystem>
#include <functional>
#include <iosfwd>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "dcoupling/plot/gnuplot.hpp"

namespace dcoupling::experiments {

struct ReproduceOptions {
  std::filesystem::path out_dir = "out/reproduce";
  bool quick = false;  ///< fewer trials (the region-of-attraction study), same experiments
  int threads = 1;  ///< experiments run side by side on these, and so do the trials inside them
  std::uint64_t seed = 1;
  /// Called (serialised) as experiments finish: (finished, total); may be empty.
  std::function<void(std::size_t, std::size_t)> progress;
  plot::FigureFormats figures;  ///< `--figures`: which images to draw (data is always written)
};

struct FigureRef {
  std::string file;     ///< relative to the output folder, e.g. "1-homing-noise/trajectories.png"
  std::string caption;  ///< one sentence: what it shows
  bool drawn = true;    ///< false when the image was not drawn (--figures none, no gnuplot)
};

struct ExperimentResult {
  std::string id;     ///< folder name, e.g. "1-homing-noise"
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
ExperimentResult homing_with_noise(const ReproduceOptions& options);         // 1
ExperimentResult homing_rotated_translated(const ReproduceOptions& options); // 2
ExperimentResult homing_instability(const ReproduceOptions& options);        // 3
ExperimentResult formation_large_perturbation(const ReproduceOptions& options);   // 4
ExperimentResult formation_translated_groups(const ReproduceOptions& options);    // 5
ExperimentResult formation_region_of_attraction(const ReproduceOptions& options); // 6 (+ gradient baseline)
ExperimentResult homing_steady_state_error(const ReproduceOptions& options); // beyond: error vs eps

}  // namespace dcoupling::experiments
