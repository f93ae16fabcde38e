#include "cli_harness.hpp"

#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cstdio>
#include <fstream>
#include <sstream>
#include <stdexcept>

namespace dcoupling::testing {
namespace fs = std::filesystem;

namespace {
std::string quote(const std::string& s) {
  std::string out = "'";
  for (char c : s) out += c == '\'' ? std::string("'\\''") : std::string(1, c);
  return out + "'";
}
}  // namespace

std::string read_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

void write_file(const fs::path& path, const std::string& content) {
  std::ofstream out(path, std::ios::binary);
  out << content;
}

std::vector<std::string> list_files(const fs::path& dir) {
  std::vector<std::string> names;
  if (!fs::exists(dir)) return names;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename() != ".dcoupling") names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

fs::path source_dir() { return test_source_dir(); }

TempDir::TempDir(const std::string& tag) {
  static std::atomic<int> counter{0};
  path_ =
      fs::path(test_tmp_dir()) / (tag + "-" + std::to_string(::getpid()) + "-" + std::to_string(counter++));
  fs::remove_all(path_);
  fs::create_directories(path_);
}

TempDir::~TempDir() {
  std::error_code ec;
  fs::remove_all(path_, ec);
}

CommandResult run_dcoupling_with(const std::vector<std::string>& args, const std::vector<std::string>& env,
                                 const std::string& stdout_path) {
  const TempDir io("cmd");
  const fs::path out = io / "stdout", err = io / "stderr";
  std::string command = "env";
  for (const auto& e : env) command += " " + quote(e);
  command += " " + quote(test_program());
  for (const auto& a : args) command += " " + quote(a);
  command +=
      " </dev/null >" + quote(stdout_path.empty() ? out.string() : stdout_path) + " 2>" + quote(err.string());
  const int status = std::system(command.c_str());
  CommandResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  if (stdout_path.empty()) r.out = read_file(out);
  r.err = read_file(err);
  return r;
}

int spawn_dcoupling(const std::vector<std::string>& args, const fs::path& dir) {
  const std::string out = (dir / "spawn.stdout").string(), err = (dir / "spawn.stderr").string();
  std::vector<std::string> argv_text{test_program()};
  argv_text.insert(argv_text.end(), args.begin(), args.end());
  std::vector<char*> argv;
  for (auto& a : argv_text) argv.push_back(a.data());
  argv.push_back(nullptr);
  const pid_t pid = ::fork();
  if (pid == 0) {
    std::freopen("/dev/null", "r", stdin);
    std::freopen(out.c_str(), "w", stdout);
    std::freopen(err.c_str(), "w", stderr);
    ::execv(argv[0], argv.data());
    ::_exit(127);
  }
  return static_cast<int>(pid);
}

int wait_dcoupling(int pid) {
  int status = 0;
  if (::waitpid(pid, &status, 0) < 0) return -1;
  return WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
}

CommandResult run_dcoupling(const std::vector<std::string>& args, const std::string& stdin_text) {
  const TempDir io("cmd");
  const fs::path in = io / "stdin", out = io / "stdout", err = io / "stderr";
  write_file(in, stdin_text);
  std::string command = quote(test_program());
  for (const auto& a : args) command += " " + quote(a);
  command += " <" + quote(in.string()) + " >" + quote(out.string()) + " 2>" + quote(err.string());
  const int status = std::system(command.c_str());
  CommandResult r;
  r.exit_code = WIFEXITED(status) ? WEXITSTATUS(status) : 128 + WTERMSIG(status);
  r.out = read_file(out);
  r.err = read_file(err);
  return r;
}

std::vector<std::vector<std::string>> csv_rows(const std::string& csv) {
  std::vector<std::vector<std::string>> rows;
  std::stringstream in(csv);
  for (std::string line; std::getline(in, line);) {
    std::vector<std::string> cells;
    std::stringstream l(line);
    for (std::string c; std::getline(l, c, ',');) cells.push_back(c);
    rows.push_back(cells);
  }
  return rows;
}

}  // namespace dcoupling::testing
