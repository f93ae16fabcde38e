#pragma once
/// The one error the core throws for a value it cannot accept (docs/architecture.md, "Errors").
/// It carries what a caller needs to point at the value without reading the message: the
/// field in the scenario's terms, the entries at fault, what was expected and what came.
#include <cstddef>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "dcoupling/core/shape_text.hpp"

namespace dcoupling {

class InvalidInput : public std::invalid_argument {
 public:
  /// field: the value's name as a scenario file spells it ("anchors", "pairs", "gain",
  /// "agent_model.damping", "start.positions"); entries: indices of the entries at fault
  /// (none, one, or two that clash); got may be empty when there is nothing to show.
  /// what(): "field[i] and field[j]: expected E, got G".
  InvalidInput(std::string field, std::vector<std::size_t> entries, std::string expected,
               std::string got = {})
      : std::invalid_argument(compose(field, entries, expected, got)),
        field_(std::move(field)),
        entries_(std::move(entries)),
        expected_(std::move(expected)),
        got_(std::move(got)) {}
  InvalidInput(std::string field, std::string expected, std::string got = {})
      : InvalidInput(std::move(field), {}, std::move(expected), std::move(got)) {}

  const std::string& field() const noexcept { return field_; }
  const std::vector<std::size_t>& entries() const noexcept { return entries_; }
  const std::string& expected() const noexcept { return expected_; }
  const std::string& got() const noexcept { return got_; }

  /// The same fault told about the value under another name: a caller that knows it as
  /// `--vary` or `vary['k']` renames it instead of prefixing the message.
  InvalidInput renamed(std::string field) const {
    return InvalidInput(std::move(field), entries_, expected_, got_);
  }

  /// "expected E, got G": the message without its subject, for a caller that names the
  /// field itself (a FILE:LINE:COL location).
  std::string detail() const { return compose_detail(expected_, got_); }

 private:
  static std::string compose_detail(const std::string& expected, const std::string& got) {
    return "expected " + expected + (got.empty() ? std::string() : ", got " + got);
  }
  static std::string compose(const std::string& field, const std::vector<std::size_t>& entries,
                             const std::string& expected, const std::string& got) {
    std::string subject = entries.empty() ? field : std::string();
    for (std::size_t k = 0; k < entries.size(); ++k)
      subject += (k == 0 ? "" : " and ") + field + "[" + value_text(entries[k]) + "]";
    return subject + ": " + compose_detail(expected, got);
  }

  std::string field_;
  std::vector<std::size_t> entries_;
  std::string expected_;
  std::string got_;
};

}  // namespace dcoupling
