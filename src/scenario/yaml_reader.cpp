#include "dcoupling/scenario/yaml_reader.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <algorithm>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <sstream>

#include "dcoupling/io/number_format.hpp"
#include "scenario_fields.hpp"

namespace dcoupling::scenario {

YamlValue::YamlValue(YAML::Node node, std::string key_path, std::shared_ptr<const std::string> file)
    : node_(std::move(node)), key_path_(std::move(key_path)), file_(std::move(file)) {}

io::SourceLocation YamlValue::location() const {
  io::SourceLocation where{file_ ? *file_ : std::string(), 0, 0};
  const YAML::Mark mark = node_.Mark();
  if (mark.line >= 0) {
    where.line = mark.line + 1;
    where.column = mark.column + 1;
  }
  return where;
}

std::string YamlValue::describe() const {
  if (!node_.IsDefined() || node_.IsNull()) return "nothing (null)";
  if (node_.IsScalar()) {
    std::string s = node_.Scalar();
    if (s.size() > 40) s = s.substr(0, 37) + "...";
    return "'" + s + "'";
  }
  if (node_.IsSequence())
    return "a list of " + value_text(node_.size()) + " item" + (node_.size() == 1 ? "" : "s");
  if (node_.IsMap()) return "a mapping";
  return "an unknown node";
}

void YamlValue::fail(const std::string& expected) const {
  throw io::InputError(location(), key_path_, expected, describe());
}
void YamlValue::fail_message(const std::string& message) const {
  throw io::InputError(location(), key_path_, message);
}

namespace {
// yaml-cpp tags quoted scalars "!": '5' is text, not the number 5.
bool quoted_scalar(const YAML::Node& node) { return node.IsScalar() && node.Tag() == "!"; }
}  // namespace

double YamlValue::as_number() const {
  if (!node_.IsScalar()) fail("a number");
  if (quoted_scalar(node_)) fail("a number (without quotes)");
  const std::string& s = node_.Scalar();
  static const std::vector<std::string> non_finite{".inf", "+.inf", "-.inf", ".Inf", "-.Inf", ".INF", "-.INF",
                                                   ".nan", ".NaN",  ".NAN",  "inf",  "-inf",  "nan",  "NaN"};
  if (std::find(non_finite.begin(), non_finite.end(), s) != non_finite.end()) fail("a finite number");
  double value = 0.0;
  const char* begin = s.data();
  const char* end = s.data() + s.size();
  if (begin != end && *begin == '+') ++begin;
  const auto [ptr, ec] = std::from_chars(begin, end, value);
  if (ec == std::errc::result_out_of_range) fail("a finite number");
  if (ec != std::errc() || ptr != end || begin == end) fail("a number");
  if (!std::isfinite(value)) fail("a finite number");
  return value;
}

double YamlValue::as_number_at_least(double lower, bool inclusive) const {
  const double v = as_number();
  if (inclusive ? v < lower : v <= lower)
    throw io::InputError(location(), key_path_,
                         std::string("a number ") + (inclusive ? ">= " : "> ") + io::format_number(lower),
                         io::format_number(v));
  return v;
}

std::int64_t YamlValue::as_integer() const {
  if (!node_.IsScalar()) fail("an integer");
  if (quoted_scalar(node_)) fail("an integer (without quotes)");
  const std::string& s = node_.Scalar();
  std::int64_t value = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  if (ec == std::errc::result_out_of_range) fail("an integer that fits 64 bits");
  if (ec != std::errc() || ptr != s.data() + s.size() || s.empty()) fail("an integer");
  return value;
}

std::int64_t YamlValue::as_whole_number() const {
  if (!node_.IsScalar()) fail("a whole number");
  if (quoted_scalar(node_)) fail("a whole number (without quotes)");
  const std::string& s = node_.Scalar();
  std::int64_t value = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  if (ec == std::errc() && ptr == s.data() + s.size() && !s.empty()) return value;
  // 1e8, 1.5e3: a whole number written as a float, exact below 2^53.
  double number = 0.0;
  try {
    number = as_number();
  } catch (const io::InputError&) {
    fail("a whole number");
  }
  if (std::trunc(number) != number || !(std::abs(number) <= 9007199254740992.0))
    fail("a whole number (at most 2^53 when written with a fraction or an exponent)");
  return static_cast<std::int64_t>(number);
}

std::uint64_t YamlValue::as_unsigned() const {
  if (!node_.IsScalar()) fail("an integer >= 0");
  if (quoted_scalar(node_)) fail("an integer >= 0 (without quotes)");
  const std::string& s = node_.Scalar();
  std::uint64_t value = 0;
  const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), value);
  if (!s.empty() && s[0] == '-') fail("an integer >= 0");
  if (ec == std::errc::result_out_of_range) fail("an integer from 0 to 18446744073709551615");
  if (ec != std::errc() || ptr != s.data() + s.size() || s.empty()) fail("an integer >= 0");
  return value;
}

bool YamlValue::as_bool() const {
  if (node_.IsScalar()) {
    const std::string& s = node_.Scalar();
    if (s == "true" || s == "True" || s == "yes") return true;
    if (s == "false" || s == "False" || s == "no") return false;
  }
  fail("true or false");
}

std::string YamlValue::as_string() const {
  if (!node_.IsScalar()) fail("a text value");
  return node_.Scalar();
}

std::string YamlValue::as_choice(std::initializer_list<std::string_view> choices) const {
  return as_choice(std::vector<std::string_view>(choices));
}

std::string YamlValue::as_choice(const std::vector<std::string_view>& choices) const {
  std::string expected = "one of";
  for (auto c : choices) expected += std::string(expected.size() > 6 ? ", " : " ") + std::string(c);
  if (!node_.IsScalar()) fail(expected);
  const std::string s = node_.Scalar();
  for (auto c : choices)
    if (s == c) return s;
  fail(expected);
}

std::vector<YamlValue> YamlValue::items() const {
  if (!node_.IsSequence()) fail("a list");
  std::vector<YamlValue> out;
  out.reserve(node_.size());
  for (std::size_t i = 0; i < node_.size(); ++i)
    out.emplace_back(node_[i], key_path_ + "[" + value_text(i) + "]", file_);
  return out;
}

std::optional<YamlValue> YamlValue::find(std::string_view key) const {
  if (!node_.IsMap()) fail("a mapping");
  const std::string k(key);
  const std::string child_path = key_path_.empty() ? k : key_path_ + "." + k;
  for (auto it = node_.begin(); it != node_.end(); ++it)
    if (it->first.IsScalar() && it->first.Scalar() == k) return YamlValue(it->second, child_path, file_);
  return std::nullopt;
}

YamlValue YamlValue::at(std::string_view key) const {
  auto v = find(key);
  if (!v) {
    const std::string k(key);
    throw io::InputError(location(), key_path_.empty() ? k : key_path_ + "." + k,
                         "a value (the key is required)", "no such key");
  }
  return *v;
}

std::size_t edit_distance(std::string_view a, std::string_view b) {
  std::vector<std::size_t> row(b.size() + 1);
  for (std::size_t j = 0; j <= b.size(); ++j) row[j] = j;
  for (std::size_t i = 1; i <= a.size(); ++i) {
    std::size_t diagonal = row[0];
    row[0] = i;
    for (std::size_t j = 1; j <= b.size(); ++j) {
      const std::size_t up = row[j];
      row[j] = std::min({row[j] + 1, row[j - 1] + 1, diagonal + (a[i - 1] == b[j - 1] ? 0 : 1)});
      diagonal = up;
    }
  }
  return row[b.size()];
}

void YamlValue::expect_keys(std::initializer_list<std::string_view> allowed) const {
  expect_keys(std::vector<std::string_view>(allowed));
}

void YamlValue::expect_keys(const std::vector<std::string_view>& allowed) const {
  if (!node_.IsMap()) fail("a mapping");
  for (auto it = node_.begin(); it != node_.end(); ++it) {
    const std::string key = it->first.IsScalar() ? it->first.Scalar() : std::string("?");
    if (std::find(allowed.begin(), allowed.end(), key) != allowed.end()) continue;
    std::string_view best;
    std::size_t best_distance = 3;  // suggest only near misses
    for (auto candidate : allowed) {
      const std::size_t d = edit_distance(key, candidate);
      if (d < best_distance) best = candidate, best_distance = d;
    }
    std::string known;
    for (auto candidate : allowed) known += (known.empty() ? "" : ", ") + std::string(candidate);
    const YamlValue key_node(it->first, key_path_.empty() ? key : key_path_ + "." + key, file_);
    std::string message = "unknown key";
    if (!best.empty()) message += " (did you mean '" + std::string(best) + "'?)";
    message += "; expected one of: " + known;
    key_node.fail_message(message);
  }
}

Eigen::VectorXd YamlValue::as_vector(int expected_size) const {
  const auto list = items();
  if (expected_size >= 0 && static_cast<int>(list.size()) != expected_size)
    fail("a list of " + value_text(expected_size) + " number" + (expected_size == 1 ? "" : "s"));
  Eigen::VectorXd v(static_cast<Eigen::Index>(list.size()));
  for (std::size_t i = 0; i < list.size(); ++i) v[static_cast<Eigen::Index>(i)] = list[i].as_number();
  return v;
}

Eigen::MatrixXd YamlValue::as_points(int dimension, int min_count) const {
  const auto list = items();
  if (static_cast<int>(list.size()) < min_count)
    fail("a list of at least " + value_text(min_count) + " point" + (min_count == 1 ? "" : "s"));
  if (list.empty()) return Eigen::MatrixXd(std::max(dimension, 0), 0);
  if (dimension < 0) {
    if (!list[0].is_sequence() || list[0].node().size() == 0) list[0].fail("a point [x, y, ...]");
    dimension = static_cast<int>(list[0].node().size());
  }
  Eigen::MatrixXd points(dimension, static_cast<Eigen::Index>(list.size()));
  for (std::size_t i = 0; i < list.size(); ++i) {
    if (!list[i].is_sequence() || static_cast<int>(list[i].node().size()) != dimension)
      list[i].fail("a point of " + value_text(dimension) + " coordinates");
    points.col(static_cast<Eigen::Index>(i)) = list[i].as_vector(dimension);
  }
  return points;
}

Eigen::MatrixXd YamlValue::as_matrix(int rows, int cols) const {
  const auto list = items();
  const std::string shape = value_text(rows) + "x" + value_text(cols) + " matrix (a list of " +
                            value_text(rows) + " rows of " + value_text(cols) + ")";
  if (static_cast<int>(list.size()) != rows) fail("a " + shape);
  Eigen::MatrixXd m(rows, cols);
  for (int r = 0; r < rows; ++r) {
    if (!list[r].is_sequence() || static_cast<int>(list[r].node().size()) != cols)
      list[r].fail("a row of " + value_text(cols) + " numbers");
    m.row(r) = list[r].as_vector(cols).transpose();
  }
  return m;
}

namespace {

// A control byte other than tab/newline/return, or bytes that are not UTF-8: a binary file.
// The position is reported, the bytes are not echoed.
void require_text(const std::string& text, const std::string& name) {
  int line = 1, column = 1;
  for (std::size_t i = 0; i < text.size();) {
    const auto c = static_cast<unsigned char>(text[i]);
    std::size_t length = 1;
    bool ok = true;
    if (c == '\n') {
      ++line, column = 1, ++i;
      continue;
    }
    if (c < 0x20)
      ok = c == '\t' || c == '\r';
    else if (c == 0x7f)
      ok = false;
    else if (c >= 0x80) {
      length = c >= 0xf0 && c <= 0xf4 ? 4 : c >= 0xe0 ? 3 : c >= 0xc2 && c < 0xe0 ? 2 : 0;
      ok = length > 0 && c < 0xf5 && i + length <= text.size();
      for (std::size_t k = 1; ok && k < length; ++k)
        ok = (static_cast<unsigned char>(text[i + k]) & 0xc0) == 0x80;
    }
    if (!ok) {
      char code[8];
      std::snprintf(code, sizeof code, "0x%02x", c);
      throw io::InputError({name, line, column}, "",
                           std::string("not a text file (byte ") + code + " here); expected a YAML scenario");
    }
    i += length;
    ++column;
  }
}

// yaml-cpp keeps both entries of a repeated key and lookups see the first: refuse instead.
void reject_duplicate_keys(const YAML::Node& node, const std::string& name) {
  if (node.IsMap()) {
    std::vector<std::pair<std::string, YAML::Mark>> seen;
    for (auto it = node.begin(); it != node.end(); ++it) {
      if (it->first.IsScalar()) {
        const std::string key = it->first.Scalar();
        for (const auto& [k, mark] : seen)
          if (k == key) {
            const YAML::Mark here = it->first.Mark();
            throw io::InputError({name, here.line + 1, here.column + 1}, key,
                                 "duplicate key (first given at line " + value_text(mark.line + 1) + ")");
          }
        seen.emplace_back(key, it->first.Mark());
      }
      reject_duplicate_keys(it->second, name);
    }
  } else if (node.IsSequence()) {
    for (const auto& item : node) reject_duplicate_keys(item, name);
  }
}

// The line of the `---` that starts the second document (0 if not found): the first `---`
// line after some content, or the second `---` line if the text begins with one.
int second_document_line(const std::string& text) {
  int line = 0;
  bool content = false;
  std::size_t pos = 0;
  while (pos < text.size()) {
    const std::size_t eol = std::min(text.find('\n', pos), text.size());
    const std::string_view l(text.data() + pos, eol - pos);
    ++line;
    const bool marker =
        l.substr(0, 3) == "---" && (l.size() == 3 || l[3] == ' ' || l[3] == '\t' || l[3] == '\r');
    if (marker && content) return line;
    const std::size_t first = l.find_first_not_of(" \t\r");
    if (marker || (first != std::string_view::npos && l[first] != '#' && l.substr(0, 1) != "%"))
      content = true;
    pos = eol + 1;
  }
  return 0;
}

YamlValue parse(const std::string& text, const std::string& name) {
  auto file = std::make_shared<const std::string>(name);
  require_text(text, name);
  try {
    // A scenario is one document: a second one after `---` would be ignored by YAML::Load.
    // Found by scanning the text, not by YAML::LoadAll: yaml-cpp 0.7's LoadAll never returns
    // on some malformed input (found by fuzz_scenario).
    YAML::Node root = YAML::Load(text);
    if (const int line = second_document_line(text); line > 0)
      throw io::InputError({name, line, 1}, "",
                           "expected one YAML document, got a second one (after '---'); a scenario is one "
                           "document: put each scenario in its own file");
    reject_duplicate_keys(root, name);
    return YamlValue(root, "", file);
  } catch (const YAML::Exception& e) {
    io::SourceLocation where{name, e.mark.line >= 0 ? e.mark.line + 1 : 0,
                             e.mark.column >= 0 ? e.mark.column + 1 : 0};
    throw io::InputError(where, "", "YAML syntax error: " + e.msg);
  }
}
}  // namespace

std::string read_yaml_source(const std::string& path) {
  std::ostringstream buffer;
  if (path == "-") {  // standard input, named "<stdin>" in messages
    buffer << std::cin.rdbuf();
    return buffer.str();
  }
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw io::InputError({path, 0, 0}, "", "expected a file, got a directory");
  std::ifstream in(path, std::ios::binary);
  if (!in) throw io::InputError({path, 0, 0}, "", "cannot open the file for reading");
  buffer << in.rdbuf();
  return buffer.str();
}

YamlValue load_yaml_file(const std::string& path) {
  return parse(read_yaml_source(path), path == "-" ? "<stdin>" : path);
}

YamlValue load_yaml_text(const std::string& text, const std::string& name) { return parse(text, name); }

}  // namespace dcoupling::scenario
