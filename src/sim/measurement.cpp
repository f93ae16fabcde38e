#include "dcoupling/sim/measurement.hpp"

#include <cmath>

namespace dcoupling {

bool NoiseModel::is_valid(std::string* why) const {
  if (!std::isfinite(magnitude) || magnitude < 0.0) {
    if (why) *why = "expected a finite noise magnitude >= 0, got " + std::to_string(magnitude);
    return false;
  }
  return true;
}

std::string NoiseModel::name() const {
  switch (kind) {
    case Kind::none: return "none";
    case Kind::uniform: return "uniform";
    case Kind::gaussian: return "gaussian";
  }
  return "?";
}

}  // namespace dcoupling
