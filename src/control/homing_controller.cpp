#include "dcoupling/control/homing_controller.hpp"

#include <stdexcept>
#include <string>

#include "dcoupling/core/invalid_input.hpp"

namespace dcoupling {

void HomingController::validate(int n) const {
  if (gain.rows() != n || gain.cols() != n)
    throw InvalidInput("gain", "a scalar or a " + std::to_string(n) + "x" + std::to_string(n) + " matrix",
                       std::to_string(gain.rows()) + "x" + std::to_string(gain.cols()));
  if (!gain.allFinite()) throw InvalidInput("gain", "finite numbers");
}

}  // namespace dcoupling
