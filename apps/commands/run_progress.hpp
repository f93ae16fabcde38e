#pragma once
// `run`'s progress line: observers that forward every sample to the recorder and move the
// line (steps done = t / dt).
#include <cmath>

#include "console.hpp"
#include "dcoupling/sim/formation_simulation.hpp"
#include "dcoupling/sim/homing_simulation.hpp"

namespace dcoupling::cli {

// Forwards samples to the recorder and moves the progress line (steps = t / dt).
class HomingProgress : public HomingObserver {
 public:
  HomingProgress(HomingObserver& inner, ProgressLine& line, const SimulationOptions& options)
      : inner_(inner), line_(line), dt_(options.dt), total_(static_cast<std::size_t>(options.step_count())) {}
  void on_sample(double t, int agent, const Eigen::VectorXd& position, const Eigen::VectorXd& estimate,
                 double V) override {
    inner_.on_sample(t, agent, position, estimate, V);
    if (line_.enabled()) line_.update(static_cast<std::size_t>(std::llround(t / dt_)), total_);
  }
  void on_state_columns(double t, int agent, const Eigen::VectorXd& columns) override {
    inner_.on_state_columns(t, agent, columns);
  }
  void on_min_distance(double t, double d) override { inner_.on_min_distance(t, d); }

 private:
  HomingObserver& inner_;
  ProgressLine& line_;
  double dt_;
  std::size_t total_;
};

class FormationProgress : public FormationObserver {
 public:
  FormationProgress(FormationObserver& inner, ProgressLine& line, const SimulationOptions& options)
      : inner_(inner), line_(line), dt_(options.dt), total_(static_cast<std::size_t>(options.step_count())) {}
  void on_sample(double t, const Eigen::MatrixXd& positions, const Eigen::MatrixXd* estimates,
                 double W) override {
    inner_.on_sample(t, positions, estimates, W);
    if (line_.enabled()) line_.update(static_cast<std::size_t>(std::llround(t / dt_)), total_);
  }
  void on_state_columns(double t, const Eigen::MatrixXd& columns) override {
    inner_.on_state_columns(t, columns);
  }
  void on_min_distance(double t, double d) override { inner_.on_min_distance(t, d); }

 private:
  FormationObserver& inner_;
  ProgressLine& line_;
  double dt_;
  std::size_t total_;
};

// A run shows its progress only when it looks like taking more than this.
constexpr double kProgressAfterSeconds = 2.0;

}  // namespace dcoupling::cli
