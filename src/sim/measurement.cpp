#include "dcoupling/sim/measurement.hpp"

#include <cmath>

#include "dcoupling/core/invalid_input.hpp"

namespace dcoupling {

void NoiseModel::validate() const {
  if (!std::isfinite(magnitude) || magnitude < 0.0)
    throw InvalidInput("noise", "a finite noise magnitude >= 0", std::to_string(magnitude));
  if (!(dropout >= 0.0 && dropout < 1.0))
    throw InvalidInput("noise", "a dropout probability in [0, 1)", std::to_string(dropout));
  if (!(outlier_probability >= 0.0 && outlier_probability <= 1.0))
    throw InvalidInput("noise", "an outlier probability in [0, 1]", std::to_string(outlier_probability));
  if (!(std::isfinite(outlier_low) && std::isfinite(outlier_high) && 0.0 <= outlier_low &&
        outlier_low <= outlier_high))
    throw InvalidInput("noise", "outlier magnitudes 0 <= lo <= hi",
                       "[" + std::to_string(outlier_low) + ", " + std::to_string(outlier_high) + "]");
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
