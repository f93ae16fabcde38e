// `dcoupling run SCENARIO.yaml [--out DIR]` and `dcoupling check SCENARIO.yaml`.
#include <filesystem>
#include <iomanip>
#include <iostream>

#include "command.hpp"
#include "dcoupling/io/homing_output.hpp"
#include "dcoupling/io/output_files.hpp"
#include "dcoupling/io/scenario.hpp"

namespace dcoupling::cli {
namespace {

std::string default_out_dir(const std::string& scenario_path) {
  return (std::filesystem::path("out") / std::filesystem::path(scenario_path).stem()).string();
}

void warn_unstable(const HomingPrediction& prediction) {
  if (!prediction.stable)
    std::cerr << "warning: the closed loop C T^T is not Hurwitz (largest eigenvalue real part "
              << prediction.eigenvalues.front().real() << "); expect divergence\n";
}

int run_scenario(const std::string& path, const std::string& out_dir) {
  const io::Scenario scenario = io::load_scenario(path);
  const PreparedHoming prepared = prepare_homing(scenario.homing);
  warn_unstable(prepared.prediction);
  io::HomingCsvRecorder recorder(scenario.homing.dimension());
  const HomingResult result =
      simulate_homing(prepared.problem, prepared.agents, scenario.simulation, scenario.seed, &recorder);
  io::StagedOutput out(out_dir);
  out.write("trajectory.csv", recorder.trajectory_csv());
  out.write("metrics.csv", recorder.metrics_csv());
  out.write("summary.json", io::homing_summary(scenario, prepared, result).dump(2) + "\n");
  out.commit();
  std::cout << "homing: " << to_string(result.status) << " after " << result.steps << " steps (t = " << result.time
            << "), " << prepared.agents.size() << " agent(s); wrote " << out_dir << "/{trajectory.csv,metrics.csv,summary.json}\n";
  return kOk;
}

int check_scenario(const std::string& path) {
  const io::Scenario scenario = io::load_scenario(path);
  const PreparedHoming prepared = prepare_homing(scenario.homing);
  const auto& est = prepared.problem.estimator;
  std::cout << path << ": valid homing scenario\n"
            << "  dimension " << est.dimension() << ", " << est.anchor_count() << " anchors, pairs "
            << est.pair_set().describe() << " (" << est.pairs().size() << ")\n"
            << "  cond(A^T A) = " << std::setprecision(6) << est.gram_condition_number() << "\n"
            << "  closed-loop eigenvalues of C T^T:";
  for (const auto& z : prepared.prediction.eigenvalues) std::cout << " (" << z.real() << (z.imag() < 0 ? "" : "+") << z.imag() << "i)";
  std::cout << "\n  predicted " << (prepared.prediction.stable ? "stable" : "UNSTABLE") << "\n";
  for (std::size_t k = 0; k < prepared.agents.size(); ++k) {
    std::cout << "  agent " << k << " equilibrium [";
    const auto& e = prepared.agents[k].equilibrium;
    for (Eigen::Index i = 0; i < e.size(); ++i) std::cout << (i ? ", " : "") << e[i];
    std::cout << "]\n";
  }
  warn_unstable(prepared.prediction);
  return kOk;
}

}  // namespace

void register_run(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("run", "Simulate a scenario and write trajectory.csv, metrics.csv, summary.json");
  auto scenario = std::make_shared<std::string>();
  auto out = std::make_shared<std::string>();
  cmd->add_option("scenario", *scenario, "Scenario file (YAML)")->required();
  cmd->add_option("--out", *out, "Output folder (default out/<scenario name>); existing files are replaced");
  cmd->callback([&action, scenario, out] {
    action = [scenario, out] { return run_scenario(*scenario, out->empty() ? default_out_dir(*scenario) : *out); };
  });
}

void register_check(CLI::App& app, Action& action) {
  auto* cmd = app.add_subcommand("check", "Validate a scenario and print the prediction without simulating");
  auto scenario = std::make_shared<std::string>();
  cmd->add_option("scenario", *scenario, "Scenario file (YAML)")->required();
  cmd->callback([&action, scenario] { action = [scenario] { return check_scenario(*scenario); }; });
}

}  // namespace dcoupling::cli
