// Outputs that never lose a user's data, through the real binary: special files
// written through, a folder of the user's own files, interrupts at many points of a run with
// figures and of `reproduce`, a killed commit, two writers, `| head -1`, a full disk.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/mount.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/sysmacros.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <fstream>
#include <functional>
#include <iostream>
#include <map>
#include <optional>
#include <regex>
#include <thread>

#include "cli_harness.hpp"

using namespace dcoupling::testing;
namespace fs = std::filesystem;

namespace {

using Tree = std::map<std::string, std::string>;

// Every file under `root` with its bytes, but for the folder's own .dcoupling.
Tree tree(const fs::path& root) {
  Tree files;
  if (!fs::exists(root)) return files;
  for (auto it = fs::recursive_directory_iterator(root); it != fs::recursive_directory_iterator(); ++it) {
    if (it->path().filename() == ".dcoupling") {
      it.disable_recursion_pending();
      continue;
    }
    if (!it->is_directory()) files[fs::relative(it->path(), root).generic_string()] = read_file(it->path());
  }
  return files;
}

std::vector<std::string> names(const Tree& t) {
  std::vector<std::string> out;
  for (const auto& [name, bytes] : t) out.push_back(name);
  return out;
}

// What .dcoupling holds (lock, manifest; staging or manifest.new only after a SIGKILL).
std::vector<std::string> meta(const fs::path& root) { return list_files(root / ".dcoupling"); }

void copy_folder(const fs::path& from, const fs::path& to) {
  fs::remove_all(to);
  fs::copy(from, to, fs::copy_options::recursive);
}

std::string command_line(const std::vector<std::string>& args) {
  std::string c = "'" + std::string(test_program()) + "'";
  for (const auto& a : args) c += " '" + a + "'";
  return c;
}

// Runs `dcoupling ARGS | tail_command` in sh; returns what it printed and dcoupling's exit code.
std::pair<std::string, int> run_piped(const std::vector<std::string>& args, const std::string& tail_command) {
  const TempDir scratch("piped");
  const fs::path rc = scratch / "rc";
  const std::string line =
      "(" + command_line(args) + " 2>/dev/null; echo $? > '" + rc.string() + "') | " + tail_command;
  FILE* pipe = ::popen(line.c_str(), "r");
  std::string out;
  char buffer[4096];
  for (std::size_t n; (n = std::fread(buffer, 1, sizeof buffer, pipe)) > 0;) out.append(buffer, n);
  ::pclose(pipe);
  const std::string code = read_file(rc);
  return {out, code.empty() ? -1 : std::stoi(code)};
}

std::string homing_yaml(const std::string& simulation, int agents = 2) {
  std::string list;
  for (int k = 0; k < agents; ++k)
    list += (k ? ", " : "") + std::string("{start: [") + std::to_string(3 + k % 7) + ", " +
            std::to_string(4 - k % 5) + "]}";
  return "task: homing\nanchors: [[-5, -5], [5, -5], [0, 5]]\ncontroller: {gain: -5}\nagents: [" + list +
         "]\nsimulation: " + simulation + "\n";
}

std::string formation_yaml(int agents, int seed, const std::string& simulation) {
  std::string points;
  for (int k = 0; k < agents; ++k) {
    const double a = 2 * M_PI * k / agents;
    points +=
        (k ? ", [" : "[") + std::to_string(20 * std::cos(a)) + ", " + std::to_string(20 * std::sin(a)) + "]";
  }
  return "task: formation\nformation: [" + points + "]\nstart: {perturbation: 3}\ncontroller: {gain: -5}\n" +
         "seed: " + std::to_string(seed) + "\nsimulation: " + simulation + "\n";
}

// A run that opens its folder (finishing a killed commit there) and is then refused before its
// first step: its CSVs would need terabytes. It changes nothing else.
void probe(const fs::path& folder, const fs::path& scratch) {
  write_file(scratch / "huge.yaml", homing_yaml("{dt: 1.0e-6, duration: 100, converged_below: 0}", 200));
  const auto r = run_dcoupling({"run", (scratch / "huge.yaml").string(), "--out", folder.string()});
  ASSERT_EQ(r.exit_code, 1) << r.err;
  ASSERT_NE(r.err.find("free (nothing was written; the folder is unchanged)"), std::string::npos) << r.err;
}

double seconds_since(std::chrono::steady_clock::time_point start) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
}

// What a folder holds after `dcoupling ARGS` was sent `signal_number` at `delay` seconds, given
// the complete previous set `before` and the complete new set `after`: one of them, never a
// mix, never a temporary file. Returns 0 when it held `before`, 1 when `after`.
int interrupt_and_check(const std::vector<std::string>& args, const fs::path& folder, const fs::path& scratch,
                        double delay, int signal_number, const Tree& before, const Tree& after,
                        const std::function<Tree(Tree)>& mask) {
  const int pid = spawn_dcoupling(args, scratch);
  std::this_thread::sleep_for(std::chrono::duration<double>(delay));
  ::kill(pid, signal_number);
  const int code = wait_dcoupling(pid);
  const std::string what = "signal " + std::to_string(signal_number) + " at " + std::to_string(delay) +
                           " s, exit " + std::to_string(code) + ": " + read_file(scratch / "spawn.stderr");
  EXPECT_TRUE(code == 0 || code == 128 + signal_number) << what;
  const auto hidden = meta(folder);
  const bool journal = std::count(hidden.begin(), hidden.end(), "manifest.new") > 0;
  if (signal_number != SIGKILL) {
    // Caught signals wait for a commit to end and clean up: only the lock and the manifest stay.
    EXPECT_EQ(hidden, (std::vector<std::string>{"lock", "manifest"}))
        << what << "staged: " << ::testing::PrintToString(names(tree(folder / ".dcoupling" / "staging")));
  } else if (journal) {
    probe(folder, scratch);  // killed inside the commit: the next run finishes it
    EXPECT_EQ(mask(tree(folder)), after) << what << " (a killed commit, finished by the next run)";
    return 1;
  }
  const Tree now = mask(tree(folder));
  EXPECT_TRUE(now == before || now == after) << what << "\nfiles: " << ::testing::PrintToString(names(now));
  if (signal_number == SIGKILL) {
    probe(folder, scratch);  // a staging folder left by the kill is removed, the set kept
    EXPECT_EQ(meta(folder), (std::vector<std::string>{"lock", "manifest"})) << what;
    EXPECT_EQ(mask(tree(folder)), now) << what;
  }
  return now == before ? 0 : 1;
}

Tree unmasked(Tree t) { return t; }

}  // namespace

// ---------- single-file outputs ----------

TEST(InterruptsCli, FifosSocketsAndSymlinksAreWrittenThroughNotReplaced) {
  TempDir dir("special");
  const std::string scenario = (source_dir() / "examples" / "homing.yaml").string();
  const auto header = run_dcoupling({"export", scenario});
  ASSERT_EQ(header.exit_code, 0) << header.err;
  ASSERT_GT(header.out.size(), 1000u);

  // A FIFO: its reader gets the header; it stays a FIFO.
  const fs::path fifo = dir / "fifo";
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  std::string read_back;
  std::thread reader([&] { read_back = read_file(fifo); });
  const auto to_fifo = run_dcoupling({"export", scenario, "--out", fifo.string()});
  if (const int unblock = ::open(fifo.c_str(), O_WRONLY | O_NONBLOCK); unblock >= 0)
    ::close(unblock);  // the reader waits for no writer that never came
  reader.join();
  EXPECT_EQ(to_fifo.exit_code, 0) << to_fifo.err;
  EXPECT_EQ(read_back, header.out);
  EXPECT_TRUE(fs::is_fifo(fifo));

  // A socket: what connects to it gets the header; it stays a socket.
  const fs::path socket_path = dir / "sock";
  const int server = ::socket(AF_UNIX, SOCK_STREAM, 0);
  sockaddr_un address{};
  address.sun_family = AF_UNIX;
  ASSERT_LT(socket_path.string().size(), sizeof address.sun_path);
  std::strcpy(address.sun_path, socket_path.c_str());
  ASSERT_EQ(::bind(server, reinterpret_cast<sockaddr*>(&address), sizeof address), 0);
  ASSERT_EQ(::listen(server, 1), 0);
  std::string received;
  std::thread acceptor([&] {
    const int c = ::accept(server, nullptr, nullptr);
    if (c < 0) return;
    char buffer[4096];
    for (ssize_t n; (n = ::read(c, buffer, sizeof buffer)) > 0;)
      received.append(buffer, static_cast<std::size_t>(n));
    ::close(c);
  });
  const auto to_socket = run_dcoupling({"export", scenario, "--out", socket_path.string()});
  ::shutdown(server, SHUT_RDWR);  // wakes an accept no one connected to
  acceptor.join();
  ::close(server);
  EXPECT_EQ(to_socket.exit_code, 0) << to_socket.err;
  EXPECT_EQ(received, header.out);
  EXPECT_TRUE(fs::is_socket(socket_path));

  // A symlink to /proc/self/fd/1 (what /dev/stdout is) with standard output a pipe: the header
  // reaches the pipe and the link stays.
  const fs::path to_stdout = dir / "stdout";
  fs::create_symlink("/proc/self/fd/1", to_stdout);
  const auto [piped, code] = run_piped({"export", scenario, "--out", to_stdout.string()}, "cat");
  EXPECT_EQ(code, 0);
  EXPECT_EQ(piped, header.out);
  EXPECT_TRUE(fs::is_symlink(to_stdout));
  const auto [summary_piped, summary_code] =
      run_piped({"locate", "--anchors", (source_dir() / "data/uwb-planar/anchors.csv").string(), "--ranges",
                 (source_dir() / "data/uwb-planar/static_0814_ranges.csv").string(), "--dimension", "2",
                 "--summary", to_stdout.string()},
                "grep -c '\"fixes\"'");
  EXPECT_EQ(summary_code, 0);
  EXPECT_EQ(summary_piped, "1\n") << "the --summary JSON reached the pipe";

  // A symlink to a regular file replaces the file and keeps the link; a dangling one creates
  // the file it names.
  write_file(dir / "real.yaml", "old\n");
  fs::create_symlink("real.yaml", dir / "link.yaml");
  EXPECT_EQ(run_dcoupling({"new", "homing", "--out", (dir / "link.yaml").string(), "--force"}).exit_code, 0);
  EXPECT_TRUE(fs::is_symlink(dir / "link.yaml"));
  EXPECT_NE(read_file(dir / "real.yaml").find("task: homing"), std::string::npos);
  fs::create_symlink("made.h", dir / "dangling.h");
  EXPECT_EQ(run_dcoupling({"export", scenario, "--out", (dir / "dangling.h").string()}).exit_code, 0);
  EXPECT_TRUE(fs::is_symlink(dir / "dangling.h"));
  EXPECT_EQ(read_file(dir / "made.h"), header.out);

  // A directory is refused (exit 2), with or without --force, and left alone.
  fs::create_directory(dir / "folder");
  for (const auto& args :
       std::vector<std::vector<std::string>>{{"new", "homing", "--out", (dir / "folder").string(), "--force"},
                                             {"new", "homing", "--out", (dir / "folder").string()},
                                             {"export", scenario, "--out", (dir / "folder").string()}}) {
    const auto r = run_dcoupling(args);
    EXPECT_EQ(r.exit_code, 2) << args[0] << ": " << r.err;
    EXPECT_NE(r.err.find("folder: expected a file, got a directory"), std::string::npos) << r.err;
    EXPECT_TRUE(fs::is_directory(dir / "folder"));
  }
  // Nothing else appeared (no temporary file).
  EXPECT_EQ(list_files(dir.path()), (std::vector<std::string>{"dangling.h", "fifo", "folder", "link.yaml",
                                                              "made.h", "real.yaml", "sock", "stdout"}));
}

TEST(InterruptsCli, DeviceNodesAreWrittenThroughNotReplaced) {
  TempDir dir("devices");
  const fs::path null_device = dir / "null", full_device = dir / "full";
  if (::mknod(null_device.c_str(), S_IFCHR | 0666, makedev(1, 3)) != 0 ||
      ::mknod(full_device.c_str(), S_IFCHR | 0666, makedev(1, 7)) != 0)
    GTEST_SKIP() << "mknod is not allowed here (needs CAP_MKNOD): device nodes not checked";
  const std::string scenario = (source_dir() / "examples" / "homing.yaml").string();
  const std::string anchors = (source_dir() / "data/uwb-planar/anchors.csv").string(),
                    ranges = (source_dir() / "data/uwb-planar/static_0814_ranges.csv").string();
  for (const auto& args :
       std::vector<std::vector<std::string>>{{"export", scenario, "--out", null_device.string()},
                                             {"new", "homing", "--out", null_device.string()},
                                             {"locate", "--anchors", anchors, "--ranges", ranges,
                                              "--dimension", "2", "--summary", null_device.string()}}) {
    const auto r = run_dcoupling(args);
    EXPECT_EQ(r.exit_code, 0) << args[0] << ": " << r.err;
    EXPECT_EQ(fs::status(null_device).type(), fs::file_type::character) << args[0];
  }
  for (const auto& args :
       std::vector<std::vector<std::string>>{{"export", scenario, "--out", full_device.string()},
                                             {"new", "homing", "--out", full_device.string(), "--force"}}) {
    const auto r = run_dcoupling(args);
    EXPECT_EQ(r.exit_code, 1) << args[0] << ": " << r.err;
    EXPECT_NE(r.err.find("full: write failed (No space left on device)"), std::string::npos) << r.err;
    EXPECT_EQ(fs::status(full_device).type(), fs::file_type::character) << args[0];
  }
  EXPECT_EQ(list_files(dir.path()), (std::vector<std::string>{"full", "null"}));
}

// ---------- the manifest ----------

TEST(InterruptsCli, UserFilesWithOutputNamesAreNeverTouched) {
  TempDir dir("user-files");
  write_file(dir / "s.yaml", homing_yaml("{dt: 0.01, duration: 1}"));
  const fs::path out = dir / "o";
  fs::create_directory(out);
  const std::vector<std::string> mine{"error.png", "trajectory.svg", "error.dat",
                                      "roa.png",   "roa.svg",        "report.md"};
  for (const auto& name : mine) write_file(out / name, "the user's " + name);
  const auto run = [&](const std::string& figures) {
    const auto r =
        run_dcoupling({"run", (dir / "s.yaml").string(), "--out", out.string(), "--figures", figures});
    ASSERT_EQ(r.exit_code, 0) << r.err;
  };
  run("none");
  for (const auto& name : mine) EXPECT_EQ(read_file(out / name), "the user's " + name) << name;
  EXPECT_EQ(meta(out), (std::vector<std::string>{"lock", "manifest"}));
  EXPECT_NE(read_file(out / ".dcoupling" / "manifest").find("\nmetrics.csv\nsummary.json\ntrajectory.csv\n"),
            std::string::npos);
  write_file(out / "trajectory.png", "the user's trajectory.png");
  run("svg");  // writes trajectory.svg and error.svg (replacing the user's of that name), not PNGs
  EXPECT_EQ(read_file(out / "trajectory.png"), "the user's trajectory.png");
  EXPECT_EQ(read_file(out / "error.png"), "the user's error.png");
  EXPECT_NE(read_file(out / "trajectory.svg").find("<svg"), std::string::npos);
  run("none");  // removes exactly the svg run's figures: its own trajectory.svg included
  EXPECT_FALSE(fs::exists(out / "trajectory.svg"));
  EXPECT_FALSE(fs::exists(out / "error.svg"));
  EXPECT_FALSE(fs::exists(out / "error.gp"));
  EXPECT_EQ(read_file(out / "error.png"), "the user's error.png");
  EXPECT_FALSE(fs::exists(out / "error.dat")) << "the svg run wrote it (its figure data): removed with it";

  // A two-axis sweep into the same folder keeps the user's roa.png and roa.svg (it draws none).
  const auto sweep = run_dcoupling({"sweep", (dir / "s.yaml").string(), "--rotations", "0:90:90",
                                    "--perturbations", "0:1:1", "--trials", "1", "--out", out.string()});
  ASSERT_EQ(sweep.exit_code, 0) << sweep.err;
  EXPECT_EQ(read_file(out / "roa.png"), "the user's roa.png");
  EXPECT_EQ(read_file(out / "roa.svg"), "the user's roa.svg");
  EXPECT_EQ(read_file(out / "report.md"), "the user's report.md");
  // The sweep's set replaced the run's: the run's CSVs are gone, the user's files stay.
  EXPECT_EQ(list_files(out), (std::vector<std::string>{"error.png", "report.md", "roa.csv", "roa.png",
                                                       "roa.svg", "trajectory.png"}));
}

// ---------- interrupts ----------

TEST(InterruptsCli, RunWithFiguresInterruptedAtManyPointsHoldsOneCompleteSet) {
  TempDir dir("run-kill");
  // Two sets that differ in every file: seeds 1 and 2 of a run with figures.
  const std::string simulation = "{dt: 0.01, duration: 2, converged_below: 0}";
  write_file(dir / "a.yaml", formation_yaml(150, 1, simulation));
  write_file(dir / "b.yaml", formation_yaml(150, 2, simulation));
  const fs::path ref_a = dir / "ref-a", ref_b = dir / "ref-b", out = dir / "o";
  ASSERT_EQ(run_dcoupling({"run", (dir / "a.yaml").string(), "--out", ref_a.string()}).exit_code, 0);
  const auto start = std::chrono::steady_clock::now();
  ASSERT_EQ(run_dcoupling({"run", (dir / "b.yaml").string(), "--out", ref_b.string()}).exit_code, 0);
  const double duration = seconds_since(start);
  const Tree before = tree(ref_a), after = tree(ref_b);
  ASSERT_TRUE(before.count("trajectory.png") && after.count("error.svg"));
  for (const auto& [name, bytes] : after) ASSERT_NE(before.at(name), bytes) << name << " is the same in both";
  // Kill points spread over the whole run (start-up, the steps, each figure, the commit, the
  // end), every signal in turn; each starts from a copy of the complete previous set.
  const int signals[] = {SIGINT, SIGTERM, SIGKILL, SIGHUP, SIGPIPE};
  constexpr int kPoints = 15;
  int previous = 0;
  for (int k = 0; k < kPoints; ++k) {
    copy_folder(ref_a, out);
    const double delay = duration * (0.03 + 1.4 * k / kPoints);
    const int outcome = interrupt_and_check({"run", (dir / "b.yaml").string(), "--out", out.string()}, out,
                                            dir.path(), delay, signals[k % 5], before, after, unmasked);
    previous += outcome == 0;
  }
  std::cout << kPoints << " kill points: " << previous << " left the previous set, " << kPoints - previous
            << " the new one\n";
  EXPECT_GT(previous, 0) << "no interrupt landed before the commit: nothing was checked";
}

TEST(InterruptsCli, ReproduceInterruptedAtManyPointsHoldsOneCompleteSet) {
  TempDir dir("reproduce-kill");
  // Wall times are the only bytes that differ between two runs with the same seed.
  const auto mask = [](Tree t) {
    t["report.md"] = std::regex_replace(t["report.md"], std::regex(", [0-9.e+-]+ s\\)"), ", WALL s)");
    t["report.json"] = std::regex_replace(t["report.json"], std::regex("\"elapsed_seconds\": [0-9.e+-]+"),
                                          "\"elapsed_seconds\": 0");
    return t;
  };
  const fs::path ref_a = dir / "ref-a", ref_b = dir / "ref-b", out = dir / "o";
  const auto reproduce = [&](const std::string& seed, const std::string& figures, const fs::path& folder) {
    return std::vector<std::string>{"reproduce", "--quick", "--figures", figures,
                                    "--seed",    seed,      "--out",     folder.string()};
  };
  // The previous set: seed 1 without figures (so a mix would also show as images beside it).
  ASSERT_EQ(run_dcoupling(reproduce("1", "none", ref_a)).exit_code, 0);
  const auto start = std::chrono::steady_clock::now();
  ASSERT_EQ(run_dcoupling(reproduce("2", "svg", ref_b)).exit_code, 0);
  const double duration = seconds_since(start);
  const Tree before = mask(tree(ref_a)), after = mask(tree(ref_b));
  ASSERT_GT(after.size(), 80u);
  ASSERT_EQ(before.count("4-formation/trajectory.svg"), 0u);
  ASSERT_NE(before.at("4-formation/trajectory.csv"), after.at("4-formation/trajectory.csv"));
  // Four kill points over the run (the experiments and their figures run side by side).
  const int signals[] = {SIGINT, SIGKILL, SIGTERM, SIGKILL};
  int previous = 0;
  for (int k = 0; k < 4; ++k) {
    copy_folder(ref_a, out);
    previous += interrupt_and_check(reproduce("2", "svg", out), out, dir.path(), duration * (0.15 + 0.25 * k),
                                    signals[k], before, after, mask) == 0;
  }
  std::cout << "4 kill points: " << previous << " left the previous set, " << 4 - previous
            << " the new one\n";
  EXPECT_GT(previous, 0) << "no interrupt landed before the commit: nothing was checked";
}

TEST(InterruptsCli, AKilledCommitIsFinishedByTheNextRun) {
  TempDir dir("journal");
  write_file(dir / "a.yaml", homing_yaml("{dt: 0.01, duration: 1}"));
  write_file(dir / "b.yaml", homing_yaml("{dt: 0.02, duration: 1}"));
  const fs::path ref_a = dir / "ref-a", ref_b = dir / "ref-b", out = dir / "o";
  ASSERT_EQ(run_dcoupling({"run", (dir / "a.yaml").string(), "--out", ref_a.string()}).exit_code, 0);
  ASSERT_EQ(run_dcoupling({"run", (dir / "b.yaml").string(), "--out", ref_b.string(), "--figures", "none"})
                .exit_code,
            0);
  // The state a SIGKILL halfway through the commit leaves: the new manifest in place as the
  // journal, two new files moved, the rest still staged, the old figures not yet removed.
  copy_folder(ref_a, out);
  const fs::path staging = out / ".dcoupling" / "staging";
  fs::create_directories(staging);
  for (const auto& name : {"metrics.csv", "summary.json", "trajectory.csv"})
    fs::copy_file(ref_b / name, staging / name);
  fs::copy_file(ref_b / ".dcoupling" / "manifest", out / ".dcoupling" / "manifest.new");
  fs::rename(staging / "metrics.csv", out / "metrics.csv");
  fs::rename(staging / "summary.json", out / "summary.json");
  write_file(out / "notes.txt", "the user's");
  probe(out, dir.path());
  Tree expected = tree(ref_b);
  expected["notes.txt"] = "the user's";
  EXPECT_EQ(tree(out), expected);
  EXPECT_EQ(meta(out), (std::vector<std::string>{"lock", "manifest"}));
  EXPECT_EQ(read_file(out / ".dcoupling" / "manifest"), read_file(ref_b / ".dcoupling" / "manifest"));
}

TEST(InterruptsCli, ASecondWriterFailsAtOnceNamingTheHolderOrWaits) {
  TempDir dir("two-writers");
  write_file(dir / "long.yaml", homing_yaml("{dt: 1.0e-5, duration: 100, converged_below: 0}", 1));
  write_file(dir / "short.yaml", homing_yaml("{dt: 0.01, duration: 1}"));
  const fs::path out = dir / "o", ref = dir / "ref";
  ASSERT_EQ(run_dcoupling({"run", (dir / "short.yaml").string(), "--out", ref.string(), "--figures", "none"})
                .exit_code,
            0);
  const fs::path first_dir = dir / "first", waiter_dir = dir / "waiter";
  fs::create_directories(first_dir);
  fs::create_directories(waiter_dir);
  const int first = spawn_dcoupling({"run", (dir / "long.yaml").string(), "--out", out.string()}, first_dir);
  for (int i = 0; i < 600 && !fs::exists(out / ".dcoupling" / "staging" / "trajectory.csv"); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  const auto second =
      run_dcoupling({"run", (dir / "short.yaml").string(), "--out", out.string(), "--figures", "none"});
  EXPECT_EQ(second.exit_code, 1);
  EXPECT_NE(second.err.find(out.string() + ": another dcoupling (pid " + std::to_string(first) +
                            ") is writing this folder"),
            std::string::npos)
      << second.err;
  const int waiter = spawn_dcoupling(
      {"run", (dir / "short.yaml").string(), "--out", out.string(), "--figures", "none", "--wait"},
      waiter_dir);
  for (int i = 0; i < 600 && read_file(waiter_dir / "spawn.stderr").empty(); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_NE(read_file(waiter_dir / "spawn.stderr").find("waiting for pid " + std::to_string(first)),
            std::string::npos);
  ::kill(first, SIGKILL);  // the kernel releases its lock; its staging folder is left
  EXPECT_EQ(wait_dcoupling(first), 128 + SIGKILL);
  EXPECT_EQ(wait_dcoupling(waiter), 0) << read_file(waiter_dir / "spawn.stderr");
  EXPECT_EQ(tree(out), tree(ref)) << "the waiter's set alone";
  EXPECT_EQ(meta(out), (std::vector<std::string>{"lock", "manifest"})) << "the killed run's staging removed";
}

TEST(InterruptsCli, HeadOneOfReproduceExits141AndLeavesTheFolderUntouched) {
  TempDir dir("head");
  const fs::path out = dir / "r";
  const auto [first_line, code] =
      run_piped({"reproduce", "--quick", "--figures", "none", "--out", out.string()}, "head -1");
  EXPECT_EQ(code, 141) << "exit 141 as SIGPIPE: standard output's reader left";
  EXPECT_EQ(first_line, "reproducing the paper's experiments (quick) into " + out.string() + "\n");
  // Untouched (it did not exist), or complete when the closed pipe was met after the commit
  // (the last line): never some of the experiments without the report.
  if (fs::exists(out)) {
    const Tree files = tree(out);
    EXPECT_TRUE(files.count("report.md") && files.count("report.json"))
        << ::testing::PrintToString(names(files));
    std::size_t experiments = 0;
    for (const auto& e : fs::directory_iterator(out))
      experiments += e.is_directory() && e.path().filename() != ".dcoupling";
    EXPECT_EQ(experiments, 12u);
    EXPECT_EQ(meta(out), (std::vector<std::string>{"lock", "manifest"}));
  }
}

// ---------- a full disk, a read-only folder ----------

namespace {

// A tmpfs of `size` at `where` for the test's lifetime (needs CAP_SYS_ADMIN).
class SmallTmpfs {
 public:
  SmallTmpfs(const fs::path& where, const std::string& options) : where_(where) {
    fs::create_directories(where);
    mounted_ = ::mount("tmpfs", where.c_str(), "tmpfs", 0, options.c_str()) == 0;
  }
  ~SmallTmpfs() {
    if (mounted_) ::umount2(where_.c_str(), MNT_DETACH);
  }
  bool mounted() const { return mounted_; }

 private:
  fs::path where_;
  bool mounted_ = false;
};

}  // namespace

TEST(InterruptsCli, AFullDiskIsNoticedBeforeTheFirstStepOrAtTheFirstFailedWrite) {
  TempDir dir("tmpfs");
  SmallTmpfs disk(dir / "disk", "size=24m");
  if (!disk.mounted())
    GTEST_SKIP() << "cannot mount a tmpfs here (needs CAP_SYS_ADMIN): full disk not checked";
  const fs::path out = dir / "disk" / "o";
  write_file(dir / "small.yaml", homing_yaml("{dt: 0.01, duration: 1}"));
  ASSERT_EQ(run_dcoupling({"run", (dir / "small.yaml").string(), "--out", out.string()}).exit_code, 0);
  const Tree before = tree(out);
  // Projected past the free space: refused before the first step.
  write_file(dir / "big.yaml", homing_yaml("{dt: 1.0e-4, duration: 10, converged_below: 0}"));
  const auto refused = run_dcoupling({"run", (dir / "big.yaml").string(), "--out", out.string()});
  EXPECT_EQ(refused.exit_code, 1);
  EXPECT_NE(refused.err.find(out.string() + ": this run's trajectory.csv and metrics.csv needs about"),
            std::string::npos)
      << refused.err;
  EXPECT_EQ(tree(out), before);
  // Fits when it starts, then the disk fills: stopped at the first failed write, long before
  // the end (t = 100).
  // About 9 MB of CSVs over 10^7 steps, written a megabyte at a time (projected 20 MB: it fits).
  write_file(dir / "slow.yaml",
             homing_yaml("{dt: 1.0e-5, duration: 100, converged_below: 0, record_every: 100}", 1));
  const int pid = spawn_dcoupling({"run", (dir / "slow.yaml").string(), "--out", out.string()}, dir.path());
  for (int i = 0; i < 600 && !fs::exists(out / ".dcoupling" / "staging" / "trajectory.csv"); ++i)
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  {
    std::ofstream filler(dir / "disk" / "filler", std::ios::binary);
    const std::string block(4096, 'x');
    while (filler.write(block.data(), block.size())) {
    }
  }
  EXPECT_EQ(wait_dcoupling(pid), 1);
  const std::string err = read_file(dir / "spawn.stderr");
  const std::regex stopped(
      "trajectory.csv: write failed \\(No space left on device\\) at t = ([0-9.]+); the run "
      "stopped there");
  std::smatch m;
  ASSERT_TRUE(std::regex_search(err, m, stopped)) << err;
  EXPECT_LT(std::stod(m[1]), 50.0) << err;
  fs::remove(dir / "disk" / "filler");
  EXPECT_EQ(tree(out), before) << "the previous outputs stay intact";
  EXPECT_EQ(meta(out), (std::vector<std::string>{"lock", "manifest"}));
}

TEST(InterruptsCli, AReadOnlyFolderIsNamedWithTheReason) {
  TempDir dir("read-only");
  write_file(dir / "s.yaml", homing_yaml("{dt: 0.01, duration: 1}"));
  fs::path folder = dir / "ro";
  std::optional<SmallTmpfs> disk;
  if (::geteuid() == 0) {  // root writes through permissions: a read-only mount instead
    disk.emplace(folder, "size=1m");
    if (!disk->mounted() || ::mount(nullptr, folder.c_str(), nullptr, MS_REMOUNT | MS_RDONLY, nullptr) != 0)
      GTEST_SKIP() << "running as root without CAP_SYS_ADMIN: no read-only folder to try";
  } else {
    fs::create_directory(folder);
    fs::permissions(folder, fs::perms::owner_read | fs::perms::owner_exec);
  }
  const auto r = run_dcoupling({"run", (dir / "s.yaml").string(), "--out", folder.string()});
  EXPECT_EQ(r.exit_code, 1);
  EXPECT_NE(r.err.find("error: " + folder.string() + ": cannot write in this folder ("), std::string::npos)
      << r.err;
  EXPECT_EQ(r.err.find(".partial"), std::string::npos) << r.err;
  const auto export_r = run_dcoupling(
      {"export", (source_dir() / "examples" / "homing.yaml").string(), "--out", (folder / "h.h").string()});
  EXPECT_EQ(export_r.exit_code, 1);
  EXPECT_NE(export_r.err.find("h.h: cannot write in " + folder.string() + " ("), std::string::npos)
      << export_r.err;
  if (!disk) fs::permissions(folder, fs::perms::owner_all);
}
