#include "dcoupling/sim/simulation_options.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <cmath>
#include <sstream>

#include "dcoupling/core/invalid_input.hpp"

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

void SimulationOptions::validate() const {
  if (!std::isfinite(dt) || dt <= 0.0) throw InvalidInput("simulation.dt", "a finite number > 0", show(dt));
  if (!std::isfinite(duration) || duration <= 0.0)
    throw InvalidInput("simulation.duration", "a finite number > 0", show(duration));
  if (duration / dt < 1.0 - 1e-9)
    throw InvalidInput("simulation.duration", "at least one step (>= dt = " + show(dt) + ")", show(duration));
  if (!std::isfinite(converged_below) || converged_below < 0.0)
    throw InvalidInput("simulation.converged_below", "a finite number >= 0", show(converged_below));
  if (!(diverged_above > 0.0))
    throw InvalidInput("simulation.diverged_above", "a number > 0", show(diverged_above));
  if (record_every < 1)
    throw InvalidInput("simulation.record_every", "an integer >= 1", value_text(record_every));
  if (duration / dt > static_cast<double>(max_steps))
    throw InvalidInput("simulation.duration",
                       "at most simulation.max_steps = " + value_text(max_steps) +
                           " steps of dt (raise max_steps to allow more)",
                       show(duration / dt) + " steps");
}

}  // namespace dcoupling
