#pragma once
/// Fast streaming CSV: bytes in from a file, a pipe or memory; lines split into fields as
/// string_views into one fixed buffer (no allocation per row); bytes out through a sink.
///
/// A source's read() returns whatever is available (a pipe does not wait for a full
/// buffer), so a scanner over standard input hands out each line as soon as it arrives.
#include <cstdint>
#include <functional>
#include <string>
#include <string_view>
#include <vector>

#include "dcoupling/io/input_error.hpp"

namespace dcoupling::io {

class ByteSource {
 public:
  virtual ~ByteSource() = default;
  /// Up to `capacity` bytes into `buffer`; 0 only at the end of input.
  /// Throws std::runtime_error on a read error.
  virtual std::size_t read(char* buffer, std::size_t capacity) = 0;
};

/// A file by path, or standard input for "-".
class FileSource final : public ByteSource {
 public:
  /// Throws InputError ("PATH: cannot open: REASON") when the file cannot be opened.
  explicit FileSource(const std::string& path);
  ~FileSource() override;
  FileSource(const FileSource&) = delete;
  FileSource& operator=(const FileSource&) = delete;
  std::size_t read(char* buffer, std::size_t capacity) override;
  /// The path, or "<stdin>".
  const std::string& name() const { return name_; }

 private:
  int fd_ = -1;
  bool owned_ = false;
  std::string name_;
};

/// Bytes from memory; `chunk` limits each read (tests use it to cut lines across reads).
class MemorySource final : public ByteSource {
 public:
  explicit MemorySource(std::string_view data, std::size_t chunk = static_cast<std::size_t>(-1))
      : data_(data), chunk_(chunk) {}
  std::size_t read(char* buffer, std::size_t capacity) override;

 private:
  std::string_view data_;
  std::size_t chunk_;
  std::size_t position_ = 0;
};

class ByteSink {
 public:
  virtual ~ByteSink() = default;
  /// Writes all of `bytes`; throws std::runtime_error when it cannot.
  virtual void write(std::string_view bytes) = 0;
};

/// A file descriptor (standard output: 1). Does not close it.
class FdSink final : public ByteSink {
 public:
  explicit FdSink(int fd, std::string name) : fd_(fd), name_(std::move(name)) {}
  void write(std::string_view bytes) override;

 private:
  int fd_;
  std::string name_;
};

class StringSink final : public ByteSink {
 public:
  void write(std::string_view bytes) override { text.append(bytes); }
  std::string text;
};

/// Lines and comma-separated fields. Fields are trimmed of spaces and tabs; a trailing
/// '\r' (CRLF files) and a UTF-8 byte-order mark on the first line are dropped; lines that
/// are empty or blank are skipped (line numbers still count them). No quoting: a field is
/// everything between two commas.
class CsvScanner {
 public:
  static constexpr std::size_t kDefaultBufferBytes = std::size_t{1} << 20;

  /// `file_name` is used in error locations. A line longer than `buffer_bytes` is an
  /// InputError.
  CsvScanner(ByteSource& source, std::string file_name, std::size_t buffer_bytes = kDefaultBufferBytes);

  /// Called before each read of the source, which may block until input arrives: the
  /// place to flush output downstream so a pipeline sees every finished result.
  void set_before_read(std::function<void()> hook) { before_read_ = std::move(hook); }

  /// Advances to the next non-blank line; false at the end of input.
  bool next();

  int line() const { return line_; }
  std::size_t field_count() const { return fields_.size(); }
  std::string_view field(std::size_t i) const { return fields_[i]; }
  std::string_view line_text() const { return line_text_; }
  /// Location of field i: file, line, 1-based column of its first character.
  SourceLocation where(std::size_t i) const;
  SourceLocation where_line() const { return {file_name_, line_, 0}; }
  const std::string& file_name() const { return file_name_; }
  /// Bytes taken from the source so far.
  std::uint64_t bytes_read() const { return bytes_read_; }

 private:
  bool fill();  // false at end of input

  ByteSource& source_;
  std::string file_name_;
  std::vector<char> buffer_;
  std::size_t begin_ = 0, end_ = 0, scanned_ = 0;
  bool eof_ = false;
  bool first_line_ = true;
  int line_ = 0;
  std::uint64_t bytes_read_ = 0;
  std::string_view line_text_;
  std::vector<std::string_view> fields_;
  std::function<void()> before_read_;
};

/// Whole-field numbers ("+" allowed, no spaces inside); false when the text is not one.
bool parse_number(std::string_view text, double& value);
bool parse_integer(std::string_view text, std::int64_t& value);

/// A field for messages: 'text' (shortened past 40 characters), or "an empty field".
std::string quote_field(std::string_view text);

}  // namespace dcoupling::io
