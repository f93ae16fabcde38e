#pragma once
/// Time-varying targets (homing waypoints, formation schedules): when a switch takes effect.
#include <cmath>
#include <cstdint>

namespace dcoupling {

/// The first simulation step whose start time k dt is at or after t (to within 1e-9 dt, so
/// t = 0.5 with dt = 0.01 is step 50 although 0.5 / 0.01 rounds above 50). The target in force
/// over step k is the last one whose switch step is <= k: piecewise constant, held over a step
/// (every RK4 stage of a step sees the same target) and, under sampled control, read at samples.
inline std::int64_t switch_step(double t, double dt) {
  return static_cast<std::int64_t>(std::ceil(t / dt - 1e-9));
}

}  // namespace dcoupling
