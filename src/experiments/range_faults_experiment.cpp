// Beyond the paper, experiment 10: a formation whose ranges have NLOS outliers and dropouts,
// the distance-coupled law (eq:formation_control) against the gradient baseline under the
// same measurement draws.
#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <numbers>
#include <sstream>

#include "dcoupling/analysis/formation_linearization.hpp"
#include "dcoupling/experiments/reproduce.hpp"
#include "dcoupling/io/number_format.hpp"
#include "dcoupling/io/output_files.hpp"
#include "dcoupling/plot/figures.hpp"
#include "dcoupling/scenario/formation_output.hpp"
#include "dcoupling/sim/formation_scenario.hpp"
#include "dcoupling/studies/parallel.hpp"
#include "experiment_support.hpp"
#include "field_support.hpp"

namespace dcoupling::experiments {
// Named, so that a unity batch with the other experiment files sees no clashes.
namespace field {
namespace {

// Chosen here: six agents about 7 m across (a room with UWB radios), one inside the hull.
Eigen::MatrixXd room_formation() {
  Eigen::MatrixXd x(2, 6);
  x << 0.0, 4.0, 6.0, 3.0, -1.0, 2.2,  //
      0.0, -0.5, 3.0, 5.5, 4.0, 2.4;
  return x;
}

// W(t) averaged over t >= from, and the metrics rows of a shown run.
struct TailAverage : FormationObserver {
  explicit TailAverage(double from_time, int csv_every = 0) : from(from_time), every(csv_every) {
    if (every) csv = "t,W\n";
  }
  void on_sample(double t, const Eigen::MatrixXd&, const Eigen::MatrixXd*, double W) override {
    if (t >= from - 1e-9) sum += W, ++count;
    if (every && samples++ % every == 0) {
      io::append_number(csv, io::rounded_time(t));
      csv += ",";
      io::append_number(csv, W);
      csv += "\n";
    }
  }
  double mean() const { return count ? sum / static_cast<double>(count) : std::nan(""); }
  double from, sum = 0.0;
  std::int64_t count = 0, samples = 0;
  int every;
  std::string csv;
};

// The steps of experiment 10, in their own namespace (a unity batch holds the other experiments).
namespace faulty_ranges {

constexpr double kDuration = 30.0, kTailFrom = 20.0, kPerturbation = 1.0, kSettledPerAgent = 0.5;
const char* const kConditionNames[3] = {"noise-free", "noise", "faults"};

std::array<NoiseModel, 3> range_conditions() {
  std::array<NoiseModel, 3> conditions = {NoiseModel::exact(), NoiseModel::uniform(0.05),
                                          NoiseModel::uniform(0.05)};
  conditions[2].dropout = 0.1;
  conditions[2].outlier_probability = 0.05;
  conditions[2].outlier_low = 0.5;
  conditions[2].outlier_high = 3.0;
  return conditions;
}

ExperimentResult describe_experiment(int seeds, double k_gradient) {
  return new_experiment(
      "10-formation-range-faults",
      "Beyond the paper: a formation whose ranges have 5% NLOS outliers and 10% dropouts, distance-coupled "
      "against "
      "gradient",
      "Not in the paper (its noise is bounded and every range arrives). With 5% NLOS outliers and 10% "
      "dropouts on "
      "top of the range noise, the distance-coupled formation still settles in a neighbourhood of X_eq: no "
      "run "
      "diverges and, in every seed, W averaged over the last 10 s is below 0.5 m per agent, the smallest "
      "NLOS "
      "excess (the faults cost less than one outlier on every agent).",
      {"C = alpha I with alpha = -5 (paper); pairs: all (paper)",
       "integrator: explicit Euler, dt = 0.01 s: ranges measured at every step, 100 Hz (chosen here)"},
      {"X_eq: 6 agents (0,0), (4,-0.5), (6,3), (3,5.5), (-1,4), (2.2,2.4) m, single integrators (chosen "
       "here)",
       "X(0) = X_eq + U[-1, 1] m, the same for both laws and all three range conditions; duration 30 s; " +
           std::to_string(seeds) + " seeds (chosen here)",
       "ranges: noise-free; noise = d + U[-0.05, 0.05] m; faults = that noise, then outliers d + U[0.5, 3.0] "
       "m "
       "with probability 0.05 and dropouts with probability 0.1 (issue's values); a dropped range: the "
       "distance-coupled agent estimates from the rest (holding its command without n + 1), the gradient law "
       "leaves that edge out (chosen here / docs/scenarios.md)",
       "gradient law: k = " + number(k_gradient) +
           " (its slowest linearised rate at X_eq equals |alpha|), complete "
           "graph; both laws draw the same range errors (chosen here)",
       "figure of merit: W averaged over t in [20, 30] s, per seed; medians over the seeds (chosen here)"});
}

struct Run {
  RunStatus status = RunStatus::max_time;
  double initial_W = 0, final_W = 0, tail_W = 0;
};

// Every seed under every problem ([law * 3 + condition]); the first seed's metrics rows in shown_csv.
std::vector<Run> run_seeds(const std::vector<FormationProblem>& problems, const Eigen::MatrixXd& target,
                           double k_gradient, int seeds, const ReproduceOptions& options,
                           std::vector<std::string>& shown_csv) {
  SimulationOptions o;
  o.dt = kFieldDt;
  o.duration = kDuration;
  o.converged_below = 0.0;  // the whole duration: the tail is the measure
  o.diverged_above = 1e4;
  FormationScenario start_scenario = law_scenario(target, 0, k_gradient);
  start_scenario.start.perturbation = kPerturbation;
  const std::size_t per_seed = problems.size();
  std::vector<Run> runs(static_cast<std::size_t>(seeds) * per_seed);
  shown_csv.assign(per_seed, "");
  parallel_for(runs.size(), options.threads, [&](std::size_t task, int) {
    const std::size_t t = task / per_seed, which = task % per_seed;
    const Eigen::MatrixXd start = formation_start(start_scenario, derive_seed(options.seed, {10, t}));
    TailAverage tail(kTailFrom, t == 0 ? 5 : 0);
    const FormationResult res =
        simulate_formation(problems[which], start, o, derive_seed(options.seed, {10, t, 1}), &tail);
    runs[task] = {res.status, res.initial_W, res.final_W, tail.mean()};
    if (t == 0) shown_csv[which] = tail.csv;
  });
  return runs;
}

// seeds.csv and the counts per law and range condition ([law][condition]).
struct Tally {
  std::string table;
  std::vector<double> tails[2][3];
  int diverged[2][3] = {}, within[2][3] = {};
  double median_tail[2][3] = {};
};

Tally tally(const std::vector<Run>& runs, std::size_t per_seed, double agents) {
  Tally c;
  c.table = "seed,law,ranges,status,initial_W,final_W,tail_mean_W\n";
  for (std::size_t task = 0; task < runs.size(); ++task) {
    const std::size_t t = task / per_seed, which = task % per_seed;
    const int law = static_cast<int>(which / 3), k = static_cast<int>(which % 3);
    const Run& run = runs[task];
    c.table += std::to_string(t) + "," + kLawNames[law] + "," + kConditionNames[k] + "," +
               std::string(to_string(run.status)) + "," + number(run.initial_W) + "," + number(run.final_W) +
               "," + number(run.tail_W) + "\n";
    c.diverged[law][k] += run.status == RunStatus::diverged;
    // A diverged run counts as not settled (its tail is not a number).
    c.within[law][k] += run.status != RunStatus::diverged && run.tail_W < kSettledPerAgent * agents;
    c.tails[law][k].push_back(run.status == RunStatus::diverged ? std::numeric_limits<double>::infinity()
                                                                : run.tail_W);
  }
  for (int law = 0; law < 2; ++law)
    for (int k = 0; k < 3; ++k) c.median_tail[law][k] = median(c.tails[law][k]);
  return c;
}

void render_error_figure(const std::filesystem::path& dir) {
  plot::Figure w;
  w.name = "formation_error";
  w.title = "W(t), first seed: faults (5% NLOS, 10% dropouts), noise only, noise-free";
  w.xlabel = "t (s)";
  w.ylabel = "W (m)";
  w.log_y = true;
  const std::string dash[3] = {" dt 2 lw 1.5", " lw 1", " lw 2"};
  for (int law = 0; law < 2; ++law)
    for (int c = 2; c >= 0; --c)
      w.series.push_back(
          {std::string("metrics_") + kLawFiles[law] + "_" + kConditionNames[c] + ".csv", "1:2",
           std::string(kLawNames[law]) + ", " + kConditionNames[c],
           "lines" + dash[c] + " lc rgb '" + plot::colour(law ? (c == 1 ? 3 : 2) : (c == 1 ? 1 : 0)) + "'",
           ""});
  // The noise-free runs reach rounding (1e-14): cut there so the noisy levels stay readable.
  w.preamble.push_back("set yrange [1e-4:*]");
  w.preamble.push_back("set arrow from first " + number(kTailFrom) + ", graph 0 to first " +
                       number(kTailFrom) + ", graph 1 nohead dt 3 lc rgb '#888888'");
  render_or_warn(w, dir);
}

nlohmann::json law_numbers(const Tally& c) {
  nlohmann::json laws = nlohmann::json::object();
  for (int law = 0; law < 2; ++law) {
    nlohmann::json by = nlohmann::json::object();
    const double* med = c.median_tail[law];
    for (int k = 0; k < 3; ++k)
      by[kConditionNames[k]] = {
          {"median_tail_mean_W", std::isfinite(med[k]) ? nlohmann::json(med[k]) : nlohmann::json()},
          {"diverged", c.diverged[law][k]},
          {"settled", c.within[law][k]}};
    by["faults_over_noise"] = med[2] / med[1];
    by["faults_minus_noise"] = med[2] - med[1];
    laws[kLawNames[law]] = by;
  }
  return laws;
}

// Degradation: the W the faults add to the noise-only level (the two laws' noise-only
// levels differ, so a ratio would reward the noisier one); the ratio is reported too.
std::string finding(const Tally& c, int seeds) {
  const auto& med = c.median_tail;
  const double added[2] = {med[0][2] - med[0][1], med[1][2] - med[1][1]};
  const double ratio[2] = {med[0][2] / med[0][1], med[1][2] / med[1][1]};
  const int better = added[0] <= added[1] ? 0 : 1;
  std::ostringstream f;
  f << "median over " << seeds << " seeds of W averaged over the last 10 s: distance-coupled " << med[0][1]
    << " m with noise only, " << med[0][2] << " m with outliers and dropouts (x" << ratio[0] << "), gradient "
    << med[1][1] << " -> " << med[1][2] << " m (x" << ratio[1] << "); the " << kLawNames[better]
    << " law degrades less: the faults add " << added[better] << " m to its W against " << added[1 - better]
    << " m (" << 100.0 * (1.0 - added[better] / added[1 - better])
    << "% less); diverged: " << c.diverged[0][2] << " distance-coupled, " << c.diverged[1][2]
    << " gradient; below 0.5 m per agent: " << c.within[0][2] << " and " << c.within[1][2] << " of " << seeds
    << ".";
  return f.str();
}

}  // namespace faulty_ranges
}  // namespace
}  // namespace field

ExperimentResult formation_range_faults(const ReproduceOptions& options) {
  using namespace field;
  namespace steps = faulty_ranges;
  const int seeds = options.quick ? 5 : 20;
  const Eigen::MatrixXd target = room_formation();
  const double k_gradient = matched_gradient_gain(target);
  ExperimentResult r = steps::describe_experiment(seeds, k_gradient);
  const std::filesystem::path dir = options.out_dir / r.id;
  std::vector<FormationProblem> problems;  // [law * 3 + condition]
  for (int law = 0; law < 2; ++law)
    for (const NoiseModel& noise : steps::range_conditions()) {
      FormationScenario s = law_scenario(target, law, k_gradient);
      s.start.perturbation = steps::kPerturbation;
      s.noise = noise;
      problems.push_back(prepare_formation(s));
    }
  std::vector<std::string> shown_csv;
  const std::vector<steps::Run> runs =
      steps::run_seeds(problems, target, k_gradient, seeds, options, shown_csv);
  const steps::Tally counts = steps::tally(runs, problems.size(), static_cast<double>(target.cols()));

  io::StagedOutput out(dir);
  out.write("seeds.csv", counts.table);
  for (std::size_t which = 0; which < problems.size(); ++which)
    out.write(
        std::string("metrics_") + kLawFiles[which / 3] + "_" + steps::kConditionNames[which % 3] + ".csv",
        shown_csv[which]);
  out.commit();
  steps::render_error_figure(dir);
  r.figures = {
      {r.id + "/formation_error.png",
       "W(t) (eq:formation_error) of both laws from the same start: with outliers and dropouts (thick), with "
       "range noise only (thin), noise-free (dashed, cut at 1e-4); the tail average is taken right of the "
       "dotted line."}};
  r.numbers = {{"seeds", seeds},
               {"gradient_gain", k_gradient},
               {"tail_from", steps::kTailFrom},
               {"laws", steps::law_numbers(counts)}};
  r.agrees = counts.diverged[0][2] == 0 && counts.within[0][2] == seeds;
  r.finding = steps::finding(counts, seeds);
  return r;
}

}  // namespace dcoupling::experiments
