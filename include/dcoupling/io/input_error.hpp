#pragma once
/// Bad input from a file: where it is, which key, what was expected and what came.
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

}  // namespace dcoupling::io
