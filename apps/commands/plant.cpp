// `dcoupling plant SCENARIO.yaml`: the other end of `live`, for software-in-the-loop tests
// (runtime/plant.hpp): simulates the bodies and the radio, sends range lines, applies the
// commands that come back, and writes trajectory.csv, metrics.csv and summary.json as `run`
// does (without figures). Homing and formation (the distance-coupled law) scenarios. In
// lockstep the folder is `run`'s, byte for byte.
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>
#include <variant>

#include "command.hpp"
#include "console.hpp"
#include "dcoupling/io/number_format.hpp"
#include "dcoupling/io/output_files.hpp"
#include "dcoupling/runtime/plant.hpp"
#include "dcoupling/scenario/detail/summary_json.hpp"
#include "dcoupling/scenario/formation_output.hpp"
#include "dcoupling/scenario/homing_output.hpp"
#include "dcoupling/scenario/scenario.hpp"
#include "dcoupling/sim/formation_scenario.hpp"
#include "dcoupling/studies/formation_prediction.hpp"
#include "key_location.hpp"
#include "number_checks.hpp"

namespace dcoupling::cli {
namespace {

struct PlantArgs {
  std::string scenario, out, output = "-", commands, spawn, tags;
  bool lockstep = false, wait = false;
  double timeout = 10.0;
  int baud = 115200;
};

// The two channels to the controller: a spawned one's pipes, or --output and --commands.
struct ControllerEnds {
  runtime::SpawnedController child;
  runtime::Channel ranges_out, commands_in;
  const runtime::Channel& to() const { return child.pid > 0 ? child.to_child : ranges_out; }
  const runtime::Channel& from() const { return child.pid > 0 ? child.from_child : commands_in; }
};

void open_ends(const PlantArgs& args, ControllerEnds& ends) {
  if (!args.spawn.empty()) {
    ends.child = runtime::spawn_controller(args.spawn);
  } else {
    ends.commands_in = runtime::open_input(args.commands, args.baud, "--commands");
    ends.ranges_out = runtime::open_output(args.output, args.baud, "--output");
  }
}

// Runs the simulation; on an error the spawned controller is waited for (and said) first.
// Returns the controller's exit code (0 without one); the range lines are closed after.
template <class Simulate>
int simulate_with(ControllerEnds& ends, Simulate&& simulate) {
  try {
    simulate();
  } catch (...) {
    if (ends.child.pid > 0) {
      const int code = runtime::wait_controller(ends.child);
      std::cerr << "plant: the controller exited with " << code << "\n";
    }
    throw;
  }
  int code = 0;
  if (ends.child.pid > 0) code = runtime::wait_controller(ends.child);
  ends.ranges_out = runtime::Channel();  // the end of the range lines: a live on the other end finishes
  return code;
}

int controller_exit(int code) {
  if (code == 0) return kOk;
  std::cerr << "plant: the controller exited with " << code << "\n";
  return kFailure;
}

runtime::PlantOptions plant_options(const PlantArgs& args, std::size_t agents) {
  runtime::PlantOptions options;
  options.lockstep = args.lockstep;
  options.timeout = args.timeout;
  if (!args.tags.empty()) {
    std::vector<std::string> ids;
    std::stringstream in(args.tags);
    for (std::string id; std::getline(in, id, ',');) ids.push_back(id);
    if (ids.size() != agents)
      throw io::InputError({}, "--tags", std::to_string(agents) + " comma-separated ids",
                           std::to_string(ids.size()));
    options.tags = runtime::IdList(std::move(ids));
  }
  return options;
}

std::string plant_folder(const PlantArgs& args) {
  return args.out.empty()
             ? (std::filesystem::path("out") / (scenario_stem(args.scenario) + "_plant")).string()
             : args.out;
}

// A formation: the bodies and the inter-agent ranging here, the distance-coupled law's
// estimates and commands from the controller (FormationControlLink); the folder is run's.
int run_formation_plant(const PlantArgs& args, const scenario::Scenario& scenario) {
  const auto problem_owner = scenario.formation_problem();
  const FormationProblem& problem = *problem_owner;
  if (!std::holds_alternative<DistanceCoupledFormation>(problem.controller))
    throw io::InputError(key_location(scenario, {"controller", "law"}), "controller.law",
                         "distance-coupled (the controller on the other end answers each agent's ranges with "
                         "its estimate and command; the gradient law needs relative positions, not ranges)",
                         std::string(problem.law_name()));
  if (problem.safety)
    throw io::InputError(
        key_location(scenario, {"safety"}), "safety",
        "no safety: block (the safety filter belongs to the controller, which plant does not run)",
        "a safety: block");
  const Eigen::MatrixXd start = formation_start(scenario.formation(), scenario.seed);
  const auto prediction = predict_formation(problem, scenario.formation(), scenario.simulation, start);
  const int n = problem.dimension(), m = problem.agent_count();
  runtime::PlantOptions options = plant_options(args, static_cast<std::size_t>(m));
  options.formation = true;
  const std::string out_dir = plant_folder(args);
  io::OutputFolder folder(out_dir, args.wait);
  io::StagedOutput out(out_dir);
  std::ofstream& trajectory = out.open("trajectory.csv");
  std::ofstream& metrics = out.open("metrics.csv");
  scenario::FormationCsvStream csv(trajectory, metrics, n, true, problem.model.state_column_names(n));
  ControllerEnds ends;
  open_ends(args, ends);
  runtime::PlantLink link(ends.to(), ends.from(), problem.target_in_force(0), options);
  FormationResult result;
  const int code = simulate_with(ends, [&] {
    result = simulate_formation(problem, start, scenario.simulation, scenario.seed, &csv, &link);
  });
  csv.flush();
  out.write("summary.json",
            scenario::formation_summary(scenario, problem, start, result, prediction).dump(2) + "\n");
  out.commit();
  folder.commit();
  std::cerr << "plant (" << (args.lockstep ? "lockstep" : "real time") << "): formation "
            << to_string(result.status) << " after " << result.steps
            << " steps (t = " << io::rounded_time(result.time) << "), " << m << " agents, W "
            << io::format_number(result.initial_W) << " -> " << io::format_number(result.final_W) << "; "
            << link.counters().describe() << "; wrote " << out_dir
            << "/{trajectory.csv,metrics.csv,summary.json}\n";
  return controller_exit(code);
}

int run_plant(const PlantArgs& args) {
  const scenario::Scenario scenario = scenario::load_scenario(args.scenario);
  if (args.spawn.empty() == args.commands.empty())
    throw io::InputError({}, "--commands",
                         "either --commands (where the controller's command lines come from) or --spawn",
                         args.spawn.empty() ? "neither" : "both");
  if (scenario.is_formation()) return run_formation_plant(args, scenario);
  const auto prepared_owner = scenario.prepared_homing();
  const PreparedHoming& prepared = *prepared_owner;
  const int n = scenario.homing().dimension();
  const runtime::PlantOptions options = plant_options(args, prepared.agents.size());
  const std::string out_dir = plant_folder(args);
  io::OutputFolder folder(out_dir, args.wait);
  io::StagedOutput out(out_dir);
  std::ofstream& trajectory = out.open("trajectory.csv");
  std::ofstream& metrics = out.open("metrics.csv");
  scenario::HomingCsvStream csv(trajectory, metrics, n, prepared.problem.model.state_column_names(n));
  ControllerEnds ends;
  open_ends(args, ends);
  runtime::PlantLink link(ends.to(), ends.from(), n, prepared.agents, options);
  HomingResult result;
  const int code = simulate_with(ends, [&] {
    result =
        simulate_homing(prepared.problem, prepared.agents, scenario.simulation, scenario.seed, &csv, &link);
  });
  csv.flush();
  out.write("summary.json", scenario::homing_summary(scenario, prepared, result).dump(2) + "\n");
  out.commit();
  folder.commit();
  std::cerr << "plant (" << (args.lockstep ? "lockstep" : "real time") << "): " << to_string(result.status)
            << " after " << result.steps << " steps (t = " << io::rounded_time(result.time) << "), "
            << prepared.agents.size() << " agent(s); " << link.counters().describe() << "; wrote " << out_dir
            << "/{trajectory.csv,metrics.csv,summary.json}\n";
  return controller_exit(code);
}

}  // namespace

void register_plant(CLI::App* cmd, Action& action) {
  auto args = std::make_shared<PlantArgs>();
  cmd->add_option("scenario", args->scenario, "Scenario file (YAML)")->required();
  cmd->add_option(
      "--out", args->out,
      "Output folder for trajectory.csv, metrics.csv, summary.json (default out/<scenario name>_plant)");
  cmd->add_flag(
      "--lockstep", args->lockstep,
      "Send the next epoch only when the last one's command came: the loop is `run`'s, number for number");
  cmd->add_option(
      "--spawn", args->spawn,
      "Start this controller command (sh -c) with its standard input and output as the two channels");
  cmd->add_option("--output", args->output,
                  "Range lines: - (standard output), a file or FIFO, udp://127.0.0.1:PORT")
      ->capture_default_str();
  cmd->add_option("--commands", args->commands,
                  "Command lines from the controller: a FIFO, a file, udp://127.0.0.1:PORT (bound)");
  cmd->add_option("--timeout", args->timeout, "Lockstep: seconds to wait for a command before giving up")
      ->capture_default_str()
      ->check(positive_number());
  cmd->add_option("--tags", args->tags, "The agents' tag ids written in the tag_id column (default 0,1,...)");
  cmd->add_option("--baud", args->baud, "Serial devices: the baud rate")->capture_default_str();
  add_wait_flag(cmd, args->wait);
  cmd->callback([&action, args] { action = [args] { return run_plant(*args); }; });
}

}  // namespace dcoupling::cli
