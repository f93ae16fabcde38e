#pragma once
/// The text `dcoupling live` reads and writes, parsed and written without allocating.
///
/// In: CSV lines `t,epoch,anchor_id,tag_id,range` (the columns `locate` reads), one range a
/// line; an optional header as the first line names the columns in any order (extra columns,
/// such as ground truth, are ignored). Without a header the five columns come in that order.
///  - anchor_id: the anchor's id, by default its index in the scenario's `anchors:` (0, 1, ...).
///  - tag_id: the agent's tag, by default the agent's index in `agents:` (0, 1, ...);
///    `--tags` gives other ids. A tag no agent has is another robot's: counted, not an error.
///  - formation scenarios: anchor_id is the other agent's tag (inter-agent ranges).
///  - `t,epoch,,tag_id,` (no anchor, no range) ends that tag's epoch: an epoch completes when
///    every anchor's range arrived, when a line of a later epoch of the same tag arrives, at
///    such an end line, or at the end of the input.
/// Out: one JSON object per line per command (append_command_json).
#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "dcoupling/runtime/live_controller.hpp"

namespace dcoupling::runtime {

/// Ids in index order (anchors, or the agents' tags); lookup by text, no allocation.
class IdList {
 public:
  IdList() = default;
  explicit IdList(std::vector<std::string> ids) : ids_(std::move(ids)) {}
  /// "0", "1", ..., count - 1.
  static IdList numbered(int count);
  /// The index of `id`, or -1.
  int find(std::string_view id) const;
  int size() const { return static_cast<int>(ids_.size()); }
  const std::string& operator[](int i) const { return ids_[static_cast<std::size_t>(i)]; }
  /// "0, 1, 2" (for messages; at most 8 shown).
  std::string describe() const;

 private:
  std::vector<std::string> ids_;
};

struct RangeLine {
  double t = 0.0;
  std::int64_t epoch = 0;
  int anchor = -1;  ///< index; -1 on an end-of-epoch line
  int agent = 0;
  double range = 0.0;
};

/// Why a line was refused: its 1-based column, the column's name, what was expected, what came.
struct LineFault {
  int column = 0;
  const char* field = "";
  const char* expected = "";
  std::string_view got;
};

enum class LineKind { range, end_of_epoch, header, blank, foreign_tag, malformed };

class RangeLineParser {
 public:
  RangeLineParser(IdList anchors, IdList tags);
  /// One line without its newline ('\r' tolerated). A header is taken only as the first
  /// non-blank line; a header without the five columns is malformed (fault.field names the
  /// missing one). Never allocates.
  LineKind parse(std::string_view line, RangeLine& out, LineFault& fault);
  const IdList& anchors() const { return anchors_; }
  const IdList& tags() const { return tags_; }

 private:
  IdList anchors_, tags_;
  int t_ = 0, epoch_ = 1, anchor_ = 2, tag_ = 3, range_ = 4;
  int needed_ = 5;  ///< fields a data line must have
  bool first_ = true;
};

/// `t,epoch,anchor,tag,range\n`, numbers in shortest round-trip form (what the plant sends).
void append_range_line(std::string& out, double t, std::int64_t epoch, std::string_view anchor,
                       std::string_view tag, double range);
/// `t,epoch,,tag,\n`: the end of that tag's epoch.
void append_end_line(std::string& out, double t, std::int64_t epoch, std::string_view tag);
/// `{"t": 1.25, "agent": 0, "estimate": [x, y], "command": [ux, uy], "status": "ok"}\n`, numbers
/// in shortest round-trip form. Allocates only when `out` lacks the capacity.
void append_command_json(std::string& out, const LiveCommand& command);

/// A command line read back (the plant's side); sizes follow the line.
struct ParsedCommand {
  double t = 0.0;
  int agent = 0;
  std::vector<double> estimate, command;
  CommandStatus status = CommandStatus::ok;
};
/// Parses one line append_command_json wrote; false with `why` otherwise.
bool parse_command_json(std::string_view line, ParsedCommand& out, std::string& why);

}  // namespace dcoupling::runtime
