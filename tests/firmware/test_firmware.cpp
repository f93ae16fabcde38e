// The exported header on the target instruction set: examples/firmware built with
// arm-none-eabi-gcc for a Cortex-M4F (single-precision FPU) and run under QEMU's netduinoplus2
// (an STM32F405). The library makes 10^4 range vectors per run (exact and noisy, random
// dropouts); the firmware's answers must agree with the library's estimator (all anchors, and
// the heard subset), its refusals must be the right ones, and its commands u = C (x - x_eq).
// Skipped, saying why, when the cross tools are not installed.
#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <sstream>

#include "barrier_cases.hpp"
#include "cli_harness.hpp"
#include "dcoupling/core/random.hpp"
#include "dcoupling/estimation/distance_coupled_estimator.hpp"
#include "dcoupling/scenario/scenario.hpp"
#include "dcoupling/sim/formation_simulation.hpp"
#include "dcoupling/sim/homing_scenario.hpp"

using namespace dcoupling::testing;
namespace fs = std::filesystem;

namespace {

const std::string kGcc = DCOUPLING_ARM_GCC, kQemu = DCOUPLING_QEMU, kNm = DCOUPLING_ARM_NM,
                  kSize = DCOUPLING_ARM_SIZE, kMake = DCOUPLING_MAKE;

bool cross_tools_present() {
  return !kGcc.empty() && !kQemu.empty() && !kNm.empty() && !kSize.empty() && !kMake.empty();
}

#define SKIP_WITHOUT_CROSS_TOOLS()                                                                   \
  if (!cross_tools_present())                                                                        \
  GTEST_SKIP()                                                                                       \
      << "firmware tests need arm-none-eabi-gcc with newlib (rdimon.specs), arm-none-eabi-nm/size, " \
         "qemu-system-arm and make; not found at configure time (apt-get install gcc-arm-none-eabi " \
         "libnewlib-arm-none-eabi qemu-system-arm)"

int shell(const std::string& command) {
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// What the firmware runs, as the library has it: the estimator, C and the targets.
struct Controller {
  dcoupling::DistanceCoupledEstimator estimator;
  Eigen::MatrixXd gain, targets;
};

Controller controller_of(const fs::path& scenario) {
  const dcoupling::scenario::Scenario s = dcoupling::scenario::load_scenario(scenario.string());
  if (s.is_homing()) {
    const auto prepared = dcoupling::prepare_homing(s.homing());
    return {prepared.problem.estimator, s.homing().gain, s.homing().targets};
  }
  const auto problem = dcoupling::prepare_formation(s.formation());
  const auto& law = std::get<dcoupling::DistanceCoupledFormation>(problem.controller);
  return {law.estimator(), law.gain(), law.target()};
}

// The same estimator on the heard anchors only (pairs with both ends heard); nullopt when the
// library refuses that subset.
std::optional<dcoupling::DistanceCoupledEstimator> subset_estimator(
    const dcoupling::DistanceCoupledEstimator& full, const std::vector<unsigned char>& heard) {
  std::vector<int> index(heard.size(), -1);
  int q = 0;
  for (std::size_t i = 0; i < heard.size(); ++i)
    if (heard[i]) index[i] = q++;
  Eigen::MatrixXd anchors(full.dimension(), q);
  for (std::size_t i = 0; i < heard.size(); ++i)
    if (heard[i]) anchors.col(index[i]) = full.anchors().col(static_cast<Eigen::Index>(i));
  dcoupling::PairSet pairs = dcoupling::PairSet::all_pairs();
  if (full.pair_set().kind != dcoupling::PairSet::Kind::all) {
    std::vector<std::pair<int, int>> list;
    for (const auto& [i, j] : full.pairs())
      if (heard[static_cast<std::size_t>(i)] && heard[static_cast<std::size_t>(j)])
        list.emplace_back(index[static_cast<std::size_t>(i)], index[static_cast<std::size_t>(j)]);
    pairs = dcoupling::PairSet::from_list(std::move(list));
  }
  try {
    return dcoupling::DistanceCoupledEstimator(anchors, pairs);
  } catch (const std::invalid_argument&) {
    return std::nullopt;
  }
}

double header_macro(const std::string& header, const std::string& name) {
  const std::string key = "#define " + name + " ";
  const auto at = header.find(key);
  if (at == std::string::npos) throw std::runtime_error("no " + name + " in the header");
  return std::strtod(header.c_str() + at + key.size(), nullptr);
}

struct Vector {
  Eigen::VectorXd truth, ranges;
  std::vector<unsigned char> heard;
  int agent = 0;
  bool exact = true;
};

// Positions uniform over twice the anchors' bounding box; the first half exact, the second
// with U[-0.05, 0.05] m noise; each anchor heard with probability 0.7.
std::vector<Vector> make_vectors(const Controller& c, int count, std::uint64_t seed) {
  const Eigen::MatrixXd& a = c.estimator.anchors();
  const Eigen::VectorXd lo = a.rowwise().minCoeff(), hi = a.rowwise().maxCoeff();
  const Eigen::VectorXd centre = (lo + hi) / 2, half = hi - lo;
  dcoupling::Rng rng(seed, {static_cast<std::uint64_t>(a.cols())});
  std::vector<Vector> out;
  for (int v = 0; v < count; ++v) {
    Vector t;
    t.truth.resize(a.rows());
    for (Eigen::Index r = 0; r < a.rows(); ++r) t.truth[r] = centre[r] + half[r] * rng.uniform(-1, 1);
    t.exact = v < count / 2;
    t.ranges.resize(a.cols());
    for (Eigen::Index i = 0; i < a.cols(); ++i) {
      const double d = (t.truth - a.col(i)).norm();
      t.ranges[i] = t.exact ? d : std::max(0.0, d + rng.uniform(-0.05, 0.05));
      t.heard.push_back(rng.uniform01() < 0.7 ? 1 : 0);
    }
    t.agent = static_cast<int>(rng.next() % static_cast<std::uint64_t>(c.targets.cols()));
    out.push_back(std::move(t));
  }
  return out;
}

std::string vectors_header(const std::vector<Vector>& vectors, bool single) {
  std::ostringstream h;
  h << "/* Range vectors from the dcoupling library (tests/firmware). */\n#define TV_COUNT " << vectors.size()
    << "\n";
  char text[40];
  h << "static const dc_real tv_ranges[TV_COUNT][DC_ANCHORS] = {\n";
  for (const auto& v : vectors) {
    h << "{";
    for (Eigen::Index i = 0; i < v.ranges.size(); ++i) {
      if (single)
        std::snprintf(text, sizeof text, "%.9gf", static_cast<double>(static_cast<float>(v.ranges[i])));
      else
        std::snprintf(text, sizeof text, "%.17g", v.ranges[i]);
      h << (i ? ", " : "") << text;
    }
    h << "},\n";
  }
  h << "};\nstatic const unsigned char tv_available[TV_COUNT][DC_ANCHORS] = {\n";
  for (const auto& v : vectors) {
    h << "{";
    for (std::size_t i = 0; i < v.heard.size(); ++i) h << (i ? "," : "") << int(v.heard[i]);
    h << "},\n";
  }
  h << "};\nstatic const int tv_agent[TV_COUNT] = {";
  for (std::size_t k = 0; k < vectors.size(); ++k)
    h << (k == 0 ? "\n" : k % 40 ? "," : ",\n") << vectors[k].agent;
  h << "};\n";
  return h.str();
}

double from_hex(const std::string& token, bool single) {
  const std::uint64_t bits = std::stoull(token, nullptr, 16);
  if (single) {
    const auto b = static_cast<std::uint32_t>(bits);
    float f;
    std::memcpy(&f, &b, sizeof f);
    return f;
  }
  double d;
  std::memcpy(&d, &bits, sizeof d);
  return d;
}

struct Build {
  fs::path dir, header, elf;
};

// make -C examples/firmware: header (dcoupling export), then the firmware with `vectors` in.
Build build_firmware(const TempDir& dir, const fs::path& scenario, const std::string& precision,
                     const std::string& vectors_text = "") {
  Build b{dir.path(), dir / "dc.h", dir / "fw.elf"};
  const std::string make = kMake + " -s -C " + (source_dir() / "examples" / "firmware").string() +
                           " BUILD=" + dir.path().string() + " DCOUPLING=" + test_program() +
                           " SCENARIO=" + scenario.string() + " PRECISION=" + precision;
  EXPECT_EQ(shell(make + " header > " + (dir / "export.log").string() + " 2>&1"), 0)
      << read_file(dir / "export.log");
  if (!vectors_text.empty()) {
    write_file(dir / "vectors.h", vectors_text);
    const std::string log = (dir / "build.log").string();
    EXPECT_EQ(shell(make + " TEST_VECTORS=" + (dir / "vectors.h").string() + " firmware > " + log + " 2>&1"),
              0)
        << read_file(log);
  }
  return b;
}

std::string run_qemu(const Build& b) {
  const fs::path out = b.dir / "qemu.out";
  // The documented command (README "On the robot"); timeout only guards a hung emulator.
  const std::string command =
      "timeout 120 " + kQemu +
      " -M netduinoplus2 -nographic -semihosting-config enable=on,target=native -kernel " + b.elf.string() +
      " > " + out.string() + " 2>&1 < /dev/null";
  EXPECT_EQ(shell(command), 0) << read_file(out);
  return read_file(out);
}

// Everything the firmware printed against the library; returns a short tally.
void check_against_library(const fs::path& scenario, const std::string& precision, int count) {
  const bool single = precision == "float";
  const Controller c = controller_of(scenario);
  const int n = c.estimator.dimension();
  const auto vectors = make_vectors(c, count, 2026);
  TempDir dir("firmware");
  const Build b = build_firmware(dir, scenario, precision, vectors_header(vectors, single));
  ASSERT_TRUE(fs::exists(b.elf)) << scenario;
  const std::string header = read_file(b.header);
  const double bound = single ? header_macro(header, "DC_ACCURACY") : 1e-9;
  const double available_bound = single ? header_macro(header, "DC_ACCURACY_AVAILABLE") : 1e-9;
  const double pivot = header_macro(header, "DC_DEGENERATE_PIVOT");
  if (single) {
    EXPECT_LE(bound, 1e-3) << scenario;  // the shipped examples: at most 1 mm in float
    EXPECT_LE(available_bound, 1e-3) << scenario;
  }
  std::istringstream lines(run_qemu(b));
  std::map<std::uint64_t, std::optional<dcoupling::DistanceCoupledEstimator>> subsets;  // by heard mask
  int v = 0, refused_degenerate = 0, refused_few = 0, accepted = 0;
  double worst = 0, worst_available = 0;
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("done ", 0) == 0) {
      EXPECT_EQ(std::stoi(line.substr(5)), count);
      break;
    }
    ASSERT_LT(v, count) << line;
    const Vector& t = vectors[static_cast<std::size_t>(v)];
    std::istringstream tokens(line);
    std::vector<std::string> tok;
    for (std::string s; tokens >> s;) tok.push_back(s);
    ASSERT_EQ(tok.size(), static_cast<std::size_t>(3 * n + 1)) << line;
    Eigen::VectorXd x(n), heard_x(n), u(n);
    for (int r = 0; r < n; ++r) {
      x[r] = from_hex(tok[static_cast<std::size_t>(r)], single);
      heard_x[r] = from_hex(tok[static_cast<std::size_t>(n + 1 + r)], single);
      u[r] = from_hex(tok[static_cast<std::size_t>(2 * n + 1 + r)], single);
    }
    const int code = std::stoi(tok[static_cast<std::size_t>(n)]);
    const std::string where = scenario.filename().string() + " " + precision + " vector " + std::to_string(v);

    const Eigen::VectorXd expected = c.estimator.estimate(t.ranges);
    worst = std::max(worst, (x - expected).norm());
    EXPECT_LE((x - expected).norm(), bound)
        << where << ": firmware " << x.transpose() << ", library " << expected.transpose();

    int heard_count = 0;
    for (unsigned char h : t.heard) heard_count += h;
    std::uint64_t mask = 0;
    for (std::size_t i = 0; i < t.heard.size(); ++i) mask |= std::uint64_t{t.heard[i]} << i;
    auto it = subsets.find(mask);
    if (it == subsets.end()) it = subsets.emplace(mask, subset_estimator(c.estimator, t.heard)).first;
    if (code != 0) {
      EXPECT_TRUE((heard_x.array() == -7.0).all()) << where << ": position changed on refusal";
    }
    if (heard_count < n + 1) {
      EXPECT_EQ(code, 1) << where;
      ++refused_few;
    } else if (!it->second) {
      EXPECT_EQ(code, 2) << where << ": the library refuses this subset";
      ++refused_degenerate;
    } else if (code == 2) {
      // Only a near-degenerate subset may be refused while the library still accepts it.
      EXPECT_GE(it->second->gram_condition_number(), 0.1 / (n * pivot)) << where;
      ++refused_degenerate;
    } else {
      ASSERT_EQ(code, 0) << where;
      ++accepted;
      Eigen::VectorXd sub_ranges(it->second->anchor_count());
      for (std::size_t i = 0, k = 0; i < t.heard.size(); ++i)
        if (t.heard[i]) sub_ranges[static_cast<Eigen::Index>(k++)] = t.ranges[static_cast<Eigen::Index>(i)];
      const Eigen::VectorXd sub_expected = it->second->estimate(sub_ranges);
      worst_available = std::max(worst_available, (heard_x - sub_expected).norm());
      EXPECT_LE((heard_x - sub_expected).norm(), available_bound)
          << where << ": firmware " << heard_x.transpose() << ", library on the subset "
          << sub_expected.transpose();
    }

    const Eigen::VectorXd expected_u = c.gain * (x - c.targets.col(t.agent));
    const double scale = c.gain.norm() * (x.norm() + c.targets.col(t.agent).norm()) + 1.0;
    EXPECT_LE((u - expected_u).norm(), (single ? 1e-5 : 1e-13) * scale) << where;
    ++v;
  }
  EXPECT_EQ(v, count) << scenario;
  EXPECT_GT(accepted, count / 10) << scenario;  // 3-D, 4 anchors: all heard 24% of the time
  std::cout << scenario.filename().string() << " " << precision << ": " << v
            << " vectors, largest |firmware - library| " << worst << " m (bound " << bound
            << "); heard subsets: " << accepted << " estimated (largest difference " << worst_available
            << " m, bound " << available_bound << "), " << refused_few << " with < n + 1 anchors, "
            << refused_degenerate << " degenerate\n";
}

fs::path example(const std::string& name) { return source_dir() / "examples" / name; }

// ---- The barrier filter (safety:) on the target. ----

// Nine agents in a 12 m room of four anchors, the filter's block and a body.
std::string safety_scenario(const std::string& body) {
  std::string agents;
  for (int k = 0; k < 9; ++k)
    agents += "  - {start: [" + std::to_string(k % 3 - 1) + ", " + std::to_string(k / 3 - 1) +
              "], target: [" + std::to_string(1 - k % 3) + ", " + std::to_string(1 - k / 3) + "]}\n";
  return "task: homing\nanchors: [[-6, -6], [6, -6], [6, 6], [-6, 6]]\ncontroller: {gain: -1}\nagents:\n" +
         agents +
         "simulation: {dt: 0.02, duration: 1}\n"
         "safety: {radius: 0.2, gamma: 5, boundary: [[-1.7, -1.7], [1.7, 1.7]], margin: 0.03, neighbours: "
         "4}\n"
         "agent_model: " +
         body + "\n";
}

std::string c_number(double v, bool single) {
  char text[40];
  if (std::isnan(v)) return "NAN";
  std::snprintf(text, sizeof text, single ? "%.9g" : "%.17g",
                single ? static_cast<double>(static_cast<float>(v)) : v);
  std::string out = text;
  if (out.find_first_of(".e") == std::string::npos) out += ".0";  // 0f is not a C constant
  return single ? out + "f" : out;
}

std::string safety_vectors_header(const dcoupling::testing::BarrierCaseSet& set, bool single) {
  const int n = set.dimension, m = set.agents;
  const bool unicycle = set.model.as<dcoupling::UnicycleBody>() != nullptr;
  const bool di = set.model.as<dcoupling::DoubleIntegratorBody>() != nullptr;
  std::ostringstream h;
  h << "#define TV_SAFETY_COUNT " << set.cases.size() << "\n";
  const auto table = [&](const std::string& name, const std::string& size, auto&& row) {
    h << "static const dc_real " << name << "[TV_SAFETY_COUNT]" << size << " = {\n";
    for (const auto& c : set.cases) h << "{" << row(c) << "},\n";
    h << "};\n";
  };
  const auto list = [&](const Eigen::MatrixXd& values) {
    std::string out;
    for (Eigen::Index i = 0; i < values.size(); ++i)
      out += (i ? ", " : "") + c_number(values.data()[i], single);
    return out;
  };
  using Case = dcoupling::testing::BarrierCase;
  table("tv_safety_own", "[DC_DIMENSION]", [&](const Case& c) { return list(c.own); });
  table("tv_safety_known", "[DC_AGENTS * DC_DIMENSION]", [&](const Case& c) { return list(c.known); });
  table("tv_safety_ranges", "[DC_AGENTS]", [&](const Case& c) { return list(c.ranges); });
  table("tv_safety_nominal", "[DC_DIMENSION]", [&](const Case& c) { return list(c.nominal); });
  if (di)
    table("tv_safety_velocities", "[DC_AGENTS * DC_DIMENSION]",
          [&](const Case& c) { return list(c.velocities); });
  if (unicycle) {
    table("tv_safety_cos", "[1]", [&](const Case& c) { return c_number(std::cos(c.heading), single); });
    table("tv_safety_sin", "[1]", [&](const Case& c) { return c_number(std::sin(c.heading), single); });
  }
  h << "static const unsigned char tv_safety_heard[DC_AGENTS] = {";
  for (int j = 0; j < m; ++j) h << (j ? ", " : "") << 1;
  h << "};\nstatic const int tv_safety_agent[TV_SAFETY_COUNT] = {";
  for (std::size_t k = 0; k < set.cases.size(); ++k) h << (k ? ", " : "") << set.cases[k].agent;
  h << "};\n#define TV_SAFETY_FILTER(v, command) dc_safety_filter(tv_safety_own[v], tv_safety_known[v], "
    << (di ? "tv_safety_velocities[v], " : "") << "tv_safety_heard, tv_safety_ranges[v], tv_safety_agent[v], "
    << (unicycle ? "tv_safety_cos[v][0], tv_safety_sin[v][0], " : "") << "command)\n";
  (void)n;
  return h.str();
}

// The firmware's safe commands against the simulator's SafetyLayer: within 1e-9 (double) or
// 1e-4 (float) of 1 + |u_nom| on every vector; float may decide a sliver-feasible QP the other
// way (at most 1 in 100 vectors).
void check_safety_against_library(const std::string& body, const std::string& precision) {
  const bool single = precision == "float";
  TempDir dir("firmware_safety");
  const fs::path scenario = dir / "safety.yaml";
  write_file(scenario, safety_scenario(body));
  const dcoupling::scenario::Scenario s = dcoupling::scenario::load_scenario(scenario.string());
  const auto set =
      dcoupling::testing::make_barrier_cases(*s.homing().safety, s.homing().model, 2, 9, 30, 2031);
  const Controller c = controller_of(scenario);
  const Build b =
      build_firmware(dir, scenario, precision,
                     vectors_header(make_vectors(c, 2, 1), single) + safety_vectors_header(set, single));
  ASSERT_TRUE(fs::exists(b.elf)) << body;
  std::istringstream lines(run_qemu(b));
  std::size_t v = 0;
  int differing = 0, codes[3] = {0, 0, 0};
  double worst = 0;
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("s ", 0) != 0) continue;
    ASSERT_LT(v, set.cases.size()) << line;
    std::istringstream tokens(line.substr(2));
    int code = -1;
    tokens >> code;
    ASSERT_TRUE(code >= 0 && code <= 2) << line;
    ++codes[code];
    Eigen::Vector2d u;
    for (int r = 0; r < 2; ++r) {
      std::string hex;
      tokens >> hex;
      u[r] = from_hex(hex, single);
    }
    const auto& expected = set.cases[v];
    const double difference = (u - expected.expected).norm() / (1.0 + expected.nominal.norm());
    if (difference > (single ? 1e-4 : 1e-9))
      ++differing;
    else
      worst = std::max(worst, difference);
    ++v;
  }
  EXPECT_EQ(v, set.cases.size()) << body << " " << precision;
  EXPECT_LE(differing, single ? static_cast<int>(set.cases.size()) / 100 : 0) << body << " " << precision;
  EXPECT_GT(codes[1], static_cast<int>(set.cases.size()) / 4) << body;  // the filter was active
  std::cout << body << " " << precision << ": " << v << " safety vectors (unconstrained " << codes[0]
            << ", filtered " << codes[1] << ", infeasible " << codes[2]
            << "), largest |firmware - simulator| / (1 + "
            << "|u_nom|) " << worst << ", beyond tolerance " << differing << "\n";
}

}  // namespace

TEST(Firmware, SafetyFilterOnTheCortexM4IsTheSimulatorsForEveryBody) {
  SKIP_WITHOUT_CROSS_TOOLS();
  check_safety_against_library("{dynamics: single-integrator, max_speed: 1.2}", "double");
  check_safety_against_library("{dynamics: single-integrator, max_speed: 1.2}", "float");
  check_safety_against_library("{dynamics: unicycle, offset: 0.1, max_speed: 0.8, max_turn_rate: 2.5}",
                               "float");
  check_safety_against_library("{dynamics: double-integrator, damping: 0.5, max_speed: 0.5}", "double");
}

TEST(Firmware, EightAnchorRoomOnTheCortexM4InFloat) {
  SKIP_WITHOUT_CROSS_TOOLS();
  check_against_library(example("firmware/room_8_anchors.yaml"), "float", 10000);
}

TEST(Firmware, EightAnchorRoomOnTheCortexM4InDouble) {
  SKIP_WITHOUT_CROSS_TOOLS();
  check_against_library(example("firmware/room_8_anchors.yaml"), "double", 10000);
}

TEST(Firmware, ShippedExamplesOnTheCortexM4InFloatAndDouble) {
  SKIP_WITHOUT_CROSS_TOOLS();
  for (const char* name : {"homing.yaml", "homing_3d.yaml", "formation.yaml", "firmware/room_4_anchors.yaml"})
    for (const char* precision : {"float", "double"}) check_against_library(example(name), precision, 2000);
}

TEST(Firmware, FloatBuildHasNoDoubleArithmeticAndTheEstimatorNeedsNoLibrary) {
  SKIP_WITHOUT_CROSS_TOOLS();
  const fs::path scenario = example("firmware/room_8_anchors.yaml");
  const Controller c = controller_of(scenario);
  TempDir dir("firmware");
  const Build b = build_firmware(dir, scenario, "float", vectors_header(make_vectors(c, 10, 1), true));
  ASSERT_TRUE(fs::exists(b.elf));
  const std::string symbols = (dir / "symbols.txt").string();
  ASSERT_EQ(shell(kNm + " " + b.elf.string() + " > " + symbols), 0);
  const std::string table = read_file(symbols);
  EXPECT_EQ(table.find("__aeabi_d"), std::string::npos)
      << "double-precision soft-float calls in a float build";
  EXPECT_EQ(table.find("__aeabi_f2d"), std::string::npos);
  // The estimator and controller alone (the header's three functions, out of line): no
  // undefined symbol at all, so no malloc, no soft-float, no libm. (The firmware image links
  // newlib's malloc only for its own stdio reentrancy behind write().)
  const std::string make = kMake + " -s -C " + (source_dir() / "examples" / "firmware").string() +
                           " BUILD=" + dir.path().string() + " DCOUPLING=" + test_program() +
                           " SCENARIO=" + scenario.string() + " PRECISION=float";
  ASSERT_EQ(
      shell(make + " " + (dir / "estimator.o").string() + " > " + (dir / "size.log").string() + " 2>&1"), 0)
      << read_file(dir / "size.log");
  ASSERT_EQ(shell(kNm + " -u " + (dir / "estimator.o").string() + " > " + symbols), 0);
  EXPECT_EQ(read_file(symbols), "");
  ASSERT_EQ(shell(kNm + " " + (dir / "main.o").string() + " > " + symbols), 0);
  EXPECT_EQ(read_file(symbols).find("malloc"), std::string::npos);
}

TEST(Firmware, EstimatorAndControllerFitInTwoKilobytesForEightAnchors) {
  SKIP_WITHOUT_CROSS_TOOLS();
  for (const char* name : {"firmware/room_4_anchors.yaml", "firmware/room_8_anchors.yaml"})
    for (const char* precision : {"float", "double"}) {
      TempDir dir("firmware");
      const std::string make = kMake + " -s -C " + (source_dir() / "examples" / "firmware").string() +
                               " BUILD=" + dir.path().string() + " DCOUPLING=" + test_program() +
                               " SCENARIO=" + example(name).string() + " PRECISION=" + precision;
      ASSERT_EQ(shell(make + " size > " + (dir / "size.txt").string() + " 2>&1"), 0)
          << read_file(dir / "size.txt");
      // arm-none-eabi-size: a "text data bss dec hex filename" line, then the figures.
      const std::string report = read_file(dir / "size.txt");
      const auto columns = report.find("filename\n");
      ASSERT_NE(columns, std::string::npos) << report;
      long text = 0;
      std::istringstream(report.substr(columns + 9)) >> text;
      std::cout << name << " " << precision << ": estimator + controller text " << text << " bytes\n";
      if (std::string(precision) == "float" && std::string(name).find("8_anchors") != std::string::npos) {
        EXPECT_LT(text, 2048) << name;
      }
      EXPECT_GT(text, 100) << name;
    }
}

TEST(Firmware, DemoPrintsTheEstimateOfAKnownPoint) {
  SKIP_WITHOUT_CROSS_TOOLS();
  TempDir dir("firmware");
  const Build b = build_firmware(dir, example("firmware/room_8_anchors.yaml"), "float");
  const std::string make = kMake + " -s -C " + (source_dir() / "examples" / "firmware").string() +
                           " BUILD=" + dir.path().string() + " DCOUPLING=" + test_program() +
                           " SCENARIO=" + example("firmware/room_8_anchors.yaml").string() +
                           " PRECISION=float";
  ASSERT_EQ(shell(make + " firmware > " + (dir / "build.log").string() + " 2>&1"), 0)
      << read_file(dir / "build.log");
  const std::string out = run_qemu(b);
  // Centroid (5, 3) + (0.25, 0.5): every line in millimetres.
  EXPECT_NE(out.find("truth             5250 3500 mm"), std::string::npos) << out;
  EXPECT_NE(out.find("dc_estimate       5250 3500 mm"), std::string::npos) << out;
  EXPECT_NE(out.find("code 0"), std::string::npos) << out;
  EXPECT_NE(out.find("estimate        5250 3500 mm"), std::string::npos) << out;
  // u = -1 (x - (5, 3)) in mm/s.
  EXPECT_NE(out.find("dc_command (mm/s) -250 -500 mm"), std::string::npos) << out;
}
