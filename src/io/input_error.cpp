#include "dcoupling/io/input_error.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <algorithm>

#include "dcoupling/core/invalid_input.hpp"

namespace dcoupling::io {

std::string format_location(const SourceLocation& where) {
  std::string out = where.file.empty() ? std::string("<input>") : where.file;
  if (where.line > 0) out.append(1, ':').append(value_text(where.line));
  if (where.line > 0 && where.column > 0) out.append(1, ':').append(value_text(where.column));
  return out;
}

namespace {
std::string compose(const SourceLocation& where, const std::string& key, const std::string& body) {
  return format_location(where) + ": " + (key.empty() ? "" : key + ": ") + body;
}
}  // namespace

InputError::InputError(SourceLocation where, std::string key, std::string expected, std::string got)
    : std::runtime_error(compose(where, key, "expected " + expected + ", got " + got)),
      where_(std::move(where)),
      key_(std::move(key)),
      message_("expected " + expected + ", got " + got) {}

InputError::InputError(SourceLocation where, std::string key, std::string message)
    : std::runtime_error(compose(where, key, message)),
      where_(std::move(where)),
      key_(std::move(key)),
      message_(std::move(message)) {}

std::string RowNaming::row(int where) const { return (table_ ? "row " : "line ") + value_text(where); }

std::string RowNaming::at(int where) const {
  return table_ ? source_ + "[" + value_text(where) + "]" : source_ + ":" + value_text(where);
}

std::exception_ptr RowNaming::error(int where, int column, const std::string& key,
                                    const std::string& expected, const std::string& got) const {
  if (!table_)
    return std::make_exception_ptr(InputError(SourceLocation{source_, where, column}, key, expected, got));
  const std::string field = key.empty() ? source_ : source_ + "['" + key + "']";
  return std::make_exception_ptr(
      InvalidInput(field, {static_cast<std::size_t>(std::max(where, 0))}, expected, got));
}

void RowNaming::fail(int where, int column, const std::string& key, const std::string& expected,
                     const std::string& got) const {
  std::rethrow_exception(error(where, column, key, expected, got));
}

void RowNaming::fail_table(const std::string& key, const std::string& expected,
                           const std::string& got) const {
  if (!table_) throw InputError(SourceLocation{source_, 0, 0}, key, expected, got);
  throw InvalidInput(key.empty() ? source_ : source_ + "['" + key + "']", expected, got);
}

}  // namespace dcoupling::io
