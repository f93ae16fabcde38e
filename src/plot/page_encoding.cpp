// What the pages are made of besides their data: JSON files read with located errors, base64
// of the float32 blocks, JSON safe inside <script>, HTML text (src/plot/view_pages.hpp).
#include <algorithm>
#include <bit>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "dcoupling/io/input_error.hpp"
#include "view_pages.hpp"

namespace dcoupling::plot::detail {
namespace fs = std::filesystem;
using nlohmann::json;

json read_json_file(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw io::InputError({path.string(), 0, 0}, "", "cannot open the file for reading");
  std::ostringstream text;
  text << in.rdbuf();
  try {
    return json::parse(text.str());
  } catch (const json::parse_error& e) {
    // nlohmann counts bytes; the line is what a reader looks for.
    const std::string s = text.str();
    const std::size_t at = std::min<std::size_t>(e.byte == 0 ? 0 : e.byte - 1, s.size());
    const int line =
        1 + static_cast<int>(std::count(s.begin(), s.begin() + static_cast<std::ptrdiff_t>(at), '\n'));
    const std::size_t line_start = s.rfind('\n', at == 0 ? 0 : at - 1);
    const int column = static_cast<int>(at - (line_start == std::string::npos ? 0 : line_start + 1)) + 1;
    throw io::InputError({path.string(), line, column}, "", "valid JSON (" + std::string(e.what()) + ")");
  }
}

std::string base64(const void* data, std::size_t size) {
  static const char table[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  const auto* bytes = static_cast<const unsigned char*>(data);
  std::string out;
  out.reserve((size + 2) / 3 * 4);
  std::size_t i = 0;
  for (; i + 2 < size; i += 3) {
    const unsigned v = (bytes[i] << 16) | (bytes[i + 1] << 8) | bytes[i + 2];
    out += table[v >> 18], out += table[(v >> 12) & 63], out += table[(v >> 6) & 63], out += table[v & 63];
  }
  if (i < size) {
    const unsigned v = (bytes[i] << 16) | (i + 1 < size ? bytes[i + 1] << 8 : 0);
    out += table[v >> 18], out += table[(v >> 12) & 63];
    out += i + 1 < size ? table[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

static_assert(std::endian::native == std::endian::little, "the page reads little-endian float32");

std::string base64_floats(const std::vector<float>& values) {
  return base64(values.data(), values.size() * sizeof(float));
}
std::string base64_doubles(const std::vector<double>& values) {
  return base64(values.data(), values.size() * sizeof(double));
}

// JSON inside <script type="application/json">: no '<' may start a closing tag.
std::string script_json(const json& value) {
  const std::string text = value.dump(-1, ' ', false, json::error_handler_t::replace);
  std::string out;
  out.reserve(text.size());
  for (char c : text) {
    if (c == '<')
      out += "\\u003c";
    else
      out += c;
  }
  return out;
}

std::string html_escape(const std::string& s) {
  std::string out;
  for (char c : s) {
    switch (c) {
      case '&': out += "&amp;"; break;
      case '<': out += "&lt;"; break;
      case '>': out += "&gt;"; break;
      case '"': out += "&quot;"; break;
      default: out += c;
    }
  }
  return out;
}

}  // namespace dcoupling::plot::detail
