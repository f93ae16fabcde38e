#pragma once
/// The figures the tool draws from its own data files.
#include <Eigen/Core>
#include <cstddef>
#include <limits>
#include <string>
#include <vector>

#include "dcoupling/plot/gnuplot.hpp"

namespace dcoupling::plot {

/// Palette shared by every figure (agent k gets colour k mod 8).
std::string colour(int index);

/// Figures of at most this many agents get one legend entry per agent; larger groups get
/// one entry and a colour scale over the agent index.
inline constexpr int kLegendAgents = 8;

/// The numbers a figure's data keeps by default, over all its blocks: 125 000 points of a
/// 2-D path with estimates. More cannot be told apart in a figure and cost gnuplot seconds
/// and the SVG megabytes per 100 000 points (256 unicycles over 1900 steps: 12.5 s and a
/// 51 MB SVG with 2 000 000; 3.5 s and 13 MB with this).
inline constexpr std::size_t kFigureValueBudget = 500'000;

/// A figure's data held in bounded memory: rows of `width` numbers in `blocks` blocks
/// (one per agent). Each block keeps every row until its share of `value_budget` is full,
/// then every second kept row and every second new one (its stride doubles), and always
/// its last row. Memory is O(blocks) whatever the number of rows offered.
class DecimatedBlocks {
 public:
  DecimatedBlocks(int blocks, int width, std::size_t value_budget = kFigureValueBudget);
  /// Rows with a non-finite value are dropped (never written).
  void add(int block, const double* row);
  /// Whitespace-separated rows, each followed by its block index; blocks separated by two
  /// blank lines, so gnuplot draws every block in one pass (`lc variable`, `index k`).
  std::string text() const;
  int blocks() const { return static_cast<int>(blocks_.size()); }
  int width() const { return width_; }
  bool empty() const;
  /// Range of a column over the rows offered (infinities when none).
  double min(int column) const { return lo_[static_cast<std::size_t>(column)]; }
  double max(int column) const { return hi_[static_cast<std::size_t>(column)]; }
  /// Smallest positive value of a column (for log axes); infinity when none.
  double min_positive(int column) const { return lo_positive_[static_cast<std::size_t>(column)]; }

 private:
  struct Block {
    std::vector<double> rows;  ///< kept rows, width_ each
    std::vector<double> last;  ///< the last row offered
    std::size_t offered = 0, stride = 1;
    bool last_kept = true;
  };
  int width_;
  std::size_t capacity_;  ///< rows kept per block before thinning
  std::vector<Block> blocks_;
  std::vector<double> lo_, hi_, lo_positive_;
};

/// What a path figure shows besides the paths (all optional; n x count matrices).
struct PathFigureSpec {
  std::string name = "trajectory", title, data_file = "trajectory.dat";
  int dimension = 2;
  bool with_estimates = false;      ///< paths rows hold n position then n estimate columns
  Eigen::MatrixXd anchors;          ///< true anchor positions (homing)
  Eigen::MatrixXd targets;          ///< per-agent targets x_eq (homing)
  Eigen::MatrixXd equilibria;       ///< predicted equilibria x* (homing)
  Eigen::MatrixXd final_positions;  ///< where each agent ended
  Eigen::MatrixXd target_outline;   ///< formation: X_eq fitted onto the final positions
};

/// Paths of every agent from `paths` (written to spec.data_file by the caller), start in
/// each agent's colour, end points, anchors/targets or target and final shapes. 2-D: x-y;
/// 3-D: x-y and x-z side by side. Axis ranges hold every drawn point (nothing clipped).
Figure path_figure(const PathFigureSpec& spec, const DecimatedBlocks& paths);

/// An error value over time from `values` (rows t, value; one block per agent or one
/// block), log scale when every value is positive, linear otherwise.
Figure value_figure(const std::string& name, const std::string& title, const std::string& ylabel,
                    const std::string& data_file, const std::string& series_title,
                    const DecimatedBlocks& values);

/// x-y paths from a `t,agent,x,y[,est_x,est_y]` CSV: solid true path per agent, its
/// estimate as dots when `with_estimates`, start marked.
Figure trajectory_figure(const std::string& name, const std::string& title, const std::string& csv,
                         int agents, bool with_estimates);

/// An error value over time from a CSV with columns `t[,agent],<value>`; one line per agent
/// when `agents` > 0 (an `agent` column), else a single line. Log scale on y when `log_y`.
Figure error_figure(const std::string& name, const std::string& title, const std::string& csv,
                    const std::string& value_column, int agents, bool log_y);

/// The target formation moved onto the positions it was fitted to, by the inverse of the
/// Kabsch fit aligned = R X + t (geometry/kabsch.hpp): R^T (X_eq - t), one column per agent.
Eigen::MatrixXd fitted_target(const Eigen::MatrixXd& target, const Eigen::MatrixXd& rotation,
                              const Eigen::VectorXd& translation);

/// Adds to a 2-D path figure (trajectory_figure) the final shape (the end positions joined in
/// agent order) and the target formation fitted onto it, as path_figure draws them; with
/// `in_key` false (a second group) without key entries of their own.
void add_formation_outline(Figure& figure, const Eigen::MatrixXd& final_positions,
                           const Eigen::MatrixXd& target_outline, bool in_key = true);

/// Adds `csv`'s series to `figure` with a given label and colour (one series per agent).
void add_error_series(Figure& figure, const std::string& csv, const std::string& value_column, int agents,
                      const std::string& label, const std::string& line_colour);

}  // namespace dcoupling::plot
