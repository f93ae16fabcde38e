#include "dcoupling/io/epoch_assembler.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/io/number_format.hpp"

namespace dcoupling::io {

namespace {
void parse_window(std::string_view text, const char* what, auto parse_one, auto& from, auto& to) {
  const std::size_t colon = text.find(':');
  const auto fail = [&] {
    throw InvalidInput(what, "FROM:TO (either side may be empty, TO excluded)",
                       "'" + std::string(text) + "'");
  };
  if (colon == std::string_view::npos || text.find(':', colon + 1) != std::string_view::npos) fail();
  const std::string_view a = text.substr(0, colon), b = text.substr(colon + 1);
  if (!a.empty()) {
    if (!parse_one(a, from)) fail();
  }
  if (!b.empty()) {
    if (!parse_one(b, to)) fail();
  }
  if (from && to && !(*from < *to)) throw InvalidInput(what, "FROM < TO", "'" + std::string(text) + "'");
}
}  // namespace

void EpochWindow::parse_epochs(std::string_view text, EpochWindow& window) {
  parse_window(
      text, "epochs",
      [](std::string_view s, std::optional<std::int64_t>& out) {
        std::int64_t v = 0;
        if (!parse_integer(s, v)) return false;
        out = v;
        return true;
      },
      window.first, window.end);
}

void EpochWindow::parse_times(std::string_view text, EpochWindow& window) {
  parse_window(
      text, "time",
      [](std::string_view s, std::optional<double>& out) {
        double v = 0;
        if (!parse_number(s, v) || !std::isfinite(v)) return false;
        out = v;
        return true;
      },
      window.t_from, window.t_to);
}

EpochAssembler::EpochAssembler(const AnchorTable& anchors, const IdIndex& tags, bool epoch_column,
                               RowNaming rows, BadRowPolicy& policy, EpochWindow window, OnEpoch on_epoch)
    : anchors_(anchors),
      tags_(tags),
      epoch_column_(epoch_column),
      rows_(std::move(rows)),
      policy_(policy),
      window_(window),
      on_epoch_(std::move(on_epoch)) {
  if (anchors_.count() > kMaxLocalizerAnchors)
    throw InvalidInput("anchors", "at most " + value_text(kMaxLocalizerAnchors),
                       value_text(anchors_.count()));
}

void EpochAssembler::add(const RangeRow& row) {
  bool later;
  if (epoch_column_) {
    later = !started_ || row.epoch > epoch_key_;
    if (!later && row.epoch < epoch_key_) {
      policy_.reject(rows_.error(row.line, row.key_column, "epoch",
                                 "epochs in increasing order, the rows of each epoch together",
                                 "epoch " + value_text(row.epoch) + " after epoch " + value_text(epoch_key_)),
                     "out_of_order");
      return;
    }
  } else {
    later = !started_ || row.t > t_key_;
    if (!later && row.t < t_key_) {
      policy_.reject(rows_.error(row.line, row.key_column, "t",
                                 "t non-decreasing, the rows of each t together (no epoch column)",
                                 format_number(row.t) + " after " + format_number(t_key_)),
                     "out_of_order");
      return;
    }
  }
  if (later) {
    if (started_) complete();
    started_ = true;
    epoch_key_ = row.epoch;
    t_key_ = row.t;
    epoch_number_ = epoch_column_ ? row.epoch : epoch_number_ + 1;
    in_window_ = window_.contains(epoch_number_, row.t);
    if (in_window_)
      ++epochs_seen_;
    else
      ++epochs_outside_;
  }
  if (!in_window_) {
    ++rows_outside_;
    return;
  }
  if (row.tag >= static_cast<int>(slots_.size())) slots_.resize(static_cast<std::size_t>(row.tag) + 1);
  Slot& slot = slots_[static_cast<std::size_t>(row.tag)];
  if (row.anchor_b >= 0) {
    add_difference(row, slot);
    return;
  }
  const std::uint64_t bit = std::uint64_t{1} << row.anchor;
  if (slot.mask & bit) {
    policy_.reject(
        rows_.error(row.line, row.anchor_column, "anchor_id", "each anchor once per epoch and tag",
                    "anchor '" + anchors_.ids.id(row.anchor) + "' again for tag '" + tags_.id(row.tag) +
                        "' in epoch " + value_text(epoch_number_) + " (first on " +
                        rows_.row(slot.line_of_anchor[static_cast<std::size_t>(row.anchor)]) + ")"),
        "duplicate_anchor");
    return;
  }
  if (slot.mask == 0) {
    start_slot(row, slot);
    if (slot.line_of_anchor.empty())
      slot.line_of_anchor.assign(static_cast<std::size_t>(anchors_.count()), 0);
  }
  slot.mask |= bit;
  slot.line_of_anchor[static_cast<std::size_t>(row.anchor)] = row.line;
  slot.fix.ranges.push_back({row.anchor, row.range});
  if (row.has_truth && !slot.fix.has_truth) {
    slot.fix.has_truth = true;
    slot.fix.truth = row.truth;
  }
}

void EpochAssembler::start_slot(const RangeRow& row, Slot& slot) {
  active_.push_back(row.tag);
  slot.fix.tag = row.tag;
  slot.fix.t = row.t;
  slot.fix.line = row.line;
  slot.fix.ranges.clear();
  slot.fix.tdoas.clear();
  slot.tdoa_lines.clear();
  slot.fix.has_truth = false;
}

void EpochAssembler::add_difference(const RangeRow& row, Slot& slot) {
  // A pair once per (epoch, tag), in either order: (b, a) is the same difference negated.
  for (std::size_t i = 0; slot.mask != 0 && i < slot.fix.tdoas.size(); ++i) {
    const TdoaMeasurement& m = slot.fix.tdoas[i];
    if ((m.anchor_a == row.anchor && m.anchor_b == row.anchor_b) ||
        (m.anchor_a == row.anchor_b && m.anchor_b == row.anchor)) {
      policy_.reject(
          rows_.error(row.line, row.anchor_b_column, "anchor_b", "each anchor pair once per epoch and tag",
                      "anchors '" + anchors_.ids.id(row.anchor) + "', '" + anchors_.ids.id(row.anchor_b) +
                          "' again for tag '" + tags_.id(row.tag) + "' in epoch " +
                          value_text(epoch_number_) + " (first on " + rows_.row(slot.tdoa_lines[i]) + ")"),
          "duplicate_pair");
      return;
    }
  }
  if (slot.mask == 0) start_slot(row, slot);
  slot.mask |= std::uint64_t{1} << row.anchor | std::uint64_t{1} << row.anchor_b;
  slot.fix.tdoas.push_back({row.anchor, row.anchor_b, row.range});
  slot.tdoa_lines.push_back(row.line);
  if (row.has_truth && !slot.fix.has_truth) {
    slot.fix.has_truth = true;
    slot.fix.truth = row.truth;
  }
}

void EpochAssembler::complete() {
  if (in_window_ && !active_.empty()) {
    current_.epoch = epoch_number_;
    current_.fixes.clear();
    for (int tag : active_) current_.fixes.push_back(&slots_[static_cast<std::size_t>(tag)].fix);
    on_epoch_(current_);
  }
  for (int tag : active_) slots_[static_cast<std::size_t>(tag)].mask = 0;
  active_.clear();
}

void EpochAssembler::finish() {
  if (started_) complete();
  started_ = false;
  in_window_ = false;
}

}  // namespace dcoupling::io
