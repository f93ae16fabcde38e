#include "dcoupling/io/ranges_reader.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>

#include "csv_columns.hpp"
#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/io/number_format.hpp"

namespace dcoupling::io {

using csv_detail::finite_number;
using csv_detail::Header;
using csv_detail::known_anchor;
using csv_detail::wrong_field_count;

void BadRowPolicy::reject(const InputError& error, std::string_view reason) {
  if (!skip_bad_) throw error;
  count_and_warn(error.what(), reason);
}

void BadRowPolicy::reject(const std::exception_ptr& error, std::string_view reason) {
  if (!skip_bad_) std::rethrow_exception(error);
  try {
    std::rethrow_exception(error);
  } catch (const std::exception& e) {
    count_and_warn(e.what(), reason);
  }
}

void BadRowPolicy::count_and_warn(const char* message, std::string_view reason) {
  ++skipped_;
  const auto it = by_reason_.find(reason);
  if (it == by_reason_.end())
    by_reason_.emplace(std::string(reason), 1);
  else
    ++it->second;
  if (warn_ && skipped_ <= max_warnings_) warn_(std::string(message) + " (row skipped)");
}

RangesReader::RangesReader(CsvScanner& scanner, const AnchorTable& anchors, IdIndex& tags,
                           BadRowPolicy& policy)
    : scanner_(scanner),
      anchors_(anchors),
      tags_(tags),
      policy_(policy),
      naming_(RowNaming::file(scanner.file_name())) {
  read_header();
}

RangesReader::RangesReader(CsvScanner& scanner, const AnchorTable& anchors, IdIndex& tags,
                           BadRowPolicy& policy, bool tdoa)
    : scanner_(scanner),
      anchors_(anchors),
      tags_(tags),
      policy_(policy),
      tdoa_(tdoa),
      naming_(RowNaming::file(scanner.file_name())) {
  read_header();
}

RangesReader::RangesReader(CsvScanner& scanner, IdIndex& anchor_ids, IdIndex& tags, BadRowPolicy& policy)
    : scanner_(scanner),
      anchors_(AnchorTable::none()),
      open_anchors_(&anchor_ids),
      tags_(tags),
      policy_(policy),
      naming_(RowNaming::file(scanner.file_name())) {
  read_header();
}

void RangesReader::read_header() {
  CsvScanner& scanner = scanner_;
  const Header header(scanner, tdoa_ ? "t,anchor_a,anchor_b,tdoa (and optional epoch,tag_id,gt_x,gt_y,gt_z)"
                                     : "t,anchor_id,range (and optional epoch,tag_id,gt_x,gt_y,gt_z)");
  field_count_ = header.count();
  t_ = header.require("t");
  if (tdoa_) {
    anchor_ = header.require("anchor_a");
    anchor_b_ = header.require("anchor_b");
    range_ = header.require("tdoa");
  } else {
    anchor_ = header.require("anchor_id");
    range_ = header.require("range");
  }
  epoch_ = header.find("epoch");
  tag_ = header.find("tag_id");
  gt_x_ = header.find("gt_x");
  gt_y_ = header.find("gt_y");
  gt_z_ = header.find("gt_z");
  if ((gt_x_ >= 0) != (gt_y_ >= 0) || (gt_z_ >= 0 && gt_x_ < 0))
    throw InputError(SourceLocation{scanner.file_name(), header.line(), 0}, "header",
                     "ground truth as gt_x,gt_y or gt_x,gt_y,gt_z", "columns " + header.names());
  columns_.epoch = epoch_ >= 0;
  columns_.tag = tag_ >= 0;
  columns_.truth = gt_x_ >= 0;
  columns_.truth_z = gt_z_ >= 0;
  columns_.tdoa = tdoa_;
  if (!columns_.tag) tags_.intern("");
}

bool RangesReader::next(RangeRow& row) {
  while (scanner_.next()) {
    ++rows_read_;
    if (parse(row)) return true;
  }
  return false;
}

bool RangesReader::parse(RangeRow& row) {
  const CsvScanner& s = scanner_;
  if (s.field_count() != field_count_) {
    policy_.reject(wrong_field_count(s, field_count_), "malformed_line");
    return false;
  }
  row.line = s.line();
  row.anchor_column = where(anchor_).column;
  row.key_column = where(epoch_ >= 0 ? epoch_ : t_).column;

  if (!parse_number(field(t_), row.t) || !std::isfinite(row.t)) {
    policy_.reject(InputError(where(t_), "t", "a finite number (seconds)", quote_field(field(t_))),
                   "bad_time");
    return false;
  }
  if (epoch_ >= 0 && !parse_integer(field(epoch_), row.epoch)) {
    policy_.reject(InputError(where(epoch_), "epoch", "an integer", quote_field(field(epoch_))), "bad_epoch");
    return false;
  }
  const char* const anchor_name = tdoa_ ? "anchor_a" : "anchor_id";
  row.anchor = open_anchors_ ? 0 : anchors_.ids.find(field(anchor_));
  if (row.anchor < 0) {
    policy_.reject(InputError(where(anchor_), anchor_name,
                              "one of the anchors in " + anchors_.file + " (" + anchors_.describe_ids() + ")",
                              quote_field(field(anchor_))),
                   "unknown_anchor");
    return false;
  }
  row.anchor_b = -1;
  if (tdoa_ ? !parse_second_anchor_and_tdoa(row) : !parse_range(row)) return false;
  if (!parse_truth(row)) return false;
  // Interned last, so a rejected row adds no tag (or anchor).
  row.tag = tag_ >= 0 ? tags_.intern(field(tag_)) : 0;
  if (open_anchors_) row.anchor = open_anchors_->intern(field(anchor_));
  return true;
}

bool RangesReader::parse_second_anchor_and_tdoa(RangeRow& row) {
  row.anchor_b_column = where(anchor_b_).column;
  row.anchor_b = anchors_.ids.find(field(anchor_b_));
  if (row.anchor_b < 0) {
    policy_.reject(InputError(where(anchor_b_), "anchor_b",
                              "one of the anchors in " + anchors_.file + " (" + anchors_.describe_ids() + ")",
                              quote_field(field(anchor_b_))),
                   "unknown_anchor");
    return false;
  }
  if (row.anchor_b == row.anchor) {
    policy_.reject(InputError(where(anchor_b_), "anchor_b", "an anchor other than anchor_a",
                              quote_field(field(anchor_b_)) + " (anchor_a too)"),
                   "same_anchor");
    return false;
  }
  double tdoa = 0;
  const std::string_view text = field(range_);
  if (!parse_number(text, tdoa) || !std::isfinite(tdoa)) {
    policy_.reject(
        InputError(where(range_), "tdoa", "a finite number (metres, d_b - d_a)", quote_field(text)),
        "bad_tdoa");
    return false;
  }
  row.range = tdoa;
  return true;
}

bool RangesReader::parse_range(RangeRow& row) {
  const std::string_view range_text = field(range_);
  if (!parse_number(range_text, row.range)) {
    policy_.reject(InputError(where(range_), "range", "a number (metres)", quote_field(range_text)),
                   "bad_range");
    return false;
  }
  if (!std::isfinite(row.range)) {
    policy_.reject(InputError(where(range_), "range", "a finite number", quote_field(range_text)),
                   "bad_range");
    return false;
  }
  if (row.range < 0) {
    policy_.reject(InputError(where(range_), "range", "a range >= 0", quote_field(range_text)), "bad_range");
    return false;
  }
  return true;
}

bool RangesReader::parse_truth(RangeRow& row) {
  row.has_truth = false;
  if (gt_x_ >= 0) {
    const int cols[3] = {gt_x_, gt_y_, gt_z_};
    const int given = gt_z_ >= 0 ? 3 : 2;
    int empty = 0;
    for (int k = 0; k < given; ++k) empty += field(cols[k]).empty() ? 1 : 0;
    if (empty != 0 && empty != given) {
      const int first_empty = field(cols[0]).empty() ? cols[0] : field(cols[1]).empty() ? cols[1] : cols[2];
      policy_.reject(
          InputError(where(first_empty), "ground truth",
                     "gt_x,gt_y" + std::string(given == 3 ? ",gt_z" : "") + " all given or all empty",
                     value_text(given - empty) + " of " + value_text(given) + " given"),
          "bad_truth");
      return false;
    }
    if (empty == 0) {
      static const char* const names[3] = {"gt_x", "gt_y", "gt_z"};
      row.truth.z() = std::numeric_limits<double>::quiet_NaN();
      for (int k = 0; k < given; ++k) {
        if (!parse_number(field(cols[k]), row.truth[k]) || !std::isfinite(row.truth[k])) {
          policy_.reject(InputError(where(cols[k]), names[k], "a finite number (metres) or an empty field",
                                    quote_field(field(cols[k]))),
                         "bad_truth");
          return false;
        }
      }
      row.has_truth = true;
    }
  }
  return true;
}

}  // namespace dcoupling::io
