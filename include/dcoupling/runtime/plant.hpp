#pragma once
/// `dcoupling plant`: the homing or formation simulator with its estimator and controller
/// replaced by a controller on the other end of two byte channels (HomingControlLink,
/// FormationControlLink; a formation agent's ranges are to the other agents, anchor_id their
/// tags, its own entry not sent). The simulator keeps
/// the bodies, the integrator and the ranging radio (the scenario's noise, outliers and
/// dropouts, from the same seeded draws as `dcoupling run`); the link sends each evaluation's
/// ranges as range lines (one epoch, `t` the step's start time k dt; lost ranges are not sent,
/// and an end line closes an epoch that lacks some) and applies the command that comes back.
///  - lockstep: each epoch waits for its command, so the loop is `dcoupling run`'s, number for
///    number (the lines carry shortest round-trip decimals, which parse back to the same bits).
///  - real time: the step at k dt is taken at k dt on the monotonic clock after the start;
///    the command applied is the newest received (zero before the first), and the counters
///    say how many evaluations had no command for their own epoch yet.
#include <Eigen/Core>
#include <cstdint>
#include <string>
#include <vector>

#include "dcoupling/runtime/range_lines.hpp"
#include "dcoupling/runtime/transport.hpp"
#include "dcoupling/sim/formation_simulation.hpp"
#include "dcoupling/sim/homing_simulation.hpp"

namespace dcoupling::runtime {

struct PlantOptions {
  bool lockstep = true;
  double timeout = 10.0;  ///< lockstep: seconds to wait for a command before giving up
  IdList anchors, tags;   ///< the ids written in the lines (default: indices)
  bool formation = false;  ///< inter-agent ranges: anchor_id is the other agent's tag, no own entry
};

struct PlantCounters {
  std::uint64_t epochs = 0, ranges = 0, lost_ranges = 0;
  std::uint64_t commands = 0;        ///< command lines received
  std::uint64_t bad_commands = 0;    ///< lines that were not a command (skipped)
  std::uint64_t without_fresh = 0;   ///< real time: evaluations whose epoch had no command yet
  std::uint64_t stale_commands = 0;  ///< stale or stopped lines received
  std::string describe() const;
};

class PlantLink : public HomingControlLink, public FormationControlLink {
 public:
  /// `agents`: for the estimate shown before a first command (each agent's first target).
  PlantLink(const Channel& ranges_out, const Channel& commands_in, int dimension,
            const std::vector<HomingAgent>& agents, PlantOptions options);
  /// `first_estimates`: n x agents, the estimate shown before a first command (a formation's
  /// first shape).
  PlantLink(const Channel& ranges_out, const Channel& commands_in, const Eigen::MatrixXd& first_estimates,
            PlantOptions options);
  /// Throws std::runtime_error when the controller closes its output, sends a command of the
  /// wrong size or (lockstep) does not answer within the timeout.
  void exchange(double t, int agent, const Eigen::VectorXd& ranges, Eigen::VectorXd& estimate,
                Eigen::VectorXd* command) override;
  const PlantCounters& counters() const { return counters_; }

 private:
  // Reads what is there (waiting up to `timeout` seconds for something); false at the end.
  bool read_some(double timeout);
  void take_line(std::string_view line);

  const Channel& out_;
  const Channel& in_;
  int n_;
  PlantOptions options_;
  PlantCounters counters_;
  std::int64_t epoch_ = 0;
  std::string lines_, partial_;
  struct Latest {
    Eigen::VectorXd estimate, command;
    double t = -1.0;
    std::int64_t epoch = -1;  ///< the epoch index this command answered (lockstep)
    bool any = false;
  };
  std::vector<Latest> latest_;
  std::uint64_t answers_ = 0;  ///< ok/held commands received (lockstep: one per epoch)
  bool started_ = false;
  double start_ = 0.0, last_t_ = -1.0;
  ParsedCommand parsed_;
};

/// Starts `sh -c command` with its standard input reading `to_child` and standard output
/// writing `from_child` (the plant's ends are returned); the pid is registered with the
/// interrupt cleanup.
struct SpawnedController {
  int pid = -1;
  Channel to_child, from_child;
};
SpawnedController spawn_controller(const std::string& command);
/// Waits for the spawned controller; its exit code (128 + signal when killed).
int wait_controller(SpawnedController& child);

}  // namespace dcoupling::runtime
