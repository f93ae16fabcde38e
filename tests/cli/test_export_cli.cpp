// `dcoupling export`: the generated header compiles as strict C99 (and C++), and its
// estimate and command, run as a separate C program, match the library: exact positions from
// exact ranges (homing), the library's per-agent estimate (formation), u = C (x - x_eq).
#include <gtest/gtest.h>

#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <sstream>

#include "../../src/codegen/c_header_emulation.hpp"
#include "cli_harness.hpp"
#include "dcoupling/codegen/c_header.hpp"
#include "dcoupling/control/agent_model.hpp"
#include "dcoupling/core/random.hpp"
#include "dcoupling/io/input_error.hpp"
#include "dcoupling/scenario/scenario.hpp"
#include "dcoupling/sim/formation_simulation.hpp"

using namespace dcoupling::testing;
using dcoupling::Rng;
namespace fs = std::filesystem;

namespace {

// Reads "agent r_0 ... r_{p-1}" lines; prints the estimate then the command, full precision.
const char* kDriver = R"(#include <stdio.h>
#include "dc.h"
int main(void) {
  int agent, i;
  double ranges[DC_ANCHORS], x[DC_DIMENSION], u[DC_DIMENSION];
  while (scanf("%d", &agent) == 1) {
    for (i = 0; i < DC_ANCHORS; ++i)
      if (scanf("%lf", &ranges[i]) != 1) return 1;
    dc_estimate(ranges, x);
    dc_command(x, agent, u);
    for (i = 0; i < DC_DIMENSION; ++i) printf("%.17g ", x[i]);
    for (i = 0; i < DC_DIMENSION; ++i) printf("%.17g ", u[i]);
    printf("\n");
  }
  return 0;
}
)";

int shell(const std::string& command) {
  const int status = std::system(command.c_str());
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

// Exports `scenario`, builds the driver with `compiler` and runs it on `input`; returns stdout.
std::string run_exported(const fs::path& scenario, const TempDir& dir, const std::string& input,
                         const std::string& compiler = "cc -std=c99 -x c") {
  const auto r = run_dcoupling({"export", scenario.string(), "--out", (dir / "dc.h").string()});
  EXPECT_EQ(r.exit_code, 0) << r.err;
  write_file(dir / "driver.c", kDriver);
  write_file(dir / "input.txt", input);
  const std::string build = compiler + " -Wall -Wextra -pedantic -Werror -I" + dir.path().string() + " " +
                            (dir / "driver.c").string() + " -o " + (dir / "driver").string() + " 2>" +
                            (dir / "build.log").string();
  EXPECT_EQ(shell(build), 0) << build << "\n" << read_file(dir / "build.log");
  EXPECT_EQ(shell((dir / "driver").string() + " < " + (dir / "input.txt").string() + " > " +
                  (dir / "output.txt").string()),
            0);
  return read_file(dir / "output.txt");
}

std::vector<double> numbers(const std::string& line) {
  std::vector<double> v;
  std::istringstream s(line);
  for (double x; s >> x;) v.push_back(x);
  return v;
}

}  // namespace

TEST(ExportCli, HomingHeaderRecoversExactPositionsAndTheLibrarysCommand) {
  for (const char* name : {"homing.yaml", "homing_3d.yaml"}) {
    const fs::path scenario = source_dir() / "examples" / name;
    const dcoupling::scenario::Scenario s = dcoupling::scenario::load_scenario(scenario.string());
    const auto& h = s.homing();
    const Eigen::MatrixXd& anchors = h.believed_anchors;
    const int n = h.dimension(), agents = static_cast<int>(h.targets.cols());
    Rng rng(41, {static_cast<std::uint64_t>(n)});
    std::vector<Eigen::VectorXd> positions;
    std::ostringstream input;
    input.precision(17);
    for (int trial = 0; trial < 20; ++trial) {
      Eigen::VectorXd x(n);
      for (int i = 0; i < n; ++i) x[i] = rng.uniform(-20, 20);
      positions.push_back(x);
      input << trial % agents;
      for (Eigen::Index i = 0; i < anchors.cols(); ++i) input << " " << (x - anchors.col(i)).norm();
      input << "\n";
    }
    TempDir dir("export");
    std::istringstream lines(run_exported(scenario, dir, input.str()));
    int checked = 0;
    for (std::string line; std::getline(lines, line); ++checked) {
      const auto v = numbers(line);
      ASSERT_EQ(v.size(), static_cast<std::size_t>(2 * n)) << line;
      const Eigen::VectorXd& x = positions.at(static_cast<std::size_t>(checked));
      const Eigen::VectorXd estimate = Eigen::Map<const Eigen::VectorXd>(v.data(), n);
      const Eigen::VectorXd command = Eigen::Map<const Eigen::VectorXd>(v.data() + n, n);
      // Exact ranges to the believed anchors: the estimate is the position itself.
      EXPECT_LT((estimate - x).norm(), 1e-9) << name << " trial " << checked;
      const Eigen::VectorXd expected = h.gain * (estimate - h.targets.col(checked % agents));
      EXPECT_LT((command - expected).norm(), 1e-12 * std::max(1.0, expected.norm())) << name;
    }
    EXPECT_EQ(checked, 20) << name;
  }
}

TEST(ExportCli, FormationHeaderMatchesTheLibrarysPerAgentEstimate) {
  const fs::path scenario = source_dir() / "examples" / "formation.yaml";
  const dcoupling::scenario::Scenario s = dcoupling::scenario::load_scenario(scenario.string());
  const dcoupling::FormationProblem problem = dcoupling::prepare_formation(s.formation());
  const auto& law = std::get<dcoupling::DistanceCoupledFormation>(problem.controller);
  const int n = law.dimension(), m = law.agent_count();
  Rng rng(42);
  Eigen::MatrixXd X(n, m);
  for (int k = 0; k < m; ++k)
    for (int i = 0; i < n; ++i) X(i, k) = rng.uniform(-30, 30);
  std::ostringstream input;
  input.precision(17);
  std::vector<Eigen::VectorXd> ranges;
  for (int k = 0; k < m; ++k) {
    Eigen::VectorXd d(m);
    for (int j = 0; j < m; ++j) d[j] = j == k ? 0.0 : (X.col(k) - X.col(j)).norm() + rng.uniform(-0.5, 0.5);
    ranges.push_back(d);
    input << k;
    for (int j = 0; j < m; ++j) input << " " << d[j];
    input << "\n";
  }
  TempDir dir("export");
  // Also as C++: the header is meant to be included from either.
  for (const std::string compiler : {"cc -std=c99 -x c", "c++ -std=c++17 -x c++"}) {
    std::istringstream lines(run_exported(scenario, dir, input.str(), compiler));
    int k = 0;
    for (std::string line; std::getline(lines, line); ++k) {
      const auto v = numbers(line);
      ASSERT_EQ(v.size(), static_cast<std::size_t>(2 * n)) << line;
      Eigen::VectorXd expected(n);
      law.estimate_agent(ranges.at(static_cast<std::size_t>(k)), expected);
      const Eigen::VectorXd estimate = Eigen::Map<const Eigen::VectorXd>(v.data(), n);
      EXPECT_LT((estimate - expected).norm(), 1e-12 * std::max(1.0, expected.norm()))
          << compiler << " agent " << k;
      const Eigen::VectorXd command = Eigen::Map<const Eigen::VectorXd>(v.data() + n, n);
      const Eigen::VectorXd expected_command = law.gain() * (estimate - law.target().col(k));
      EXPECT_LT((command - expected_command).norm(), 1e-12 * std::max(1.0, expected_command.norm()))
          << compiler;
    }
    EXPECT_EQ(k, m) << compiler;
  }
}

TEST(ExportCli, StandardOutputCarriesTheSameHeader) {
  TempDir dir("export");
  const std::string scenario = (source_dir() / "examples" / "homing.yaml").string();
  const auto to_file =
      run_dcoupling({"export", scenario, "--out", (dir / "dc.h").string(), "--prefix", "uwb_tag"});
  ASSERT_EQ(to_file.exit_code, 0) << to_file.err;
  const auto to_stdout = run_dcoupling({"export", scenario, "--prefix", "uwb_tag"});
  ASSERT_EQ(to_stdout.exit_code, 0) << to_stdout.err;
  EXPECT_EQ(to_stdout.out, read_file(dir / "dc.h"));
  EXPECT_NE(to_stdout.out.find("static inline void uwb_tag_estimate("), std::string::npos);
  EXPECT_NE(to_stdout.out.find("#define UWB_TAG_ANCHORS 3"), std::string::npos);
}

TEST(ExportCli, RefusesTheGradientLawAndBadPrefixesWritingNothing) {
  TempDir dir("export");
  const auto gradient =
      run_dcoupling({"export", (source_dir() / "examples" / "formation_gradient.yaml").string(), "--out",
                     (dir / "dc.h").string()});
  EXPECT_EQ(gradient.exit_code, 2);
  EXPECT_NE(gradient.err.find("formation_gradient.yaml:"), std::string::npos) << gradient.err;
  EXPECT_NE(gradient.err.find(": controller.law: expected law: distance-coupled"), std::string::npos)
      << gradient.err;
  EXPECT_NE(gradient.err.find("got 'gradient'"), std::string::npos) << gradient.err;
  const auto prefix = run_dcoupling({"export", (source_dir() / "examples" / "homing.yaml").string(), "--out",
                                     (dir / "dc.h").string(), "--prefix", "9lives"});
  EXPECT_EQ(prefix.exit_code, 2);
  EXPECT_NE(prefix.err.find("--prefix: expected a C identifier"), std::string::npos) << prefix.err;
  EXPECT_NE(prefix.err.find("got '9lives'"), std::string::npos) << prefix.err;
  EXPECT_TRUE(list_files(dir.path()).empty());
}

TEST(ExportCli, FloatRefusesNumbersFloatCannotHoldAndDoubleKeepsThem) {
  TempDir dir("export");
  const std::string formation =
      "task: formation\nformation: [[0, 0], [10, 0], [10, 10], [0, 10]]\n"
      "start: {perturbation: 1}\nseed: 1\ncontroller: {gain: GAIN}\n";
  auto scenario = [&](const std::string& gain) {
    std::string text = formation;
    text.replace(text.find("GAIN"), 4, gain);
    write_file(dir / "f.yaml", text);
    return (dir / "f.yaml").string();
  };
  const auto huge =
      run_dcoupling({"export", scenario("-1e300"), "--precision", "float", "--out", (dir / "dc.h").string()});
  EXPECT_EQ(huge.exit_code, 2) << huge.err;
  EXPECT_NE(huge.err.find("f.yaml:5:"), std::string::npos) << huge.err;
  EXPECT_NE(huge.err.find("controller.gain: the gain C holds -1e+300, which is beyond float's largest"),
            std::string::npos)
      << huge.err;
  EXPECT_EQ(huge.out.find("inf"), std::string::npos);
  const auto tiny = run_dcoupling({"export", scenario("-1e-40"), "--precision", "float"});
  EXPECT_EQ(tiny.exit_code, 2) << tiny.err;
  EXPECT_NE(tiny.err.find("below float's smallest normal"), std::string::npos) << tiny.err;
  EXPECT_TRUE(tiny.out.empty()) << tiny.out;
  EXPECT_TRUE(list_files(dir.path()) == std::vector<std::string>{"f.yaml"});
  // In double the same numbers are the scenario's own, exactly.
  const auto exact = run_dcoupling({"export", scenario("-1e300")});
  EXPECT_EQ(exact.exit_code, 0) << exact.err;
  EXPECT_NE(exact.out.find("{{-1e+300, 0},"), std::string::npos) << exact.out;
}

namespace {

// Reads "bits available" per anchor (the range's bits in hex); prints the bits of dc_estimate,
// the code of dc_estimate_available and the bits of its position (-7 when refused).
const char* kBitsDriver = R"(#include <stdio.h>
#include <string.h>
#include "dc.h"
static void put(const dc_real* v) {
  int r;
  for (r = 0; r < DC_DIMENSION; ++r) {
    if (sizeof(dc_real) == 4) {
      unsigned int b;
      memcpy(&b, &v[r], 4);
      printf("%08x ", b);
    } else {
      unsigned long long b;
      memcpy(&b, &v[r], 8);
      printf("%016llx ", b);
    }
  }
}
int main(void) {
  dc_real ranges[DC_ANCHORS], x[DC_DIMENSION], y[DC_DIMENSION];
  unsigned char available[DC_ANCHORS];
  unsigned long long bits;
  int i, a, code;
  for (;;) {
    for (i = 0; i < DC_ANCHORS; ++i) {
      if (scanf("%llx %d", &bits, &a) != 2) return 0;
      if (sizeof(dc_real) == 4) {
        unsigned int b = (unsigned int)bits;
        memcpy(&ranges[i], &b, 4);
      } else {
        memcpy(&ranges[i], &bits, 8);
      }
      available[i] = (unsigned char)a;
    }
    dc_estimate(ranges, x);
    for (i = 0; i < DC_DIMENSION; ++i) y[i] = (dc_real)-7;
    code = dc_estimate_available(ranges, available, y);
    put(x);
    printf("%d ", code);
    put(y);
    printf("\n");
  }
}
)";

std::uint64_t bits_of(double v, bool single) {
  if (single) {
    const float f = static_cast<float>(v);
    std::uint32_t b;
    std::memcpy(&b, &f, 4);
    return b;
  }
  std::uint64_t b;
  std::memcpy(&b, &v, 8);
  return b;
}

// A homing scenario written for the test (5 anchors, 2-D) with the given pair set.
fs::path write_scenario(const TempDir& dir, const std::string& pairs) {
  const fs::path path = dir / "pairs.yaml";
  write_file(
      path,
      "task: homing\nanchors: [[0, 0], [8, 1], [9, 7], [1, 6], [4, 3.5]]\ncontroller: {gain: -2, pairs: " +
          pairs + "}\nagents:\n  - {start: [1, 1], target: [4, 4]}\n");
  return path;
}

}  // namespace

TEST(ExportCli, FloatHeaderCompilesWithoutOneDoubleOperation) {
  TempDir dir("export");
  for (const char* name : {"homing.yaml", "formation.yaml", "firmware/room_8_anchors.yaml"}) {
    const auto r = run_dcoupling({"export", (source_dir() / "examples" / name).string(), "--precision",
                                  "float", "--out", (dir / "dc.h").string()});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::string header = read_file(dir / "dc.h");
    EXPECT_NE(header.find("typedef float dc_real;"), std::string::npos);
    EXPECT_EQ(header.find("double"), std::string::npos) << name;  // not even in a comment's code
    write_file(dir / "use.c",
               "#include \"dc.h\"\nfloat use(const float* d, const unsigned char* a, float* x) {\n"
               "  float u[DC_DIMENSION];\n  dc_estimate(d, x);\n  dc_command(x, 0, u);\n"
               "  return (float)dc_estimate_available(d, a, x) + u[0];\n}\n");
    // -Wdouble-promotion and -Wfloat-conversion catch any double constant or operation.
    for (const std::string compiler : {"cc -std=c99 -x c", "c++ -std=c++17 -x c++"}) {
      const std::string build =
          compiler + " -c -Wall -Wextra -pedantic -Wdouble-promotion -Wfloat-conversion -Werror -I" +
          dir.path().string() + " " + (dir / "use.c").string() + " -o " + (dir / "use.o").string() + " 2>" +
          (dir / "build.log").string();
      EXPECT_EQ(shell(build), 0) << name << "\n" << read_file(dir / "build.log");
    }
  }
}

TEST(ExportCli, HeaderArithmeticIsWhatTheToolEmulatesBitForBit) {
  // The accuracy the header states is computed by emulating its arithmetic; the compiled
  // header (no FMA contraction, as the emulation) must give exactly the emulated bits.
  TempDir dir("export");
  std::vector<fs::path> scenarios = {source_dir() / "examples" / "homing.yaml",
                                     source_dir() / "examples" / "homing_3d.yaml",
                                     source_dir() / "examples" / "formation.yaml",
                                     source_dir() / "examples" / "firmware" / "room_8_anchors.yaml"};
  TempDir scenario_dir("export");
  const fs::path reference_pairs = write_scenario(scenario_dir, "{reference: 2}");
  scenarios.push_back(reference_pairs);
  for (const auto& scenario : scenarios) {
    const dcoupling::scenario::Scenario s = dcoupling::scenario::load_scenario(scenario.string());
    const auto model = dcoupling::codegen::controller_export(s);
    for (const auto precision : {dcoupling::codegen::HeaderPrecision::single_precision,
                                 dcoupling::codegen::HeaderPrecision::double_precision}) {
      const bool single = precision == dcoupling::codegen::HeaderPrecision::single_precision;
      write_file(dir / "dc.h", dcoupling::codegen::c_header(model, "dc", precision));
      write_file(dir / "driver.c", kBitsDriver);
      const std::string build = "cc -std=c99 -O2 -ffp-contract=off -Wall -Wextra -Werror -I" +
                                dir.path().string() + " " + (dir / "driver.c").string() + " -o " +
                                (dir / "driver").string() + " 2>" + (dir / "build.log").string();
      ASSERT_EQ(shell(build), 0) << read_file(dir / "build.log");
      const auto n = model.anchors.rows(), p = model.anchors.cols();
      Rng rng(43, {static_cast<std::uint64_t>(p)});
      std::ostringstream input;
      std::vector<Eigen::VectorXd> ranges;
      std::vector<std::vector<unsigned char>> heard;
      for (int trial = 0; trial < 300; ++trial) {
        Eigen::VectorXd x(n), d(p);
        for (Eigen::Index r = 0; r < n; ++r) x[r] = rng.uniform(-15, 25);
        std::vector<unsigned char> h;
        for (Eigen::Index i = 0; i < p; ++i) {
          d[i] = (x - model.anchors.col(i)).norm() + (trial % 2 ? rng.uniform(-0.1, 0.1) : 0.0);
          h.push_back(rng.uniform01() < 0.75 ? 1 : 0);
          char text[40];
          std::snprintf(text, sizeof text, "%llx %d ", static_cast<unsigned long long>(bits_of(d[i], single)),
                        h.back());
          input << text;
        }
        input << "\n";
        ranges.push_back(d);
        heard.push_back(h);
      }
      write_file(dir / "input.txt", input.str());
      ASSERT_EQ(shell((dir / "driver").string() + " < " + (dir / "input.txt").string() + " > " +
                      (dir / "output.txt").string()),
                0);
      std::istringstream lines(read_file(dir / "output.txt"));
      std::size_t trial = 0;
      int accepted = 0;
      for (std::string line; std::getline(lines, line); ++trial) {
        ASSERT_LT(trial, ranges.size());
        std::string expected;
        char text[40];
        const Eigen::VectorXd x =
            dcoupling::codegen::emulate_header_estimate(model, precision, ranges[trial]);
        for (Eigen::Index r = 0; r < n; ++r) {
          std::snprintf(text, sizeof text, single ? "%08llx " : "%016llx ",
                        static_cast<unsigned long long>(bits_of(x[r], single)));
          expected += text;
        }
        Eigen::VectorXd y = Eigen::VectorXd::Constant(n, -7.0);
        const int code = dcoupling::codegen::emulate_header_estimate_available(
            model, precision, ranges[trial], heard[trial], y);
        accepted += code == 0;
        expected += std::to_string(code) + " ";
        for (Eigen::Index r = 0; r < n; ++r) {
          std::snprintf(text, sizeof text, single ? "%08llx " : "%016llx ",
                        static_cast<unsigned long long>(bits_of(y[r], single)));
          expected += text;
        }
        EXPECT_EQ(line, expected) << scenario.filename() << (single ? " float" : " double") << " trial "
                                  << trial;
      }
      EXPECT_EQ(trial, ranges.size());
      EXPECT_GT(accepted, 30) << scenario.filename();
    }
  }
}

TEST(ExportCli, FloatHeaderStatesItsAccuracyAndKeepsIt) {
  const fs::path scenario = source_dir() / "examples" / "firmware" / "room_8_anchors.yaml";
  const dcoupling::scenario::Scenario s = dcoupling::scenario::load_scenario(scenario.string());
  const auto model = dcoupling::codegen::controller_export(s);
  const auto single = dcoupling::codegen::HeaderPrecision::single_precision;
  dcoupling::codegen::HeaderAccuracy accuracy;
  const std::string header = dcoupling::codegen::c_header(model, "dc", single, &accuracy);
  // Stated in the comment and as macros; under a millimetre for this room (float).
  EXPECT_NE(header.find("cond(A^T A) = "), std::string::npos);
  EXPECT_NE(header.find("101 x 101 grid over twice the anchors' bounding box [-5, 15] x [-3, 9]"),
            std::string::npos)
      << header.substr(0, 2500);
  EXPECT_GT(accuracy.estimate_error, 0.0);
  EXPECT_LT(accuracy.estimate_bound, 1e-3);
  EXPECT_LT(accuracy.available_bound, 1e-3);
  EXPECT_GE(accuracy.estimate_bound, 2 * accuracy.estimate_error);
  EXPECT_TRUE(accuracy.every_subset);
  // 2^8 subsets, 219 of them with >= 3 anchors; three anchors on one wall are refused (4 walls).
  EXPECT_EQ(accuracy.subsets_checked + accuracy.subsets_refused, 219);
  EXPECT_EQ(accuracy.subsets_refused, 4);
  // Independent draws inside the grid's box (not grid points): within the stated bound.
  Rng rng(44);
  double worst = 0.0;
  for (int trial = 0; trial < 20000; ++trial) {
    Eigen::Vector2d x(rng.uniform(-5, 15), rng.uniform(-3, 9));
    Eigen::VectorXd d(model.anchors.cols());
    for (Eigen::Index i = 0; i < d.size(); ++i) d[i] = (x - model.anchors.col(i)).norm();
    worst = std::max(worst, (dcoupling::codegen::emulate_header_estimate(model, single, d) - x).norm());
  }
  EXPECT_LE(worst, accuracy.estimate_bound);
  // The double header's figure is at rounding level.
  dcoupling::codegen::HeaderAccuracy in_double;
  (void)dcoupling::codegen::c_header(model, "dc", dcoupling::codegen::HeaderPrecision::double_precision,
                                     &in_double);
  EXPECT_LT(in_double.estimate_bound, 1e-12);
  EXPECT_LT(in_double.estimate_bound, accuracy.estimate_bound * 1e-6);
}

TEST(ExportCli, CentredFormKeepsFloatAccurateFarFromTheOrigin) {
  // A room 1 km from the origin. On the device, the subset estimate needs g_i = d_i^2 - |a_i|^2;
  // in float |a_i|^2 ~ 2e6 carries errors of ~0.1 m^2 that do not cancel. The header works
  // with a_i - centroid instead, and stays under a millimetre.
  TempDir dir("export");
  const fs::path scenario = dir / "far.yaml";
  write_file(scenario,
             "task: homing\nanchors: [[1000, 1000], [1010, 1000], [1010, 1006], [1000, 1006]]\n"
             "controller: {gain: -1}\nagents:\n  - {start: [1001, 1001], target: [1005, 1003]}\n");
  const auto model =
      dcoupling::codegen::controller_export(dcoupling::scenario::load_scenario(scenario.string()));
  const auto acc =
      dcoupling::codegen::header_accuracy(model, dcoupling::codegen::HeaderPrecision::single_precision);
  EXPECT_LT(acc.estimate_bound, 1e-3);
  EXPECT_LT(acc.available_bound, 1e-3);
  // The oracle of the alternative: x = -1/2 S^-1 sum (a_i - mean)(d_i^2 - |a_i|^2), all in float.
  double naive_worst = 0.0;
  for (const Eigen::Vector2d& x : {Eigen::Vector2d(995, 997), Eigen::Vector2d(1003.3, 1002.1)}) {
    float mean[2] = {0, 0}, S[2][2] = {{0, 0}, {0, 0}}, y[2] = {0, 0};
    for (Eigen::Index i = 0; i < 4; ++i)
      for (int r = 0; r < 2; ++r) mean[r] += static_cast<float>(model.anchors(r, i)) / 4.0f;
    for (Eigen::Index i = 0; i < 4; ++i) {
      const float a0 = static_cast<float>(model.anchors(0, i)), a1 = static_cast<float>(model.anchors(1, i));
      const float d = static_cast<float>((x - model.anchors.col(i)).norm());
      const float g = d * d - (a0 * a0 + a1 * a1);
      const float e[2] = {a0 - mean[0], a1 - mean[1]};
      for (int r = 0; r < 2; ++r) {
        y[r] += e[r] * g;
        for (int c = 0; c < 2; ++c) S[r][c] += e[r] * e[c];
      }
    }
    const float det = S[0][0] * S[1][1] - S[0][1] * S[1][0];
    const float x0 = -0.5f * (S[1][1] * y[0] - S[0][1] * y[1]) / det;
    const float x1 = -0.5f * (S[0][0] * y[1] - S[1][0] * y[0]) / det;
    naive_worst = std::max(naive_worst, std::hypot(x0 - x[0], x1 - x[1]));
  }
  EXPECT_GT(naive_worst, 10 * acc.available_bound)
      << "naive " << naive_worst << ", header " << acc.available_error;
}

TEST(ExportCli, RefusesWhatTheHeaderCannotExpressNamingTheKey) {
  // Keys another part of the tool may add (sampled-data control, saturation): the export
  // must refuse them, located, rather than write a controller that differs from the simulation.
  for (const auto& [text, key] : std::vector<std::pair<std::string, std::string>>{
           {"control: {period: 0.05, jitter: 0.01}\n", "control.jitter"},
           {"noise: {model: none, dropout: 0.1}\n", "noise.dropout"},
           {"controller: {gain: -1, saturation: 2}\n", "controller.saturation"},
           {"agents:\n  - {target: [0, 0], speed: 1}\n", "agents[0].speed"}}) {
    const auto root = dcoupling::scenario::load_yaml_text("task: homing\n" + text, "s.yaml");
    try {
      dcoupling::codegen::check_exportable_keys(root);
      ADD_FAILURE() << "accepted " << text;
    } catch (const dcoupling::io::InputError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find("s.yaml:"), std::string::npos) << what;
      EXPECT_NE(what.find(key + ": the exported header does not express this key"), std::string::npos)
          << what;
    }
  }
  const auto fine = dcoupling::scenario::load_yaml_text(
      "task: homing\nanchors: [[0, 0], [1, 0], [0, 1]]\nanchor_error: {rotation: 10}\ncontroller: {gain: -1, "
      "pairs: all}\n"
      "agents:\n  - {start: [1, 1], target: [0, 0], heading: 90}\nnoise: {model: none}\nseed: 3\nsimulation: "
      "{dt: 0.1}\n"
      "agent_model: {dynamics: unicycle, offset: 0.1}\n",
      "s.yaml");
  EXPECT_NO_THROW(dcoupling::codegen::check_exportable_keys(fine));
  // A precision the header does not have: a usage error, exit 2, nothing written.
  TempDir dir("export");
  const auto r = run_dcoupling({"export", (source_dir() / "examples" / "homing.yaml").string(), "--precision",
                                "half", "--out", (dir / "dc.h").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find("--precision"), std::string::npos) << r.err;
  EXPECT_TRUE(list_files(dir.path()).empty());
}

// control.period / control.delay: the header's sampled-data step returns the command of the
// ranges passed `delay` calls earlier (zeros before), the library's u = C (x - x_eq) of them.
TEST(ExportCli, SampledHeaderDelaysTheCommandByWholeCalls) {
  TempDir dir("export");
  const fs::path scenario = dir / "sampled.yaml";
  write_file(scenario,
             "task: homing\nanchors: [[0, 0], [10, 0], [0, 10], [7, 8]]\ncontroller: {gain: -2}\n"
             "agents: [{start: [1, 2], target: [3, -1]}]\nsimulation: {dt: 0.01}\ncontrol: {period: 0.05, "
             "delay: 2}\n");
  const char* driver = R"(#include <stdio.h>
#include "dc.h"
int main(void) {
  int i;
  double ranges[DC_ANCHORS], u[DC_DIMENSION];
  dc_sampled_state state;
  dc_sampled_init(&state);
  printf("%.17g %d\n", DC_CONTROL_PERIOD, DC_CONTROL_DELAY);
  for (;;) {
    for (i = 0; i < DC_ANCHORS; ++i)
      if (scanf("%lf", &ranges[i]) != 1) return 0;
    dc_sampled_step(&state, ranges, 0, u);
    for (i = 0; i < DC_DIMENSION; ++i) printf("%.17g ", u[i]);
    printf("\n");
  }
}
)";
  const auto r = run_dcoupling({"export", scenario.string(), "--out", (dir / "dc.h").string()});
  ASSERT_EQ(r.exit_code, 0) << r.err;
  write_file(dir / "driver.c", driver);
  const dcoupling::scenario::Scenario s = dcoupling::scenario::load_scenario(scenario.string());
  const Eigen::MatrixXd& anchors = s.homing().believed_anchors;
  std::vector<Eigen::Vector2d> positions;
  std::ostringstream input;
  input.precision(17);
  for (int k = 0; k < 6; ++k) {
    positions.emplace_back(1.0 + k, 2.0 - 0.5 * k);
    for (Eigen::Index i = 0; i < anchors.cols(); ++i)
      input << (positions.back() - anchors.col(i)).norm() << " ";
    input << "\n";
  }
  write_file(dir / "input.txt", input.str());
  const std::string build = "cc -std=c99 -Wall -Wextra -pedantic -Werror -I" + dir.path().string() + " " +
                            (dir / "driver.c").string() + " -o " + (dir / "driver").string() + " 2>" +
                            (dir / "build.log").string();
  ASSERT_EQ(shell(build), 0) << read_file(dir / "build.log");
  ASSERT_EQ(shell((dir / "driver").string() + " < " + (dir / "input.txt").string() + " > " +
                  (dir / "output.txt").string()),
            0);
  std::istringstream lines(read_file(dir / "output.txt"));
  std::string line;
  ASSERT_TRUE(std::getline(lines, line));
  EXPECT_EQ(numbers(line), (std::vector<double>{0.05, 2.0}));
  for (int k = 0; k < 6; ++k) {
    ASSERT_TRUE(std::getline(lines, line)) << k;
    const auto v = numbers(line);
    ASSERT_EQ(v.size(), 2u);
    const Eigen::Vector2d got(v[0], v[1]);
    const Eigen::Vector2d expected =
        k < 2 ? Eigen::Vector2d::Zero()
              : Eigen::Vector2d(s.homing().gain *
                                (positions[static_cast<std::size_t>(k - 2)] - s.homing().targets.col(0)));
    EXPECT_LT((got - expected).norm(), 1e-9) << "call " << k;
  }
  EXPECT_NE(read_file(dir / "dc.h").find("zero-order hold"), std::string::npos);
}

TEST(ExportCli, DoubleIsTheDefaultAndStatesItsAccuracyOnStandardError) {
  const std::string scenario = (source_dir() / "examples" / "homing.yaml").string();
  const auto plain = run_dcoupling({"export", scenario});
  const auto explicit_double = run_dcoupling({"export", scenario, "--precision", "double"});
  ASSERT_EQ(plain.exit_code, 0) << plain.err;
  EXPECT_EQ(plain.out, explicit_double.out);
  EXPECT_NE(plain.out.find("typedef double dc_real;"), std::string::npos);
  EXPECT_NE(plain.out.find("static inline int dc_estimate_available(const dc_real ranges[DC_ANCHORS]"),
            std::string::npos);
  EXPECT_NE(plain.err.find("accuracy (double"), std::string::npos) << plain.err;
  const auto single = run_dcoupling({"export", scenario, "--precision", "float"});
  ASSERT_EQ(single.exit_code, 0) << single.err;
  EXPECT_NE(single.out.find("typedef float dc_real;"), std::string::npos);
  EXPECT_EQ(single.err.find("warning"), std::string::npos) << single.err;
}

// agent_model: the header's body step (single integrator with max_speed: the saturated
// velocity; double integrator: a = u - D v; unicycle: speed and turn rate from u and the
// heading), compiled as C and run, against the library's AgentModel::derivative.
TEST(ExportCli, AgentModelBodyStepMatchesTheSimulatedDerivative) {
  const std::string head =
      "task: homing\nanchors: [[-5, -5], [5, -5], [0, 5]]\ncontroller: {gain: -1}\nagents: [{start: [3, "
      "4]}]\n"
      "simulation: {dt: 0.01, duration: 1}\n";
  const char* driver = R"(#include <math.h>
#include <stdio.h>
#include "dc.h"
int main(void) {
  double u[2], in[2], out[2];
  while (scanf("%lf %lf %lf %lf", &u[0], &u[1], &in[0], &in[1]) == 4) {
#if defined(BODY_SINGLE)
    dc_velocity(u, out);
#elif defined(BODY_DOUBLE)
    dc_acceleration(u, in, out);
#else
    dc_wheel_command(u, cos(in[0]), sin(in[0]), &out[0], &out[1]);
#endif
    printf("%.17g %.17g\n", out[0], out[1]);
  }
  return 0;
}
)";
  struct Body {
    const char* name;
    std::string model;
    const char* define;
  };
  for (const Body& body :
       {Body{"single", "agent_model: {dynamics: single-integrator, max_speed: 1.5}\n", "BODY_SINGLE"},
        Body{"double", "agent_model: {dynamics: double-integrator, damping: [[3, 0.5], [-0.25, 2]]}\n",
             "BODY_DOUBLE"},
        Body{"unicycle",
             "agent_model: {dynamics: unicycle, offset: 0.2, max_speed: 1.5, "
             "max_turn_rate: 3}\n",
             "BODY_UNICYCLE"}}) {
    SCOPED_TRACE(body.name);
    TempDir dir("export-body");
    write_file(dir / "s.yaml", head + body.model);
    const auto exported =
        run_dcoupling({"export", (dir / "s.yaml").string(), "--out", (dir / "dc.h").string()});
    ASSERT_EQ(exported.exit_code, 0) << exported.err;
    const dcoupling::AgentModel model =
        dcoupling::scenario::load_scenario((dir / "s.yaml").string()).homing().model;
    // Commands from inside to well past the limits; velocities / headings all round.
    Rng rng(43, {});
    std::ostringstream input;
    input.precision(17);
    std::vector<std::array<double, 4>> cases;
    for (int k = 0; k < 40; ++k) {
      const double scale = k < 20 ? 1.0 : 10.0;
      cases.push_back({rng.uniform(-scale, scale), rng.uniform(-scale, scale), rng.uniform(-3.2, 3.2),
                       rng.uniform(-2, 2)});
      input << cases.back()[0] << " " << cases.back()[1] << " " << cases.back()[2] << " " << cases.back()[3]
            << "\n";
    }
    write_file(dir / "driver.c", driver);
    write_file(dir / "input.txt", input.str());
    const std::string build = std::string("cc -std=c99 -Wall -Wextra -pedantic -Werror -D") + body.define +
                              " -I" + dir.path().string() + " " + (dir / "driver.c").string() + " -o " +
                              (dir / "driver").string() + " -lm 2>" + (dir / "build.log").string();
    ASSERT_EQ(shell(build), 0) << build << "\n" << read_file(dir / "build.log");
    ASSERT_EQ(shell((dir / "driver").string() + " < " + (dir / "input.txt").string() + " > " +
                    (dir / "output.txt").string()),
              0);
    std::istringstream lines(read_file(dir / "output.txt"));
    std::size_t checked = 0;
    int limited = 0;
    for (std::string line; std::getline(lines, line); ++checked) {
      const auto v = numbers(line);
      ASSERT_EQ(v.size(), 2u) << line;
      const auto& c = cases.at(checked);
      Eigen::VectorXd u(2);  // dynamic: the derivative is instantiated for n = 2 and 3
      u << c[0], c[1];
      Eigen::VectorXd state(model.state_size(2)), dx(model.state_size(2));
      Eigen::Vector2d expected;
      if (std::string(body.name) == "single") {
        state << 0, 0;
        model.derivative(state, u, dx);
        expected = dx;
        limited += u.norm() > model.max_speed();
      } else if (std::string(body.name) == "double") {
        state << 0, 0, c[2], c[3];
        model.derivative(state, u, dx);
        expected = dx.tail(2);
      } else {
        state << 0, 0, c[2];
        model.derivative(state, u, dx);
        // The derivative is (s cos t, s sin t, w): recover s from it.
        expected << dx.head(2).dot(Eigen::Vector2d(std::cos(c[2]), std::sin(c[2]))), dx[2];
        limited += std::abs(expected[0]) == model.max_speed() ||
                   std::abs(expected[1]) == std::get<dcoupling::UnicycleBody>(model.body).max_turn_rate;
      }
      EXPECT_LT((Eigen::Vector2d(v[0], v[1]) - expected).norm(), 1e-12 * std::max(1.0, expected.norm()))
          << line << " vs " << expected.transpose();
    }
    EXPECT_EQ(checked, cases.size());
    if (std::string(body.name) != "double") EXPECT_GT(limited, 5) << "the limits must bind in some cases";
  }
}

// safety: the header gains <prefix>_safety_filter (src/codegen/barrier_filter.h, the same text the
// unit tests compile against the simulator); it compiles as strict C99 and C++ in both
// precisions, filters a head-on pair as the barrier says, and sidestep (timers the header does
// not keep) is refused, located.
TEST(ExportCli, SafetyBlockExportsTheBarrierFilterAndRefusesTheSidestep) {
  TempDir dir("export_safety");
  const std::string scenario =
      "task: homing\nanchors: [[-6, -6], [6, -6], [6, 6], [-6, 6]]\ncontroller: {gain: -1}\n"
      "agents:\n  - {start: [1, 0], target: [-1, 0]}\n  - {start: [-1, 0], target: [1, 0]}\n"
      "simulation: {dt: 0.02, duration: 1}\n"
      "safety: {radius: 0.2, gamma: 5, margin: 0.05, neighbours: 1}\n";
  write_file(dir / "s.yaml", scenario);
  for (const std::string precision : {"double", "float"}) {
    const auto r = run_dcoupling(
        {"export", (dir / "s.yaml").string(), "--precision", precision, "--out", (dir / "dc.h").string()});
    ASSERT_EQ(r.exit_code, 0) << r.err;
    const std::string header = read_file(dir / "dc.h");
    EXPECT_NE(header.find("#define DC_SAFETY_RADIUS 0.2"), std::string::npos);
    EXPECT_NE(header.find("static inline int dc_safety_filter("), std::string::npos);
    EXPECT_EQ(header.find("dck_"), std::string::npos) << "kernel tokens left unrenamed";
    // Agent 0 at (0.5, 0) heading left at 1 m/s into agent 1 at (-0.5, 0): D = 2 (0.2 + 0.05) = 0.5,
    // h = 1 - 0.25 = 0.75, row 2 u_x... -2 e^T u = -2 u_x <= 2.5 h: u_x >= -0.9375.
    write_file(
        dir / "driver.c",
        "#include <stdio.h>\n#include \"dc.h\"\nint main(void) {\n"
        "  dc_real own[2] = {0.5, 0}, known[4] = {0.5, 0, -0.5, 0}, ranges[2] = {0, 1}, u[2] = {-1, 0.25};\n"
        "  const unsigned char heard[2] = {0, 1};\n"
        "  int code = dc_safety_filter(own, known, heard, ranges, 0, u);\n"
        "  printf(\"%d %.9g %.9g\\n\", code, (double)u[0], (double)u[1]);\n  return 0;\n}\n");
    for (const std::string compiler : {"cc -std=c99 -x c", "c++ -std=c++17 -x c++"}) {
      const std::string build = compiler + " -Wall -Wextra -pedantic -Werror -I" + dir.path().string() + " " +
                                (dir / "driver.c").string() + " -lm -o " + (dir / "driver").string() + " 2>" +
                                (dir / "build.log").string();
      ASSERT_EQ(shell(build), 0) << build << "\n" << read_file(dir / "build.log");
      ASSERT_EQ(shell((dir / "driver").string() + " > " + (dir / "out.txt").string()), 0);
      const auto v = numbers(read_file(dir / "out.txt"));
      ASSERT_EQ(v.size(), 3u);
      EXPECT_EQ(v[0], 1);
      EXPECT_NEAR(v[1], -0.9375, precision == "float" ? 1e-6 : 1e-12) << compiler << " " << precision;
      EXPECT_NEAR(v[2], 0.25, precision == "float" ? 1e-6 : 1e-12);
    }
  }
  // Without safety: no filter in the header.
  const auto plain = run_dcoupling({"export", (source_dir() / "examples" / "homing.yaml").string()});
  ASSERT_EQ(plain.exit_code, 0);
  EXPECT_EQ(plain.out.find("safety_filter"), std::string::npos);
  // sidestep: true is refused at its key, nothing written.
  write_file(dir / "side.yaml", scenario.substr(0, scenario.size() - 2) + ", deadlock: {sidestep: true}}\n");
  const auto r = run_dcoupling({"export", (dir / "side.yaml").string(), "--out", (dir / "side.h").string()});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("side.yaml:"), std::string::npos) << r.err;
  EXPECT_NE(r.err.find("safety.deadlock.sidestep: the exported header does not express this key"),
            std::string::npos)
      << r.err;
  EXPECT_FALSE(fs::exists(dir / "side.h"));
}
