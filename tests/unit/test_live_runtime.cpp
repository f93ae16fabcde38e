// The live runtime (runtime/): the step API against the estimator's maths, the line
// protocol's epochs and faults, the watchdog and the sampled commands, driven by a clock
// the test holds (no sleeping, no timing).
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/runtime/live_session.hpp"
#include "dcoupling/runtime/range_lines.hpp"
#include "dcoupling/scenario/scenario.hpp"

using namespace dcoupling;
using namespace dcoupling::runtime;

namespace {

const double kNaN = std::numeric_limits<double>::quiet_NaN();

scenario::Scenario scenario_from(const std::string& yaml) {
  return scenario::parse_scenario(scenario::load_yaml_text(yaml));
}

// Three anchors in the plane, two agents, gain -5, exact ranges: estimates are positions.
const char* kHoming = R"(task: homing
anchors: [[-5, -5], [5, -5], [0, 5]]
controller: {gain: -5, pairs: all}
agents:
  - {start: [3, 4], target: [0, 0]}
  - {start: [-6, 2], target: [1, -1]}
seed: 1
simulation: {integrator: euler, dt: 0.01, duration: 1}
)";

std::vector<double> ranges_to(const Eigen::MatrixXd& anchors, const Eigen::Vector2d& x) {
  std::vector<double> d;
  for (Eigen::Index i = 0; i < anchors.cols(); ++i) d.push_back((anchors.col(i) - x).norm());
  return d;
}

class Lines : public CommandSink {
 public:
  void write(std::string_view lines) override { text.append(lines); }
  std::vector<ParsedCommand> parsed() const {
    std::vector<ParsedCommand> out;
    std::size_t from = 0;
    for (auto nl = text.find('\n'); nl != std::string::npos; from = nl + 1, nl = text.find('\n', from)) {
      ParsedCommand c;
      std::string why;
      EXPECT_TRUE(parse_command_json(std::string_view(text).substr(from, nl - from), c, why)) << why;
      out.push_back(c);
    }
    return out;
  }
  std::string text;
};

struct Fixture {
  explicit Fixture(const std::string& yaml, LiveSessionOptions options = {}, LiveOptions live = {})
      : scenario(scenario_from(yaml)),
        prepared(scenario.is_homing() ? scenario.prepared_homing() : nullptr),
        formation(scenario.is_formation() ? scenario.formation_problem() : nullptr),
        controller(prepared ? LiveController(*prepared, with_dt(live, scenario.simulation.dt))
                            : LiveController(*formation, with_dt(live, scenario.simulation.dt))),
        session(controller,
                RangeLineParser(IdList::numbered(controller.anchor_count()),
                                IdList::numbered(controller.agent_count())),
                sink, options, [this](const std::string& m) { reports.push_back(m); }) {}
  static LiveOptions with_dt(LiveOptions o, double dt) {
    o.dt = dt;
    return o;
  }
  scenario::Scenario scenario;
  std::shared_ptr<const PreparedHoming> prepared;
  std::shared_ptr<const FormationProblem> formation;
  LiveController controller;
  Lines sink;
  std::vector<std::string> reports;
  LiveSession session;
};

}  // namespace

TEST(LiveController, ExactRangesGiveThePositionAndTheGainTimesTheError) {
  const auto s = scenario_from(kHoming);
  const auto prepared = s.prepared_homing();
  LiveController c(*prepared, {});
  std::mt19937_64 rng(31);
  std::uniform_real_distribution<double> u(-4.0, 4.0);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Vector2d x(u(rng), u(rng));
    const auto d = ranges_to(prepared->problem.estimator.anchors(), x);
    const LiveCommand& out = c.step(trial % 2, 0.1 * trial, d);
    SCOPED_TRACE("trial " + std::to_string(trial));
    EXPECT_EQ(out.status, CommandStatus::ok);
    EXPECT_EQ(out.ranges, 3);
    EXPECT_NEAR((out.estimate - x).norm(), 0.0, 1e-12);
    const Eigen::Vector2d target = trial % 2 ? Eigen::Vector2d(1, -1) : Eigen::Vector2d(0, 0);
    EXPECT_NEAR((out.command - (-5.0) * (x - target)).norm(), 0.0, 1e-11);
  }
}

TEST(LiveController, TheFullSetIsTheSimulatorsEstimatorBitForBit) {
  const auto s = scenario_from(kHoming);
  const auto prepared = s.prepared_homing();
  LiveController c(*prepared, {});
  const std::vector<double> d = {7.25, 9.5, 4.125};  // not consistent with any point: the linear map alone
  Eigen::VectorXd expected(2);
  prepared->problem.estimator.estimate(Eigen::Map<const Eigen::VectorXd>(d.data(), 3), expected);
  const LiveCommand& out = c.step(0, 0.0, d);
  EXPECT_EQ(out.estimate[0], expected[0]);
  EXPECT_EQ(out.estimate[1], expected[1]);
}

TEST(LiveController, TooFewRangesHoldTheLastEstimate) {
  const auto s = scenario_from(kHoming);
  const auto prepared = s.prepared_homing();
  LiveController c(*prepared, {});
  // Before any fix: the target is held, so the command is zero.
  const LiveCommand& first = c.step(1, 0.0, std::vector<double>{3.0, kNaN, kNaN});
  EXPECT_EQ(first.status, CommandStatus::held);
  EXPECT_EQ(first.command.norm(), 0.0);
  const Eigen::Vector2d x(2.0, 1.0);
  const Eigen::VectorXd fixed = c.step(1, 0.01, ranges_to(prepared->problem.estimator.anchors(), x)).estimate;
  const LiveCommand& held = c.step(1, 0.02, std::vector<double>{kNaN, 2.0, kNaN});
  EXPECT_EQ(held.status, CommandStatus::held);
  EXPECT_EQ(held.estimate, fixed);
  EXPECT_NEAR((held.command - (-5.0) * (x - Eigen::Vector2d(1, -1))).norm(), 0.0, 1e-11);
}

TEST(LiveController, WaypointsSwitchOnTheStepGridAsTheSimulatorDoes) {
  const auto s = scenario_from(R"(task: homing
anchors: [[-5, -5], [5, -5], [0, 5]]
controller: {gain: -5, pairs: all}
agents:
  - start: [3, 4]
    waypoints:
      - {t: 0, target: [0, 0]}
      - {t: 0.5, target: [2, 1]}
simulation: {integrator: euler, dt: 0.01, duration: 1}
)");
  const auto prepared = s.prepared_homing();
  LiveController c(*prepared, {0, {}, {}, 0.01});
  // 50 * 0.01 is 0.5000000000000001 > 0.5 and 49 * 0.01 + 0.01 is 0.5: both step 50.
  EXPECT_EQ(c.target_at(0, 49 * 0.01), Eigen::Vector2d(0, 0));
  EXPECT_EQ(c.target_at(0, 50 * 0.01), Eigen::Vector2d(2, 1));
  EXPECT_EQ(c.target_at(0, 49 * 0.01 + 0.01), Eigen::Vector2d(2, 1));
  EXPECT_EQ(c.target_at(0, 0.4999), Eigen::Vector2d(0, 0));
}

TEST(LiveController, TrackingConvergesOnAStillTagAndReportsItsCovariance) {
  const auto s = scenario_from(kHoming);
  const auto prepared = s.prepared_homing();
  LiveOptions options;
  options.track = true;
  options.range_sigma = 0.05;
  LiveController c(*prepared, options);
  const Eigen::Vector2d x(1.5, -0.5);
  const auto d = ranges_to(prepared->problem.estimator.anchors(), x);
  double first_variance = 0.0;
  for (int k = 0; k < 50; ++k) {
    const LiveCommand& out = c.step(0, 0.1 * k, d);
    ASSERT_EQ(out.status, CommandStatus::ok);
    ASSERT_TRUE(out.has_covariance);
    if (k == 1) first_variance = out.covariance.trace();
  }
  const LiveCommand& last = c.last(0);
  EXPECT_NEAR((last.estimate - x).norm(), 0.0, 1e-6);
  EXPECT_LT(last.covariance.trace(), first_variance);
}

TEST(RangeLines, CommandJsonRoundTripsEveryBit) {
  LiveCommand c;
  c.estimate.resize(3);
  c.command.resize(3);
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> u(-1e3, 1e3);
  std::string text;
  ParsedCommand back;
  std::string why;
  for (int trial = 0; trial < 100; ++trial) {
    c.t = u(rng) * 1e-3;
    c.agent = trial;
    for (int i = 0; i < 3; ++i) c.estimate[i] = u(rng) / 7.0, c.command[i] = u(rng) * 1e-9;
    c.status = static_cast<CommandStatus>(trial % 4);
    text.clear();
    append_command_json(text, c);
    ASSERT_EQ(text.back(), '\n');
    ASSERT_TRUE(parse_command_json(std::string_view(text).substr(0, text.size() - 1), back, why)) << why;
    EXPECT_EQ(back.t, c.t);
    EXPECT_EQ(back.agent, c.agent);
    EXPECT_EQ(back.status, c.status);
    for (int i = 0; i < 3; ++i) {
      EXPECT_EQ(back.estimate[static_cast<std::size_t>(i)], c.estimate[i]);
      EXPECT_EQ(back.command[static_cast<std::size_t>(i)], c.command[i]);
    }
  }
}

TEST(RangeLines, TheDocumentedCommandLine) {
  LiveCommand c;
  c.t = 1.25;
  c.estimate = Eigen::Vector2d(0.5, -2);
  c.command = Eigen::Vector2d(-2.5, 10);
  c.status = CommandStatus::held;
  std::string text;
  append_command_json(text, c);
  EXPECT_EQ(text,
            "{\"t\": 1.25, \"agent\": 0, \"estimate\": [0.5, -2], \"command\": [-2.5, 10], \"status\": "
            "\"held\"}\n");
}

TEST(RangeLines, HeaderInAnyOrderAndFaultsNameTheColumn) {
  RangeLineParser p(IdList::numbered(3), IdList({"tagA", "tagB"}));
  RangeLine r;
  LineFault f;
  EXPECT_EQ(p.parse("range,tag_id,anchor_id,epoch,t,gt_x", r, f), LineKind::header);
  ASSERT_EQ(p.parse("4.5,tagB,2,7,0.25,9", r, f), LineKind::range);
  EXPECT_EQ(r.range, 4.5);
  EXPECT_EQ(r.agent, 1);
  EXPECT_EQ(r.anchor, 2);
  EXPECT_EQ(r.epoch, 7);
  EXPECT_EQ(r.t, 0.25);
  EXPECT_EQ(p.parse(",tagA,,8,0.5", r, f), LineKind::end_of_epoch);
  EXPECT_EQ(p.parse("1,tagZ,0,8,0.5", r, f), LineKind::foreign_tag);
  ASSERT_EQ(p.parse("x,tagA,0,8,0.5", r, f), LineKind::malformed);
  EXPECT_EQ(f.column, 1);
  EXPECT_STREQ(f.field, "range");
  EXPECT_EQ(f.got, "x");
  ASSERT_EQ(p.parse("1,tagA,5,8,0.5", r, f), LineKind::malformed);
  EXPECT_STREQ(f.field, "anchor_id");
  EXPECT_EQ(f.column, 3);
  ASSERT_EQ(p.parse("1,tagA,0,8.5,0.5", r, f), LineKind::malformed);
  EXPECT_STREQ(f.field, "epoch");
  ASSERT_EQ(p.parse("nan,tagA,0,8,0.5", r, f), LineKind::malformed);
  EXPECT_EQ(p.parse("  ", r, f), LineKind::blank);
}

TEST(LiveSession, OneCommandPerCompletedEpochHoweverTheBytesAreCut) {
  Fixture fx(kHoming);
  const auto& anchors = fx.prepared->problem.estimator.anchors();
  const Eigen::Vector2d x(1, 2);
  const auto d = ranges_to(anchors, x);
  std::string text;
  for (int e = 0; e < 3; ++e)
    for (int i = 0; i < 3; ++i)
      append_range_line(text, 0.01 * e, e, std::to_string(i), "0", d[static_cast<std::size_t>(i)]);
  // Fed one byte at a time: lines span calls.
  for (const char ch : text) fx.session.feed(std::string_view(&ch, 1), 0.0);
  const auto commands = fx.sink.parsed();
  ASSERT_EQ(commands.size(), 3u);
  for (const auto& c : commands) {
    EXPECT_EQ(c.agent, 0);
    EXPECT_EQ(c.status, CommandStatus::ok);
    EXPECT_NEAR(c.estimate[0], 1.0, 1e-12);
    EXPECT_NEAR(c.command[1], -10.0, 1e-11);
  }
  EXPECT_EQ(commands[2].t, 0.02);
  EXPECT_EQ(fx.session.counters().epochs, 3u);
  EXPECT_EQ(fx.session.counters().ranges, 9u);
}

TEST(LiveSession, EpochsCompleteAtALaterEpochAnEndLineOrTheEnd) {
  Fixture fx(kHoming);
  const auto d = ranges_to(fx.prepared->problem.estimator.anchors(), Eigen::Vector2d(0, 0));
  std::string text;
  append_range_line(text, 0.0, 0, "0", "1", d[0]);
  append_range_line(text, 0.0, 0, "1", "1", d[1]);
  fx.session.feed(text, 0.0);
  EXPECT_TRUE(fx.sink.text.empty());  // two of three: still open
  text.clear();
  append_range_line(text, 0.01, 1, "0", "1", d[0]);  // a later epoch completes epoch 0 (held)
  fx.session.feed(text, 0.0);
  ASSERT_EQ(fx.sink.parsed().size(), 1u);
  EXPECT_EQ(fx.sink.parsed()[0].status, CommandStatus::held);
  text.clear();
  append_end_line(text, 0.01, 1, "1");  // an end line completes epoch 1
  fx.session.feed(text, 0.0);
  ASSERT_EQ(fx.sink.parsed().size(), 2u);
  text.clear();
  append_range_line(text, 0.02, 2, "2", "1", d[2]);
  fx.session.feed(text, 0.0);
  fx.session.finish(0.0);  // the end of the input completes epoch 2
  EXPECT_EQ(fx.sink.parsed().size(), 3u);
  EXPECT_EQ(fx.session.counters().held, 3u);
}

TEST(LiveSession, LateAndOutOfOrderEpochsAreDroppedAndCountedOnce) {
  Fixture fx(kHoming);
  const auto d = ranges_to(fx.prepared->problem.estimator.anchors(), Eigen::Vector2d(0, 0));
  std::string text;
  for (int e : {5, 3, 6}) {
    for (int i = 0; i < 3; ++i)
      append_range_line(text, 0.01 * e, e, std::to_string(i), "0", d[static_cast<std::size_t>(i)]);
  }
  append_range_line(text, 0.01, 6, "0", "0", d[0]);  // epoch 6 again after it completed: late
  append_end_line(text, 0.06, 6, "0");  // an end line after the epoch completed: not late, nothing sent
  fx.session.feed(text, 0.0);
  EXPECT_EQ(fx.sink.parsed().size(), 2u);  // 5 and 6
  EXPECT_EQ(fx.session.counters().late_epochs, 2u);
  EXPECT_EQ(fx.session.counters().late_lines, 4u);
}

TEST(LiveSession, MalformedLinesAreReportedWithTheirPlaceAndSkipped) {
  Fixture fx(kHoming);
  fx.session.feed("0,0,0,0,1.5\n0,0,1,0,oops\n0,0,2,0,2.5\n", 0.0);
  EXPECT_EQ(fx.session.counters().malformed, 1u);
  ASSERT_EQ(fx.reports.size(), 1u);
  EXPECT_NE(fx.reports[0].find("<stdin>:2:5: range: expected a finite number, got 'oops'"), std::string::npos)
      << fx.reports[0];
  LiveSessionOptions strict;
  strict.strict = true;
  Fixture fs(kHoming, strict);
  EXPECT_THROW(fs.session.feed("0,0,0,0,1.5\n0,0,9,0,1\n", 0.0), io::InputError);
}

TEST(LiveSession, TheWatchdogSendsOneStaleZeroCommandUntilRangesComeBack) {
  LiveSessionOptions options;
  options.watchdog = 0.2;
  Fixture fx(kHoming, options);
  const auto d = ranges_to(fx.prepared->problem.estimator.anchors(), Eigen::Vector2d(2, 2));
  std::string text;
  for (int i = 0; i < 3; ++i)
    append_range_line(text, 1.0, 0, std::to_string(i), "0", d[static_cast<std::size_t>(i)]);
  fx.session.feed(text, 10.0);
  EXPECT_DOUBLE_EQ(fx.session.next_deadline(), 10.2);
  fx.session.tick(10.1);
  EXPECT_EQ(fx.sink.parsed().size(), 1u);
  fx.session.tick(10.25);
  fx.session.tick(10.5);
  auto commands = fx.sink.parsed();
  ASSERT_EQ(commands.size(), 2u);
  EXPECT_EQ(commands[1].status, CommandStatus::stale);
  EXPECT_EQ(commands[1].command, std::vector<double>({0.0, 0.0}));
  EXPECT_NEAR(commands[1].t, 1.25, 1e-12);  // the data clock advanced by the silence
  EXPECT_EQ(fx.session.counters().stale, 1u);
  fx.session.stop(11.0);
  commands = fx.sink.parsed();
  ASSERT_EQ(commands.size(), 4u);  // one per agent
  EXPECT_EQ(commands[2].status, CommandStatus::stopped);
  EXPECT_EQ(commands[3].agent, 1);
}

TEST(LiveSession, WithAPeriodCommandsComeAtTheSamplesDelayedByTheScenariosDelay) {
  const std::string yaml = std::string(kHoming) + "control: {period: 0.05, delay: 1}\n";
  LiveSessionOptions options;
  options.period = true;
  Fixture fx(yaml, options);
  const auto& anchors = fx.prepared->problem.estimator.anchors();
  std::string text;
  auto send = [&](int e, const Eigen::Vector2d& x, double now) {
    text.clear();
    const auto d = ranges_to(anchors, x);
    for (int i = 0; i < 3; ++i)
      append_range_line(text, 0.05 * e, e, std::to_string(i), "0", d[static_cast<std::size_t>(i)]);
    fx.session.feed(text, now);
  };
  send(0, Eigen::Vector2d(1, 0), 100.0);
  EXPECT_TRUE(fx.sink.text.empty());  // epochs only update the estimate
  EXPECT_DOUBLE_EQ(fx.session.next_deadline(), 100.0);
  fx.session.tick(100.0);  // sample 0: the command of sample -1 (none yet): zero
  send(1, Eigen::Vector2d(0, 1), 100.03);
  fx.session.tick(100.05);  // sample 1: sample 0's command, from x = (1, 0)
  const auto commands = fx.sink.parsed();
  ASSERT_EQ(commands.size(), 2u);
  EXPECT_EQ(commands[0].command, std::vector<double>({0.0, 0.0}));
  EXPECT_NEAR(commands[1].command[0], -5.0, 1e-11);
  EXPECT_NEAR(commands[1].command[1], 0.0, 1e-11);
  EXPECT_NEAR(commands[1].estimate[1], 1.0, 1e-12);  // the latest estimate is reported with it
}

TEST(LiveController, AFormationAgentIsTheLawsEstimateAndCommandOfItsOwnRangesBitForBit) {
  const auto s = scenario_from(R"(task: formation
formation: [[0, 0], [10, 0], [10, 10], [0, 10]]
start: {positions: [[1, 2], [9, 1], [11, 9], [0, 12]]}
controller: {law: distance-coupled, gain: -5, pairs: all}
simulation: {integrator: euler, dt: 0.01, duration: 1}
)");
  const auto problem = s.formation_problem();
  const auto& law = std::get<DistanceCoupledFormation>(problem->controller);
  LiveController c(*problem, {});
  ASSERT_TRUE(c.formation());
  EXPECT_EQ(c.ranges_per_epoch(), 3);
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-3.0, 13.0);
  for (int trial = 0; trial < 10; ++trial) {
    Eigen::MatrixXd X(2, 4);
    for (int k = 0; k < 4; ++k) X.col(k) = Eigen::Vector2d(u(rng), u(rng));
    Eigen::MatrixXd estimates(2, 4), commands(2, 4);
    for (int k = 0; k < 4; ++k) {
      Eigen::VectorXd d(4), e(2);
      for (int j = 0; j < 4; ++j) d[j] = (X.col(k) - X.col(j)).norm();
      law.estimate_agent(d, e);
      estimates.col(k) = e;
    }
    law.command(estimates, commands);  // U = C (X̃ - X_eq), the simulator's group form
    for (int k = 0; k < 4; ++k) {
      std::vector<double> d(4);
      for (int j = 0; j < 4; ++j)
        d[static_cast<std::size_t>(j)] = j == k ? 0.0 : (X.col(k) - X.col(j)).norm();
      const LiveCommand& out = c.step(k, 0.0, d);
      SCOPED_TRACE("trial " + std::to_string(trial) + " agent " + std::to_string(k));
      EXPECT_EQ(out.status, CommandStatus::ok);
      // Bit for bit (what makes plant --lockstep | live reproduce run).
      EXPECT_TRUE((out.estimate.array() == estimates.col(k).array()).all());
      EXPECT_TRUE((out.command.array() == commands.col(k).array()).all())
          << (out.command - commands.col(k)).transpose();
    }
  }
  const auto gradient = scenario_from(R"(task: formation
formation: [[0, 0], [10, 0], [10, 10], [0, 10]]
start: {positions: [[1, 2], [9, 1], [11, 9], [0, 12]]}
controller: {law: gradient, gain: 1, edges: complete}
simulation: {integrator: euler, dt: 0.01, duration: 1}
)");
  EXPECT_THROW(LiveController(*gradient.formation_problem(), {}), InvalidInput);
}

TEST(LiveSession, FormationEpochsCompleteWithEveryOtherAgentsRange) {
  Fixture fx(R"(task: formation
formation: [[0, 0], [4, 0], [0, 3]]
start: {positions: [[0, 0], [4, 0], [0, 3]]}
controller: {law: distance-coupled, gain: -5, pairs: all}
simulation: {integrator: euler, dt: 0.01, duration: 1}
)");
  // At X_eq every agent's estimate is its own x_eq,k and its command zero.
  fx.session.feed("0,0,1,0,4\n0,0,2,0,3\n0,0,0,1,4\n0,0,2,1,5\n0,0,1,2,5\n0,0,0,2,3\n0,1,2,2,3\n", 0.0);
  const auto commands = fx.sink.parsed();
  ASSERT_EQ(commands.size(), 3u);
  for (const auto& cmd : commands) {
    EXPECT_EQ(cmd.status, CommandStatus::ok);
    EXPECT_NEAR(std::hypot(cmd.command[0], cmd.command[1]), 0.0, 1e-9);
  }
  EXPECT_NEAR(commands[2].estimate[1], 3.0, 1e-12);
  EXPECT_EQ(fx.session.counters().malformed, 1u);  // agent 2's range to itself
}
