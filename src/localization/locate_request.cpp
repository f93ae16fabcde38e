// The requests' rules (LocateRequest::validate, CalibrateRequest::validate: the one home of
// the options' rules for the command line and Python), resolve(): a request into settings,
// and what each filter runs with from the settings.
#include <cmath>
#include <string>
#include <tuple>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/core/shape_text.hpp"
#include "dcoupling/localization/locate_pipeline.hpp"

namespace dcoupling {

const char* to_string(SmoothCovariance c) { return c == SmoothCovariance::rts ? "rts" : "filtered"; }
const char* to_string(PatternBelow p) { return p == PatternBelow::off ? "off" : "hold"; }

std::string spelled(const OptionSpelling& spell, std::string_view option) {
  return spell ? spell(option) : std::string(option);
}

namespace {

// The rules locate and calibrate share: the dimension, a height whose square does not overflow.
void check_dimension_and_height(int dimension, const std::optional<double>& height,
                                const OptionSpelling& spell) {
  const auto name = [&](std::string_view option) { return spelled(spell, option); };
  if (dimension != 0 && dimension != 2 && dimension != 3)
    throw InvalidInput(name("dimension"), "2 or 3", value_text(dimension));
  if (height && !(std::abs(*height) <= 1e6))
    throw InvalidInput(name("height"),
                       "a finite height within +-1e6 (a larger one overflows the squared ranges)",
                       number_text(*height));
}

}  // namespace

void CalibrateRequest::validate(int anchor_dimension, const OptionSpelling& spell) const {
  const auto name = [&](std::string_view option) { return spelled(spell, option); };
  check_dimension_and_height(dimension, height, spell);
  if (height && anchor_dimension != 3)
    throw InvalidInput(name("height"), "anchors with a z column (the height is the tag's z)",
                       value_text(anchor_dimension) + "-D anchors");
  if (pattern_harmonics != std::vector<int>{2} && pattern_harmonics != std::vector<int>{1, 2}) {
    std::string got;
    for (const int h : pattern_harmonics) got += (got.empty() ? "" : ",") + value_text(h);
    throw InvalidInput(name("pattern_harmonics"), "2 or 1,2", got.empty() ? "none" : got);
  }
  if (!(std::isfinite(pattern_min_speed) && pattern_min_speed >= 0))
    throw InvalidInput(name("pattern_min_speed"), "a finite number >= 0 (m/s)",
                       number_text(pattern_min_speed));
}

void LocateRequest::validate(int anchor_count, int anchor_dimension, const OptionSpelling& spell) const {
  const auto name = [&](std::string_view option) { return spelled(spell, option); };
  const auto at_least = [&](std::string_view option, double value, double low, bool strict,
                            const char* unit) {
    if (std::isfinite(value) && (strict ? value > low : value >= low)) return;
    throw InvalidInput(name(option),
                       std::string("a finite number ") + (strict ? "> " : ">= ") + number_text(low) + unit,
                       number_text(value));
  };
  check_dimension_and_height(dimension, height, spell);
  if (tdoa && bias)
    throw InvalidInput(
        name("bias"),
        "ranges (a bias table is per anchor and tag; " + name("tdoa") + " differences have none)",
        name("tdoa"));
  if (tdoa && !weights.empty())
    throw InvalidInput(name("weights"),
                       "ranges (per-anchor range sigmas; for " + name("tdoa") + " give " +
                           name("range_sigma") + ", the sigma of one difference)",
                       name("tdoa"));
  if (rigid_body && !(track || smooth))
    throw InvalidInput(name("rigid_body"), "only with " + name("track") + " or " + name("smooth"),
                       "single-epoch fixes");
  if (rigid_body && tdoa)
    throw InvalidInput(name("rigid_body"), "ranges (the rigid-body tracker takes ranges)", name("tdoa"));
  if (rigid_body && anchor_dimension == 3 && !height && dimension != 2)
    throw InvalidInput(name("rigid_body"),
                       "a planar solve (" + name("height") + " Z or " + name("dimension") + " 2)",
                       "a 3-D solve");
  if (refine && (track || smooth))
    throw InvalidInput(name("refine"),
                       "single-epoch fixes (" + name(track ? "track" : "smooth") + " fits the ranges itself)",
                       "both");
  if (!weights.empty() && !refine)
    throw InvalidInput(name("weights"), "only with " + name("refine") + " (they weight the refinement)",
                       "no " + name("refine"));
  if (smooth_covariance && !smooth)
    throw InvalidInput(name("smooth_covariance"), "only with " + name("smooth"), "no " + name("smooth"));
  if (smooth_lag && !smooth)
    throw InvalidInput(name("smooth_lag"), "only with " + name("smooth"), "no " + name("smooth"));
  if (smooth_lag) at_least("smooth_lag", *smooth_lag, 0, true, " (seconds)");
  if ((nlos_seed || nlos_extra) && !inject_nlos)
    throw InvalidInput(name(nlos_seed ? "nlos_seed" : "nlos_extra"), "only with " + name("inject_nlos"),
                       "no " + name("inject_nlos"));
  if (!(min_flatness >= 0 && min_flatness <= 0.999))
    throw InvalidInput(name("min_flatness"), "a number in [0, 0.999]", number_text(min_flatness));
  at_least("robust_threshold", robust_threshold, 0, true, " (metres)");
  if (range_sigma) at_least("range_sigma", *range_sigma, 0, true, " (metres)");
  at_least("process_noise", process_noise, 0, false, " (m^2/s^3)");
  at_least("gate", gate, 0, false, " (standard deviations)");
  at_least("pattern_min_speed", pattern_min_speed, 0, false, " (m/s)");
  if (inject_nlos && !(*inject_nlos >= 0 && *inject_nlos <= 1))
    throw InvalidInput(name("inject_nlos"), "a fraction in [0, 1]", number_text(*inject_nlos));
  if (nlos_extra) {
    const auto [lo, hi] = *nlos_extra;
    if (!(std::isfinite(lo) && std::isfinite(hi) && lo >= 0 && hi >= lo))
      throw InvalidInput(name("nlos_extra"), "MIN:MAX with 0 <= MIN <= MAX (metres)",
                         number_text(lo) + ":" + number_text(hi));
  }
  if (!weights.empty()) {
    if (static_cast<int>(weights.size()) != anchor_count)
      throw InvalidInput(name("weights"), "one sigma per anchor (" + value_text(anchor_count) + ")",
                         value_text(weights.size()));
    for (std::size_t i = 0; i < weights.size(); ++i)
      if (!(weights[i] > 0 && std::isfinite(weights[i])))
        throw InvalidInput(name("weights"), {i}, "a finite sigma > 0 (metres)", number_text(weights[i]));
  }
  (void)anchor_dimension;  // the anchors' own rules are the localizer's (resolve)
}

std::optional<NlosInjection> LocateRequest::nlos() const {
  if (!inject_nlos) return std::nullopt;
  NlosInjection n;
  n.fraction = *inject_nlos;
  if (nlos_seed) n.seed = *nlos_seed;
  if (nlos_extra) std::tie(n.min_extra, n.max_extra) = *nlos_extra;
  return n;
}

TrackerOptions LocateSettings::tracker_options() const {
  TrackerOptions options = tracker;  // the solve's geometry is the localizer's
  options.dimension = localizer.dimension;
  options.tag_height = localizer.tag_height;
  options.min_flatness = localizer.min_flatness;
  return options;
}

TdoaOptions LocateSettings::tdoa_options() const {
  TdoaOptions options;
  options.dimension = localizer.dimension;
  options.tag_height = localizer.tag_height;
  options.min_flatness = localizer.min_flatness;
  options.sigma = localizer.default_range_sigma;
  options.robust = localizer.robust;
  options.robust_threshold = localizer.robust_threshold;
  options.robust_fit = localizer.robust_fit;
  return options;
}

LocateSettings resolve(const LocateRequest& request, int anchor_count, int anchor_dimension,
                       const OptionSpelling& spell) {
  request.validate(anchor_count, anchor_dimension, spell);
  LocateSettings settings;
  settings.localizer.dimension = request.height && request.dimension == 0 ? 2 : request.dimension;
  settings.localizer.tag_height = request.height;
  settings.localizer.refine = request.refine;
  settings.localizer.range_sigma = request.weights;
  settings.localizer.min_flatness = request.min_flatness;
  settings.localizer.robust = request.robust;
  settings.localizer.robust_threshold = request.robust_threshold;
  settings.track = request.track || request.smooth;
  settings.tdoa = request.tdoa;
  settings.smooth = request.smooth;
  settings.smooth_covariance = request.smooth_covariance.value_or(SmoothCovariance::filtered);
  settings.smooth_lag = request.smooth_lag;
  settings.tracker.process_noise = request.process_noise;
  settings.tracker.gate = request.gate;
  settings.tracker.robust_threshold = request.robust_threshold;
  settings.tracker.pattern_min_speed = request.pattern_min_speed;
  settings.tracker.pattern_hold_heading = request.pattern_below == PatternBelow::hold;
  settings.tracker.pattern_jacobian = request.pattern_jacobian;
  if (request.range_sigma) {
    settings.localizer.default_range_sigma = *request.range_sigma;
    settings.tracker.range_sigma = *request.range_sigma;
  }
  settings.nlos = request.nlos();
  settings.tracker.dimension = settings.localizer.dimension;
  settings.tracker.tag_height = settings.localizer.tag_height;
  settings.tracker.min_flatness = settings.localizer.min_flatness;
  if (settings.track) settings.tracker.validate(anchor_count, anchor_dimension);
  return settings;
}

}  // namespace dcoupling
