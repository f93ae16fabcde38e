#pragma once
/// Fixed-step explicit integrators for x' = f(x) over any Eigen state (vector or n x m matrix).
#include <Eigen/Core>
#include <utility>

#include "dcoupling/sim/simulation_options.hpp"

namespace dcoupling {

/// Stage buffers, sized once; a step never allocates.
template <class State>
struct IntegratorWorkspace {
  State k1, k2, k3, k4, stage;
  void resize_like(const State& x) {
    k1.resizeLike(x);
    k2.resizeLike(x);
    k3.resizeLike(x);
    k4.resizeLike(x);
    stage.resizeLike(x);
  }
};

/// One step of size dt from x into x_next (which may be x itself: every update is
/// element-wise, so the bits are those of the in-place step). `derivative(x, dx_out,
/// stage_index)` is called with stage_index 0 first at x (so a caller can record what the
/// controller saw at t). Out of place, a caller keeps x_k by swapping buffers, not copying.
template <class State, class Derivative>
void integrate_step(Integrator integrator, Derivative&& derivative, const State& x, State& x_next, double dt,
                    IntegratorWorkspace<State>& ws) {
  if (integrator == Integrator::euler) {
    derivative(x, ws.k1, 0);
    x_next = x + dt * ws.k1;
    return;
  }
  derivative(x, ws.k1, 0);
  ws.stage = x + (0.5 * dt) * ws.k1;
  derivative(ws.stage, ws.k2, 1);
  ws.stage = x + (0.5 * dt) * ws.k2;
  derivative(ws.stage, ws.k3, 2);
  ws.stage = x + dt * ws.k3;
  derivative(ws.stage, ws.k4, 3);
  x_next = x + (dt / 6.0) * (ws.k1 + 2.0 * ws.k2 + 2.0 * ws.k3 + ws.k4);
}

/// One step of size dt in place.
template <class State, class Derivative>
void integrate_step(Integrator integrator, Derivative&& derivative, State& x, double dt,
                    IntegratorWorkspace<State>& ws) {
  integrate_step(integrator, std::forward<Derivative>(derivative), x, x, dt, ws);
}

}  // namespace dcoupling
