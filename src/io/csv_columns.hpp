#pragma once
// Column lookup and field checks the localization CSV readers share (anchor tables, the
// ranges reader). Private to src/io: not installed.
#include <cmath>
#include <map>
#include <string>

#include "dcoupling/core/shape_text.hpp"
#include "dcoupling/io/anchor_tables.hpp"
#include "dcoupling/io/csv_stream.hpp"
#include "dcoupling/io/input_error.hpp"
#include "dcoupling/io/number_format.hpp"

namespace dcoupling::io::csv_detail {

/// Column name -> field index of a header line.
class Header {
 public:
  Header(CsvScanner& scanner, const std::string& expected_columns) : scanner_(scanner) {
    if (!scanner.next())
      throw InputError(SourceLocation{scanner.file_name(), 0, 0}, "header",
                       "a header line with columns " + expected_columns, "an empty file");
    line_ = scanner.line();
    count_ = scanner.field_count();
    for (std::size_t i = 0; i < count_; ++i) {
      const std::string name(scanner.field(i));
      names_ += (i ? "," : "") + name;
      if (!columns_.emplace(name, static_cast<int>(i)).second)
        throw InputError(scanner.where(i), "header", "each column name once", "'" + name + "' twice");
    }
  }
  int find(const std::string& name) const {
    const auto it = columns_.find(name);
    return it == columns_.end() ? -1 : it->second;
  }
  int require(const std::string& name) const {
    const int i = find(name);
    if (i < 0)
      throw InputError(SourceLocation{scanner_.file_name(), line_, 0}, "header", "a column '" + name + "'",
                       "columns " + names_);
    return i;
  }
  std::size_t count() const { return count_; }
  const std::string& names() const { return names_; }
  int line() const { return line_; }

 private:
  CsvScanner& scanner_;
  std::map<std::string, int> columns_;
  std::size_t count_ = 0;
  std::string names_;
  int line_ = 0;
};

inline InputError wrong_field_count(const CsvScanner& scanner, std::size_t expected) {
  return InputError(
      scanner.where_line(), "", value_text(expected) + " comma-separated fields (as in the header)",
      value_text(scanner.field_count()) + " in '" + std::string(scanner.line_text().substr(0, 60)) +
          (scanner.line_text().size() > 60 ? "...'" : "'"));
}

/// A finite number from field i, or an InputError naming the column.
inline double finite_number(const CsvScanner& scanner, int i, const std::string& column) {
  double value = 0.0;
  const auto field = static_cast<std::size_t>(i);
  const std::string_view text = scanner.field(field);
  if (!parse_number(text, value))
    throw InputError(scanner.where(field), column, "a number (metres)", quote_field(text));
  if (!std::isfinite(value))
    throw InputError(scanner.where(field), column, "a finite number", quote_field(text));
  return value;
}

inline int known_anchor(const CsvScanner& scanner, int i, const AnchorTable& anchors) {
  const std::string_view id = scanner.field(static_cast<std::size_t>(i));
  const int index = anchors.ids.find(id);
  if (index < 0)
    throw InputError(scanner.where(static_cast<std::size_t>(i)), "anchor_id",
                     "one of the anchors in " + anchors.file + " (" + anchors.describe_ids() + ")",
                     quote_field(id));
  return index;
}

}  // namespace dcoupling::io::csv_detail
