// The key-path setter behind `sweep --vary`: path syntax, numbers written where the file had
// them (line and column kept), missing keys created, and refusals located at the node.
#include <gtest/gtest.h>

#include "dcoupling/io/roa_output.hpp"
#include "dcoupling/scenario/scenario.hpp"
#include "dcoupling/scenario/scenario_override.hpp"
#include "dcoupling/studies/sweep.hpp"

using namespace dcoupling;

namespace {

const char* kText =
    "task: homing\n"
    "anchors: [[-5, -5], [5, -5], [0, 5]]\n"
    "controller: {gain: -5}\n"
    "agents:\n"
    "  - {start: [1, 2]}\n"
    "  - start: [3, 4]\n"
    "noise:\n"
    "seed: 5\n";

std::string error_of(const scenario::YamlValue& root, const std::string& path, double value) {
  try {
    scenario::set_scenario_number(root, path, value);
  } catch (const io::InputError& e) {
    return e.what();
  } catch (const std::invalid_argument& e) {
    return std::string("invalid_argument: ") + e.what();
  }
  return "";
}

}  // namespace

TEST(ScenarioOverride, KeyPathsParseIntoNamesAndIndices) {
  const auto steps = scenario::parse_key_path("agents[1].start[0]");
  ASSERT_EQ(steps.size(), 4u);
  EXPECT_EQ(steps[0].key, "agents");
  EXPECT_EQ(steps[0].index, -1);
  EXPECT_EQ(steps[1].index, 1);
  EXPECT_EQ(steps[2].key, "start");
  EXPECT_EQ(steps[3].index, 0);
  EXPECT_EQ(scenario::parse_key_path("controller.gain[1][0]").size(), 4u);
  EXPECT_EQ(scenario::parse_key_path("max_turn_rate").size(), 1u);
  for (const char* bad : {"", ".a", "a.", "a..b", "a[", "a[]", "a[-1]", "a[x]", "a]", "[0]", "a b", "a,b",
                          "a=1", "a[1234567890]"})
    EXPECT_THROW(scenario::parse_key_path(bad), std::invalid_argument) << bad;
}

TEST(ScenarioOverride, ANumberReplacesTheOldOneAtItsLineAndColumn) {
  const scenario::YamlValue root = scenario::load_yaml_text(kText, "s.yaml");
  scenario::set_scenario_number(root, "controller.gain", -2.5);
  scenario::set_scenario_number(root, "agents[1].start[0]", 0.15);
  const auto gain = root.at("controller").at("gain");
  EXPECT_EQ(gain.node().Scalar(), "-2.5");
  EXPECT_EQ(gain.location().line, 3);
  EXPECT_EQ(gain.location().column, 20);
  const auto x = root.at("agents").items()[1].at("start").items()[0];
  EXPECT_EQ(x.as_number(), 0.15);
  EXPECT_EQ(x.location().line, 6);
  EXPECT_EQ(x.location().column, 13);
  // The rest of the tree is untouched, and the scenario reads the new values.
  const scenario::Scenario s = scenario::parse_scenario(root);
  EXPECT_EQ(s.homing().gain(0, 0), -2.5);
  EXPECT_EQ(s.homing().gain(1, 1), -2.5);
  EXPECT_EQ(s.homing().starts(0, 1), 0.15);
  EXPECT_EQ(s.homing().starts(1, 1), 4.0);
  EXPECT_EQ(s.homing().starts(0, 0), 1.0);
  // Shortest round trip: the double written is the double read.
  scenario::set_scenario_number(root, "controller.gain", 0.1 + 0.2);
  EXPECT_EQ(scenario::parse_scenario(root).homing().gain(0, 0), 0.1 + 0.2);
}

TEST(ScenarioOverride, MissingKeysAndEmptyMappingsAreCreatedForTheReaderToJudge) {
  const scenario::YamlValue root = scenario::load_yaml_text(kText, "s.yaml");
  scenario::set_scenario_number(root, "simulation.dt", 0.02);   // no simulation mapping at all
  scenario::set_scenario_number(root, "noise.magnitude", 0.5);  // `noise:` left empty
  const auto dt = root.at("simulation").at("dt");
  EXPECT_EQ(dt.as_number(), 0.02);
  EXPECT_EQ(dt.location().line, 1);  // created: the place of its mapping (here the root)
  EXPECT_EQ(root.at("noise").at("magnitude").as_number(), 0.5);
  // The reader then decides: a magnitude without a model is refused, with its own message.
  try {
    (void)scenario::parse_scenario(root);
    ADD_FAILURE() << "expected an InputError";
  } catch (const io::InputError& e) {
    EXPECT_EQ(e.key(), "noise.magnitude");
    EXPECT_NE(std::string(e.what()).find("a magnitude needs noise.model"), std::string::npos) << e.what();
  }
  const scenario::YamlValue fresh = scenario::load_yaml_text(kText, "s.yaml");
  scenario::set_scenario_number(fresh, "simulation.dt", 0.02);
  EXPECT_EQ(scenario::parse_scenario(fresh).simulation.dt, 0.02);
  // A whole number is written as an integer, for the integer keys (1e6 is not "1e+06").
  scenario::set_scenario_number(fresh, "simulation.max_steps", 1e6);
  EXPECT_EQ(fresh.at("simulation").at("max_steps").node().Scalar(), "1000000");
  EXPECT_EQ(scenario::parse_scenario(fresh).simulation.max_steps, 1000000);
}

TEST(ScenarioOverride, OnlyNumbersAreReplacedAndIndicesMustExist) {
  const scenario::YamlValue root = scenario::load_yaml_text(kText, "s.yaml");
  EXPECT_EQ(
      error_of(root, "task", 1),
      "s.yaml:1:7: task: expected a number (only numeric keys can be swept) (for --vary task), got 'homing'");
  EXPECT_EQ(error_of(root, "anchors[0]", 1).rfind("s.yaml:2:11: anchors[0]: expected a number", 0), 0u)
      << error_of(root, "anchors[0]", 1);
  EXPECT_EQ(error_of(root, "agents[2].start[0]", 1)
                .rfind("s.yaml:5:3: agents: expected a list with an item [2]", 0),
            0u)
      << error_of(root, "agents[2].start[0]", 1);
  EXPECT_EQ(error_of(root, "controller[0]", 1)
                .rfind("s.yaml:3:13: controller: expected a list, to take item [0]", 0),
            0u)
      << error_of(root, "controller[0]", 1);
  EXPECT_EQ(error_of(root, "seed.x", 1).rfind("s.yaml:8:7: seed: expected a mapping, to hold the key 'x'", 0),
            0u)
      << error_of(root, "seed.x", 1);
  EXPECT_EQ(error_of(root, "a..b", 1).rfind("invalid_argument: key path: expected names joined by '.'", 0),
            0u)
      << error_of(root, "a..b", 1);
  EXPECT_NE(error_of(root, "a..b", 1).find("got 'a..b' (unexpected '.')"), std::string::npos);
  // Nothing was changed by the refusals.
  EXPECT_EQ(root.at("task").as_string(), "homing");
  EXPECT_EQ(root.at("seed").as_unsigned(), 5u);
}

TEST(ScenarioOverride, KeyAxesGoBetweenRotationsAndPerturbationsInTheGridAndTheTable) {
  SweepSpec spec;
  spec.keys = {{"noise.magnitude", {0.0, 0.5}}};
  spec.perturbations = {1.0, 2.0, 3.0};
  spec.trials = 2;
  const auto axes = sweep_axes(spec);
  ASSERT_EQ(axes.size(), 2u);
  EXPECT_EQ(axes[0].kind, SweepAxis::Kind::key);
  EXPECT_EQ(axes[1].kind, SweepAxis::Kind::perturbation);
  const auto cells = sweep_grid(
      spec, [](const SweepPoint& p) { return p.key_value[0] > 0 ? Verdict::stable : Verdict::unstable; });
  ASSERT_EQ(cells.size(), 6u);
  EXPECT_EQ(cells[4].point.key_index[0], 1);
  EXPECT_EQ(cells[4].point.key_value[0], 0.5);
  EXPECT_EQ(cells[4].point.perturbation_index, 1);
  EXPECT_EQ(cells[4].point.perturbation, 2.0);
  EXPECT_EQ(cells[4].point.rotation_index, 0);
  // Key axes do not enter the trial seed (common random numbers along a key).
  EXPECT_EQ(sweep_trial_seed(7, cells[1].point, 3), sweep_trial_seed(7, cells[4].point, 3));
  EXPECT_NE(sweep_trial_seed(7, cells[0].point, 3), sweep_trial_seed(7, cells[1].point, 3));
  const std::string csv = io::roa_csv(cells, spec);
  EXPECT_EQ(
      csv.substr(0, csv.find('\n')),
      "noise.magnitude,perturbation,trials,converged,diverged,undecided,diverged_fraction,predicted_stable,"
      "prediction");
  EXPECT_NE(csv.find("\n0.5,2,2,0,0,0,0,1,stable\n"), std::string::npos) << csv;
  EXPECT_NE(csv.find("\n0,3,2,0,0,0,0,0,unstable\n"), std::string::npos) << csv;

  SweepSpec two;
  two.rotations_deg = {0.0, 90.0};
  two.keys = {{"controller.gain", {-1.0}}};
  EXPECT_EQ(sweep_axes(two)[0].kind, SweepAxis::Kind::rotation);
  EXPECT_EQ(sweep_axes(two)[1].kind, SweepAxis::Kind::key);
  two.perturbations = {0.0};
  EXPECT_THROW(sweep_axes(two), std::invalid_argument);
  SweepSpec empty;
  empty.keys = {{"controller.gain", {}}};
  EXPECT_THROW(sweep_axes(empty), std::invalid_argument);
}
