// Beyond the paper, experiment 12: the antipodal swap (docs/theory.md §8), the classic test of
// collision avoidance: 8, 16 and 32 robots on a circle each homing to the antipode of its
// start, with range noise, dropouts and a sampled, delayed loop, without the barrier filter,
// with it, and with it and the deadlock sidestep, over seeded trials.
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>

#include "dcoupling/experiments/reproduce.hpp"
#include "dcoupling/io/number_format.hpp"
#include "dcoupling/io/output_files.hpp"
#include "dcoupling/plot/figures.hpp"
#include "dcoupling/sim/formation_scenario.hpp"
#include "dcoupling/sim/homing_scenario.hpp"
#include "dcoupling/studies/parallel.hpp"
#include "experiment_support.hpp"
#include "field_support.hpp"

namespace dcoupling::experiments {
// Named, so that a unity batch with the other experiment files sees no clashes.
namespace swaps {
namespace {

// Chosen here: robots of radius 0.2 m, the circle 0.25 m of radius per robot (1.57 m between
// neighbours), four anchors 2 m outside it, walls 1.5 m outside it.
constexpr int kSizes[3] = {8, 16, 32};
constexpr double kRadius = 0.2, kGamma = 5.0, kDt = 0.02, kSpeed = 1.0;
constexpr double kEps = 0.02, kDropout = 0.05, kPeriod = 0.1;
constexpr int kDelay = 1;
constexpr double kDuration = 90.0, kConverged = 1e-2;
constexpr const char* kConditions[3] = {"unfiltered", "filtered", "sidestep"};

double circle_radius(int m) { return 0.25 * m; }

HomingScenario swap_scenario(int m) {
  const double R = circle_radius(m), A = R + 2.0, B = R + 1.5;
  HomingScenario s;
  s.believed_anchors.resize(2, 4);
  s.believed_anchors << -A, A, A, -A, -A, -A, A, A;
  s.world_T_anchor = AffineTransform::identity(2);
  s.gain = -Eigen::MatrixXd::Identity(2, 2);
  s.starts.resize(2, m);
  s.targets.resize(2, m);
  for (int k = 0; k < m; ++k) {
    const double a = 2 * std::numbers::pi * k / m;
    s.starts.col(k) << R * std::cos(a), R * std::sin(a);
    s.targets.col(k) = -s.starts.col(k);
  }
  s.noise = NoiseModel::uniform(kEps);
  s.noise.dropout = kDropout;
  s.control.period = kPeriod;
  s.control.delay = kDelay;
  s.model = SingleIntegratorBody{kSpeed};
  SafetySettings safety;
  safety.filter.radius = kRadius;
  safety.filter.gamma = kGamma;
  safety.margin_auto = true;
  safety.filter.lower = Eigen::Vector2d(-B, -B);
  safety.filter.upper = Eigen::Vector2d(B, B);
  s.safety = safety;
  return s;
}

// The minimum pairwise distance of every step (the first trial's, for the figure).
struct MinDistanceTrace : HomingObserver {
  void on_sample(double, int, const Eigen::VectorXd&, const Eigen::VectorXd&, double) override {}
  void on_min_distance(double t, double d) override {
    io::append_number(csv, io::rounded_time(t));
    csv += ",";
    io::append_number(csv, d);
    csv += "\n";
  }
  std::string csv = "t,min_distance\n";
};

struct Trial {
  SafetyResult safety;
  int arrived = 0;
  double time_to_goal = std::numeric_limits<double>::quiet_NaN();  // all arrived: the last one's time
};

using field::median;
using field::number;

ExperimentResult describe_swaps(int trials) {
  return new_experiment(
      "12-antipodal-swaps",
      "Beyond the paper: antipodal swaps of 8, 16 and 32 robots with the decentralised barrier filter",
      "Not in the paper (it has no collision avoidance). Every robot homing to the antipode of its start "
      "crosses the centre: without a filter pairs collide; with the per-agent barrier filter of "
      "docs/theory.md §8 and margin: auto no pair comes closer than 2 radius, whatever the range noise, "
      "dropouts and broadcast delay declared here; the symmetric jam it leaves at the centre can "
      "deadlock, and the sidestep (off by default) resolves it.",
      {"homing (eq:homing_control), C = -I, single integrators |u| <= 1 m/s; explicit Euler, dt = 0.02 s "
       "(chosen here)"},
      {"m in {8, 16, 32} robots at angles 2 pi k / m on a circle of radius m / 4 m, each x_eq the "
       "antipode of its start; 4 anchors at the corners of the square of half-side m / 4 + 2 m (chosen "
       "here)",
       "ranges d + U[-0.02, 0.02] m, each range (to anchors, and the filter's to neighbours) lost with "
       "probability 0.05; control.period = 0.1 s, control.delay = 1 (the command and the broadcast "
       "estimates one period late) (chosen here)",
       "safety: radius 0.2 m, gamma 5 /s, 8 neighbours, walls 1.5 m outside the circle, margin: auto, "
       "deadlock after 5 s below 0.02 m/s (defaults) (chosen here)",
       "conditions: unfiltered (the same run with the commands passed through: the record only), "
       "filtered, filtered + deadlock.sidestep; " +
           std::to_string(trials) + " seeded trials each, " + number(kDuration) +
           " s at most, arrived = V below 0.01 (chosen here)",
       "collisions: pairs closer than 2 radius at some step, once per pair; deadlock rate: the share "
       "of trials in which some robot deadlocked; time to goal: the last robot's arrival, trials in "
       "which every robot arrived (medians) (chosen here)",
       "formation laws: the swap is not posed for them. Both see pairwise distances only, and the "
       "antipodal arrangement is the start rotated by pi, with the start's distances: X(0) is already "
       "an equilibrium of the distance-coupled and gradient laws (measured below), so nothing moves"});
}

// One prepared problem per size and condition, [size * 3 + condition].
std::vector<PreparedHoming> prepare_conditions() {
  std::vector<PreparedHoming> prepared;  // [size * 3 + condition]
  for (const int m : kSizes)
    for (int c = 0; c < 3; ++c) {
      PreparedHoming p = prepare_homing(swap_scenario(m));
      p.problem.safety->filter_on = c != 0;
      p.problem.safety->sidestep = c == 2;
      prepared.push_back(std::move(p));
    }
  return prepared;
}

// Every trial of every size and condition; traces: the first trial of the 32-robot swap, each condition.
std::vector<Trial> run_trials(const std::vector<PreparedHoming>& prepared, int trials,
                              const ReproduceOptions& options, std::vector<std::string>& traces) {
  SimulationOptions o;
  o.dt = kDt;
  o.duration = kDuration;
  o.converged_below = kConverged;
  o.diverged_above = 1e4;

  const std::size_t per_trial = prepared.size();
  std::vector<Trial> runs(static_cast<std::size_t>(trials) * per_trial);
  traces.assign(3, "");
  parallel_for(runs.size(), options.threads, [&](std::size_t task, int) {
    const std::size_t t = task / per_trial, which = task % per_trial;
    const bool shown = t == 0 && which / 3 == 2;
    MinDistanceTrace trace;
    const PreparedHoming& p = prepared[which];
    // The same seed for the three conditions of a trial: the same range draws until they part.
    const HomingResult res = simulate_homing(
        p.problem, p.agents, o, derive_seed(options.seed, {12, which / 3, t}), shown ? &trace : nullptr);
    Trial& out = runs[task];
    out.safety = *res.safety;
    for (const auto& a : res.agents) out.arrived += a.status == RunStatus::converged;
    if (out.arrived == static_cast<int>(res.agents.size())) out.time_to_goal = io::rounded_time(res.time);
    if (shown) traces[which % 3] = std::move(trace.csv);
  });
  return runs;
}

struct FormationOnSwap {
  double W[2] = {0, 0}, moved[2] = {0, 0};
};

// The formation laws on the swap: initial W and how far any agent moves in 2 s (noise-free).
FormationOnSwap formation_on_swap(const ReproduceOptions& options) {
  FormationOnSwap result;
  const int m = kSizes[0];
  const HomingScenario h = swap_scenario(m);
  for (int law = 0; law < 2; ++law) {
    FormationScenario s = field::law_scenario(h.targets, static_cast<std::size_t>(law), 1.0);
    s.start.positions = h.starts;
    const FormationProblem problem = prepare_formation(s);
    struct Moved : FormationObserver {
      Eigen::MatrixXd first;
      double most = 0.0;
      void on_sample(double, const Eigen::MatrixXd& X, const Eigen::MatrixXd*, double) override {
        if (first.size() == 0) first = X;
        most = std::max(most, (X - first).colwise().norm().maxCoeff());
      }
    } moved;
    SimulationOptions fo;
    fo.dt = kDt;
    fo.duration = 2.0;
    fo.converged_below = 0.0;
    const FormationResult res = simulate_formation(problem, formation_start(s, options.seed), fo, 1, &moved);
    result.W[law] = res.initial_W;
    result.moved[law] = moved.most;
  }
  return result;
}

// trials.csv, swaps.csv and the counts per size and condition ([size][condition]).
struct SwapTally {
  std::string table, summary;
  nlohmann::json by_size = nlohmann::json::object();
  int filtered_collisions = 0, unfiltered_collisions_32 = 0;
  double margin_32 = 0.0;
  double rate[3][3] = {}, ttg[3][3] = {}, mean_collisions[3][3] = {}, closest[3][3] = {};
};

SwapTally tally(const std::vector<Trial>& runs, std::size_t per_trial, int trials) {
  SwapTally counts;
  counts.table =
      "robots,condition,trial,margin,collisions,min_distance,boundary_exits,infeasible_steps,"
      "active_fraction,deadlocked,arrived,time_to_goal\n";
  counts.summary =
      "robots,condition,trials,collisions_mean,collision_trials,min_distance_min,deadlock_rate,"
      "arrived_all,time_to_goal_median\n";
  for (std::size_t which = 0; which < per_trial; ++which) {
    const int size = static_cast<int>(which / 3), c = static_cast<int>(which % 3), m = kSizes[size];
    int collisions = 0, collision_trials = 0, deadlock_trials = 0, all_arrived = 0;
    double nearest = std::numeric_limits<double>::infinity();
    std::vector<double> times;
    for (int t = 0; t < trials; ++t) {
      const Trial& run = runs[static_cast<std::size_t>(t) * per_trial + which];
      const SafetyResult& s = run.safety;
      counts.table += std::to_string(m) + "," + kConditions[c] + "," + std::to_string(t) + "," +
                      number(s.margin) + "," + std::to_string(s.collisions) + "," + number(s.min_distance) +
                      "," + std::to_string(s.boundary_exits) + "," + std::to_string(s.infeasible_steps) +
                      "," + number(s.active_fraction) + "," + std::to_string(s.deadlocked) + "," +
                      std::to_string(run.arrived) + "," +
                      (std::isfinite(run.time_to_goal) ? number(run.time_to_goal) : std::string("")) + "\n";
      collisions += s.collisions;
      collision_trials += s.collisions > 0;
      deadlock_trials += s.deadlocked > 0;
      nearest = std::min(nearest, s.min_distance);
      if (std::isfinite(run.time_to_goal)) {
        ++all_arrived;
        times.push_back(run.time_to_goal);
      }
      if (c != 0) counts.filtered_collisions += s.collisions;
      if (c == 0 && m == 32) counts.unfiltered_collisions_32 += s.collisions;
      if (m == 32) counts.margin_32 = s.margin;
    }
    counts.rate[size][c] = static_cast<double>(deadlock_trials) / trials;
    counts.ttg[size][c] = median(times);
    counts.mean_collisions[size][c] = static_cast<double>(collisions) / trials;
    counts.closest[size][c] = nearest;
    counts.summary += std::to_string(m) + "," + kConditions[c] + "," + std::to_string(trials) + "," +
                      number(counts.mean_collisions[size][c]) + "," + std::to_string(collision_trials) + "," +
                      number(nearest) + "," + number(counts.rate[size][c]) + "," +
                      std::to_string(all_arrived) + "," +
                      (times.empty() ? std::string("") : number(counts.ttg[size][c])) + "\n";
    counts.by_size[std::to_string(m)][kConditions[c]] = {
        {"collisions", collisions},
        {"collision_trials", collision_trials},
        {"min_distance", nearest},
        {"deadlock_trials", deadlock_trials},
        {"deadlock_rate", counts.rate[size][c]},
        {"arrived_all", all_arrived},
        {"time_to_goal_median", times.empty() ? nlohmann::json() : nlohmann::json(counts.ttg[size][c])}};
  }
  return counts;
}

std::string collisions_table(const SwapTally& counts) {
  // The collision figure's data: one row per size, one column per condition.
  std::string csv = "robots,unfiltered,filtered,sidestep\n";
  for (int size = 0; size < 3; ++size)
    csv += std::to_string(kSizes[size]) + "," + number(counts.mean_collisions[size][0]) + "," +
           number(counts.mean_collisions[size][1]) + "," + number(counts.mean_collisions[size][2]) + "\n";
  return csv;
}

void render_swap_figures(const std::filesystem::path& dir) {
  plot::Figure d;
  d.name = "min_distance";
  d.title = "32-robot swap, first trial: minimum pairwise distance; dashed: contact at 2 radius";
  d.xlabel = "t (s)";
  d.ylabel = "min |p_i - p_j| (m)";
  for (int c = 0; c < 3; ++c)
    d.series.push_back(
        {std::string("min_distance_32_") + kConditions[c] + ".csv", "1:2", kConditions[c],
         std::string("lines lw ") + (c == 1 ? "2.5" : "1.5") + " lc rgb '" + plot::colour(c) + "'", ""});
  d.preamble.push_back("set arrow from graph 0, first " + number(2 * kRadius) + " to graph 1, first " +
                       number(2 * kRadius) + " nohead dt 2 lw 2 lc rgb '#cc0000'");
  render_or_warn(d, dir);
  plot::Figure k;
  k.name = "collisions";
  k.title = "Colliding pairs per trial against the number of robots";
  k.xlabel = "robots";
  k.ylabel = "colliding pairs per trial";
  for (int c = 0; c < 3; ++c)
    k.series.push_back({"collisions.csv", "1:" + std::to_string(c + 2), kConditions[c],
                        "linespoints pt 7 lw 2 lc rgb '" + plot::colour(c) + "'", ""});
  k.preamble.push_back("set xtics (8, 16, 32)");
  k.preamble.push_back("set logscale x 2");
  render_or_warn(k, dir);
}

std::string swap_finding(const SwapTally& counts, const FormationOnSwap& formation, int trials) {
  auto seconds = [](double t) { return std::isnan(t) ? std::string("none") : number(t); };
  std::ostringstream f;
  f << "colliding pairs per trial, unfiltered: " << counts.mean_collisions[0][0] << " (8 robots), "
    << counts.mean_collisions[1][0] << " (16), " << counts.mean_collisions[2][0]
    << " (32); filtered: " << counts.filtered_collisions << " in all " << 2 * 3 * trials
    << " filtered trials (closest pair "
    << std::min({counts.closest[0][1], counts.closest[1][1], counts.closest[2][1], counts.closest[0][2],
                 counts.closest[1][2], counts.closest[2][2]})
    << " m, contact at " << 2 * kRadius << " m; margin: auto = " << counts.margin_32
    << " m at 32 robots). Deadlock rate without the sidestep: " << counts.rate[0][1] << ", "
    << counts.rate[1][1] << ", " << counts.rate[2][1] << "; with it: " << counts.rate[0][2] << ", "
    << counts.rate[1][2] << ", " << counts.rate[2][2]
    << ". Median time to goal unfiltered / filtered / sidestep (s): 8 robots " << seconds(counts.ttg[0][0])
    << " / " << seconds(counts.ttg[0][1]) << " / " << seconds(counts.ttg[0][2])
    << ", 16: " << seconds(counts.ttg[1][0]) << " / " << seconds(counts.ttg[1][1]) << " / "
    << seconds(counts.ttg[1][2]) << ", 32: " << seconds(counts.ttg[2][0]) << " / "
    << seconds(counts.ttg[2][1]) << " / " << seconds(counts.ttg[2][2])
    << " (none: no trial in which every robot arrived)."
    << " Formation laws on the 8-robot swap: initial W " << formation.W[0] << " (distance-coupled), "
    << formation.W[1] << " (gradient); no agent moves more than "
    << std::max(formation.moved[0], formation.moved[1]) << " m in 2 s.";
  return f.str();
}

}  // namespace
}  // namespace swaps

ExperimentResult antipodal_swaps(const ReproduceOptions& options) {
  using namespace swaps;
  const int trials = options.quick ? 2 : 20;
  ExperimentResult r = describe_swaps(trials);
  const std::filesystem::path dir = options.out_dir / r.id;
  const std::vector<PreparedHoming> prepared = prepare_conditions();
  std::vector<std::string> traces;
  const std::vector<Trial> runs = run_trials(prepared, trials, options, traces);
  const FormationOnSwap formation = formation_on_swap(options);
  const SwapTally counts = tally(runs, prepared.size(), trials);
  io::StagedOutput out(dir);
  out.write("trials.csv", counts.table);
  out.write("swaps.csv", counts.summary);
  out.write("collisions.csv", collisions_table(counts));
  for (int c = 0; c < 3; ++c) out.write(std::string("min_distance_32_") + kConditions[c] + ".csv", traces[c]);
  out.commit();
  render_swap_figures(dir);
  r.figures = {{r.id + "/min_distance.png",
                "The 32-robot swap's minimum pairwise distance over time in its first trial: unfiltered it "
                "drops through contact (dashed) as the paths cross the centre; filtered it stays above it."},
               {r.id + "/collisions.png",
                "Colliding pairs per trial (mean over the trials) for 8, 16 and 32 robots, without the "
                "filter, with it, and with it and the sidestep."}};

  r.numbers = {
      {"trials", trials},
      {"radius", kRadius},
      {"margin_32", counts.margin_32},
      {"robots", counts.by_size},
      {"formation",
       {{"distance-coupled", {{"initial_W", formation.W[0]}, {"max_displacement", formation.moved[0]}}},
        {"gradient", {{"initial_W", formation.W[1]}, {"max_displacement", formation.moved[1]}}}}}};
  r.agrees = counts.filtered_collisions == 0 && counts.unfiltered_collisions_32 > 0;
  r.finding = swap_finding(counts, formation, trials);
  return r;
}

}  // namespace dcoupling::experiments
