// A law and a body defined outside the library (toy_law.hpp, toy_body.hpp) run through the
// library's own group simulator (sim/formation_loop.hpp) with no change to its sources. Oracles:
// the toy law is the distance-coupled law with C = -k I (k a power of two, so the two forms
// round alike: the same bits); the car without a turn limit is the library's unicycle; with
// one, every recorded Euler step turns no tighter than the radius.
#include <gtest/gtest.h>

#include <cmath>
#include <numbers>
#include <vector>

#include "dcoupling/sim/formation_loop.hpp"
#include "toy_body.hpp"
#include "toy_law.hpp"

using namespace dcoupling;

namespace {

struct Recorder : FormationObserver {
  void on_sample(double t, const Eigen::MatrixXd& positions, const Eigen::MatrixXd* estimated,
                 double W) override {
    times.push_back(t);
    points.push_back(positions);
    if (estimated) estimates.push_back(*estimated);
    errors.push_back(W);
  }
  void on_state_columns(double, const Eigen::MatrixXd& columns) override { state_columns.push_back(columns); }
  std::vector<double> times, errors;
  std::vector<Eigen::MatrixXd> points, estimates, state_columns;
};

Eigen::MatrixXd pentagon() {
  Eigen::MatrixXd X(2, 5);
  for (int k = 0; k < 5; ++k)
    X.col(k) << 3.0 * std::cos(0.4 * std::numbers::pi * k), 3.0 * std::sin(0.4 * std::numbers::pi * k);
  return X;
}

Eigen::MatrixXd perturbed(const Eigen::MatrixXd& X, double size, unsigned seed) {
  Rng rng(seed);
  Eigen::MatrixXd out = X;
  for (Eigen::Index i = 0; i < out.size(); ++i) out.data()[i] += rng.uniform(-size, size);
  return out;
}

SimulationOptions short_run(Integrator integrator = Integrator::rk4) {
  SimulationOptions o;
  o.dt = 0.01;
  o.duration = 3.0;
  o.integrator = integrator;
  return o;
}

void expect_same_bits(const Recorder& a, const Recorder& b) {
  ASSERT_EQ(a.times.size(), b.times.size());
  ASSERT_EQ(a.estimates.size(), b.estimates.size());
  ASSERT_EQ(a.state_columns.size(), b.state_columns.size());
  for (std::size_t i = 0; i < a.times.size(); ++i) {
    ASSERT_EQ(a.times[i], b.times[i]);
    ASSERT_EQ(a.errors[i], b.errors[i]) << "sample " << i;
    ASSERT_TRUE(a.points[i] == b.points[i]) << "sample " << i << "\n"
                                            << a.points[i] << "\nvs\n"
                                            << b.points[i];
  }
  for (std::size_t i = 0; i < a.estimates.size(); ++i) ASSERT_TRUE(a.estimates[i] == b.estimates[i]) << i;
  for (std::size_t i = 0; i < a.state_columns.size(); ++i)
    ASSERT_TRUE(a.state_columns[i] == b.state_columns[i]) << i;
}

// The toy law on `body` against the library's distance-coupled law C = -k I on `model`.
template <class Body>
void expect_toy_law_is_distance_coupled(const NoiseModel& noise, const Body& body, const AgentModel& model,
                                        bool with_schedule, Integrator integrator = Integrator::rk4) {
  const double k = 0.5;
  const Eigen::MatrixXd shape = pentagon(), second = 1.5 * pentagon();
  BasicFormationProblem<toy::ProportionalEstimateLaw, Body> toy{toy::ProportionalEstimateLaw(shape, k),
                                                                noise};
  toy.model = body;
  FormationProblem library{DistanceCoupledFormation(shape, -k * Eigen::MatrixXd::Identity(2, 2)), noise};
  library.model = model;
  if (with_schedule) {
    toy.schedule = {{0.0, toy::ProportionalEstimateLaw(shape, k)},
                    {1.0, toy::ProportionalEstimateLaw(second, k)}};
    toy.controller = toy.schedule.back().controller;
    library.schedule = {{0.0, DistanceCoupledFormation(shape, -k * Eigen::MatrixXd::Identity(2, 2))},
                        {1.0, DistanceCoupledFormation(second, -k * Eigen::MatrixXd::Identity(2, 2))}};
    library.controller = library.schedule.back().controller;
  }
  const Eigen::MatrixXd start = perturbed(shape, 1.0, 7);
  Recorder a, b;
  const FormationResult toy_result = simulate_formation(toy, start, short_run(integrator), 11, &a);
  const FormationResult library_result = simulate_formation(library, start, short_run(integrator), 11, &b);
  EXPECT_EQ(toy_result.status, library_result.status);
  EXPECT_EQ(toy_result.steps, library_result.steps);
  EXPECT_EQ(toy_result.shape, library_result.shape);
  EXPECT_TRUE(toy_result.final_positions == library_result.final_positions);
  EXPECT_GT(a.times.size(), 100u);
  expect_same_bits(a, b);
}

TEST(ExtensionLaw, ProportionalEstimateLawIsTheDistanceCoupledLawWithExactRanges) {
  expect_toy_law_is_distance_coupled(NoiseModel::exact(), AgentModel{}, AgentModel{}, false);
}

TEST(ExtensionLaw, ProportionalEstimateLawIsTheDistanceCoupledLawWithNoisyRanges) {
  expect_toy_law_is_distance_coupled(NoiseModel::gaussian(0.05), AgentModel{}, AgentModel{}, false);
}

TEST(ExtensionLaw, ProportionalEstimateLawIsTheDistanceCoupledLawWithDropoutsAndASchedule) {
  NoiseModel noise = NoiseModel::gaussian(0.02);
  noise.dropout = 0.2;
  expect_toy_law_is_distance_coupled(noise, AgentModel{}, AgentModel{}, true);
}

AgentModel unicycle(double offset) { return UnicycleBody{.offset = offset}; }

TEST(ExtensionBody, CarWithoutATurnLimitIsTheLibrarysUnicycle) {
  // Both extension points at once: the toy law drives the toy body as the library's law its unicycle.
  expect_toy_law_is_distance_coupled(NoiseModel::gaussian(0.02), toy::CarBody(0.2, 0.0), unicycle(0.2),
                                     false);
}

// The largest |Δθ| / (|Δaxle| / R) over every agent and recorded Euler step (1: the limit holds
// with equality somewhere), the axle recovered from the ranging point and the heading column.
double largest_turn_ratio(const Recorder& r, double offset, double radius) {
  double largest = 0.0;
  const double to_radians = std::numbers::pi / 180.0;
  for (std::size_t i = 0; i + 1 < r.points.size(); ++i)
    for (Eigen::Index k = 0; k < r.points[i].cols(); ++k) {
      const double h0 = r.state_columns[i](0, k) * to_radians, h1 = r.state_columns[i + 1](0, k) * to_radians;
      const Eigen::Vector2d a0 = r.points[i].col(k) - offset * Eigen::Vector2d(std::cos(h0), std::sin(h0));
      const Eigen::Vector2d a1 =
          r.points[i + 1].col(k) - offset * Eigen::Vector2d(std::cos(h1), std::sin(h1));
      const double turn = std::abs(std::remainder(h1 - h0, 2.0 * std::numbers::pi));
      const double allowed = (a1 - a0).norm() / radius;
      if (turn > 1e-9) largest = std::max(largest, turn / std::max(allowed, 1e-300));
    }
  return largest;
}

TEST(ExtensionBody, CarNeverTurnsTighterThanItsRadius) {
  const double offset = 0.2, radius = 1.0;
  const Eigen::MatrixXd shape = pentagon();
  // Every car starts facing away from its place: the unicycle would turn almost on the spot.
  Eigen::VectorXd headings(5);
  for (int k = 0; k < 5; ++k) headings[k] = 0.4 * std::numbers::pi * k;
  auto run = [&](const auto& body) {
    BasicFormationProblem<toy::ProportionalEstimateLaw, std::decay_t<decltype(body)>> problem{
        toy::ProportionalEstimateLaw(shape, 1.0), NoiseModel::exact()};
    problem.model = body;
    problem.start_headings = headings;
    Recorder r;
    simulate_formation(problem, perturbed(shape, 0.5, 3), short_run(Integrator::euler), 5, &r);
    return r;
  };
  const Recorder car = run(toy::CarBody(offset, radius)), free = run(toy::CarBody(offset, 0.0));
  ASSERT_GT(car.points.size(), 100u);
  const double car_ratio = largest_turn_ratio(car, offset, radius);
  EXPECT_LE(car_ratio, 1.0 + 1e-6);
  EXPECT_GE(car_ratio, 0.999) << "the limit never binds: the check would pass without it";
  EXPECT_GT(largest_turn_ratio(free, offset, radius), 2.0)
      << "the unlimited car must break the bound it is checked on";
}

TEST(ExtensionBody, SafetyNeedsALibraryBodyAndABadRadiusIsLocated) {
  BasicFormationProblem<toy::ProportionalEstimateLaw, toy::CarBody> problem{
      toy::ProportionalEstimateLaw(pentagon(), 1.0), NoiseModel::exact(), toy::CarBody(0.2, -1.0)};
  try {
    simulate_formation(problem, pentagon(), short_run(), 1);
    FAIL() << "a negative radius ran";
  } catch (const InvalidInput& e) {
    EXPECT_EQ(e.field(), "agent_model.min_turn_radius");
  }
  problem.model = toy::CarBody(0.2, 1.0);
  problem.safety = SafetySettings{};
  try {
    simulate_formation(problem, pentagon(), short_run(), 1);
    FAIL() << "safety ran on a body the filter does not know";
  } catch (const InvalidInput& e) {
    EXPECT_EQ(e.field(), "safety");
  }
}

}  // namespace
