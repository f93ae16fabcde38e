// Messages a new user meets, through the real binary: each says what was expected
// and what came, in words, without echoing binary bytes, 309-digit numbers or garbled text.
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <random>

#include "cli_harness.hpp"

using namespace dcoupling::testing;
namespace fs = std::filesystem;
using nlohmann::json;

namespace {

const char* kHoming = R"(task: homing
anchors: [[-5, -5], [5, -5], [0, 5]]
controller: {gain: -5}
agents:
  - {start: [3, 4], target: [0, 0]}
simulation: {dt: 0.01, duration: 1}
)";

// Every byte printable ASCII or a newline: nothing from a binary file reaches the terminal.
bool printable(const std::string& text) {
  for (const char c : text)
    if (!(c == '\n' || (c >= 0x20 && c < 0x7f))) return false;
  return true;
}

}  // namespace

TEST(MessagesCli, LocateWithOneAnchorSaysHowManyAreNeeded) {
  TempDir dir("one-anchor");
  write_file(dir / "anchors.csv", "anchor_id,x,y\n0,0,0\n");
  write_file(dir / "ranges.csv", "t,anchor_id,range\n0,0,1.5\n");
  const auto r = run_dcoupling(
      {"locate", "--anchors", (dir / "anchors.csv").string(), "--ranges", (dir / "ranges.csv").string()});
  EXPECT_EQ(r.exit_code, 2) << r.err;
  EXPECT_NE(r.err.find("got only 1 anchor (locating in 2-D needs at least n + 1 = 3 anchors that are not "
                       "affinely dependent)"),
            std::string::npos)
      << r.err;
  EXPECT_EQ(r.err.find("anchor cannot locate"), std::string::npos) << r.err;
}

TEST(MessagesCli, ACheckpointOfRandomBytesIsNamedNotEchoed) {
  TempDir dir("ckpt-bytes");
  write_file(dir / "h.yaml", kHoming);
  std::mt19937 rng(27);
  std::string bytes(2000, '\0');
  for (char& c : bytes) c = static_cast<char>(rng() & 0xff);
  bytes[0] = '\x9c';
  write_file(dir / "c.ckpt", bytes);
  const auto r = run_dcoupling({"sweep", (dir / "h.yaml").string(), "--rotations", "0:90:90", "--trials", "1",
                                "--checkpoint", (dir / "c.ckpt").string(), "--out", (dir / "out").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_TRUE(printable(r.err)) << r.err;
  EXPECT_LT(r.err.size(), 300u) << r.err;
  EXPECT_NE(r.err.find("c.ckpt:1:1: checkpoint: expected a dcoupling sweep checkpoint"), std::string::npos)
      << r.err;
  EXPECT_NE(r.err.find("got bytes that are not text, starting '\\x9c"), std::string::npos) << r.err;
  EXPECT_EQ(read_file(dir / "c.ckpt"), bytes);
}

TEST(MessagesCli, NumberOptionsSayTheRangeInWords) {
  TempDir dir("ranges");
  write_file(dir / "h.yaml", kHoming);
  const std::string anchors = (source_dir() / "data/uwb-planar/anchors.csv").string();
  struct Case {
    std::vector<std::string> args;
    std::string expected;
  };
  const std::vector<Case> cases = {
      // locate's numbers: LocateRequest::validate()'s messages (Python's too).
      {{"locate", "--anchors", anchors, "--range-sigma", "0"},
       "--range-sigma: expected a finite number > 0 (metres), got 0"},
      {{"locate", "--anchors", anchors, "--range-sigma", "nan"},
       "--range-sigma: expected a finite number > 0 (metres), got nan"},
      {{"locate", "--anchors", anchors, "--gate", "-1"},
       "--gate: expected a finite number >= 0 (standard deviations), got -1"},
      {{"locate", "--anchors", anchors, "--process-noise", "inf"},
       "expected a finite number >= 0 (m^2/s^3), got inf"},
      {{"locate", "--anchors", anchors, "--min-flatness", "1"}, "expected a number in [0, 0.999], got 1"},
      {{"locate", "--anchors", anchors, "--inject-nlos", "1.5"}, "expected a fraction in [0, 1], got 1.5"},
      {{"survey", "--loss-scale", "0"}, "--loss-scale: expected a number > 0, got 0"},
      {{"sweep", (dir / "h.yaml").string(), "--trials", "0"},
       "expected a whole number from 1 to 10000000, got 0"},
      {{"sweep", (dir / "h.yaml").string(), "--trials", "1.5"},
       "expected a whole number from 1 to 10000000, got 1.5"},
      {{"sweep", (dir / "h.yaml").string(), "--threads", "5000"},
       "expected a whole number from 0 to 4096, got 5000"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.args[0] + " " + c.args[c.args.size() - 2] + " " + c.args.back());
    const auto r = run_dcoupling(c.args);
    EXPECT_EQ(r.exit_code, 2);
    EXPECT_NE(r.err.find(c.expected), std::string::npos) << r.err;
    EXPECT_EQ(r.err.find("0.000000"), std::string::npos) << r.err;  // no %f bounds (DBL_MIN, DBL_MAX)
    EXPECT_EQ(r.err.find("179769"), std::string::npos) << r.err;
    EXPECT_LT(r.err.size(), 200u) << r.err;
  }
  // An end that is allowed is taken.
  const auto edge = run_dcoupling({"locate", "--anchors", anchors, "--ranges",
                                   (source_dir() / "data/uwb-planar/static_0814_ranges.csv").string(),
                                   "--height", "0.964", "--min-flatness", "0", "--gate", "0"});
  EXPECT_EQ(edge.exit_code, 0) << edge.err;
}

TEST(MessagesCli, CheckJsonIsOneDocumentOnBothStreams) {
  TempDir dir("check-json-only");
  write_file(dir / "bad.yaml", "task: homing\nanchors: 3\n");
  const auto bad = run_dcoupling({"check", "--json", (dir / "bad.yaml").string()});
  EXPECT_EQ(bad.exit_code, 2);
  EXPECT_EQ(bad.err, "");  // so `2>&1` is still JSON
  EXPECT_EQ(json::parse(bad.out)["error"]["key"], "anchors");
  // An option error is a JSON document too, naming the scenario given.
  const auto bogus = run_dcoupling({"check", (dir / "bad.yaml").string(), "--json", "--bogus"});
  EXPECT_EQ(bogus.exit_code, 2);
  EXPECT_EQ(bogus.err, "");
  const json j = json::parse(bogus.out);
  EXPECT_EQ(j["error"]["file"], (dir / "bad.yaml").string());
  EXPECT_NE(j["error"]["message"].get<std::string>().find("--bogus"), std::string::npos) << bogus.out;
  const auto missing = run_dcoupling({"check", "--json"});
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_TRUE(json::parse(missing.out)["error"]["file"].is_null()) << missing.out;
  // Without --json, option errors stay CLI11's text on stderr.
  const auto plain = run_dcoupling({"check", (dir / "bad.yaml").string(), "--bogus"});
  EXPECT_EQ(plain.exit_code, 2);
  EXPECT_EQ(plain.out, "");
  EXPECT_NE(plain.err.find("--bogus"), std::string::npos);
}

TEST(MessagesCli, MaxStepsTakesTheDocumentedDefaultAndTooManyStepsNamesIt) {
  TempDir dir("max-steps");
  std::string text = kHoming;
  text.replace(text.find("simulation: {dt: 0.01, duration: 1}"), std::string::npos,
               "simulation: {dt: 0.01, duration: 1, max_steps: 1e8, record_every: 1.0e1}\n");
  write_file(dir / "ok.yaml", text);
  const auto ok = run_dcoupling({"check", "--json", (dir / "ok.yaml").string()});
  EXPECT_EQ(ok.exit_code, 0) << ok.out;
  text.replace(text.find("max_steps: 1e8"), 14, "max_steps: 50");
  write_file(dir / "few.yaml", text);
  const auto few = run_dcoupling({"check", (dir / "few.yaml").string()});
  EXPECT_EQ(few.exit_code, 2);
  EXPECT_NE(few.err.find("simulation.duration: expected at most simulation.max_steps = 50 steps of dt (raise "
                         "max_steps to allow more), got 100 steps"),
            std::string::npos)
      << few.err;
  text.replace(text.find("max_steps: 50"), 13, "max_steps: 1.5");
  write_file(dir / "frac.yaml", text);
  const auto frac = run_dcoupling({"check", (dir / "frac.yaml").string()});
  EXPECT_EQ(frac.exit_code, 2);
  EXPECT_NE(frac.err.find("simulation.max_steps: expected a whole number"), std::string::npos) << frac.err;
}

TEST(MessagesCli, ASecondYamlDocumentIsRefusedWhereItStarts) {
  TempDir dir("two-docs");
  write_file(dir / "two.yaml", std::string(kHoming) + "---\n" + kHoming);
  const auto r = run_dcoupling({"check", (dir / "two.yaml").string()});
  EXPECT_EQ(r.exit_code, 2);
  EXPECT_NE(r.err.find((dir / "two.yaml").string() + ":7:1: expected one YAML document, got a second one"),
            std::string::npos)
      << r.err;
  // A leading `---` (the first document's start) and a comment are fine.
  write_file(dir / "one.yaml", "# a scenario\n---\n" + std::string(kHoming));
  EXPECT_EQ(run_dcoupling({"check", (dir / "one.yaml").string()}).exit_code, 0);
  const auto piped =
      run_dcoupling({"run", "-", "--out", (dir / "out").string()}, std::string(kHoming) + "---\n");
  EXPECT_EQ(piped.exit_code, 2);
  EXPECT_NE(piped.err.find("<stdin>:7:1:"), std::string::npos) << piped.err;
  EXPECT_FALSE(fs::exists(dir / "out"));
}

TEST(MessagesCli, CheckFromStandardInputSaysStdin) {
  const auto r = run_dcoupling({"check", "-"}, kHoming);
  EXPECT_EQ(r.exit_code, 0) << r.err;
  EXPECT_EQ(r.out.rfind("<stdin>: valid homing scenario", 0), 0u) << r.out;
  const auto f = run_dcoupling({"check", "-"}, read_file(source_dir() / "examples/formation.yaml"));
  EXPECT_EQ(f.out.rfind("<stdin>: valid formation scenario", 0), 0u) << f.out;
}
