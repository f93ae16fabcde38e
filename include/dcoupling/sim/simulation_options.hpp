#pragma once
/// Fixed-step integration settings and run outcomes shared by every simulator.
#include <atomic>
#include <cstdint>
#include <string>
#include <string_view>

#include "dcoupling/core/integration_scheme.hpp"

namespace dcoupling {

/// Outcome of one run; `worst` orders them diverged > max_time > converged.
enum class RunStatus { converged, max_time, diverged };
std::string_view to_string(RunStatus status);
inline RunStatus worst(RunStatus a, RunStatus b) { return static_cast<int>(a) > static_cast<int>(b) ? a : b; }

struct SimulationOptions {
  Integrator integrator = Integrator::euler;
  double dt = 0.01;
  double duration = 10.0;
  double converged_below = 1e-9;         ///< stop an agent when its error value falls below
  double diverged_above = 1e6;           ///< stop when a state norm exceeds (or is not finite)
  int record_every = 1;                  ///< record every k-th step (the final state always)
  std::int64_t max_steps = 100'000'000;  ///< sanity limit on duration / dt
  /// Polled once per step when set (the Python bindings' Ctrl-C): once true, the run ends
  /// where it is, as if the duration had run out (status max_time).
  const std::atomic<bool>* cancel = nullptr;

  bool cancelled() const { return cancel && cancel->load(std::memory_order_relaxed); }

  std::int64_t step_count() const;
  /// Throws InvalidInput (field "simulation.dt", "simulation.duration", ...) for inconsistent options.
  void validate() const;
};

}  // namespace dcoupling
