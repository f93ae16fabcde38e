#include "dcoupling/codegen/c_header.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <algorithm>
#include <bit>
#include <cctype>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <limits>
#include <optional>
#include <sstream>
#include <stdexcept>
#include <variant>

#include "c_header_emulation.hpp"
#include "codegen_kernels.hpp"
#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/io/input_error.hpp"
#include "dcoupling/io/number_format.hpp"
#include "dcoupling/sim/formation_scenario.hpp"
#include "dcoupling/sim/formation_simulation.hpp"
#include "header_text.hpp"

namespace dcoupling::codegen {

const char* to_string(ExportedTask task) { return task == ExportedTask::homing ? "homing" : "formation"; }
namespace {

std::string upper(std::string s) {
  for (char& c : s) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  return s;
}

std::string short_number(double v, int digits = 2) {
  char text[32];
  std::snprintf(text, sizeof text, "%.*g", digits, v);
  return text;
}

}  // namespace

bool is_c_prefix(const std::string& prefix) {
  if (prefix.empty() || prefix.size() > 32) return false;
  if (!(std::isalpha(static_cast<unsigned char>(prefix[0])) || prefix[0] == '_')) return false;
  for (char c : prefix)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_')) return false;
  return true;
}

namespace {
// A kernel's text as the header carries it: its opening comment (about the file) dropped,
// dck_ / DCK_ renamed to the prefix, DCK_SQRT to the precision's square root.
std::string kernel_text(std::string_view source, const std::string& p, const std::string& P, bool single) {
  std::string text(source);
  text.erase(0, text.find("*/\n\n") + 4);
  const auto replace_all = [&](const std::string& from, const std::string& to) {
    for (std::size_t at = text.find(from); at != std::string::npos; at = text.find(from, at + to.size()))
      text.replace(at, from.size(), to);
  };
  replace_all("DCK_SQRT", single ? "sqrtf" : "sqrt");
  replace_all("DCK_", P + "_");
  replace_all("dck_", p + "_");
  return text;
}

// safety: the barrier filter (docs/theory.md §8) between u and the body.
void append_safety(std::ostringstream& h, const ControllerExport& e, const Printer& pr, const std::string& p,
                   const std::string& P, const std::string& real, const std::string& D) {
  BarrierFilterOptions f = e.safety->filter;
  const int n = static_cast<int>(e.weights.rows());
  const BarrierBody body = std::visit([n](const auto& b) { return barrier_body(b, n); }, e.model.body);
  if (body.braking_speed > 0.0) f.body_margin = body.braking_speed / f.gamma;
  const bool single = pr.single();
  const auto number = [&](double v) {
    std::string out;
    pr.number(out, v);
    return out;
  };
  const auto vector = [&](const Eigen::VectorXd& v) {
    return v.size() ? pr.vector(v) : pr.vector(Eigen::VectorXd::Zero(e.weights.rows()));
  };
  const int kind = body.kind;
  h << "/* ---- Collision avoidance: the scenario's safety block, the decentralised barrier filter of\n"
    << "   docs/theory.md section 8 between u = " << p
    << "_command and the body. Each agent keeps a disc of\n"
    << "   radius " << P << "_SAFETY_RADIUS + " << P << "_SAFETY_MARGIN"
    << (kind == 2 ? " + max_speed / gamma (braking)" : "") << " away from its " << P
    << "_SAFETY_NEIGHBOURS nearest\n"
    << "   others" << (f.has_boundary() ? " and inside the arena" : "")
    << ", solving its own small QP exactly (no allocation, no iteration). ---- */\n"
    << "#include <math.h>\n"
    << "#define " << P << "_SAFETY_RADIUS " << number(f.radius) << " /* metres */\n"
    << "#define " << P << "_SAFETY_MARGIN " << number(f.margin) << " /* metres"
    << (e.safety->margin_auto ? ": margin: auto, the estimate's error bound (section 8.3)" : "") << " */\n"
    << "#define " << P << "_SAFETY_GAMMA " << number(f.gamma)
    << " /* 1/s; call the filter at least every 1 / " << P << "_SAFETY_GAMMA s */\n"
    << "#define " << P << "_SAFETY_NEIGHBOURS " << f.neighbours << "\n\n"
    << kernel_text(codegen::barrier_filter_kernel_source, p, P, single) << "\n"
    << "static const " << p << "_barrier_config " << p << "_safety = {" << number(f.barrier_distance())
    << ", " << P << "_SAFETY_GAMMA, " << number(single ? 1e-5 : 1e-12) << ", "
    << number(single ? 1e-5 : 1e-12) << ", " << P << "_SAFETY_NEIGHBOURS, " << (f.has_boundary() ? 1 : 0)
    << ",\n    " << vector(f.lower) << ", " << vector(f.upper) << "};\n"
    << "static const " << p << "_barrier_body " << p << "_safety_body = {" << kind << ", "
    << (body.max_speed > 0.0 ? number(body.max_speed) : pr.literal("0.0")) << ", "
    << (body.max_turn_rate > 0.0 ? number(body.max_turn_rate) : pr.literal("0.0")) << ", "
    << (body.offset > 0.0 ? number(body.offset) : pr.literal("0.0")) << ",\n    "
    << pr.array(body.damping, "     ") << "};\n\n"
    << "/* The safe command of agent `agent` (0 <= agent < " << P << "_AGENTS): command in: the law's u,\n"
    << "   out: the nearest u the barrier allows. own: its position estimate; known[" << D
    << " * j + r]: agent j's\n"
    << "   position as it knows it (broadcast; non-finite: unknown); ranges[j]: its measured range to j,\n"
    << "   used where heard[j] != 0 (the direction from own - known_j, the length measured)."
    << (kind == 1 ? "\n   cos and sin of the heading: the limits bind on the wheels." : "")
    << (kind == 2 ? "\n   velocities[" + D +
                        " * j + r]: every agent's velocity (own odometry, the others' broadcast)."
                  : "")
    << "\n   Returns 0 (no row active), 1 (filtered), 2 (infeasible: the safest command, "
    << (kind == 2 ? "braking" : "zero") << "). */\n"
    << "static inline int " << p << "_safety_filter(const " << real << " own[" << D << "], const " << real
    << " known[], " << (kind == 2 ? "const " + real + " velocities[], " : "")
    << "const unsigned char heard[],\n"
    << std::string(p.size() + 33, ' ') << "const " << real << " ranges[], int agent, "
    << (kind == 1 ? real + " cos_heading, " + real + " sin_heading, " : "") << real << " command[" << D
    << "]) {\n"
    << "  return " << p << "_barrier_safe_command(&" << p << "_safety, &" << p << "_safety_body, " << P
    << "_AGENTS, agent, own, known, " << (kind == 2 ? "velocities" : "0") << ", heard, ranges,\n"
    << std::string(p.size() + 30, ' ') << (kind == 1 ? "cos_heading, sin_heading" : "0, 0") << ", command);\n"
    << "}\n\n";
}

// The names every part of the header uses: the prefix as given and in capitals, the real
// type (and the C type it stands for), the dimension and anchor-count macros, 0 in that type.
struct HeaderNames {
  const Printer& pr;
  std::string p, P, real, type, D, A, zero;
};

// The opening comment: what the header computes, from which scenario, and the accuracy checked.
void append_header_comment(std::ostringstream& h, const ControllerExport& e, const HeaderNames& t,
                           const HeaderAccuracy& acc) {
  const auto& [pr, p, P, real, type, D, A, zero] = t;
  const auto n = e.weights.rows();
  const bool formation = e.task == ExportedTask::formation;
  std::string box;
  for (Eigen::Index r = 0; r < n; ++r)
    box += (r ? " x [" : "[") + short_number(acc.grid_low[r], 4) + ", " + short_number(acc.grid_high[r], 4) +
           "]";
  std::string grid = value_text(acc.grid_per_axis);
  for (Eigen::Index r = 1; r < n; ++r) grid += " x " + value_text(acc.grid_per_axis);
  h << "/* " << p << ".h: distance-coupled " << to_string(e.task)
    << " controller, generated by `dcoupling export` from\n"
    << "   " << e.source << ". Regenerate instead of editing.\n\n"
    << "   Position estimate, closed form of eq:distance-coupled_position (pairs: " << e.pairs << "):\n"
    << "     x = W d^2 + c,  d_i the measured range to " << (formation ? "agent" : "anchor")
    << " i, in the order of\n"
    << "     " << p << "_anchors"
    << (formation ? " (agent k passes its own range to itself as 0, available)" : "") << ".\n"
    << "   Control (eq:" << (formation ? "formation_control" : "control")
    << "): u = C (x - x_eq), x_eq = " << p << "_targets[agent].\n"
    << "   C99 or C++, no allocation, "
    << (std::visit([](const auto& b) { return step_calls_sqrt(b); }, e.model.body)
            ? "no library but sqrt (max_speed)"
            : "no library")
    << "; every number and argument is " << real << " (" << type << ").\n\n"
    << "   Arithmetic chosen for accuracy in " << type << ": the rows of W sum to 0, so " << p
    << "_estimate forms\n"
    << "   x = c + sum_i W_i (d_i - d_0)(d_i + d_0), differences of squares that are never large squares\n"
    << "   cancelling; " << p << "_estimate_available works on the anchors centred on their centroid\n"
    << "   (" << p << "_centred, " << p << "_centroid), ranges relative to each other the same way.\n\n"
    << "   Accuracy, checked by `dcoupling export` running this header's arithmetic in " << type << " with\n"
    << "   exact ranges on a " << grid << " grid over twice the anchors' bounding box " << box << ":\n"
    << "     " << p << "_estimate: largest error " << short_number(acc.estimate_error) << " m; stated bound "
    << P << "_ACCURACY = " << short_number(acc.estimate_bound) << " m.\n"
    << "     " << p << "_estimate_available: largest error " << short_number(acc.available_error)
    << " m over " << (acc.every_subset ? "every subset" : "all and every one-missing subset")
    << " of >= " << n + 1 << " anchors (" << acc.subsets_checked << " checked, " << acc.subsets_refused
    << " refused as degenerate);\n"
    << "       stated bound " << P << "_ACCURACY_AVAILABLE = " << short_number(acc.available_bound) << " m.\n"
    << "     cond(A^T A) = " << short_number(e.condition_number, 6) << ".\n"
    << "   Range errors add to this: the estimate is linear in d^2. */\n";
}

// The include guard, the real type and the sizes and bounds as macros.
void append_header_macros(std::ostringstream& h, const ControllerExport& e, const HeaderNames& t,
                          const HeaderAccuracy& acc, HeaderPrecision precision) {
  const auto& [pr, p, P, real, type, D, A, zero] = t;
  const auto n = e.weights.rows(), anchors = e.weights.cols(), agents = e.targets.cols();
  std::string pivot;
  pr.single() ? append_c_float(pivot, degenerate_pivot(precision))
              : append_c_number(pivot, degenerate_pivot(precision));
  std::string bound_text, available_bound_text;
  pr.number(bound_text, acc.estimate_bound);
  pr.number(available_bound_text, acc.available_bound);
  h << "#ifndef " << P << "_H\n#define " << P << "_H\n\n"
    << "typedef " << type << " " << real << ";\n\n"
    << "#define " << D << " " << n << "\n"
    << "#define " << A << " " << anchors << "\n"
    << "#define " << P << "_AGENTS " << agents << "\n"
    << "#define " << P << "_ACCURACY " << bound_text << " /* metres, " << p << "_estimate, see above */\n"
    << "#define " << P << "_ACCURACY_AVAILABLE " << available_bound_text << " /* metres, " << p
    << "_estimate_available */\n"
    << "/* " << p
    << "_estimate_available refuses a subset whose L D L^T pivot is <= this x the trace of its\n"
    << "   Gram matrix (cond >~ 1 / (" << D << " x this)); changing it voids " << P
    << "_ACCURACY_AVAILABLE. */\n"
    << "#ifndef " << P << "_DEGENERATE_PIVOT\n#define " << P << "_DEGENERATE_PIVOT " << pivot << "\n#endif\n";
  if (!e.all_pairs) h << "#define " << P << "_PAIRS " << e.pair_list.size() << "\n";
}

// The estimator's and the law's tables: anchors, W, c, the centred anchors, pairs, C, targets.
void append_header_tables(std::ostringstream& h, const ControllerExport& e, const HeaderNames& t) {
  const auto& [pr, p, P, real, type, D, A, zero] = t;
  const bool formation = e.task == ExportedTask::formation;
  h << "\n/* "
    << (formation ? "X_eq, the target formation (also the anchors of every agent's estimate)"
                  : "The anchors where the controller believes they are")
    << ", one per row. */\n"
    << "static const " << real << " " << p << "_anchors[" << A << "][" << D
    << "] = " << pr.array(e.anchors.transpose(), "    ") << ";\n\n"
    << "/* W: row r weighs the squared ranges for coordinate r. */\n"
    << "static const " << real << " " << p << "_weights[" << D << "][" << A
    << "] = " << pr.array(e.weights, "    ") << ";\n"
    << "static const " << real << " " << p << "_offset[" << D << "] = " << pr.vector(e.offset) << ";\n\n"
    << "/* The anchors' centroid, each anchor relative to it, and its squared norm. */\n"
    << "static const " << real << " " << p << "_centroid[" << D << "] = " << pr.vector(e.centroid) << ";\n"
    << "static const " << real << " " << p << "_centred[" << A << "][" << D
    << "] = " << pr.array(e.centred.transpose(), "    ") << ";\n"
    << "static const " << real << " " << p << "_centred_norms[" << A
    << "] = " << pr.vector(e.centred_squared_norms) << ";\n";
  if (!e.all_pairs) {
    h << "/* The pairs (i, j) of the estimate. */\nstatic const unsigned short " << p << "_pairs[" << P
      << "_PAIRS][2] = {";
    for (std::size_t r = 0; r < e.pair_list.size(); ++r)
      h << (r ? (r % 8 ? ", " : ",\n    ") : "") << "{" << e.pair_list[r].first << ", "
        << e.pair_list[r].second << "}";
    h << "};\n";
  }
  h << "\n/* C, the gain (the loop is stable when C T^T is Hurwitz: `dcoupling check`). */\n"
    << "static const " << real << " " << p << "_gain[" << D << "][" << D << "] = " << pr.array(e.gain, "    ")
    << ";\n"
    << "/* x_eq of each agent, one per row. */\n"
    << "static const " << real << " " << p << "_targets[" << P << "_AGENTS][" << D
    << "] = " << pr.array(e.targets.transpose(), "    ") << ";\n\n";
}

// The estimator's kernel (codegen), its two entry points and the law u = C (x - x_eq).
void append_estimate_and_command(std::ostringstream& h, const ControllerExport& e, const HeaderNames& t) {
  const auto& [pr, p, P, real, type, D, A, zero] = t;
  const bool single = pr.single();
  h << kernel_text(codegen::estimator_kernel_source, p, P, single) << "\n"
    << "/* The tables the estimates read. */\n"
    << "static const " << p << "_estimator_tables " << p << "_tables = {" << A << ", &" << p
    << "_weights[0][0], " << p << "_offset, " << p << "_centroid, &" << p << "_centred[0][0],\n    " << p
    << "_centred_norms, "
    << (e.all_pairs ? std::string("1, 0, 0") : "0, " + P + "_PAIRS, &" + p + "_pairs[0][0]") << ", " << P
    << "_DEGENERATE_PIVOT};\n\n"
    << "/* x = W d^2 + c from all " << A << " measured ranges. */\n"
    << "static inline void " << p << "_estimate(const " << real << " ranges[" << A << "], " << real
    << " position[" << D << "]) {\n"
    << "  " << p << "_estimate_with(&" << p << "_tables, ranges, position);\n"
    << "}\n\n"
    << "/* The estimate from the anchors heard (available[i] != 0), the same estimator on that subset:\n"
    << "   x = centroid - 1/2 G^-1 y with G the Gram matrix of the heard "
    << (e.all_pairs ? "anchors" : "pairs") << " and y their weighted range\n"
    << "   differences (A^T A = 4 G, eq:distance-coupled_position), solved by L D L^T on the stack.\n"
    << "   Returns 0; 1 when fewer than " << D << " + 1 anchors are heard; 2 when they are degenerate\n"
    << "   (collinear in 2-D, coplanar in 3-D, or close to it). On nonzero, position is unchanged. */\n"
    << "static inline int " << p << "_estimate_available(const " << real << " ranges[" << A
    << "], const unsigned char available[" << A << "],\n"
    << std::string(p.size() + 38, ' ') << real << " position[" << D << "]) {\n"
    << "  return " << p << "_estimate_available_with(&" << p << "_tables, ranges, available, position);\n"
    << "}\n\n"
    << "/* u = C (x - x_eq) for agent `agent` (0 <= agent < " << P << "_AGENTS) at estimate `position`.\n"
    << (e.control_period > 0.0
            ? "   The law itself; this scenario runs it sampled: " + p + "_sampled_step below. */\n"
            : std::string("   The continuous-time law the simulation integrates (no control.period in this\n"
                          "   scenario: call it as often as ranges come). */\n"))
    << "static inline void " << p << "_command(const " << real << " position[" << D << "], int agent, "
    << real << " command[" << D << "]) {\n"
    << "  int r, c;\n"
    << "  for (r = 0; r < " << D << "; ++r) {\n"
    << "    " << real << " u = " << zero << ";\n"
    << "    for (c = 0; c < " << D << "; ++c) u += " << p << "_gain[r][c] * (position[c] - " << p
    << "_targets[agent][c]);\n"
    << "    command[r] = u;\n"
    << "  }\n"
    << "}\n\n";
}

// Sampled-data control (control.period): the state of the held and queued commands and the step.
void append_sampled_step(std::ostringstream& h, const ControllerExport& e, const HeaderNames& t) {
  const auto& [pr, p, P, real, type, D, A, zero] = t;
  std::string period;
  append_c_number(period, e.control_period);
  const std::string R = P + "_CONTROL_DELAY + 1";
  h << "/* Sampled-data control (control.period, control.delay), as `dcoupling run` simulates it:\n"
    << "   call " << p << "_sampled_step once every " << P
    << "_CONTROL_PERIOD seconds with the ranges measured\n"
    << "   then; hold the command it returns (zero-order hold) until the next call. The command returned\n"
    << "   is the one computed " << P << "_CONTROL_DELAY calls earlier (0 for the first " << P
    << "_CONTROL_DELAY calls): \n"
    << "   the latency of a loop whose actuation lags its measurement by that many periods. `dcoupling "
       "check`\n"
    << "   prints whether this period and delay keep the loop stable. One state per agent. */\n"
    << "#define " << P << "_CONTROL_PERIOD " << period << " /* seconds */\n"
    << "#define " << P << "_CONTROL_DELAY " << e.control_delay << " /* periods */\n"
    << "typedef struct {\n"
    << "  " << real << " issued[" << R << "][" << D << "]; /* the last " << P
    << "_CONTROL_DELAY + 1 commands */\n"
    << "  int head;                         /* where the next command goes */\n"
    << "} " << p << "_sampled_state;\n\n"
    << "static inline void " << p << "_sampled_init(" << p << "_sampled_state* state) {\n"
    << "  int k, r;\n"
    << "  for (k = 0; k < " << R << "; ++k)\n"
    << "    for (r = 0; r < " << D << "; ++r) state->issued[k][r] = " << zero << ";\n"
    << "  state->head = 0;\n"
    << "}\n\n"
    << "static inline void " << p << "_sampled_step(" << p << "_sampled_state* state, const " << real
    << " ranges[" << A << "], int agent,\n"
    << std::string(p.size() + 33, ' ') << real << " command[" << D << "]) {\n"
    << "  " << real << " position[" << D << "];\n"
    << "  int r, oldest = (state->head + 1) % (" << R << ");\n"
    << "  " << p << "_estimate(ranges, position);\n"
    << "  " << p << "_command(position, agent, state->issued[state->head]);\n"
    << "  for (r = 0; r < " << D << "; ++r) command[r] = state->issued[oldest][r];\n"
    << "  state->head = oldest;\n"
    << "}\n\n";
}

}  // namespace

std::string c_header(const ControllerExport& e, const std::string& prefix, HeaderPrecision precision,
                     HeaderAccuracy* accuracy_out) {
  if (!is_c_prefix(prefix))
    throw InvalidInput("prefix", "a C identifier ([A-Za-z_][A-Za-z0-9_]*, at most 32 characters)",
                       "'" + prefix + "'");
  const Printer pr{precision};
  const std::string p = prefix, P = upper(prefix);
  const HeaderNames t{pr,
                      p,
                      P,
                      p + "_real",
                      pr.single() ? "float" : "double",
                      P + "_DIMENSION",
                      P + "_ANCHORS",
                      pr.literal("0.0")};
  const HeaderAccuracy acc = header_accuracy(e, precision);
  if (accuracy_out) *accuracy_out = acc;
  std::ostringstream h;
  append_header_comment(h, e, t, acc);
  append_header_macros(h, e, t, acc, precision);
  append_header_tables(h, e, t);
  append_estimate_and_command(h, e, t);
  if (e.control_period > 0.0) append_sampled_step(h, e, t);
  std::visit([&](const auto& b) { append_body(h, b, BodyText{pr, p, P, t.real, t.D}); }, e.model.body);
  if (e.safety) append_safety(h, e, pr, p, P, t.real, t.D);
  h << "#endif /* " << P << "_H */\n";
  return h.str();
}

}  // namespace dcoupling::codegen
