#pragma once
// One CSV file of a run or sweep folder read line by line for the viewer's pages (html_view.cpp),
// with located errors. Internal to src/plot.
#include <algorithm>
#include <charconv>
#include <filesystem>
#include <fstream>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "dcoupling/io/input_error.hpp"

namespace dcoupling::plot::detail {

/// One CSV file read line by line: the header's column names, then rows split on commas.
class CsvReader {
 public:
  explicit CsvReader(const std::filesystem::path& path) : path_(path), in_(path, std::ios::binary) {
    if (!in_) throw io::InputError({path_.string(), 0, 0}, "", "cannot open the file for reading");
    in_.rdbuf()->pubsetbuf(buffer_.data(), static_cast<std::streamsize>(buffer_.size()));
    std::string header;
    if (!std::getline(in_, header))
      throw io::InputError({path_.string(), 1, 1}, "header", "a header line", "an empty file");
    line_ = 1;
    strip(header);
    std::size_t begin = 0;
    for (;;) {
      const std::size_t comma = header.find(',', begin);
      names_.push_back(header.substr(begin, comma == std::string::npos ? std::string::npos : comma - begin));
      if (comma == std::string::npos) break;
      begin = comma + 1;
    }
  }
  const std::vector<std::string>& names() const { return names_; }
  std::optional<std::size_t> column(const std::string& name) const {
    const auto it = std::find(names_.begin(), names_.end(), name);
    if (it == names_.end()) return std::nullopt;
    return static_cast<std::size_t>(it - names_.begin());
  }
  std::size_t require(const std::string& name) const {
    if (const auto c = column(name)) return *c;
    std::string got;
    for (const auto& n : names_) got += (got.empty() ? "" : ",") + n;
    throw io::InputError({path_.string(), 1, 1}, "header", "a column '" + name + "'", "'" + got + "'");
  }
  /// The next non-empty row's fields (views into an internal buffer); false at the end.
  bool next() {
    for (;;) {
      if (!std::getline(in_, text_)) return false;
      ++line_;
      strip(text_);
      if (text_.empty()) continue;
      fields_.clear();
      std::size_t begin = 0;
      for (;;) {
        const std::size_t comma = text_.find(',', begin);
        const std::size_t end = comma == std::string::npos ? text_.size() : comma;
        fields_.emplace_back(text_.data() + begin, end - begin);
        if (comma == std::string::npos) break;
        begin = comma + 1;
      }
      if (fields_.size() != names_.size())
        throw io::InputError({path_.string(), line_, 1}, "row",
                             std::to_string(names_.size()) + " fields (as the header)",
                             std::to_string(fields_.size()));
      return true;
    }
  }
  std::string_view field(std::size_t c) const { return fields_[c]; }
  /// Field `c` as a number; nan/inf as written by a diverged run are accepted.
  double number(std::size_t c) const {
    const std::string_view s = fields_[c];
    double v = 0;
    const auto [ptr, ec] = std::from_chars(s.data(), s.data() + s.size(), v);
    if (s.empty() || ec != std::errc() || ptr != s.data() + s.size())
      throw io::InputError({path_.string(), line_, column_of(c)}, names_[c], "a number",
                           "'" + std::string(s) + "'");
    return v;
  }
  int line() const { return line_; }
  const std::filesystem::path& path() const { return path_; }
  int column_of(std::size_t c) const { return static_cast<int>(fields_[c].data() - text_.data()) + 1; }

 private:
  static void strip(std::string& s) {
    while (!s.empty() && (s.back() == '\r' || s.back() == '\n')) s.pop_back();
  }
  std::filesystem::path path_;
  std::vector<char> buffer_ = std::vector<char>(1 << 20);
  std::ifstream in_;
  std::vector<std::string> names_;
  std::string text_;
  std::vector<std::string_view> fields_;
  int line_ = 0;
};

}  // namespace dcoupling::plot::detail
