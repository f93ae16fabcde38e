// Each body's part of the exported header (header_text.hpp): its step from u = C (x - x_eq) as
// the simulation applies it, whether that step needs <math.h>, its record for the barrier kernel.
#include <cmath>
#include <string>

#include "header_text.hpp"

namespace dcoupling::codegen {
namespace {
double limit_or_zero(double v) { return std::isfinite(v) ? v : 0.0; }
}  // namespace

// ---- single-integrator ----

void append_body(std::ostringstream& h, const SingleIntegratorBody& b, const BodyText& t) {
  if (!b.saturates()) return;  // the velocity is u itself
  const std::string sqrt_name = t.pr.single() ? "sqrtf" : "sqrt", zero = t.pr.literal("0.0");
  const std::string &p = t.p, &P = t.P, &real = t.real, &D = t.D;
  h << "/* agent_model: single-integrator with max_speed. The velocity to command is u scaled down\n"
    << "   to |u| <= " << P << "_MAX_SPEED, as the simulation applies it (x' = sat(u, max_speed)).\n"
    << "   The one library call of this header: " << sqrt_name << " from <math.h>. */\n"
    << "#include <math.h>\n"
    << "#define " << P << "_MAX_SPEED " << t.number(b.max_speed) << "\n"
    << "static inline void " << p << "_velocity(const " << real << " command[" << D << "], " << real
    << " velocity[" << D << "]) {\n"
    << "  int r;\n"
    << "  " << real << " norm2 = " << zero << ", scale = " << t.pr.literal("1.0") << ";\n"
    << "  for (r = 0; r < " << D << "; ++r) norm2 += command[r] * command[r];\n"
    << "  if (norm2 > " << P << "_MAX_SPEED * " << P << "_MAX_SPEED) scale = " << P << "_MAX_SPEED / "
    << sqrt_name << "(norm2);\n"
    << "  for (r = 0; r < " << D << "; ++r) velocity[r] = scale * command[r];\n"
    << "}\n\n";
}
bool step_calls_sqrt(const SingleIntegratorBody& b) { return b.saturates(); }
BarrierBody barrier_body(const SingleIntegratorBody& b, int n) {
  return {0, limit_or_zero(b.max_speed), 0.0, 0.0, Eigen::MatrixXd::Zero(n, n)};
}

// ---- double-integrator ----

void append_body(std::ostringstream& h, const DoubleIntegratorBody& b, const BodyText& t) {
  const std::string &p = t.p, &P = t.P, &real = t.real, &D = t.D;
  h << "/* agent_model: double-integrator. u = C (x - x_eq) is the commanded acceleration; with the\n"
    << "   agent's own velocity v (odometry) the acceleration applied is a = u - D v (D: " << p
    << "_damping).\n";
  if (b.saturates())
    h << "   The simulation keeps |v| <= " << P
      << "_MAX_SPEED (a limit of the vehicle, not computed here). */\n"
      << "#define " << P << "_MAX_SPEED " << t.number(b.max_speed) << "\n";
  else
    h << "   */\n";
  h << "static const " << real << " " << p << "_damping[" << D << "][" << D
    << "] = " << t.pr.array(b.damping, "    ") << ";\n"
    << "static inline void " << p << "_acceleration(const " << real << " command[" << D << "], const " << real
    << " velocity[" << D << "],\n"
    << std::string(p.size() + 33, ' ') << real << " acceleration[" << D << "]) {\n"
    << "  int r, c;\n"
    << "  for (r = 0; r < " << D << "; ++r) {\n"
    << "    " << real << " a = command[r];\n"
    << "    for (c = 0; c < " << D << "; ++c) a -= " << p << "_damping[r][c] * velocity[c];\n"
    << "    acceleration[r] = a;\n"
    << "  }\n"
    << "}\n\n";
}
bool step_calls_sqrt(const DoubleIntegratorBody&) { return false; }
BarrierBody barrier_body(const DoubleIntegratorBody& b, int) {
  return {2, 0.0, 0.0, 0.0, b.damping, b.max_speed};
}

// ---- unicycle ----

void append_body(std::ostringstream& h, const UnicycleBody& b, const BodyText& t) {
  const std::string &p = t.p, &P = t.P, &real = t.real;
  const bool speed = std::isfinite(b.max_speed), turn = std::isfinite(b.max_turn_rate);
  h << "/* agent_model: unicycle. The ranging point p = (x, y) + offset (cos t, sin t) follows p' = u\n"
    << "   exactly while no limit binds: the wheel command is the inverse of that map, linear speed\n"
    << "   s = cos t u_x + sin t u_y and turn rate w = (cos t u_y - sin t u_x) / offset, then clipped\n"
    << "   as the simulation clips them. Pass cos and sin of the heading t (no library call here). */\n"
    << "#define " << P << "_OFFSET " << t.number(b.offset) << " /* metres ahead of the axle */\n";
  if (speed) h << "#define " << P << "_MAX_SPEED " << t.number(b.max_speed) << "\n";
  if (turn) h << "#define " << P << "_MAX_TURN_RATE " << t.number(b.max_turn_rate) << " /* rad/s */\n";
  h << "static inline void " << p << "_wheel_command(const " << real << " command[2], " << real
    << " cos_heading, " << real << " sin_heading,\n"
    << std::string(p.size() + 34, ' ') << real << "* speed, " << real << "* turn_rate) {\n"
    << "  " << real << " s = cos_heading * command[0] + sin_heading * command[1];\n"
    << "  " << real << " w = (cos_heading * command[1] - sin_heading * command[0]) / " << P << "_OFFSET;\n";
  if (speed) h << BodyText::clamp("s", P + "_MAX_SPEED");
  if (turn) h << BodyText::clamp("w", P + "_MAX_TURN_RATE");
  h << "  *speed = s;\n"
    << "  *turn_rate = w;\n"
    << "}\n\n";
}
bool step_calls_sqrt(const UnicycleBody&) { return false; }
BarrierBody barrier_body(const UnicycleBody& b, int n) {
  return {1, limit_or_zero(b.max_speed), limit_or_zero(b.max_turn_rate), b.offset,
          Eigen::MatrixXd::Zero(n, n)};
}

}  // namespace dcoupling::codegen
