#include "dcoupling/runtime/range_lines.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <nlohmann/json.hpp>

namespace dcoupling::runtime {

IdList IdList::numbered(int count) {
  std::vector<std::string> ids;
  for (int i = 0; i < count; ++i) ids.push_back(value_text(i));
  return IdList(std::move(ids));
}

int IdList::find(std::string_view id) const {
  for (std::size_t i = 0; i < ids_.size(); ++i)
    if (ids_[i] == id) return static_cast<int>(i);
  return -1;
}

std::string IdList::describe() const {
  std::string s;
  for (std::size_t i = 0; i < ids_.size() && i < 8; ++i) s += (i ? ", " : "") + ids_[i];
  if (ids_.size() > 8) s += ", ... (" + value_text(ids_.size()) + ")";
  return s;
}

namespace {

constexpr int kMaxFields = 32;

std::string_view trim(std::string_view s) {
  while (!s.empty() && (s.front() == ' ' || s.front() == '\t')) s.remove_prefix(1);
  while (!s.empty() && (s.back() == ' ' || s.back() == '\t' || s.back() == '\r')) s.remove_suffix(1);
  return s;
}

// Splits at commas into `fields`; returns the count (fields past kMaxFields are dropped).
int split(std::string_view line, std::array<std::string_view, kMaxFields>& fields) {
  int count = 0;
  for (;;) {
    const auto comma = line.find(',');
    if (count < kMaxFields) fields[static_cast<std::size_t>(count)] = trim(line.substr(0, comma));
    ++count;
    if (comma == std::string_view::npos) break;
    line.remove_prefix(comma + 1);
  }
  return count < kMaxFields ? count : kMaxFields;
}

bool parse_double(std::string_view s, double& out) {
  if (s.empty()) return false;
  const char* end = s.data() + s.size();
  const auto r = std::from_chars(s.data(), end, out);
  return r.ec == std::errc() && r.ptr == end && std::isfinite(out);
}

bool parse_int(std::string_view s, std::int64_t& out) {
  if (s.empty()) return false;
  const char* end = s.data() + s.size();
  const auto r = std::from_chars(s.data(), end, out);
  return r.ec == std::errc() && r.ptr == end;
}

LineKind fault_at(LineFault& fault, int column, const char* field, const char* expected,
                  std::string_view got) {
  fault = {column + 1, field, expected, got};
  return LineKind::malformed;
}

void append_view(std::string& out, std::string_view s) { out.append(s.data(), s.size()); }

void append_double(std::string& out, double value) {
  char buffer[32];
  const auto r = std::to_chars(buffer, buffer + sizeof buffer, value);
  out.append(buffer, r.ptr);
}

void append_vector(std::string& out, const Eigen::VectorXd& v) {
  out += '[';
  for (Eigen::Index i = 0; i < v.size(); ++i) {
    if (i) out += ", ";
    append_double(out, v[i]);
  }
  out += ']';
}

}  // namespace

RangeLineParser::RangeLineParser(IdList anchors, IdList tags)
    : anchors_(std::move(anchors)), tags_(std::move(tags)) {}

LineKind RangeLineParser::parse(std::string_view line, RangeLine& out, LineFault& fault) {
  if (trim(line).empty()) return LineKind::blank;
  std::array<std::string_view, kMaxFields> f;
  const int count = split(line, f);
  double number = 0.0;
  if (first_) {
    first_ = false;
    if (!parse_double(f[0], number)) {
      // A header: the five columns by name, in any order.
      int* const slots[] = {&t_, &epoch_, &anchor_, &tag_, &range_};
      const char* const names[] = {"t", "epoch", "anchor_id", "tag_id", "range"};
      for (std::size_t c = 0; c < 5; ++c) {
        *slots[c] = -1;
        for (int i = 0; i < count; ++i)
          if (f[static_cast<std::size_t>(i)] == names[c]) *slots[c] = i;
        if (*slots[c] < 0)
          return fault_at(fault, 0, names[c], "a header naming t, epoch, anchor_id, tag_id, range",
                          trim(line));
      }
      needed_ = 1 + std::max({t_, epoch_, anchor_, tag_, range_});
      return LineKind::header;
    }
  }
  if (count < needed_)
    return fault_at(fault, count - 1, "line", "5 comma-separated fields: t,epoch,anchor_id,tag_id,range",
                    trim(line));
  const auto field = [&](int c) { return f[static_cast<std::size_t>(c)]; };
  if (!parse_double(field(t_), out.t)) return fault_at(fault, t_, "t", "a finite number", field(t_));
  if (!parse_int(field(epoch_), out.epoch))
    return fault_at(fault, epoch_, "epoch", "an integer", field(epoch_));
  out.agent = tags_.find(field(tag_));
  if (out.agent < 0) {
    if (field(tag_).empty()) return fault_at(fault, tag_, "tag_id", "a tag id", field(tag_));
    return LineKind::foreign_tag;
  }
  if (field(anchor_).empty() && field(range_).empty()) {
    out.anchor = -1;
    return LineKind::end_of_epoch;
  }
  out.anchor = anchors_.find(field(anchor_));
  if (out.anchor < 0) return fault_at(fault, anchor_, "anchor_id", "an anchor id", field(anchor_));
  if (!parse_double(field(range_), out.range))
    return fault_at(fault, range_, "range", "a finite number", field(range_));
  return LineKind::range;
}

void append_range_line(std::string& out, double t, std::int64_t epoch, std::string_view anchor,
                       std::string_view tag, double range) {
  append_double(out, t);
  out += ',';
  char buffer[24];
  out.append(buffer, std::to_chars(buffer, buffer + sizeof buffer, epoch).ptr);
  out += ',';
  append_view(out, anchor);
  out += ',';
  append_view(out, tag);
  out += ',';
  append_double(out, range);
  out += '\n';
}

void append_end_line(std::string& out, double t, std::int64_t epoch, std::string_view tag) {
  append_double(out, t);
  out += ',';
  char buffer[24];
  out.append(buffer, std::to_chars(buffer, buffer + sizeof buffer, epoch).ptr);
  out += ",,";
  append_view(out, tag);
  out += ",\n";
}

void append_command_json(std::string& out, const LiveCommand& c) {
  out += "{\"t\": ";
  append_double(out, c.t);
  out += ", \"agent\": ";
  char buffer[16];
  out.append(buffer, std::to_chars(buffer, buffer + sizeof buffer, c.agent).ptr);
  out += ", \"estimate\": ";
  append_vector(out, c.estimate);
  out += ", \"command\": ";
  append_vector(out, c.command);
  out += ", \"status\": \"";
  out += to_string(c.status);
  out += "\"}\n";
}

bool parse_command_json(std::string_view line, ParsedCommand& out, std::string& why) {
  const auto doc = nlohmann::json::parse(line.begin(), line.end(), nullptr, false);
  if (doc.is_discarded() || !doc.is_object()) {
    why = "not a JSON object";
    return false;
  }
  try {
    out.t = doc.at("t").get<double>();
    out.agent = doc.at("agent").get<int>();
    out.estimate = doc.at("estimate").get<std::vector<double>>();
    out.command = doc.at("command").get<std::vector<double>>();
    const std::string status = doc.at("status").get<std::string>();
    if (status == "ok")
      out.status = CommandStatus::ok;
    else if (status == "held")
      out.status = CommandStatus::held;
    else if (status == "stale")
      out.status = CommandStatus::stale;
    else if (status == "stopped")
      out.status = CommandStatus::stopped;
    else {
      why = "status: expected ok, held, stale or stopped, got " + status;
      return false;
    }
  } catch (const nlohmann::json::exception& e) {
    why = e.what();
    return false;
  }
  return true;
}

}  // namespace dcoupling::runtime
