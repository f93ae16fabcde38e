// The exported header's text, shared by its writers (private to the codegen library): how a
// number is printed in the header's type, and each body's part of the header.
#pragma once

#include <Eigen/Core>
#include <charconv>
#include <sstream>
#include <string>

#include "dcoupling/codegen/c_header.hpp"
#include "dcoupling/control/agent_model.hpp"
#include "dcoupling/io/number_format.hpp"

namespace dcoupling::codegen {

// Exactly the library's double; -0 printed as 0 (same arithmetic, tidier text).
inline void append_c_number(std::string& out, double value) {
  io::append_number(out, value == 0.0 ? 0.0 : value);
}

// The nearest float, shortest round-trip, as a C float constant ("10.0f", "1e-05f").
inline void append_c_float(std::string& out, double value) {
  const float f = value == 0.0 ? 0.0f : static_cast<float>(value);
  char buffer[32];
  const auto result = std::to_chars(buffer, buffer + sizeof buffer, f);
  std::string text(buffer, result.ptr);
  if (text.find_first_of(".e") == std::string::npos) text += ".0";
  out += text + "f";
}

struct Printer {
  HeaderPrecision precision;
  bool single() const { return precision == HeaderPrecision::single_precision; }
  void number(std::string& out, double v) const {
    single() ? append_c_float(out, v) : append_c_number(out, v);
  }
  // A literal of the header's type: "0.5" -> "0.5f" in float.
  std::string literal(const std::string& text) const { return single() ? text + "f" : text; }

  // rows x cols as a C initializer {{..}, {..}}, row by row.
  std::string array(const Eigen::MatrixXd& m, const std::string& indent) const {
    std::string out = "{";
    for (Eigen::Index r = 0; r < m.rows(); ++r) {
      out += r ? ",\n" + indent + "{" : "{";
      for (Eigen::Index c = 0; c < m.cols(); ++c) {
        if (c) out += c % 6 ? ", " : ",\n" + indent + " ";
        number(out, m(r, c));
      }
      out += "}";
    }
    return out + "}";
  }

  std::string vector(const Eigen::VectorXd& v) const {
    std::string out = "{";
    for (Eigen::Index i = 0; i < v.size(); ++i) {
      if (i) out += v.size() > 6 && i % 6 == 0 ? ",\n    " : ", ";
      number(out, v[i]);
    }
    return out + "}";
  }
};

// Each body's part of the header: append_body, its step from u = C (x - x_eq) as the
// simulation applies it (<prefix>_velocity, _acceleration, _wheel_command); step_calls_sqrt,
// whether that step needs <math.h>; barrier_body, its record for the barrier kernel
// (src/codegen/barrier_filter.h's dck_barrier_body). The build fails at the visit that lacks one.
struct BodyText {
  const Printer& pr;
  std::string p, P, real, D;
  std::string number(double v) const {
    std::string out;
    pr.number(out, v);
    return out;
  }
  static std::string clamp(const std::string& v, const std::string& limit) {
    return "  if (" + v + " > " + limit + ") " + v + " = " + limit + ";\n  if (" + v + " < -" + limit + ") " +
           v + " = -" + limit + ";\n";
  }
};

// dck_barrier_body: kind 0 (velocity commanded), 1 (unicycle wheels), 2 (double integrator, the
// look-ahead point); a limit the body lacks is 0.
struct BarrierBody {
  int kind = 0;
  double max_speed = 0.0, max_turn_rate = 0.0, offset = 0.0;
  Eigen::MatrixXd damping;
  double braking_speed = 0.0;  ///< the double integrator's max_speed: the margin max_speed / gamma
};

void append_body(std::ostringstream& h, const SingleIntegratorBody& b, const BodyText& t);
bool step_calls_sqrt(const SingleIntegratorBody& b);
BarrierBody barrier_body(const SingleIntegratorBody& b, int n);
void append_body(std::ostringstream& h, const DoubleIntegratorBody& b, const BodyText& t);
bool step_calls_sqrt(const DoubleIntegratorBody& b);
BarrierBody barrier_body(const DoubleIntegratorBody& b, int n);
void append_body(std::ostringstream& h, const UnicycleBody& b, const BodyText& t);
bool step_calls_sqrt(const UnicycleBody& b);
BarrierBody barrier_body(const UnicycleBody& b, int n);

}  // namespace dcoupling::codegen
