#include "dcoupling/control/homing_controller.hpp"

#include <stdexcept>
#include <string>

namespace dcoupling {

void HomingController::validate(int n) const {
  if (gain.rows() != n || gain.cols() != n)
    throw std::invalid_argument("gain: expected a scalar or a " + std::to_string(n) + "x" + std::to_string(n) +
                                " matrix, got " + std::to_string(gain.rows()) + "x" + std::to_string(gain.cols()));
  if (!gain.allFinite()) throw std::invalid_argument("gain: expected finite numbers");
}

}  // namespace dcoupling
