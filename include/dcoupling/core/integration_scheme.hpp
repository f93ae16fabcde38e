#pragma once
/// Which fixed-step scheme integrates x' = f(x): the simulators step with it and the
/// predictions check its amplification on the linearised loop, so it sits below both.
#include <string_view>

namespace dcoupling {

enum class Integrator { euler, rk4 };
inline std::string_view to_string(Integrator integrator) {
  return integrator == Integrator::euler ? "euler" : "rk4";
}

}  // namespace dcoupling
