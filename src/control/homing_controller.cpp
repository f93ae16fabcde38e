#include "dcoupling/control/homing_controller.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <stdexcept>
#include <string>

#include "dcoupling/core/invalid_input.hpp"

namespace dcoupling {

void HomingController::validate(int n) const {
  if (gain.rows() != n || gain.cols() != n)
    throw InvalidInput("gain", "a scalar or a " + value_text(n) + "x" + value_text(n) + " matrix",
                       value_text(gain.rows()) + "x" + value_text(gain.cols()));
  if (!gain.allFinite()) throw InvalidInput("gain", "finite numbers");
}

}  // namespace dcoupling
