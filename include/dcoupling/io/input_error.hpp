#pragma once
/// Bad input from a file: where it is, which key, what was expected and what came.
#include <exception>
#include <stdexcept>
#include <string>

namespace dcoupling::io {

struct SourceLocation {
  std::string file;
  int line = 0;    ///< 1-based; 0 when unknown
  int column = 0;  ///< 1-based; 0 when unknown
};

class InputError : public std::runtime_error {
 public:
  /// Message: "FILE:LINE:COL: key: expected ..., got ..." (parts that are unknown left out).
  InputError(SourceLocation where, std::string key, std::string expected, std::string got);
  /// A message that is not of the expected/got shape (still prefixed by the location).
  InputError(SourceLocation where, std::string key, std::string message);

  const SourceLocation& where() const { return where_; }
  const std::string& key() const { return key_; }
  /// The message without the location and key prefix (for structured reports).
  const std::string& message() const { return message_; }

 private:
  SourceLocation where_;
  std::string key_;
  std::string message_;
};

std::string format_location(const SourceLocation& where);

/// How a source of rows names a bad value: a file by FILE:LINE:COL (InputError), columns in
/// memory by NAME['column'][row] (InvalidInput whose entry is the 0-based row).
class RowNaming {
 public:
  static RowNaming file(std::string name) { return RowNaming(std::move(name), false); }
  static RowNaming table(std::string name) { return RowNaming(std::move(name), true); }
  const std::string& source() const { return source_; }
  bool is_table() const { return table_; }
  /// Another row in a message: "line 7" (a file's) or "row 5" (a table's).
  std::string row(int where) const;
  /// What a message about a whole row starts with: "FILE:LINE" or "NAME[ROW]".
  std::string at(int where) const;
  /// The error about `key` of the row at `where`; column: a file's, 1-based (0: unknown).
  std::exception_ptr error(int where, int column, const std::string& key, const std::string& expected,
                           const std::string& got) const;
  [[noreturn]] void fail(int where, int column, const std::string& key, const std::string& expected,
                         const std::string& got) const;
  /// About the whole table (no row): "FILE: key: ..." or "NAME['key']: ...".
  [[noreturn]] void fail_table(const std::string& key, const std::string& expected,
                               const std::string& got) const;

 private:
  RowNaming(std::string source, bool table) : source_(std::move(source)), table_(table) {}
  std::string source_;
  bool table_ = false;
};

}  // namespace dcoupling::io
