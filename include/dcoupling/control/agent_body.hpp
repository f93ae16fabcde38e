#pragma once
/// What the simulators ask of an agent's body (the group simulator sim/formation_loop.hpp, per
/// agent and for the group; columns = agents). The library's bodies are in control/bodies/,
/// listed once in control/agent_model.hpp; a body defined outside the library can be another
/// (tests/extension/toy_body.hpp).
#include <Eigen/Core>
#include <concepts>
#include <string>
#include <string_view>
#include <vector>

namespace dcoupling {

/// `cache` is a 2 x m scratch that ranging_points may fill and derivatives of the same states
/// read (the unicycle keeps its cos/sin there). None of these may allocate or throw but validate.
template <class B>
concept AgentBody = requires(const B& body, int n, const Eigen::MatrixXd& states, Eigen::MatrixXd& out,
                             Eigen::MatrixXd& cache, const Eigen::VectorXd& point, double heading) {
  body.validate(n);  ///< throws InvalidInput when the body does not fit n-D
  { body.state_size(n) } -> std::same_as<int>;
  { body.state_column_names(n) } -> std::same_as<std::vector<std::string>>;
  { body.moves_as_commanded() } -> std::same_as<bool>;
  { body.has_speed_state() } -> std::same_as<bool>;
  { body.constrains() } -> std::same_as<bool>;
  body.initial_state(point, heading, out.col(0));
  body.ranging_points(states, out, cache);
  body.derivatives(states, states, out, cache);
  body.derivatives(states, states, out);
  body.constrain(out.col(0));
  body.state_columns(states.col(0), out.col(0));
  { body.speed(states.col(0)) } -> std::same_as<double>;
};

/// A body a scenario's `agent_model:` can name: the simulators' (per agent too: the homing
/// simulator steps agents one by one), with its name and its prediction, the closed loop of
/// this body around the single-integrator loop matrix J (dvec U / dvec X, n rows per agent).
template <class B>
concept AgentBodyClass = AgentBody<B> && requires(const B& body, int n, const Eigen::MatrixXd& J,
                                                  const Eigen::VectorXd& state, Eigen::VectorXd& out) {
  { B::name } -> std::convertible_to<std::string_view>;
  { body.max_speed } -> std::convertible_to<double>;
  { body.saturates() } -> std::same_as<bool>;
  { body.closed_loop_matrix(J, n) } -> std::same_as<Eigen::MatrixXd>;
  { body.prediction_note() } -> std::same_as<std::string>;
  { body.ranging_speed_bound() } -> std::same_as<double>;
  { body.closed_loop_text(std::string_view()) } -> std::same_as<std::string>;
  { body.closed_loop_norm(1.0, Eigen::Index(), Eigen::Index()) } -> std::same_as<double>;
  body.ranging_point(state, out);
  body.derivative(state, state, out);
};

/// saturation's part of a body's prediction note.
inline std::string saturation_note(bool saturates, std::string note) {
  if (saturates)
    note += std::string(note.empty() ? "" : "; ") +
            "saturation (max_speed/max_turn_rate): the prediction is local, for commands within the limits";
  return note;
}

}  // namespace dcoupling
