#pragma once
/// Sampled-data control with delay (scenario keys `control.period`, `control.delay`): the
/// controller samples the ranges and computes its command at t = k T only, a zero-order hold
/// keeps it over [k T, (k + 1) T), and with delay d the command applied over that interval
/// is the one computed at (k - d) T; before the first d commands exist the applied command
/// is 0. period 0 means the controller runs at every evaluation of the integrator, as in
/// the paper's continuous loop.
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <sstream>
#include <string>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/core/shape_text.hpp"

namespace dcoupling {

struct SampledControl {
  double period = 0.0;  ///< T, seconds; 0: continuous (every integrator evaluation)
  int delay = 0;        ///< d, whole periods between measurement and actuation

  bool sampled() const { return period > 0.0; }

  /// Simulation steps per period (T / dt rounded); call only after validate_for(dt).
  std::int64_t steps_per_period(double dt) const {
    return static_cast<std::int64_t>(std::llround(period / dt));
  }
  /// T must be 0 or a positive whole multiple of dt (within 1e-9 relative); d >= 0;
  /// d > 0 needs a period. Throws InvalidInput (field "control.period" or "control.delay").
  void validate_for(double dt) const {
    auto show = [](double v) {
      std::ostringstream os;
      os << v;
      return os.str();
    };
    if (delay < 0) throw InvalidInput("control.delay", "an integer >= 0", value_text(delay));
    if (period == 0.0) {
      if (delay > 0) throw InvalidInput("control.delay", "a control.period to count the delay in");
      return;
    }
    if (!std::isfinite(period) || period < 0.0)
      throw InvalidInput("control.period", "a finite number > 0", show(period));
    const double ratio = period / dt;
    const double whole = std::round(ratio);
    if (whole < 1.0 || std::abs(ratio - whole) > 1e-9 * std::max(1.0, ratio))
      throw InvalidInput("control.period",
                         "a positive whole multiple of simulation.dt = " + show(dt) +
                             " (the controller runs on simulation steps)",
                         show(period) + " = " + show(ratio) + " dt");
  }
};

}  // namespace dcoupling
