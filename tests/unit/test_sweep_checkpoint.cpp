// Sweep checkpoints: what is appended is read back; a torn last line (a kill mid-write) is
// dropped; another sweep's checkpoint, or a file that is no checkpoint, is refused.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>

#include "dcoupling/io/input_error.hpp"
#include "dcoupling/io/sweep_checkpoint.hpp"

using namespace dcoupling;
namespace fs = std::filesystem;

namespace {

struct Scratch {
  fs::path dir =
      fs::temp_directory_path() / ("dcoupling-ckpt-" + std::to_string(::getpid()) + "-" +
                                   ::testing::UnitTest::GetInstance()->current_test_info()->name());
  Scratch() {
    fs::remove_all(dir);
    fs::create_directories(dir);
  }
  ~Scratch() { fs::remove_all(dir); }
};

std::string slurp(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}
void spit(const fs::path& p, const std::string& text) { std::ofstream(p, std::ios::binary) << text; }

SweepCell cell(int converged, int diverged, int undecided) {
  SweepCell c;
  c.trials = converged + diverged + undecided;
  c.converged = converged, c.diverged = diverged, c.undecided = undecided;
  return c;
}

io::SweepIdentity identity() {
  io::SweepIdentity id;
  id.scenario_bytes = "task: homing\n";
  id.seed = 5;
  id.trials = 4;
  id.rotations = true;
  id.rotation_values = {0, 90, 180};
  id.version = "0.1.0";
  return id;
}

std::string error_of(const fs::path& path, const std::string& fingerprint, std::size_t cells = 3) {
  try {
    io::SweepCheckpoint c(path, fingerprint, cells, 4);
  } catch (const io::InputError& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST(SweepCheckpoint, FingerprintChangesWithEveryIngredient) {
  const std::string base = io::sweep_fingerprint(identity());
  EXPECT_EQ(base.size(), 16u);
  EXPECT_EQ(base, io::sweep_fingerprint(identity()));
  auto changed = [&](auto edit) {
    io::SweepIdentity id = identity();
    edit(id);
    return io::sweep_fingerprint(id);
  };
  EXPECT_NE(base, changed([](auto& id) { id.scenario_bytes += " "; }));
  EXPECT_NE(base, changed([](auto& id) { id.seed = 6; }));
  EXPECT_NE(base, changed([](auto& id) { id.trials = 5; }));
  EXPECT_NE(base, changed([](auto& id) { id.rotation_values[1] = std::nextafter(90.0, 91.0); }));
  EXPECT_NE(base, changed([](auto& id) { id.perturbations = true; }));
  EXPECT_NE(base, changed([](auto& id) { id.version = "0.2.0"; }));
  // --vary keys: their presence, path and values (and no keys leaves the fingerprint alone).
  const std::string keyed = changed([](auto& id) { id.keys = {{"noise.magnitude", {0.0, 0.1}}}; });
  EXPECT_NE(base, keyed);
  EXPECT_NE(keyed, changed([](auto& id) { id.keys = {{"noise.magnitudf", {0.0, 0.1}}}; }));
  EXPECT_NE(keyed, changed([](auto& id) {
              id.keys = {{"noise.magnitude", {0.0, std::nextafter(0.1, 1.0)}}};
            }));
  EXPECT_NE(changed([](auto& id) {
              id.keys = {{"a", {1.0}}, {"b", {2.0}}};
            }),
            changed([](auto& id) {
              id.keys = {{"b", {2.0}}, {"a", {1.0}}};
            }));
  EXPECT_EQ(base, changed([](auto& id) { id.keys.clear(); }));
  EXPECT_NE(base, changed([](auto& id) {  // values moved from one axis to the other
              id.perturbation_values = id.rotation_values;
              id.rotation_values.clear();
            }));
}

TEST(SweepCheckpoint, AppendedPointsAreReadBackAndATornLastLineIsDropped) {
  Scratch s;
  const fs::path file = s.dir / "c.ckpt";
  const std::string fp = io::sweep_fingerprint(identity());
  {
    io::SweepCheckpoint c(file, fp, 3, 4);
    EXPECT_EQ(c.done_count(), 0u);
    c.append(2, cell(1, 2, 1));
    c.append(0, cell(4, 0, 0));
  }
  spit(file, slurp(file) + "cell 1 3");  // killed mid-write
  {
    io::SweepCheckpoint c(file, fp, 3, 4);
    EXPECT_EQ(c.done(), (std::vector<bool>{true, false, true}));
    std::vector<SweepCell> cells(3);
    c.fill(cells);
    EXPECT_EQ(cells[2].converged, 1);
    EXPECT_EQ(cells[2].diverged, 2);
    EXPECT_EQ(cells[2].undecided, 1);
    EXPECT_EQ(cells[0].converged, 4);
    EXPECT_EQ(cells[1].trials, 0);
    EXPECT_EQ(slurp(file).find("cell 1 3"), std::string::npos);  // torn line cut off before appending
    c.append(1, cell(0, 0, 4));
  }
  const std::string text = slurp(file);
  EXPECT_EQ(text.substr(text.size() - 26), "cell 0 4 0 0\ncell 1 0 0 4\n") << text;
  io::SweepCheckpoint again(file, fp, 3, 4);
  EXPECT_EQ(again.done_count(), 3u);
}

TEST(SweepCheckpoint, AnotherSweepsCheckpointIsRefusedWithTheLocation) {
  Scratch s;
  const fs::path file = s.dir / "c.ckpt";
  { io::SweepCheckpoint c(file, io::sweep_fingerprint(identity()), 3, 4); }
  io::SweepIdentity other = identity();
  other.seed = 6;
  const std::string e = error_of(file, io::sweep_fingerprint(other));
  EXPECT_EQ(e.rfind(file.string() + ":3:13: fingerprint: expected " + io::sweep_fingerprint(other), 0), 0u)
      << e;
  EXPECT_NE(e.find("got " + io::sweep_fingerprint(identity())), std::string::npos) << e;
  // Same fingerprint but another grid size: refused on the cells line.
  EXPECT_NE(error_of(file, io::sweep_fingerprint(identity()), 4).find(":4:1: checkpoint: expected 'cells 4'"),
            std::string::npos);
}

TEST(SweepCheckpoint, MalformedFilesAreRefusedAndLeftAlone) {
  Scratch s;
  const std::string fp = io::sweep_fingerprint(identity());
  const fs::path csv = s.dir / "roa.csv";
  spit(csv, "rotation_deg,trials\n0,4\n");
  EXPECT_NE(
      error_of(csv, fp).find(
          "roa.csv:1:1: checkpoint: expected a dcoupling sweep checkpoint (a text file starting '# dcoupling "
          "sweep checkpoint'), got 'rotation_deg,trials'"),
      std::string::npos);
  EXPECT_EQ(slurp(csv), "rotation_deg,trials\n0,4\n");

  const fs::path file = s.dir / "c.ckpt";
  { io::SweepCheckpoint c(file, fp, 3, 4); }
  const std::string header = slurp(file);
  spit(file, header + "cell 0 1 1 1\n");
  EXPECT_NE(error_of(file, fp).find(":5:1: cell: expected counts that add up to 4 trials"),
            std::string::npos);
  spit(file, header + "cell 3 4 0 0\n");
  EXPECT_NE(error_of(file, fp).find("a grid point index below 3"), std::string::npos);
  spit(file, header + "cell 1 4 0 0\ncell 1 4 0 0\n");
  EXPECT_NE(error_of(file, fp).find(":6:1: cell: expected each grid point once"), std::string::npos);
  spit(file, header + "cell 1 4 0 x\n");
  EXPECT_NE(error_of(file, fp).find("four whole numbers"), std::string::npos);
  spit(file, header + "cell 1 -4 8 0\n");
  EXPECT_NE(error_of(file, fp).find("four whole numbers"), std::string::npos);
}

// A file of random bytes: the message says what was expected and shows a short, escaped
// prefix (printable ASCII only), not the bytes themselves.
TEST(SweepCheckpoint, RandomBytesAreNamedNotEchoed) {
  Scratch s;
  const fs::path file = s.dir / "noise.bin";
  std::mt19937 rng(27);
  std::string bytes(4096, '\0');
  for (char& c : bytes) c = static_cast<char>(rng() & 0xff);
  bytes[0] = '\x8f';  // not text at once, whatever the seed gives
  spit(file, bytes);
  const std::string e = error_of(file, io::sweep_fingerprint(identity()));
  EXPECT_EQ(e.rfind(file.string() + ":1:1: checkpoint: expected a dcoupling sweep checkpoint", 0), 0u) << e;
  EXPECT_NE(e.find("got bytes that are not text, starting '\\x8f"), std::string::npos) << e;
  EXPECT_LT(e.size(), file.string().size() + 220) << e;
  for (const char c : e) EXPECT_TRUE(c >= 0x20 && c < 0x7f) << "byte " << int(static_cast<unsigned char>(c));
  EXPECT_EQ(slurp(file), bytes);  // left alone
}
