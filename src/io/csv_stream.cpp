#include "dcoupling/io/csv_stream.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cerrno>
#include <charconv>
#include <cstdlib>
#include <cstring>
#include <stdexcept>

namespace dcoupling::io {

FileSource::FileSource(const std::string& path) : name_(path == "-" ? "<stdin>" : path) {
  if (path == "-") {
    fd_ = 0;
    return;
  }
  do {
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  } while (fd_ < 0 && errno == EINTR);
  if (fd_ < 0)
    throw InputError(SourceLocation{path, 0, 0}, "", std::string("cannot open: ") + std::strerror(errno));
  owned_ = true;
  struct stat info {};
  if (::fstat(fd_, &info) == 0 && S_ISDIR(info.st_mode)) {
    ::close(fd_);
    owned_ = false;
    throw InputError(SourceLocation{path, 0, 0}, "", "expected a file, got a directory");
  }
}

FileSource::~FileSource() {
  if (owned_) ::close(fd_);
}

std::size_t FileSource::read(char* buffer, std::size_t capacity) {
  for (;;) {
    const ssize_t n = ::read(fd_, buffer, capacity);
    if (n >= 0) return static_cast<std::size_t>(n);
    if (errno != EINTR) throw std::runtime_error(name_ + ": read failed: " + std::strerror(errno));
  }
}

std::size_t MemorySource::read(char* buffer, std::size_t capacity) {
  const std::size_t n = std::min({capacity, chunk_, data_.size() - position_});
  std::memcpy(buffer, data_.data() + position_, n);
  position_ += n;
  return n;
}

void FdSink::write(std::string_view bytes) {
  while (!bytes.empty()) {
    const ssize_t n = ::write(fd_, bytes.data(), bytes.size());
    if (n < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error(name_ + ": write failed: " + std::strerror(errno));
    }
    bytes.remove_prefix(static_cast<std::size_t>(n));
  }
}

CsvScanner::CsvScanner(ByteSource& source, std::string file_name, std::size_t buffer_bytes)
    : source_(source), file_name_(std::move(file_name)), buffer_(std::max<std::size_t>(buffer_bytes, 2)) {
  fields_.reserve(16);
}

bool CsvScanner::fill() {
  if (eof_) return false;
  if (begin_ > 0) {  // keep the unfinished line at the front
    std::memmove(buffer_.data(), buffer_.data() + begin_, end_ - begin_);
    end_ -= begin_;
    scanned_ -= begin_;
    begin_ = 0;
  }
  if (end_ == buffer_.size())
    throw InputError(SourceLocation{file_name_, line_ + 1, 0}, "",
                     "expected lines of at most " + value_text(buffer_.size()) + " bytes, got a longer one");
  if (before_read_) before_read_();
  const std::size_t n = source_.read(buffer_.data() + end_, buffer_.size() - end_);
  bytes_read_ += n;
  end_ += n;
  if (n == 0) eof_ = true;
  return n > 0;
}

bool CsvScanner::next() {
  for (;;) {
    const char* base = buffer_.data();
    const void* newline = std::memchr(base + scanned_, '\n', end_ - scanned_);
    std::size_t line_end;
    std::size_t after;
    if (newline) {
      line_end = static_cast<std::size_t>(static_cast<const char*>(newline) - base);
      after = line_end + 1;
    } else {
      scanned_ = end_;
      if (fill()) continue;
      if (begin_ == end_) return false;
      line_end = after = end_;  // last line without a newline
    }
    std::size_t line_begin = begin_;
    begin_ = scanned_ = after;
    ++line_;
    if (line_end > line_begin && base[line_end - 1] == '\r') --line_end;
    if (first_line_) {
      first_line_ = false;
      if (line_end - line_begin >= 3 && std::memcmp(base + line_begin, "\xEF\xBB\xBF", 3) == 0)
        line_begin += 3;
    }
    line_text_ = std::string_view(base + line_begin, line_end - line_begin);
    if (line_text_.find_first_not_of(" \t") == std::string_view::npos) continue;
    fields_.clear();
    std::string_view rest = line_text_;
    for (;;) {
      const std::size_t comma = rest.find(',');
      std::string_view f = rest.substr(0, comma);
      while (!f.empty() && (f.front() == ' ' || f.front() == '\t')) f.remove_prefix(1);
      while (!f.empty() && (f.back() == ' ' || f.back() == '\t')) f.remove_suffix(1);
      fields_.push_back(f);
      if (comma == std::string_view::npos) break;
      rest.remove_prefix(comma + 1);
    }
    return true;
  }
}

SourceLocation CsvScanner::where(std::size_t i) const {
  const auto column = i < fields_.size() ? static_cast<int>(fields_[i].data() - line_text_.data()) + 1 : 0;
  return {file_name_, line_, column};
}

bool parse_number(std::string_view text, double& value) {
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  if (text.empty()) return false;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  if (ec == std::errc::result_out_of_range && ptr == text.data() + text.size()) {
    // Rare: strtod gives +-inf on overflow (reported as not finite) and 0 or a subnormal on underflow.
    value = std::strtod(std::string(text).c_str(), nullptr);
    return true;
  }
  return ec == std::errc() && ptr == text.data() + text.size();
}

bool parse_integer(std::string_view text, std::int64_t& value) {
  if (!text.empty() && text.front() == '+') text.remove_prefix(1);
  if (text.empty()) return false;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), value);
  return ec == std::errc() && ptr == text.data() + text.size();
}

std::string quote_field(std::string_view text) {
  if (text.empty()) return "an empty field";
  const bool shorten = text.size() > 40;
  std::string quoted(1, '\'');
  quoted.append(shorten ? text.substr(0, 37) : text);
  if (shorten) quoted.append("...");
  quoted.push_back('\'');
  return quoted;
}

}  // namespace dcoupling::io
