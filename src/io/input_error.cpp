#include "dcoupling/io/input_error.hpp"

namespace dcoupling::io {

std::string format_location(const SourceLocation& where) {
  std::string out = where.file.empty() ? std::string("<input>") : where.file;
  if (where.line > 0) out.append(1, ':').append(std::to_string(where.line));
  if (where.line > 0 && where.column > 0) out.append(1, ':').append(std::to_string(where.column));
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

}  // namespace dcoupling::io
