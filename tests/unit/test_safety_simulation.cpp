// The safety filter inside the homing and formation simulators: antipodal swaps that collide
// without it keep every pair apart with it, for each body, with exact and noisy ranges.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <map>
#include <numbers>

#include "dcoupling/sim/formation_scenario.hpp"
#include "dcoupling/sim/homing_scenario.hpp"
#include "library_bodies.hpp"

using namespace dcoupling;

namespace {

// The true minimum pairwise distance over the recorded samples (every step), independently
// of the SafetyLayer's own record.
struct MinDistance : HomingObserver {
  std::map<double, std::vector<Eigen::VectorXd>> at;
  std::vector<double> reported;
  void on_sample(double t, int, const Eigen::VectorXd& p, const Eigen::VectorXd&, double) override {
    at[t].push_back(p);
  }
  void on_min_distance(double, double d) override { reported.push_back(d); }
  double closest() const {
    double best = std::numeric_limits<double>::infinity();
    for (const auto& [t, ps] : at)
      for (std::size_t i = 0; i < ps.size(); ++i)
        for (std::size_t j = i + 1; j < ps.size(); ++j) best = std::min(best, (ps[i] - ps[j]).norm());
    return best;
  }
};

HomingScenario swap_scenario(int m, std::string_view body, NoiseModel noise) {
  HomingScenario s;
  s.believed_anchors.resize(2, 4);
  s.believed_anchors << -6, 6, 6, -6, -6, -6, 6, 6;
  s.world_T_anchor = {Eigen::Matrix2d::Identity(), Eigen::Vector2d::Zero()};
  s.gain = -Eigen::MatrixXd::Identity(2, 2);
  s.starts.resize(2, m);
  s.targets.resize(2, m);
  for (int k = 0; k < m; ++k) {
    const double a = 2 * std::numbers::pi * k / m;
    s.starts.col(k) << 2.5 * std::cos(a), 2.5 * std::sin(a);
    s.targets.col(k) = -s.starts.col(k);
  }
  s.noise = noise;
  s.model = dcoupling::testing::body_named(body, 2.0 * Eigen::MatrixXd::Identity(2, 2), 0.1, 1.0, 6.0);
  if (body == UnicycleBody::name) {
    s.headings.resize(m);
    for (int k = 0; k < m; ++k) s.headings[k] = 2 * std::numbers::pi * k / m + std::numbers::pi;
  }
  return s;
}

SafetySettings settings(double radius, double margin) {
  SafetySettings safety;
  safety.filter.radius = radius;
  safety.filter.gamma = 5.0;
  safety.filter.margin = margin;
  safety.filter.neighbours = 7;
  safety.filter.lower = Eigen::Vector2d(-4, -4);
  safety.filter.upper = Eigen::Vector2d(4, 4);
  return safety;
}

SimulationOptions swap_options() {
  SimulationOptions o;
  o.dt = 0.02;
  o.duration = 12.0;
  o.converged_below = 1e-2;
  return o;
}

}  // namespace

TEST(SafetySimulation, HomingSwapsCollideWithoutTheFilter) {
  const PreparedHoming prepared = prepare_homing(swap_scenario(8, SingleIntegratorBody::name, {}));
  MinDistance probe;
  simulate_homing(prepared.problem, prepared.agents, swap_options(), 1, &probe);
  EXPECT_LT(probe.closest(), 0.1);  // every path crosses the centre
}

TEST(SafetySimulation, HomingSwapsKeepEveryPairApartForEachBody) {
  const double radius = 0.25;
  for (const std::string_view body :
       {SingleIntegratorBody::name, UnicycleBody::name, DoubleIntegratorBody::name}) {
    for (const bool noisy : {false, true}) {
      const NoiseModel noise = noisy ? NoiseModel::uniform(0.02) : NoiseModel::exact();
      PreparedHoming prepared = prepare_homing(swap_scenario(8, body, noise));
      // Noisy: the range bound halved plus the estimate's (a few centimetres here).
      prepared.problem.safety = settings(radius, noisy ? 0.06 : 0.0);
      // The exact swap is symmetric: it deadlocks at the centre unless the sidestep breaks the tie.
      prepared.problem.safety->sidestep = true;
      prepared.problem.safety->deadlock_time = 1.0;
      MinDistance probe;
      SimulationOptions o = swap_options();
      o.duration = 30.0;
      const HomingResult result = simulate_homing(prepared.problem, prepared.agents, o, 3, &probe);
      SCOPED_TRACE(std::string(body) + (noisy ? " noisy" : " exact"));
      ASSERT_TRUE(result.safety.has_value());
      const SafetyResult& safety = *result.safety;
      EXPECT_EQ(safety.collisions, 0);
      EXPECT_EQ(safety.boundary_exits, 0);
      EXPECT_GE(probe.closest(), 2 * radius);
      EXPECT_NEAR(safety.min_distance, probe.closest(), 1e-12);
      EXPECT_GT(safety.active_fraction, 0.0);
      EXPECT_EQ(probe.reported.size(), static_cast<std::size_t>(result.steps));
      // They still get somewhere: at least half reach their targets.
      int arrived = 0;
      for (const auto& a : result.agents) arrived += a.status == RunStatus::converged;
      EXPECT_GE(arrived, 4) << "deadlocked " << safety.deadlocked;
    }
  }
}

TEST(SafetySimulation, TheSymmetricSwapDeadlocksWithoutTheSidestepAndIsReported) {
  PreparedHoming prepared = prepare_homing(swap_scenario(8, SingleIntegratorBody::name, {}));
  prepared.problem.safety = settings(0.25, 0.0);
  prepared.problem.safety->deadlock_time = 1.0;
  const HomingResult result = simulate_homing(prepared.problem, prepared.agents, swap_options(), 3);
  EXPECT_EQ(result.safety->collisions, 0);
  EXPECT_EQ(result.safety->deadlocked, 8);
  for (const auto& a : result.agents) EXPECT_EQ(a.status, RunStatus::max_time);
}

TEST(SafetySimulation, DoubleIntegratorWithoutASpeedLimitIsRefused) {
  PreparedHoming prepared = prepare_homing(swap_scenario(4, DoubleIntegratorBody::name, {}));
  prepared.problem.model.max_speed() = std::numeric_limits<double>::infinity();
  prepared.problem.safety = settings(0.2, 0.0);
  try {
    simulate_homing(prepared.problem, prepared.agents, swap_options(), 1);
    FAIL() << "expected InvalidInput";
  } catch (const InvalidInput& e) {
    EXPECT_EQ(e.field(), "safety");
  }
}

// Every step's true positions and the estimates the distance-coupled law used there.
struct FrameProbe : FormationObserver {
  std::vector<Eigen::MatrixXd> positions, estimates;
  void on_sample(double, const Eigen::MatrixXd& p, const Eigen::MatrixXd* e, double) override {
    positions.push_back(p);
    if (e) estimates.push_back(*e);
  }
  // Over the steps and the pairs closer than `reach`: the largest direction error |n - n̂| of
  // the known relative position, the largest |u_i - u_j| (the held command: x(k+1) - x(k) =
  // dt u) and the largest frame loss η = (n̂ - n)ᵀ(u_i - u_j) of §8.3's bound.
  struct Frame {
    double direction = 0.0, relative_speed = 0.0, loss = 0.0;
  };
  Frame frame(double reach, double dt) const {
    Frame f;
    for (std::size_t k = 0; k + 1 < positions.size() && k < estimates.size(); ++k) {
      const Eigen::MatrixXd& x = positions[k];
      const Eigen::MatrixXd u = (positions[k + 1] - x) / dt;
      for (Eigen::Index i = 0; i < x.cols(); ++i)
        for (Eigen::Index j = i + 1; j < x.cols(); ++j) {
          const Eigen::Vector2d e = x.col(i) - x.col(j);
          if (!(e.norm() < reach)) continue;
          const Eigen::Vector2d n = e.normalized();
          const Eigen::Vector2d known = (estimates[k].col(i) - estimates[k].col(j)).normalized();
          const Eigen::Vector2d du = u.col(i) - u.col(j);
          f.direction = std::max(f.direction, (n - known).norm());
          f.relative_speed = std::max(f.relative_speed, du.norm());
          f.loss = std::max(f.loss, (known - n).dot(du));
        }
    }
    return f;
  }
};

TEST(SafetySimulation, FormationNeighbourSwapKeepsAgentsApartUnderBothLaws) {
  // X(0) is the target with neighbours 0-1, 2-3, 4-5 swapped: not a symmetry of the hexagon
  // (adjacent and opposite distances trade places), so W(0) > 0 and each pair must cross over.
  // (A mirrored or rotated start has the target's distances: both laws would sit still.)
  const int m = 6;
  FormationScenario s;
  s.formation.resize(2, m);
  for (int k = 0; k < m; ++k) {
    const double a = 2 * std::numbers::pi * (k + 0.3) / m;
    s.formation.col(k) << 2 * std::cos(a), 2 * std::sin(a);
  }
  s.start.positions.resize(2, m);
  for (int k = 0; k < m; ++k) s.start.positions.col(k) = s.formation.col(k ^ 1);
  // A centimetre off the symmetric start, so the pairs slide past each other (the symmetric
  // jam holds them at contact, the frame a pure scale, until rounding breaks it at ~7 s).
  s.start.positions(0, 0) += 0.01;
  s.model.max_speed() = 1.0;
  s.safety = settings(0.2, 0.0);
  s.safety->filter.lower.resize(0);
  s.safety->filter.upper.resize(0);
  s.safety->margin_auto = true;
  SimulationOptions o = swap_options();
  o.duration = 8.0;
  for (int law = 0; law < 2; ++law) {
    if (law == 0) {
      DistanceCoupledParameters p;
      p.gain = -Eigen::MatrixXd::Identity(2, 2);
      s.law = p;
    } else {
      GradientParameters p;
      p.gain = 0.2;
      s.law = p;
    }
    FormationProblem problem = prepare_formation(s);
    // margin: auto with exact ranges is the frame's term alone: ε v_max / γ for the
    // distance-coupled law's estimates X̃ = L(X) X + c; the gradient law senses e itself.
    EXPECT_EQ(problem.safety->filter.margin, law == 0 ? kFrameDirectionError * 1.0 / 5.0 : 0.0) << law;
    problem.safety->filter_on = false;  // the record alone: how close the unfiltered law brings them
    const FormationResult plain = simulate_formation(problem, formation_start(s, 1), o, 1);
    ASSERT_TRUE(plain.safety.has_value()) << law;
    EXPECT_GT(plain.initial_W, 1.0) << law;
    EXPECT_LT(plain.safety->min_distance, 0.4) << law << ": the unfiltered crossing comes closer than 2 r";
    problem.safety->filter_on = true;
    FrameProbe probe;
    const FormationResult filtered = simulate_formation(problem, formation_start(s, 1), o, 1, &probe);
    ASSERT_TRUE(filtered.safety.has_value()) << law;
    EXPECT_EQ(filtered.safety->collisions, 0) << law;
    EXPECT_GE(filtered.safety->min_distance, 0.4) << law;
    if (law == 1) continue;
    // The bound's hypotheses held: directions within ε of the truth, |u_i - u_j| <= 2 v_max;
    // and the pairs came no closer than D - η / γ with this run's loss η.
    const double D = problem.safety->filter.barrier_distance();
    const FrameProbe::Frame f = probe.frame(2 * D, o.dt);
    EXPECT_LE(f.direction, kFrameDirectionError);
    EXPECT_GT(f.direction, 0.05);  // the frame is not the world's (0.12 here: 7°)
    EXPECT_LE(f.relative_speed, 2.0 + 1e-12);
    EXPECT_LT(filtered.safety->min_distance, D);  // the loss shows: inside D, not inside 2 r
    EXPECT_GE(filtered.safety->min_distance, D - f.loss / 5.0);
    // Margin 0: the frame's loss takes pairs inside D = 2 r, never deeper than the bound
    // D - η / γ with the loss η this run had (docs/theory.md §8.3).
    problem.safety->filter.margin = 0.0;
    FrameProbe bare;
    const FormationResult unmargined = simulate_formation(problem, formation_start(s, 1), o, 1, &bare);
    const FrameProbe::Frame g = bare.frame(0.8, o.dt);  // reach 2 D
    EXPECT_GT(unmargined.safety->collisions, 0);
    EXPECT_LT(unmargined.safety->min_distance, 0.4);
    EXPECT_GT(g.loss, 0.0);
    EXPECT_GE(unmargined.safety->min_distance, 0.4 - g.loss / 5.0);
  }
}

TEST(SafetySimulation, MarginAutoCoversTheBroadcastDelayWhenTheSpeedIsBounded) {
  // §8.3: a neighbour's broadcast of sample s - d is in use until sample s + 1: the position
  // it gives lags by at most v_max (d + 1) T.
  HomingScenario s = swap_scenario(4, SingleIntegratorBody::name, NoiseModel::uniform(0.02));
  s.safety = settings(0.2, 0.0);
  s.safety->margin_auto = true;
  const double without = prepare_homing(s).problem.safety->filter.margin;
  EXPECT_GT(without, 0.01);  // at least half the range bound
  s.control.period = 0.1;
  s.control.delay = 2;
  EXPECT_NEAR(prepare_homing(s).problem.safety->filter.margin, without + 1.0 * 3 * 0.1, 1e-15);
  s.model.max_speed() = 0.5;
  EXPECT_NEAR(prepare_homing(s).problem.safety->filter.margin, without + 0.5 * 3 * 0.1, 1e-15);
  s.control.delay = 0;
  EXPECT_NEAR(prepare_homing(s).problem.safety->filter.margin, without + 0.5 * 0.1, 1e-15);
  // The unicycle's ranging point also swings about the axle: sqrt(s² + (ℓ ω)²) = 0.5 here.
  const AgentModel unicycle = UnicycleBody{.offset = 0.1, .max_speed = 0.3, .max_turn_rate = 4.0};
  s.control.delay = 2;
  EXPECT_NEAR(broadcast_delay_margin(unicycle, s.control), 0.5 * 3 * 0.1, 1e-15);
  // No speed bound, or continuous control (a broadcast every step): nothing to add.
  s.model.max_speed() = std::numeric_limits<double>::infinity();
  EXPECT_EQ(prepare_homing(s).problem.safety->filter.margin, without);
  s.model.max_speed() = 1.0;
  s.control = {};
  EXPECT_EQ(prepare_homing(s).problem.safety->filter.margin, without);
  // A number is kept as given.
  s.control.period = 0.1;
  s.safety->margin_auto = false;
  s.safety->filter.margin = 0.05;
  EXPECT_EQ(prepare_homing(s).problem.safety->filter.margin, 0.05);
}

TEST(SafetySimulation, MarginAutoCoversTheFormationsFrameWhenTheSpeedIsBounded) {
  // §8.3: ε V / (2 γ) with ε = 2 sin 15° and V = 2 v_max, v_max the ranging point's bound.
  AgentModel model;
  EXPECT_EQ(frame_margin(model, 5.0), 0.0);  // no speed bound: not covered
  model.max_speed() = 0.5;
  EXPECT_NEAR(frame_margin(model, 5.0), 2 * std::sin(15 * std::numbers::pi / 180) * 0.5 / 5.0, 1e-16);
  model =
      UnicycleBody{.offset = 0.1, .max_speed = 0.3, .max_turn_rate = 4.0};  // sqrt(0.3² + (0.1 · 4)²) = 0.5
  EXPECT_NEAR(frame_margin(model, 2.5), kFrameDirectionError * 0.5 / 2.5, 1e-16);
  std::get<UnicycleBody>(model.body).max_turn_rate = std::numeric_limits<double>::infinity();
  EXPECT_EQ(frame_margin(model, 2.5), 0.0);
  // Only the distance-coupled law's margin gets it, on top of the noise's terms.
  FormationScenario s;
  s.formation.resize(2, 4);
  s.formation << 0, 2, 2, 0, 0, 0, 2, 2;
  s.start.positions = s.formation;
  s.noise = NoiseModel::uniform(0.02);
  s.safety = settings(0.2, 0.0);
  s.safety->margin_auto = true;
  DistanceCoupledParameters coupled;
  coupled.gain = -Eigen::MatrixXd::Identity(2, 2);
  s.law = coupled;
  const double unbounded = prepare_formation(s).safety->filter.margin;
  EXPECT_GT(unbounded, 0.01);  // half the range bound and the estimate's term
  s.model.max_speed() = 1.0;
  EXPECT_NEAR(prepare_formation(s).safety->filter.margin, unbounded + kFrameDirectionError / 5.0, 1e-15);
  GradientParameters gradient;
  gradient.gain = 0.2;
  s.law = gradient;
  EXPECT_EQ(prepare_formation(s).safety->filter.margin, 0.01);  // δ / 2 alone
}

TEST(SafetySimulation, WithTheFilterOffTheRecordIsKeptAndTheCommandsPassUnfiltered) {
  // filter_on = false: the same run but for the filter (reproduce's unfiltered swaps).
  PreparedHoming prepared = prepare_homing(swap_scenario(8, SingleIntegratorBody::name, {}));
  prepared.problem.safety = settings(0.25, 0.0);
  prepared.problem.safety->filter_on = false;
  MinDistance probe;
  const HomingResult result = simulate_homing(prepared.problem, prepared.agents, swap_options(), 3, &probe);
  ASSERT_TRUE(result.safety.has_value());
  EXPECT_EQ(result.safety->collisions, 28);  // every pair of 8 meets at the centre
  EXPECT_LT(result.safety->min_distance, 0.1);
  EXPECT_NEAR(result.safety->min_distance, probe.closest(), 1e-12);
  EXPECT_EQ(result.safety->active_fraction, 0.0);
  EXPECT_EQ(result.safety->infeasible_steps, 0);
  EXPECT_EQ(result.safety->deadlocked, 0);
  for (const auto& a : result.agents) EXPECT_EQ(a.status, RunStatus::converged);
}

TEST(SafetySimulation, APairHeldAtContactByExactRangesIsNoCollision) {
  // Exact ranges, margin 0: the jam holds pairs at h = 0, D = 2 r, to the last bits of rounding.
  // Contact, not a collision (the record counts pairs closer by more than 1e-9 of 2 r).
  PreparedHoming prepared = prepare_homing(swap_scenario(32, SingleIntegratorBody::name, {}));
  prepared.problem.safety = settings(0.2, 0.0);
  SimulationOptions o = swap_options();
  o.duration = 20.0;
  MinDistance probe;
  const HomingResult result = simulate_homing(prepared.problem, prepared.agents, o, 3, &probe);
  EXPECT_EQ(result.safety->collisions, 0);
  EXPECT_NEAR(probe.closest(), 0.4, 1e-9);  // the jam is at contact
  EXPECT_GE(probe.closest(), 0.4 * (1 - 1e-9));
}
