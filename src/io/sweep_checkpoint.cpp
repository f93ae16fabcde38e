#include "dcoupling/io/sweep_checkpoint.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <fcntl.h>
#include <unistd.h>

#include <bit>
#include <cerrno>
#include <charconv>
#include <cstring>
#include <fstream>
#include <sstream>
#include <stdexcept>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/io/input_error.hpp"
#include "dcoupling/io/output_files.hpp"

namespace dcoupling::io {
namespace fs = std::filesystem;

namespace {

constexpr const char* kTitle =
    "# dcoupling sweep checkpoint: finished grid points (cell INDEX CONVERGED DIVERGED UNDECIDED)";
constexpr int kFormatVersion = 1;

void put_u64(std::string& s, std::uint64_t v) {
  for (int k = 0; k < 8; ++k) s.push_back(static_cast<char>((v >> (8 * k)) & 0xff));
}
void put_values(std::string& s, const char* tag, bool swept, const std::vector<double>& values) {
  s += tag;
  s.push_back(swept ? '1' : '0');
  put_u64(s, values.size());
  for (double v : values) put_u64(s, std::bit_cast<std::uint64_t>(v));
}

std::string hex64(std::uint64_t v) {
  static const char* digits = "0123456789abcdef";
  std::string out(16, '0');
  for (int k = 15; k >= 0; --k, v >>= 4) out[static_cast<std::size_t>(k)] = digits[v & 0xf];
  return out;
}

// A line of the file for messages: a short prefix with anything but printable ASCII escaped
// (\xNN), so a file of random bytes is named, not echoed to the terminal.
std::string quoted(const std::string& line) {
  static const char* digits = "0123456789abcdef";
  std::string shown;
  bool binary = false;
  std::size_t i = 0;
  for (; i < line.size() && shown.size() < 40; ++i) {
    const auto c = static_cast<unsigned char>(line[i]);
    if (c >= 0x20 && c < 0x7f) {
      shown.push_back(static_cast<char>(c));
      continue;
    }
    binary = true;
    shown += "\\x";
    shown.push_back(digits[c >> 4]);
    shown.push_back(digits[c & 0xf]);
  }
  const std::string out = "'" + shown + (i < line.size() ? "...'" : "'");
  return binary ? "bytes that are not text, starting " + out : out;
}

// The whole file, or nothing when there is none.
std::string read_whole_file(const fs::path& path, const std::string& file) {
  std::error_code ec;
  const bool exists = fs::exists(path, ec);
  std::string text;
  if (exists) {
    std::ifstream in(path, std::ios::binary);
    if (!in) throw InputError({file, 0, 0}, "checkpoint", "cannot open the file for reading");
    std::ostringstream buffer;
    buffer << in.rdbuf();
    text = buffer.str();
  }
  return text;
}

std::string checkpoint_header(const std::string& fingerprint, std::size_t cells) {
  return std::string(kTitle) + "\nversion " + value_text(kFormatVersion) + "\nfingerprint " + fingerprint +
         "\ncells " + value_text(cells) + "\n";
}

// The header: four lines, each compared whole; the fingerprint line names the mismatch.
// Returns the offset after it (line_no: its lines).
std::size_t check_header(const std::string& text, const std::string& header, const std::string& fingerprint,
                         const std::string& file, int& line_no) {
  std::size_t pos = 0;
  std::istringstream expected(header);
  std::string want;
  while (std::getline(expected, want)) {
    ++line_no;
    const std::size_t eol = text.find('\n', pos);
    const std::string got = text.substr(pos, eol == std::string::npos ? std::string::npos : eol - pos);
    if (got != want || eol == std::string::npos) {
      if (line_no == 1)
        throw InputError({file, 1, 1}, "checkpoint",
                         "a dcoupling sweep checkpoint (a text file starting '# dcoupling sweep checkpoint')",
                         quoted(got));
      if (line_no == 3 && got.rfind("fingerprint ", 0) == 0)
        throw InputError(
            {file, 3, 13}, "fingerprint",
            fingerprint + " (this scenario, seed, grid and --vary keys, trials and version)",
            got.substr(12) + ", a checkpoint of another sweep (use another file, or delete this one)");
      throw InputError({file, line_no, 1}, "checkpoint", "'" + want + "'", quoted(got));
    }
    pos = eol + 1;
  }
  return pos;
}

// A "cell" line's numbers: four, or seven with a safety record (SAFETY DEADLOCKED COLLIDED),
// the last three 0 without one; `read` says how many.
struct CellNumbers {
  long long v[7] = {0, 0, 0, 0, 0, 0, 0};
  int read = 0;
};

template <class Bad>  // bad(what): the InputError naming this line
CellNumbers cell_numbers(const std::string& line, const Bad& bad) {
  if (line.rfind("cell ", 0) != 0) throw bad("'cell INDEX CONVERGED DIVERGED UNDECIDED'");
  CellNumbers numbers;
  long long* v = numbers.v;
  const char* p = line.data() + 5;
  const char* end = line.data() + line.size();
  for (int k = 0; k < 7; ++k) {
    if (k == 4 && p == end) break;
    if (k > 0) {
      if (p >= end || *p != ' ') throw bad("four whole numbers after 'cell' (seven with a safety record)");
      ++p;
    }
    const auto [q, err] = std::from_chars(p, end, v[k]);
    if (err != std::errc() || q == p || v[k] < 0)
      throw bad("four whole numbers after 'cell' (seven with a safety record)");
    p = q;
    numbers.read = k + 1;
  }
  if (p != end) throw bad("four whole numbers after 'cell' (seven with a safety record)");
  return numbers;
}

}  // namespace

std::string sweep_fingerprint(const SweepIdentity& id) {
  std::string s = "dcoupling-sweep/" + value_text(kFormatVersion) + "/" + id.version + "/";
  put_u64(s, id.scenario_bytes.size());
  s += id.scenario_bytes;
  put_u64(s, id.seed);
  put_u64(s, static_cast<std::uint64_t>(id.trials));
  put_values(s, "R", id.rotations, id.rotation_values);
  put_values(s, "P", id.perturbations, id.perturbation_values);
  // Only when there are keys, so the fingerprints of rotation/perturbation sweeps stay as they were.
  for (const SweepKeyAxis& key : id.keys) {
    s += "K";
    put_u64(s, key.key.size());
    s += key.key;
    put_values(s, "V", true, key.values);
  }
  std::uint64_t h = 0xcbf29ce484222325ull;  // FNV-1a 64
  for (unsigned char c : s) h = (h ^ c) * 0x100000001b3ull;
  return hex64(h);
}

SweepCheckpoint::SweepCheckpoint(fs::path path, const std::string& fingerprint, std::size_t cells, int trials)
    : path_(std::move(path)), trials_(trials), done_(cells, false), counts_(cells) {
  const std::string file = path_.string();
  const std::string text = read_whole_file(path_, file);
  const std::string header = checkpoint_header(fingerprint, cells);
  std::size_t keep = 0;  // bytes of whole lines to keep
  if (text.empty()) {
    write_file_atomically(path_, header);  // never a torn header
    keep = header.size();
  } else {
    int line_no = 0;
    const std::size_t cells_begin = check_header(text, header, fingerprint, file, line_no);
    keep = read_cells(text, cells_begin, line_no, file);
  }
  fd_ = ::open(path_.c_str(), O_WRONLY | O_APPEND | O_CLOEXEC);
  if (fd_ < 0)
    throw std::runtime_error(file + ": cannot open the checkpoint for appending (" + std::strerror(errno) +
                             ")");
  if (!text.empty() && keep < text.size() && ::ftruncate(fd_, static_cast<off_t>(keep)) != 0)
    throw std::runtime_error(file + ": cannot drop the torn last line (" + std::strerror(errno) + ")");
}

std::size_t SweepCheckpoint::read_cells(const std::string& text, std::size_t pos, int line_no,
                                        const std::string& file) {
  const std::size_t cells = done_.size();
  const int trials = trials_;
  std::size_t keep = pos;
  for (;;) {
    if (pos >= text.size()) break;
    const std::size_t eol = text.find('\n', pos);
    if (eol == std::string::npos) break;  // torn last line: dropped by the caller
    ++line_no;
    const std::string line = text.substr(pos, eol - pos);
    auto bad = [&](const std::string& what) {
      return InputError({file, line_no, 1}, "cell", what, quoted(line));
    };
    const CellNumbers numbers = cell_numbers(line, bad);
    const long long* v = numbers.v;
    if (numbers.read == 7 && (v[4] != trials || v[5] > v[4] || v[6] > v[4]))
      throw bad("safety counts of at most " + value_text(trials) + " trials");
    if (static_cast<unsigned long long>(v[0]) >= cells)
      throw bad("a grid point index below " + value_text(cells));
    if (v[1] + v[2] + v[3] != trials) throw bad("counts that add up to " + value_text(trials) + " trials");
    const auto c = static_cast<std::size_t>(v[0]);
    if (done_[c]) throw bad("each grid point once (point " + value_text(c) + " is listed twice)");
    done_[c] = true;
    counts_[c] = {static_cast<int>(v[1]), static_cast<int>(v[2]), static_cast<int>(v[3]),
                  static_cast<int>(v[4]), static_cast<int>(v[5]), static_cast<int>(v[6])};
    pos = eol + 1;
    keep = pos;
  }
  return keep;
}

SweepCheckpoint::~SweepCheckpoint() {
  if (fd_ >= 0) ::close(fd_);
}

std::size_t SweepCheckpoint::done_count() const {
  std::size_t n = 0;
  for (bool d : done_) n += d ? 1 : 0;
  return n;
}

void SweepCheckpoint::fill(std::vector<SweepCell>& cells) const {
  if (cells.size() != done_.size())
    throw InvalidInput("checkpoint", value_text(done_.size()) + " grid points", value_text(cells.size()));
  for (std::size_t c = 0; c < cells.size(); ++c) {
    if (!done_[c]) continue;
    cells[c].trials = trials_;
    cells[c].converged = counts_[c].converged;
    cells[c].diverged = counts_[c].diverged;
    cells[c].undecided = counts_[c].undecided;
    cells[c].safety_trials = counts_[c].safety;
    cells[c].deadlock_trials = counts_[c].deadlocked;
    cells[c].collision_trials = counts_[c].collided;
  }
}

void SweepCheckpoint::append(std::size_t index, const SweepCell& cell) {
  std::string line = "cell " + value_text(index) + " " + value_text(cell.converged) + " " +
                     value_text(cell.diverged) + " " + value_text(cell.undecided);
  if (cell.safety_trials > 0)
    line += " " + value_text(cell.safety_trials) + " " + value_text(cell.deadlock_trials) + " " +
            value_text(cell.collision_trials);
  line += "\n";
  // One write(2) per line: with O_APPEND a kill leaves at most this line torn.
  const ssize_t n = ::write(fd_, line.data(), line.size());
  if (n != static_cast<ssize_t>(line.size()) || ::fdatasync(fd_) != 0)
    throw std::runtime_error(path_.string() + ": cannot append to the checkpoint (" + std::strerror(errno) +
                             ")");
}

}  // namespace dcoupling::io
