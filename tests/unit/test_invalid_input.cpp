// The core's structured error: the field, the entries at fault, expected and got as data,
// and the message composed from them (what io pins to a FILE:LINE:COL without reading it).
#include <gtest/gtest.h>

#include <Eigen/Core>
#include <functional>
#include <string>

#include "dcoupling/control/formation_controller.hpp"
#include "dcoupling/control/gradient_formation.hpp"
#include "dcoupling/control/homing_controller.hpp"
#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/core/shape_text.hpp"
#include "dcoupling/estimation/distance_coupled_estimator.hpp"
#include "dcoupling/geometry/kabsch.hpp"
#include "dcoupling/scenario/scenario_override.hpp"
#include "dcoupling/sim/measurement.hpp"
#include "dcoupling/studies/sweep.hpp"

using namespace dcoupling;

namespace {

InvalidInput caught(const std::function<void()>& f) {
  try {
    f();
  } catch (const InvalidInput& e) {
    return e;
  }
  ADD_FAILURE() << "expected an InvalidInput";
  return InvalidInput("none", "nothing");
}

Eigen::MatrixXd square_with_repeat() {
  Eigen::MatrixXd a(2, 4);
  a << 0, 1, 0, 1,  //
      0, 0, 0, 1;   // points 0 and 2 coincide
  return a;
}

}  // namespace

TEST(InvalidInput, MessageIsComposedFromItsParts) {
  const InvalidInput none("gain", "finite numbers");
  EXPECT_STREQ(none.what(), "gain: expected finite numbers");
  EXPECT_EQ(none.detail(), "expected finite numbers");
  const InvalidInput one("pairs", {3}, "two different anchors", "[1, 1]");
  EXPECT_STREQ(one.what(), "pairs[3]: expected two different anchors, got [1, 1]");
  EXPECT_EQ(one.detail(), "expected two different anchors, got [1, 1]");
  const InvalidInput two("anchors", {0, 2}, "distinct anchors", "p and q");
  EXPECT_STREQ(two.what(), "anchors[0] and anchors[2]: expected distinct anchors, got p and q");
  // Still a std::invalid_argument for callers that do not care which field.
  EXPECT_THROW(throw two, std::invalid_argument);
}

TEST(InvalidInput, RenamedIsTheSameFaultUnderAnotherName) {
  const InvalidInput e("key path", {2}, "names joined by '.'", "'a..b'");
  const InvalidInput r = e.renamed("--vary");
  EXPECT_EQ(r.field(), "--vary");
  EXPECT_EQ(r.entries(), e.entries());
  EXPECT_EQ(r.expected(), e.expected());
  EXPECT_EQ(r.got(), e.got());
  EXPECT_STREQ(r.what(), "--vary[2]: expected names joined by '.', got 'a..b'");
  EXPECT_EQ(e.field(), "key path");
}

// A value in a message reads back as what was given: integers as std::to_string writes them,
// floating point in the shortest round-trip form (std::to_string's six decimals made -1e-9
// "-0.000000", a value that reads as zero and hides why it was refused).
TEST(InvalidInput, ValuesInMessagesReadBackAsGiven) {
  EXPECT_EQ(value_text(7), "7");
  EXPECT_EQ(value_text(std::size_t{12}), "12");
  EXPECT_EQ(value_text(-3LL), "-3");
  EXPECT_EQ(value_text(-0.5), "-0.5");
  EXPECT_EQ(value_text(1e-9), "1e-09");
  EXPECT_EQ(value_text(0.1 + 0.2), "0.30000000000000004");
  EXPECT_EQ(value_text(2.5f), "2.5");
  const InvalidInput tiny = caught([] { (void)inclusive_range(0.0, 1.0, -1e-9); });
  EXPECT_EQ(tiny.got(), "step -1e-09");
}

// The library's argument checks are InvalidInputs whose parts a caller reads, not messages.
TEST(InvalidInput, LibraryArgumentChecksCarryTheirParts) {
  const InvalidInput step = caught([] { (void)inclusive_range(0.0, 1.0, -0.5); });
  EXPECT_EQ(step.field(), "range");
  EXPECT_EQ(step.expected(), "a STEP that goes from FROM towards TO");
  EXPECT_EQ(step.got(), "step -0.5");
  const InvalidInput few = caught([] { (void)kabsch(Eigen::MatrixXd::Zero(3, 2), Eigen::MatrixXd::Zero(3, 2)); });
  EXPECT_EQ(few.field(), "kabsch");
  EXPECT_EQ(few.got(), "2");
  const InvalidInput path = caught([] { (void)scenario::parse_key_path("noise..magnitude"); });
  EXPECT_EQ(path.field(), "key path");
  EXPECT_EQ(path.got(), "'noise..magnitude' (unexpected '.')");
  const InvalidInput trials = caught([] {
    SweepSpec spec;
    spec.rotations_deg = {0.0};
    spec.trials = 0;
    (void)sweep_grid(spec, nullptr);
  });
  EXPECT_EQ(trials.field(), "trials");
  EXPECT_EQ(trials.got(), "0");
}

TEST(InvalidInput, EstimatorNamesTheRepeatedAnchors) {
  const InvalidInput e = caught([] { DistanceCoupledEstimator estimator(square_with_repeat()); });
  EXPECT_EQ(e.field(), "anchors");
  EXPECT_EQ(e.entries(), (std::vector<std::size_t>{0, 2}));
  EXPECT_EQ(e.expected(), "distinct anchors");
  EXPECT_NE(e.got().find("closer than the tolerance"), std::string::npos) << e.got();
}

TEST(InvalidInput, FormationSpeaksOfItsAgents) {
  // The formation's target is the estimator's anchor set; its errors name the formation.
  const InvalidInput e = caught([] { DistanceCoupledFormation formation(square_with_repeat(), -1.0); });
  EXPECT_EQ(e.field(), "formation");
  EXPECT_EQ(e.entries(), (std::vector<std::size_t>{0, 2}));
  EXPECT_EQ(e.expected(), "distinct agents");
  EXPECT_EQ(std::string(e.what()).find("anchor"), std::string::npos) << e.what();

  Eigen::MatrixXd line(2, 3);
  line << 0, 1, 2,  //
      0, 0, 0;
  const InvalidInput collinear = caught([&] { DistanceCoupledFormation formation(line, -1.0); });
  EXPECT_EQ(collinear.field(), "formation");
  EXPECT_EQ(collinear.expected(), "agents that span 2-D (not affinely dependent)");
  EXPECT_EQ(collinear.got().rfind("3 agents collinear", 0), 0u) << collinear.got();
}

TEST(InvalidInput, PairsGainEdgesAndNoiseAreFields) {
  Eigen::MatrixXd square(2, 4);
  square << 0, 1, 1, 0,  //
      0, 0, 1, 1;
  const InvalidInput pairs = caught([&] {
    DistanceCoupledEstimator estimator(square, PairSet::from_list({{0, 1}, {2, 2}}));
  });
  EXPECT_EQ(pairs.field(), "pairs");
  EXPECT_EQ(pairs.entries(), (std::vector<std::size_t>{1}));
  EXPECT_EQ(pairs.got(), "[2, 2]");

  const InvalidInput gain = caught([] { HomingController{Eigen::MatrixXd::Identity(3, 3)}.validate(2); });
  EXPECT_EQ(gain.field(), "gain");
  EXPECT_EQ(gain.got(), "3x3");

  const InvalidInput edges = caught([&] { GradientFormation formation(square, 1.0, {{0, 1}, {1, 4}}); });
  EXPECT_EQ(edges.field(), "edges");
  EXPECT_EQ(edges.entries(), (std::vector<std::size_t>{1}));

  NoiseModel noise = NoiseModel::uniform(0.1);
  noise.dropout = 1.0;
  const InvalidInput dropout = caught([&] { noise.validate(); });
  EXPECT_EQ(dropout.field(), "noise");
  EXPECT_EQ(dropout.expected(), "a dropout probability in [0, 1)");
}
