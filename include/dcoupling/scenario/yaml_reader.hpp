#pragma once
/// Strict, located reading of YAML: every value knows its file, line, column and key path,
/// so any complaint reads "FILE:LINE:COL: key.path: expected ..., got ...".
#include <yaml-cpp/yaml.h>

#include <Eigen/Core>
#include <cstdint>
#include <initializer_list>
#include <memory>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "dcoupling/io/input_error.hpp"

namespace dcoupling::scenario {

class YamlValue {
 public:
  YamlValue(YAML::Node node, std::string key_path, std::shared_ptr<const std::string> file);

  const std::string& key_path() const { return key_path_; }
  io::SourceLocation location() const;
  const YAML::Node& node() const { return node_; }

  bool is_map() const { return node_.IsMap(); }
  bool is_sequence() const { return node_.IsSequence(); }
  bool is_scalar() const { return node_.IsScalar(); }
  bool is_null() const { return node_.IsNull(); }

  /// How the value looks, for "got ...": "the text 'abc'", "a list of 3 items", "a mapping".
  std::string describe() const;
  [[noreturn]] void fail(const std::string& expected) const;
  [[noreturn]] void fail_message(const std::string& message) const;

  double as_number() const;  ///< finite number
  double as_number_at_least(double lower, bool inclusive = true) const;
  std::int64_t as_integer() const;
  /// An integer, or a whole number written as a float (1e8, 2.5e3) up to 2^53.
  std::int64_t as_whole_number() const;
  std::uint64_t as_unsigned() const;
  bool as_bool() const;
  std::string as_string() const;
  /// One of `choices`.
  std::string as_choice(std::initializer_list<std::string_view> choices) const;
  std::string as_choice(const std::vector<std::string_view>& choices) const;

  std::vector<YamlValue> items() const;  ///< a sequence's items (fails otherwise)
  std::optional<YamlValue> find(std::string_view key) const;
  YamlValue at(std::string_view key) const;  ///< required key
  /// Fails on any key outside `allowed`, suggesting the nearest allowed key.
  void expect_keys(std::initializer_list<std::string_view> allowed) const;
  void expect_keys(const std::vector<std::string_view>& allowed) const;

  /// A list of numbers; size checked when expected_size >= 0.
  Eigen::VectorXd as_vector(int expected_size = -1) const;
  /// A list of points [[..], [..]] -> n x count matrix (one point per column); every point
  /// has `dimension` coordinates (or the first point's count when dimension < 0).
  Eigen::MatrixXd as_points(int dimension = -1, int min_count = 1) const;
  /// A list of rows -> rows x cols matrix (square when cols < 0 and rows given).
  Eigen::MatrixXd as_matrix(int rows, int cols) const;

 private:
  YAML::Node node_;
  std::string key_path_;
  std::shared_ptr<const std::string> file_;
};

/// Parses `path` ("-": standard input, named "<stdin>" in messages); throws io::InputError with
/// the line and column on a syntax error.
YamlValue load_yaml_file(const std::string& path);
/// The text load_yaml_file parses (same "-" and error rules), for callers that keep it.
std::string read_yaml_source(const std::string& path);
/// Parses text (for tests and fuzzing); `name` is used in messages.
YamlValue load_yaml_text(const std::string& text, const std::string& name = "<text>");

}  // namespace dcoupling::scenario
