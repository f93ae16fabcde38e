// The C++ side of the numpy comparison (bench/peers/compare.py) and of the peak-RSS
// measurement (bench/run.sh): one formation run of m agents on a ring of radius 10, n = 2,
// C = -I, X(0) = X_eq + U[-1, 1] (seed 1), Euler dt 0.01 for a fixed number of steps.
//
//   dcoupling_bench_peer_driver --agents M --steps N [--path fast|measured] [--noise EPS]
//       [--repeat R] [--snapshot-every K] [--start FILE] [--out FILE]
//
// Prints "seconds_per_step median min max" (process CPU time) over R runs. --start writes X_eq and X(0)
// (2n rows of m values) so the peer starts from the same bytes; --out writes the snapshots
// X(0), X(K), X(2K), ..., X(N), 2 rows each, at full precision.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <ctime>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <numbers>
#include <optional>
#include <string>
#include <vector>

#include "dcoupling/sim/formation_scenario.hpp"
#include "dcoupling/sim/formation_simulation.hpp"

using namespace dcoupling;

namespace {

class Snapshots : public FormationObserver {
 public:
  void on_sample(double, const Eigen::MatrixXd& positions, const Eigen::MatrixXd*, double) override {
    states.push_back(positions);
  }
  std::vector<Eigen::MatrixXd> states;
};

void write_rows(std::ostream& os, const Eigen::MatrixXd& m) {
  for (Eigen::Index i = 0; i < m.rows(); ++i) {
    for (Eigen::Index j = 0; j < m.cols(); ++j) os << (j ? " " : "") << m(i, j);
    os << '\n';
  }
}

struct DriverArgs {
  int agents = 16, repeat = 1;
  long steps = 100, snapshot_every = 0;
  double noise = 0.0;
  std::string path = "fast", start_file, out_file;
};

// The command line, or nothing (after a message) when it is not one.
std::optional<DriverArgs> parse_args(int argc, char** argv) {
  DriverArgs args;
  for (int a = 1; a + 1 < argc; a += 2) {
    const std::string key = argv[a], value = argv[a + 1];
    if (key == "--agents")
      args.agents = std::stoi(value);
    else if (key == "--steps")
      args.steps = std::stol(value);
    else if (key == "--path")
      args.path = value;
    else if (key == "--noise")
      args.noise = std::stod(value);
    else if (key == "--repeat")
      args.repeat = std::stoi(value);
    else if (key == "--snapshot-every")
      args.snapshot_every = std::stol(value);
    else if (key == "--start")
      args.start_file = value;
    else if (key == "--out")
      args.out_file = value;
    else {
      std::cerr << "unknown option " << key << "\n";
      return std::nullopt;
    }
  }
  if (args.path != "fast" && args.path != "measured") {
    std::cerr << "--path: expected fast or measured\n";
    return std::nullopt;
  }
  return args;
}

// m agents on a ring of radius 10, C = -I, X(0) = X_eq + U[-1, 1].
FormationScenario ring_scenario(int agents, double noise) {
  FormationScenario s;
  s.formation.resize(2, agents);
  for (int k = 0; k < agents; ++k) {
    const double angle = 2.0 * std::numbers::pi * k / agents;
    s.formation(0, k) = 10.0 * std::cos(angle);
    s.formation(1, k) = 10.0 * std::sin(angle);
  }
  s.law = DistanceCoupledParameters{-Eigen::MatrixXd::Identity(2, 2)};
  s.start.perturbation = 1.0;
  if (noise > 0.0) s.noise = NoiseModel::uniform(noise);
  return s;
}

void write_file(const std::string& path, const std::vector<Eigen::MatrixXd>& blocks) {
  std::ofstream os(path);
  os << std::setprecision(17);
  for (const auto& block : blocks) write_rows(os, block);
}

}  // namespace

int main(int argc, char** argv) {
  const std::optional<DriverArgs> parsed = parse_args(argc, argv);
  if (!parsed) return 2;
  const DriverArgs& args = *parsed;
  const FormationScenario s = ring_scenario(args.agents, args.noise);
  FormationProblem problem = prepare_formation(s);
  // Exact ranges through path (b): each an NLOS outlier of excess U[0, 0] (two draws a range,
  // nothing added), so the loop cannot take the affine path (c).
  if (args.path == "measured" && problem.noise.is_ideal()) problem.noise.outlier_probability = 1.0;
  const Eigen::MatrixXd start = formation_start(s, 1);

  SimulationOptions options;
  options.dt = 0.01;
  options.duration = static_cast<double>(args.steps) * options.dt;
  options.converged_below = 0.0;  // run every step
  options.record_every = static_cast<int>(args.snapshot_every > 0 ? args.snapshot_every : args.steps + 1);

  std::vector<double> per_step;
  Snapshots snapshots;
  for (int r = 0; r < args.repeat; ++r) {
    Snapshots* observer = r == 0 && !args.out_file.empty() ? &snapshots : nullptr;
    const std::clock_t t0 = std::clock();  // process CPU time: the machine may be shared
    const FormationResult result = simulate_formation(problem, start, options, 1, observer);
    const std::clock_t t1 = std::clock();
    if (result.steps != args.steps) {
      std::cerr << "run stopped after " << result.steps << " of " << args.steps << " steps\n";
      return 1;
    }
    per_step.push_back(static_cast<double>(t1 - t0) / CLOCKS_PER_SEC / static_cast<double>(args.steps));
  }
  std::sort(per_step.begin(), per_step.end());
  std::cout << std::setprecision(6) << "seconds_per_step " << per_step[per_step.size() / 2] << " "
            << per_step.front() << " " << per_step.back() << "\n";
  if (!args.start_file.empty()) write_file(args.start_file, {s.formation, start});
  if (!args.out_file.empty()) write_file(args.out_file, snapshots.states);
  return 0;
}
