#include "dcoupling/sim/simulation_options.hpp"

#include <cmath>
#include <sstream>

namespace dcoupling {
namespace {
std::string show(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}
}  // namespace

std::string_view to_string(RunStatus status) {
  switch (status) {
    case RunStatus::converged: return "converged";
    case RunStatus::max_time: return "max_time";
    case RunStatus::diverged: return "diverged";
  }
  return "?";
}

std::int64_t SimulationOptions::step_count() const {
  // Whole steps only, so a run never passes `duration` (dt 0.03, duration 1: 33 steps, t = 0.99).
  return static_cast<std::int64_t>(std::floor(duration / dt + 1e-9));
}

bool SimulationOptions::is_valid(std::string* why) const {
  auto fail = [&](std::string msg) {
    if (why) *why = std::move(msg);
    return false;
  };
  if (!std::isfinite(dt) || dt <= 0.0) return fail("dt: expected a finite number > 0, got " + show(dt));
  if (!std::isfinite(duration) || duration <= 0.0)
    return fail("duration: expected a finite number > 0, got " + show(duration));
  if (duration / dt < 1.0 - 1e-9)
    return fail("duration: expected at least one step (>= dt = " + show(dt) + "), got " + show(duration));
  if (!std::isfinite(converged_below) || converged_below < 0.0)
    return fail("converged_below: expected a finite number >= 0, got " + show(converged_below));
  if (!(diverged_above > 0.0))
    return fail("diverged_above: expected a number > 0, got " + show(diverged_above));
  if (record_every < 1) return fail("record_every: expected an integer >= 1, got " + std::to_string(record_every));
  if (duration / dt > static_cast<double>(max_steps))
    return fail("duration/dt: expected at most " + std::to_string(max_steps) + " steps, got " +
                show(duration / dt));
  return true;
}

}  // namespace dcoupling
