// `dcoupling plant SCENARIO.yaml`: the other end of `live`, for software-in-the-loop tests
// (runtime/plant.hpp): simulates the bodies and the radio, sends range lines, applies the
// commands that come back, and writes trajectory.csv, metrics.csv and summary.json as `run`
// does (without figures). In lockstep the folder is `run`'s, byte for byte.
#include <filesystem>
#include <fstream>
#include <iostream>
#include <memory>
#include <sstream>

#include "command.hpp"
#include "console.hpp"
#include "dcoupling/io/detail/summary_json.hpp"
#include "dcoupling/io/homing_output.hpp"
#include "dcoupling/io/number_format.hpp"
#include "dcoupling/io/output_files.hpp"
#include "dcoupling/io/scenario.hpp"
#include "dcoupling/runtime/plant.hpp"
#include "number_checks.hpp"

namespace dcoupling::cli {
namespace {

struct PlantArgs {
  std::string scenario, out, output = "-", commands, spawn, tags;
  bool lockstep = false, wait = false;
  double timeout = 10.0;
  int baud = 115200;
};

int run_plant(const PlantArgs& args) {
  const io::Scenario scenario = io::load_scenario(args.scenario);
  if (scenario.is_formation())
    throw io::InputError(
        {scenario.source, 0, 0}, "task",
        "task: homing (plant simulates homing scenarios; formation scenarios are not live yet)", "formation");
  if (args.spawn.empty() == args.commands.empty())
    throw io::InputError({}, "--commands",
                         "either --commands (where the controller's command lines come from) or --spawn",
                         args.spawn.empty() ? "neither" : "both");
  const auto prepared_owner = scenario.prepared_homing();
  const PreparedHoming& prepared = *prepared_owner;
  const int n = scenario.homing().dimension();
  const std::string out_dir =
      args.out.empty() ? (std::filesystem::path("out") / (scenario_stem(args.scenario) + "_plant")).string()
                       : args.out;
  runtime::PlantOptions options;
  options.lockstep = args.lockstep;
  options.timeout = args.timeout;
  if (!args.tags.empty()) {
    std::vector<std::string> ids;
    std::stringstream in(args.tags);
    for (std::string id; std::getline(in, id, ',');) ids.push_back(id);
    if (ids.size() != prepared.agents.size())
      throw io::InputError({}, "--tags", std::to_string(prepared.agents.size()) + " comma-separated ids",
                           std::to_string(ids.size()));
    options.tags = runtime::IdList(std::move(ids));
  }
  io::OutputFolder folder(out_dir, args.wait);
  io::StagedOutput out(out_dir);
  std::ofstream& trajectory = out.open("trajectory.csv");
  std::ofstream& metrics = out.open("metrics.csv");
  io::HomingCsvStream csv(trajectory, metrics, n, prepared.problem.model.state_column_names(n));

  runtime::SpawnedController child;
  runtime::Channel ranges_out, commands_in;
  if (!args.spawn.empty()) {
    child = runtime::spawn_controller(args.spawn);
  } else {
    commands_in = runtime::open_input(args.commands, args.baud, "--commands");
    ranges_out = runtime::open_output(args.output, args.baud, "--output");
  }
  const runtime::Channel& to = args.spawn.empty() ? ranges_out : child.to_child;
  const runtime::Channel& from = args.spawn.empty() ? commands_in : child.from_child;
  runtime::PlantLink link(to, from, n, prepared.agents, options);
  HomingResult result;
  try {
    result =
        simulate_homing(prepared.problem, prepared.agents, scenario.simulation, scenario.seed, &csv, &link);
  } catch (...) {
    if (child.pid > 0) {
      const int code = runtime::wait_controller(child);
      std::cerr << "plant: the controller exited with " << code << "\n";
    }
    throw;
  }
  int controller_code = 0;
  if (child.pid > 0) controller_code = runtime::wait_controller(child);
  ranges_out = runtime::Channel();  // the end of the range lines: a live on the other end finishes
  csv.flush();
  out.write("summary.json", io::homing_summary(scenario, prepared, result).dump(2) + "\n");
  out.commit();
  folder.commit();
  std::cerr << "plant (" << (args.lockstep ? "lockstep" : "real time") << "): " << to_string(result.status)
            << " after " << result.steps << " steps (t = " << io::rounded_time(result.time) << "), "
            << prepared.agents.size() << " agent(s); " << link.counters().describe() << "; wrote " << out_dir
            << "/{trajectory.csv,metrics.csv,summary.json}\n";
  if (controller_code != 0) {
    std::cerr << "plant: the controller exited with " << controller_code << "\n";
    return kFailure;
  }
  return kOk;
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
