#include "dcoupling/sim/measurement.hpp"

#include <cmath>

namespace dcoupling {

bool NoiseModel::is_valid(std::string* why) const {
  if (!std::isfinite(magnitude) || magnitude < 0.0) {
    if (why) *why = "expected a finite noise magnitude >= 0, got " + std::to_string(magnitude);
    return false;
  }
  if (!(dropout >= 0.0 && dropout < 1.0)) {
    if (why) *why = "expected a dropout probability in [0, 1), got " + std::to_string(dropout);
    return false;
  }
  if (!(outlier_probability >= 0.0 && outlier_probability <= 1.0)) {
    if (why) *why = "expected an outlier probability in [0, 1], got " + std::to_string(outlier_probability);
    return false;
  }
  if (!(std::isfinite(outlier_low) && std::isfinite(outlier_high) && 0.0 <= outlier_low && outlier_low <= outlier_high)) {
    if (why)
      *why = "expected outlier magnitudes 0 <= lo <= hi, got [" + std::to_string(outlier_low) + ", " +
             std::to_string(outlier_high) + "]";
    return false;
  }
  return true;
}

std::string NoiseModel::prediction_scope() const {
  if (!has_range_faults()) return "";
  return "noise-free loop: the prediction assumes every range arrives and none is an NLOS outlier; with "
         "dropouts and outliers it is local (a guide, not a guarantee)";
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
