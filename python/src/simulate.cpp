// simulate() and predict(): the library's simulators with in-memory recorders that fill
// numpy arrays, and summary.json's content from the same writers as `dcoupling run`.
#include <pybind11/stl.h>

#include <algorithm>
#include <limits>
#include <memory>
#include <type_traits>
#include <variant>

#include "common.hpp"
#include "dcoupling/io/number_format.hpp"
#include "dcoupling/scenario/detail/summary_json.hpp"
#include "dcoupling/scenario/formation_output.hpp"
#include "dcoupling/scenario/homing_output.hpp"
#include "dcoupling/scenario/scenario.hpp"
#include "dcoupling/studies/formation_prediction.hpp"

namespace dcoupling::python {
namespace {

using scenario::Scenario;

// Samples a run records: every record_every-th step plus the final state.
std::size_t expected_samples(const SimulationOptions& o) {
  return static_cast<std::size_t>(o.step_count() / o.record_every) + 2;
}
constexpr std::size_t kMaxReservedDoubles = std::size_t{1} << 27;  // 1 GiB: beyond, grow as needed

// Formation samples as flat row-major blocks: X (n x m, column-major) is already the
// (m, n) C-order block numpy wants, so each sample is one contiguous copy.
class FormationArrays final : public FormationObserver {
 public:
  FormationArrays(std::size_t block, bool with_estimates, std::size_t samples)
      : with_estimates_(with_estimates) {
    if (samples * block * 2 < kMaxReservedDoubles) {
      t.reserve(samples), W.reserve(samples), positions.reserve(samples * block);
      if (with_estimates) estimates.reserve(samples * block);
    }
  }
  // The model's state columns (velocities, headings), c x m: the (m, c) block numpy wants.
  void on_state_columns(double /*time*/, const Eigen::MatrixXd& columns) override {
    states.insert(states.end(), columns.data(), columns.data() + columns.size());
  }
  void on_sample(double time, const Eigen::MatrixXd& X, const Eigen::MatrixXd* estimate, double w) override {
    t.push_back(io::rounded_time(time));  // as trajectory.csv writes t (15 significant digits)
    W.push_back(w);
    positions.insert(positions.end(), X.data(), X.data() + X.size());
    if (with_estimates_ && estimate)
      estimates.insert(estimates.end(), estimate->data(), estimate->data() + estimate->size());
  }
  bool with_estimates_;
  std::vector<double> t, W, positions, estimates, states;
};

// Homing agents run (and stop) independently: samples per agent, merged on a common t later.
class HomingArrays final : public HomingObserver {
 public:
  HomingArrays(int agents, int n, std::size_t samples) : agents_(static_cast<std::size_t>(agents)), n_(n) {
    if (samples * agents_.size() * static_cast<std::size_t>(n) * 2 < kMaxReservedDoubles)
      for (auto& a : agents_) {
        a.t.reserve(samples), a.V.reserve(samples);
        a.positions.reserve(samples * static_cast<std::size_t>(n));
        a.estimates.reserve(samples * static_cast<std::size_t>(n));
      }
  }
  void on_state_columns(double /*time*/, int agent, const Eigen::VectorXd& columns) override {
    Agent& a = agents_[static_cast<std::size_t>(agent)];
    a.states.insert(a.states.end(), columns.data(), columns.data() + columns.size());
  }
  void on_sample(double time, int agent, const Eigen::VectorXd& x, const Eigen::VectorXd& estimate,
                 double V) override {
    Agent& a = agents_[static_cast<std::size_t>(agent)];
    a.t.push_back(io::rounded_time(time));  // as trajectory.csv writes t (15 significant digits)
    a.V.push_back(V);
    a.positions.insert(a.positions.end(), x.data(), x.data() + x.size());
    a.estimates.insert(a.estimates.end(), estimate.data(), estimate.data() + estimate.size());
  }
  struct Agent {
    std::vector<double> t, V, positions, estimates, states;
  };
  std::vector<Agent> agents_;
  int n_;
};

struct FormationRun {
  std::shared_ptr<const Scenario> scenario;
  std::shared_ptr<const FormationProblem> problem;
  Eigen::MatrixXd start;
  FormationResult result;
};

struct HomingRun {
  std::shared_ptr<const Scenario> scenario;
  std::shared_ptr<const PreparedHoming> prepared;
  HomingResult result;
};

/// What simulate() returns: arrays filled during the run, the summary built on request.
struct Result {
  py::object t, positions, estimates, metric, recorded, states;
  std::vector<std::string> state_names;  ///< AgentModel::state_column_names: vx, vy[, vz] or heading
  std::string status, metric_name;
  std::int64_t steps = 0;
  double time = 0.0;
  std::variant<FormationRun, HomingRun> run;
  py::object summary_cache;
  py::object safety = py::none();  ///< with a `safety:` block: the episode's record, as summary.json's

  py::object summary() {
    if (summary_cache) return summary_cache;
    if (const auto* f = std::get_if<FormationRun>(&run)) {
      const auto prediction =
          predict_formation(*f->problem, f->scenario->formation(), f->scenario->simulation, f->start);
      summary_cache = json_to_python(
          scenario::formation_summary(*f->scenario, *f->problem, f->start, f->result, prediction));
    } else {
      const auto& h = std::get<HomingRun>(run);
      summary_cache = json_to_python(scenario::homing_summary(*h.scenario, *h.prepared, h.result));
    }
    return summary_cache;
  }
};

py::object safety_record(const std::optional<SafetyResult>& safety) {
  if (!safety) return py::none();
  py::dict d;
  d["min_distance"] = safety->min_distance;
  d["collisions"] = safety->collisions;
  d["boundary_exits"] = safety->boundary_exits;
  d["infeasible_steps"] = safety->infeasible_steps;
  d["active_fraction"] = safety->active_fraction;
  d["deadlocked"] = safety->deadlocked;
  d["radius"] = safety->radius;
  d["margin"] = safety->margin;
  return d;
}

// Rough operation count of a run, to decide whether it needs the interruptible worker.
double work_estimate(const Scenario& s) {
  const SimulationOptions& o = s.simulation;
  const double steps = static_cast<double>(o.step_count()) * (o.integrator == Integrator::rk4 ? 4.0 : 1.0);
  if (s.is_homing()) {
    const double agents = static_cast<double>(s.homing().starts.cols());
    return steps * agents * static_cast<double>(s.homing().believed_anchors.size());
  }
  const double m = s.formation().agent_count(), n = s.formation().dimension();
  // A law without estimates sums over every other agent (O(m^2)), as do measured ranges.
  const bool relative_sensing = std::visit(
      [](const auto& p) { return !std::decay_t<decltype(p)>::Law::has_estimates; }, s.formation().law);
  const bool quadratic = relative_sensing || !s.formation().noise.is_exact();
  return steps * m * ((quadratic ? m : n * n) + n * n);
}

// Below this (a few ms here) a run goes on the calling thread, still without the GIL: a
// worker thread's hand-over costs about 60 us, 6% of a 1000-step, 64-agent formation, and
// Ctrl-C waits at most for the run itself. Above it, run_interruptible.
constexpr double kInlineWork = 4e6;

template <class Work>
auto run_short_or_interruptible(const Scenario& s, Work&& work) {
  if (work_estimate(s) < kInlineWork) {
    static const std::atomic<bool> never{false};
    py::gil_scoped_release release;
    return work(never);
  }
  return run_interruptible(std::forward<Work>(work));
}

std::shared_ptr<Scenario> with_seed(const std::shared_ptr<Scenario>& scenario,
                                    std::optional<std::uint64_t> seed) {
  if (!seed || *seed == scenario->seed) return scenario;
  auto copy = std::make_shared<Scenario>(*scenario);
  copy->seed = *seed;
  return copy;
}

Result simulate_formation_arrays(std::shared_ptr<const Scenario> scenario, bool record) {
  struct Out {
    std::shared_ptr<const FormationProblem> problem;
    Eigen::MatrixXd start;
    FormationResult result;
    std::unique_ptr<FormationArrays> arrays;
  };
  Out out = run_short_or_interruptible(*scenario, [&](const std::atomic<bool>& cancel) {
    Out o;
    o.problem = scenario->formation_problem();
    o.start = formation_start(scenario->formation(), scenario->seed);
    SimulationOptions options = scenario->simulation;
    options.cancel = &cancel;
    const bool with_estimates = o.problem->has_estimates();
    if (record)
      o.arrays = std::make_unique<FormationArrays>(static_cast<std::size_t>(o.problem->dimension()) *
                                                       static_cast<std::size_t>(o.problem->agent_count()),
                                                   with_estimates, expected_samples(options));
    o.result = simulate_formation(*o.problem, o.start, options, scenario->seed, o.arrays.get());
    if (cancel.load()) throw Cancelled();
    return o;
  });
  Result r;
  r.status = std::string(to_string(out.result.status));
  r.steps = out.result.steps;
  r.time = io::rounded_time(out.result.time);  // as summary.json writes it
  r.metric_name = "W";
  r.safety = safety_record(out.result.safety);
  const py::ssize_t m = out.problem->agent_count(), n = out.problem->dimension();
  r.state_names = out.problem->model.state_column_names(static_cast<int>(n));
  if (out.arrays) {
    FormationArrays& a = *out.arrays;
    const py::ssize_t samples = static_cast<py::ssize_t>(a.t.size());
    r.t = adopt(std::move(a.t), {samples});
    r.metric = adopt(std::move(a.W), {samples});
    r.positions = adopt(std::move(a.positions), {samples, m, n});
    r.estimates = a.with_estimates_ ? py::object(adopt(std::move(a.estimates), {samples, m, n})) : py::none();
    const auto c = static_cast<py::ssize_t>(r.state_names.size());
    r.states = c ? py::object(adopt(std::move(a.states), {samples, m, c})) : py::none();
  } else {
    r.t = r.metric = r.positions = r.estimates = r.states = py::none();
  }
  r.recorded = py::none();
  r.run =
      FormationRun{std::move(scenario), std::move(out.problem), std::move(out.start), std::move(out.result)};
  return r;
}

Result simulate_homing_arrays(std::shared_ptr<const Scenario> scenario, bool record) {
  struct Out {
    std::shared_ptr<const PreparedHoming> prepared;
    HomingResult result;
    std::unique_ptr<HomingArrays> arrays;
  };
  Out out = run_short_or_interruptible(*scenario, [&](const std::atomic<bool>& cancel) {
    Out o;
    o.prepared = scenario->prepared_homing();
    SimulationOptions options = scenario->simulation;
    options.cancel = &cancel;
    const int agents = static_cast<int>(o.prepared->agents.size());
    if (record)
      o.arrays =
          std::make_unique<HomingArrays>(agents, scenario->homing().dimension(), expected_samples(options));
    o.result =
        simulate_homing(o.prepared->problem, o.prepared->agents, options, scenario->seed, o.arrays.get());
    if (cancel.load()) throw Cancelled();
    return o;
  });
  Result r;
  r.status = std::string(to_string(out.result.status));
  r.steps = out.result.steps;
  r.time = io::rounded_time(out.result.time);  // as summary.json writes it
  r.metric_name = "V";
  r.safety = safety_record(out.result.safety);
  r.state_names = out.prepared->problem.model.state_column_names(scenario->homing().dimension());
  if (out.arrays) {
    // The common time axis: every sample time of any agent. Agents that have stopped (or,
    // with record_every > 1, one that stopped between two recorded steps) are NaN there.
    auto& agents = out.arrays->agents_;
    const std::size_t n = static_cast<std::size_t>(out.arrays->n_), count = agents.size();
    std::vector<double> t;
    for (const auto& a : agents) t.insert(t.end(), a.t.begin(), a.t.end());
    std::sort(t.begin(), t.end());
    t.erase(std::unique(t.begin(), t.end()), t.end());
    const std::size_t samples = t.size();
    const double nan = std::numeric_limits<double>::quiet_NaN();
    const std::size_t c = r.state_names.size();
    std::vector<double> positions(samples * count * n, nan), estimates(samples * count * n, nan),
        V(samples * count, nan);
    std::vector<double> states(samples * count * c, nan);
    std::vector<bool> mask(samples * count, false);
    for (std::size_t k = 0; k < count; ++k) {
      const auto& a = agents[k];
      std::size_t row = 0;
      for (std::size_t s = 0; s < a.t.size(); ++s) {
        while (t[row] != a.t[s]) ++row;
        const std::size_t cell = row * count + k;
        std::copy_n(a.positions.begin() + static_cast<std::ptrdiff_t>(s * n), n,
                    positions.begin() + static_cast<std::ptrdiff_t>(cell * n));
        std::copy_n(a.estimates.begin() + static_cast<std::ptrdiff_t>(s * n), n,
                    estimates.begin() + static_cast<std::ptrdiff_t>(cell * n));
        if (c)
          std::copy_n(a.states.begin() + static_cast<std::ptrdiff_t>(s * c), c,
                      states.begin() + static_cast<std::ptrdiff_t>(cell * c));
        V[cell] = a.V[s];
        mask[cell] = true;
      }
    }
    const auto S = static_cast<py::ssize_t>(samples), A = static_cast<py::ssize_t>(count),
               N = static_cast<py::ssize_t>(n);
    r.t = adopt(std::move(t), {S});
    r.positions = adopt(std::move(positions), {S, A, N});
    r.estimates = adopt(std::move(estimates), {S, A, N});
    r.states = c ? py::object(adopt(std::move(states), {S, A, static_cast<py::ssize_t>(c)})) : py::none();
    r.metric = adopt(std::move(V), {S, A});
    py::array_t<bool> recorded({S, A});
    bool* flags = recorded.mutable_data();
    for (std::size_t i = 0; i < mask.size(); ++i) flags[i] = mask[i];
    r.recorded = recorded;
  } else {
    r.t = r.metric = r.positions = r.estimates = r.recorded = r.states = py::none();
  }
  r.run = HomingRun{std::move(scenario), std::move(out.prepared), std::move(out.result)};
  return r;
}

py::object predict(const Scenario& s) {
  if (s.is_homing()) {
    const auto prepared_owner = s.prepared_homing();
    const PreparedHoming& prepared = *prepared_owner;
    return json_to_python(scenario::prediction_json(prepared.prediction, prepared.agents, s.simulation));
  }
  const auto problem_owner = s.formation_problem();
  const FormationProblem& problem = *problem_owner;
  const auto prediction = [&] {
    py::gil_scoped_release release;
    return predict_formation(problem, s.formation(), s.simulation, formation_start(s.formation(), s.seed));
  }();
  if (!prediction) return json_to_python(scenario::unknown_formation_prediction_json(problem));
  return json_to_python(scenario::formation_prediction_json(*prediction, s.simulation));
}

}  // namespace

void init_simulate(py::module_& m) {
  py::class_<Result>(m, "Result", R"(
What dcoupling.simulate returns (see help(dcoupling.simulate)): t (steps,), positions and
estimates (steps, m, n), metric (homing V (steps, m), formation W (steps,)), metric_name,
recorded (homing, (steps, m) bool), states (steps, m, c) with state_names (the agent model's
trajectory.csv columns: vx, vy[, vz] for a double integrator, heading in degrees for a
unicycle; None for a single integrator), status, steps, time, and summary (summary.json as a
dict, built on first access).
)")
      .def_readonly("states", &Result::states)
      .def_readonly("state_names", &Result::state_names)
      .def_readonly("t", &Result::t)
      .def_readonly("positions", &Result::positions)
      .def_readonly("estimates", &Result::estimates)
      .def_readonly("metric", &Result::metric)
      .def_readonly("metric_name", &Result::metric_name)
      .def_readonly("recorded", &Result::recorded)
      .def_readonly("status", &Result::status)
      .def_readonly("steps", &Result::steps)
      .def_readonly("time", &Result::time)
      .def_readonly("safety", &Result::safety)
      .def_property_readonly("summary", &Result::summary)
      .def("__repr__", [](const Result& r) {
        const std::string samples =
            r.t.is_none() ? "not recorded" : std::to_string(py::len(r.t)) + " samples";
        return "<dcoupling.Result " + r.status + " after " + std::to_string(r.steps) +
               " steps (t = " + std::string(py::str(py::float_(r.time))) + "), " + samples + ">";
      });

  m.def(
      "_simulate",
      [](const std::shared_ptr<Scenario>& scenario, std::optional<std::uint64_t> seed, bool record) {
        auto s = with_seed(scenario, seed);
        return s->is_formation() ? simulate_formation_arrays(s, record) : simulate_homing_arrays(s, record);
      },
      py::arg("scenario"), py::arg("seed") = py::none(), py::arg("record") = true);
  m.def("_predict", &predict, py::arg("scenario"));
}

}  // namespace dcoupling::python
