// `dcoupling live SCENARIO.yaml`: the controller in a robot's loop (runtime/live_session.hpp):
// range lines in (standard input, a file or FIFO, udp://, a serial device), one JSON command
// line per completed epoch out, flushed at once. Exit: 0 at the end of the input, 2 for bad
// options or (--strict) a malformed line, 130/143 after SIGINT/SIGTERM (zero commands first).
#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <iostream>
#include <memory>
#include <sstream>
#include <variant>

#include "command.hpp"
#include "dcoupling/runtime/dds_ranges.hpp"
#include "dcoupling/runtime/transport.hpp"
#include "dcoupling/scenario/scenario.hpp"
#include "key_location.hpp"
#include "number_checks.hpp"
#ifdef DCOUPLING_HAVE_DDS
#include "../dds/dds_module.hpp"
#endif

namespace dcoupling::cli {
namespace {

struct LiveArgs {
  std::string scenario, input = "-", output = "-";
  int baud = 115200;
  bool track = false, strict = false, per_epoch = false;
  double watchdog_ms = 0.0;
  std::string tags, anchor_ids, dds, dds_frame = "anchors";
  std::optional<double> range_sigma;
};

std::vector<std::string> split_ids(const std::string& text) {
  std::vector<std::string> ids;
  std::stringstream in(text);
  for (std::string id; std::getline(in, id, ',');) ids.push_back(id);
  return ids;
}

runtime::IdList id_list(const std::string& text, int count, const char* option, const char* what) {
  if (text.empty()) return runtime::IdList::numbered(count);
  auto ids = split_ids(text);
  if (static_cast<int>(ids.size()) != count)
    throw io::InputError({}, option, std::to_string(count) + " comma-separated ids, one per " + what,
                         std::to_string(ids.size()) + " ('" + text + "')");
  return runtime::IdList(std::move(ids));
}

// What live refuses for a formation, and why (docs: README "On a robot").
void check_live_formation(const scenario::Scenario& scenario, const FormationProblem& formation,
                          const LiveArgs& args) {
  if (!std::holds_alternative<DistanceCoupledFormation>(formation.controller))
    throw io::InputError(key_location(scenario, {"controller", "law"}), "controller.law",
                         "distance-coupled (live answers agent k's ranges alone; the gradient law's u_k = "
                         "k sum_j (d_kj^2 - d*_kj^2) (x_j - x_k) also needs the directions x_j - x_k, "
                         "which range lines do not carry)",
                         std::string(formation.law_name()));
  if (args.track)
    throw io::InputError({}, "--track",
                         "a homing scenario (the tracker fits a moving tag to fixed anchors, and a "
                         "formation's anchors are the other agents, which move; the law's convergence "
                         "rests on its affine estimate x_k = W d_k^2 + c, eq:formation_control, which "
                         "live uses per epoch)",
                         "a formation scenario");
  if (!args.anchor_ids.empty())
    throw io::InputError({}, "--anchor-ids",
                         "a homing scenario (a formation's anchors are its agents: --tags)", args.anchor_ids);
}

// `--input dds://TOPIC`: the range records of a DDS topic as range lines through a pipe, whose
// read end becomes `input` (runtime/dds_ranges.hpp).
std::unique_ptr<runtime::DdsRangeInput> subscribe_ranges(const std::string& spec, runtime::Channel& input) {
#ifdef DCOUPLING_HAVE_DDS
  const std::string topic = spec.substr(6);
  if (topic.empty())
    throw io::InputError({}, "--input", "dds://TOPIC, a DDS topic name (rt/NAME for a ROS 2 topic /NAME)",
                         spec);
  int fds[2];
  if (::pipe2(fds, O_CLOEXEC) != 0)
    throw std::runtime_error(std::string("cannot create a pipe: ") + std::strerror(errno));
  input = runtime::Channel(fds[0], runtime::Channel::Kind::pipe, spec);
  try {
    return make_dds_range_input(topic, fds[1]);
  } catch (...) {
    ::close(fds[1]);
    throw;
  }
#else
  static_cast<void>(input);
  throw io::InputError(
      {}, "--input",
      "a dcoupling built with Cyclone DDS for dds:// (Debian: cyclonedds-dev cyclonedds-tools)", spec);
#endif
}

int run_live(const LiveArgs& args) {
  const scenario::Scenario scenario = scenario::load_scenario(args.scenario);
  runtime::LiveOptions options;
  options.track = args.track;
  options.range_sigma = args.range_sigma;
  options.dt = scenario.simulation.dt;
  std::shared_ptr<const PreparedHoming> prepared;
  std::shared_ptr<const FormationProblem> formation;
  std::optional<runtime::LiveController> built;
  if (scenario.is_formation()) {
    formation = scenario.formation_problem();
    check_live_formation(scenario, *formation, args);
    built.emplace(*formation, options);
  } else {
    prepared = scenario.prepared_homing();
    built.emplace(*prepared, options);
  }
  runtime::LiveController& controller = *built;
  runtime::IdList tags = id_list(args.tags, controller.agent_count(), "--tags", "agent of the scenario");
  runtime::RangeLineParser parser(controller.formation() ? tags
                                                         : id_list(args.anchor_ids, controller.anchor_count(),
                                                                   "--anchor-ids", "anchor of the scenario"),
                                  tags);
  runtime::Channel input;
  std::unique_ptr<runtime::DdsRangeInput> dds_ranges;  // declared after input: unsubscribed first
  if (args.input.rfind("dds://", 0) == 0)
    dds_ranges = subscribe_ranges(args.input, input);
  else
    input = runtime::open_input(args.input, args.baud);
  const runtime::Channel output = runtime::open_output(args.output, args.baud, "--output");
  runtime::ChannelSink sink(output);
  runtime::LiveSessionOptions session_options;
  session_options.source = input.name();
  session_options.strict = args.strict;
  session_options.watchdog = args.watchdog_ms / 1e3;
  session_options.period = controller.control().sampled() && !args.per_epoch;
  runtime::LiveSession session(controller, std::move(parser), sink, session_options,
                               [](const std::string& message) { std::cerr << message << "\n"; });
#ifdef DCOUPLING_HAVE_DDS
  std::unique_ptr<runtime::CommandObserver> dds;
  if (!args.dds.empty()) {
    std::string topics;
    dds = make_dds_publisher(controller.agent_count(), runtime::DdsOptions{args.dds, args.dds_frame, -1}, topics);
    session.add_observer(*dds);
    std::cerr << "live: publishing " << topics << ", ... (DDS)\n";
  }
#else
  if (!args.dds.empty())
    throw io::InputError({}, "--dds",
                         "a dcoupling built with Cyclone DDS (Debian: cyclonedds-dev cyclonedds-tools)",
                         args.dds);
#endif
  const runtime::StopSignals stop;
  if (input.datagram() || dds_ranges) std::cerr << "live: listening on " << input.name() << "\n";
  int code = kOk;
  try {
    code = runtime::run_live(session, input, stop);
  } catch (const io::InputError&) {
    session.stop(runtime::monotonic_seconds());  // --strict: the robot stops before the error
    std::cerr << "live: " << session.counters().describe() << "\n";
    throw;
  }
  std::cerr << "live: " << session.counters().describe() << "\n";
  return code;
}

}  // namespace

void register_live(CLI::App* cmd, Action& action) {
  auto args = std::make_shared<LiveArgs>();
  cmd->add_option("scenario", args->scenario, "Scenario file (YAML): anchors, gain, agents and their targets")
      ->required();
  cmd->add_option("--input", args->input,
                  "Range lines t,epoch,anchor_id,tag_id,range: - (standard input), a file or FIFO, "
                  "udp://127.0.0.1:PORT, a serial device /dev/tty*, or dds://TOPIC (dcoupling_msgs/msg/Range "
                  "records on a DDS topic, e.g. dds://rt/robot1/ranges)")
      ->capture_default_str();
  cmd->add_option("--output", args->output,
                  "Command lines: - (standard output), a file, or udp://127.0.0.1:PORT")
      ->capture_default_str();
  cmd->add_option("--baud", args->baud, "Serial devices: the baud rate")->capture_default_str();
  cmd->add_flag("--track", args->track,
                "Estimate with the tracking filter (EKF on the ranges) instead of single-epoch fixes");
  cmd->add_option("--range-sigma", args->range_sigma,
                  "With --track: the range standard deviation (m; default from the scenario's noise)")
      ->check(positive_number());
  cmd->add_flag("--strict", args->strict, "Stop at the first malformed line (exit 2) instead of skipping it");
  cmd->add_option(
         "--watchdog", args->watchdog_ms,
         "Milliseconds without ranges after which an agent gets a zero command (status stale); 0: off")
      ->check(nonnegative_number());
  cmd->add_option("--tags", args->tags,
                  "The agents' tag ids in the tag_id column, comma-separated (default 0,1,...)");
  cmd->add_option("--anchor-ids", args->anchor_ids,
                  "The anchors' ids in the anchor_id column, comma-separated (default 0,1,...)");
  cmd->add_flag("--per-epoch", args->per_epoch,
                "With control.period: still one command per epoch (the plant holds and delays, as in run)");
  cmd->add_option(
      "--dds", args->dds,
      "Also publish ROS 2 topics through DDS: rt/NAME/agent<k>/pose (PoseWithCovarianceStamped) and "
      "rt/NAME/agent<k>/cmd_vel (Twist)");
  cmd->add_option("--dds-frame", args->dds_frame, "With --dds: the poses' header.frame_id")
      ->capture_default_str();
  cmd->callback([&action, args] { action = [args] { return run_live(*args); }; });
}

}  // namespace dcoupling::cli
