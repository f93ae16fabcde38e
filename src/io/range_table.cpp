#include "dcoupling/io/range_table.hpp"

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <limits>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/core/shape_text.hpp"
#include "dcoupling/io/number_format.hpp"

namespace dcoupling::io {

namespace {

// A column's cell as a refusal quotes it (NaN and infinities by name).
std::string cell_text(double v) {
  if (std::isnan(v)) return "nan";
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  return format_number(v);
}

constexpr int kNotLookedUp = -2;

}  // namespace

RangeTableSource::RangeTableSource(const RangeTable& table, IdIndex& anchor_ids, IdIndex& tags,
                                   BadRowPolicy& policy)
    : RangeTableSource(table, AnchorTable::none(), tags, policy) {
  if (table.tdoa) throw InvalidInput(table.name, "ranges (a survey takes no TDoA rows)", "TDoA columns");
  open_anchors_ = &anchor_ids;
}

RangeTableSource::RangeTableSource(const RangeTable& table, const AnchorTable& anchors, IdIndex& tags,
                                   BadRowPolicy& policy)
    : table_(table), anchors_(anchors), tags_(tags), policy_(policy), naming_(RowNaming::table(table.name)) {
  const std::string required = table.tdoa ? "t, anchor_a, anchor_b, tdoa" : "t, anchor_id, range";
  const char* const anchor_name = table.tdoa ? "anchor_a" : "anchor_id";
  const char* const range_name = table.tdoa ? "tdoa" : "range";
  const auto missing = [&](const std::string& column) {
    throw InvalidInput(table.name,
                       "the columns " + required + " (and optional epoch, tag_id, gt_x, gt_y, gt_z)",
                       "no '" + column + "'");
  };
  // A column of no entries is one not given (or a table of no rows, which is fine).
  rows_ =
      std::max({table.t.size(), table.range.size(), table.anchor.codes.size(), table.anchor_b.codes.size()});
  const auto check = [&](std::size_t size, const std::string& column, bool required_column) {
    if (size == 0 && (!required_column || rows_ == 0)) return;
    if (size == 0) missing(column);
    if (size != rows_)
      throw InvalidInput(table.name + "['" + column + "']",
                         "as many entries as the other columns (" + value_text(rows_) + ")",
                         value_text(size));
  };
  check(table.t.size(), "t", true);
  check(table.anchor.codes.size(), anchor_name, true);
  if (table.tdoa) check(table.anchor_b.codes.size(), "anchor_b", true);
  check(table.range.size(), range_name, true);
  check(table.epoch.size(), "epoch", false);
  check(table.epoch_real.size(), "epoch", false);
  check(table.tag.codes.size(), "tag_id", false);
  check(table.gt_x.size(), "gt_x", false);
  check(table.gt_y.size(), "gt_y", false);
  check(table.gt_z.size(), "gt_z", false);
  if (table.gt_x.empty() != table.gt_y.empty() || (!table.gt_z.empty() && table.gt_x.empty()))
    throw InvalidInput(table.name, "ground truth as gt_x, gt_y or gt_x, gt_y, gt_z",
                       std::string(table.gt_x.empty() ? "" : " gt_x") + (table.gt_y.empty() ? "" : " gt_y") +
                           (table.gt_z.empty() ? "" : " gt_z"));
  columns_.epoch = !table.epoch.empty() || !table.epoch_real.empty();
  columns_.tag = !table.tag.codes.empty();
  columns_.truth = !table.gt_x.empty();
  columns_.truth_z = !table.gt_z.empty();
  columns_.tdoa = table.tdoa;
  if (!columns_.tag) tags_.intern("");
  anchor_of_.assign(table.anchor.ids.size(), kNotLookedUp);
  anchor_b_of_.assign(table.anchor_b.ids.size(), kNotLookedUp);
  tag_of_.assign(table.tag.ids.size(), -1);
}

bool RangeTableSource::next(RangeRow& row) {
  while (next_ < rows_) {
    if (table_.poll && next_ % 4096 == 0) table_.poll();
    const std::size_t i = next_++;
    if (parse(i, row)) return true;
  }
  return false;
}

int RangeTableSource::anchor_index(const IdColumn& column, std::size_t i, std::vector<int>& cache) {
  const auto code = static_cast<std::size_t>(column.codes[i]);
  if (code >= column.ids.size()) return -1;
  if (open_anchors_) return 0;  // interned once the row is accepted
  if (cache[code] == kNotLookedUp) cache[code] = anchors_.ids.find(column.ids[code]);
  return cache[code];
}

// The rules of RangesReader::parse, on typed values: the same checks in the same order, with
// the same reasons for the skip counts.
bool RangeTableSource::parse(std::size_t i, RangeRow& row) {
  row.line = static_cast<int>(i);
  row.anchor_column = row.key_column = row.anchor_b_column = 0;
  row.t = table_.t[i];
  if (!std::isfinite(row.t)) return reject(i, "t", "a finite number (seconds)", cell_text(row.t), "bad_time");
  if (!table_.epoch.empty()) {
    row.epoch = table_.epoch[i];
  } else if (!table_.epoch_real.empty()) {
    const double e = table_.epoch_real[i];
    // Whole numbers inside int64 (2^63 is the first double outside).
    if (!(e == std::floor(e) && std::fabs(e) < 9223372036854775808.0))
      return reject(i, "epoch", "an integer", cell_text(e), "bad_epoch");
    row.epoch = static_cast<std::int64_t>(e);
  }
  const IdColumn& a = table_.anchor;
  const char* const anchor_name = table_.tdoa ? "anchor_a" : "anchor_id";
  row.anchor = anchor_index(a, i, anchor_of_);
  const auto id_text = [](const IdColumn& c, std::size_t r) {
    const auto code = static_cast<std::size_t>(c.codes[r]);
    return quote_field(code < c.ids.size() ? std::string_view(c.ids[code]) : std::string_view());
  };
  if (row.anchor < 0)
    return reject(i, anchor_name,
                  "one of the anchors in " + anchors_.file + " (" + anchors_.describe_ids() + ")",
                  id_text(a, i), "unknown_anchor");
  row.anchor_b = -1;
  row.range = table_.range[i];
  if (table_.tdoa) {
    row.anchor_b = anchor_index(table_.anchor_b, i, anchor_b_of_);
    if (row.anchor_b < 0)
      return reject(i, "anchor_b",
                    "one of the anchors in " + anchors_.file + " (" + anchors_.describe_ids() + ")",
                    id_text(table_.anchor_b, i), "unknown_anchor");
    if (row.anchor_b == row.anchor)
      return reject(i, "anchor_b", "an anchor other than anchor_a",
                    id_text(table_.anchor_b, i) + " (anchor_a too)", "same_anchor");
    if (!std::isfinite(row.range))
      return reject(i, "tdoa", "a finite number (metres, d_b - d_a)", cell_text(row.range), "bad_tdoa");
  } else {
    if (!std::isfinite(row.range))
      return reject(i, "range", "a finite number", cell_text(row.range), "bad_range");
    if (row.range < 0) return reject(i, "range", "a range >= 0", cell_text(row.range), "bad_range");
  }
  if (!parse_truth(i, row)) return false;
  intern_ids(i, row);
  return true;
}

bool RangeTableSource::reject(std::size_t i, const std::string& column, const std::string& expected,
                              const std::string& got, std::string_view reason) {
  policy_.reject(naming_.error(static_cast<int>(i), 0, column, expected, got), reason);
  return false;
}

bool RangeTableSource::parse_truth(std::size_t i, RangeRow& row) {
  row.has_truth = false;
  if (columns_.truth) {
    static const char* const names[3] = {"gt_x", "gt_y", "gt_z"};
    const std::span<const double> cols[3] = {table_.gt_x, table_.gt_y, table_.gt_z};
    const int given = columns_.truth_z ? 3 : 2;
    int empty = 0, first_empty = -1;
    for (int k = 0; k < given; ++k)
      if (std::isnan(cols[k][i])) {
        ++empty;
        if (first_empty < 0) first_empty = k;
      }
    if (empty != 0 && empty != given)
      return reject(i, names[first_empty],
                    std::string("gt_x, gt_y") + (given == 3 ? ", gt_z" : "") + " all numbers or all NaN",
                    value_text(given - empty) + " of " + value_text(given) + " given", "bad_truth");
    if (empty == 0) {
      row.truth.z() = std::numeric_limits<double>::quiet_NaN();
      for (int k = 0; k < given; ++k) {
        row.truth[k] = cols[k][i];
        if (!std::isfinite(row.truth[k]))
          return reject(i, names[k], "a finite number (metres) or NaN", cell_text(row.truth[k]), "bad_truth");
      }
      row.has_truth = true;
    }
  }
  return true;
}

void RangeTableSource::intern_ids(std::size_t i, RangeRow& row) {
  // Interned last, so a rejected row adds no tag: tags come in the order a file gives them.
  if (columns_.tag) {
    const auto code = static_cast<std::size_t>(table_.tag.codes[i]);
    int& tag = tag_of_[code];
    if (tag < 0) tag = tags_.intern(table_.tag.ids[code]);
    row.tag = tag;
  } else {
    row.tag = 0;
  }
  if (open_anchors_) {
    const auto code = static_cast<std::size_t>(table_.anchor.codes[i]);
    int& anchor = anchor_of_[code];
    if (anchor < 0) anchor = open_anchors_->intern(table_.anchor.ids[code]);
    row.anchor = anchor;
  }
}

AnchorTable anchor_table(const std::string& name, const std::vector<std::string>& ids,
                         const Eigen::MatrixXd& positions) {
  if (positions.rows() != 2 && positions.rows() != 3)
    throw InvalidInput(name, "x, y or x, y, z per anchor", value_text(positions.rows()) + " coordinates");
  if (static_cast<std::size_t>(positions.cols()) != ids.size())
    throw InvalidInput(name + "['anchor_id']", "one id per anchor (" + value_text(positions.cols()) + ")",
                       value_text(ids.size()));
  if (ids.empty()) throw InvalidInput(name, "at least one anchor", "none");
  AnchorTable table;
  table.file = name;
  static const char* const axes[3] = {"x", "y", "z"};
  for (std::size_t j = 0; j < ids.size(); ++j) {
    const auto entry = std::vector<std::size_t>{j};
    if (ids[j].empty()) throw InvalidInput(name + "['anchor_id']", entry, "an id", "an empty id");
    const int existing = table.ids.find(ids[j]);
    if (existing >= 0)
      throw InvalidInput(name + "['anchor_id']", entry, "each anchor id once",
                         quote_field(ids[j]) + " again (first in row " + value_text(existing) + ")");
    for (Eigen::Index k = 0; k < positions.rows(); ++k) {
      const double v = positions(k, static_cast<Eigen::Index>(j));
      if (!std::isfinite(v))
        throw InvalidInput(name + "['" + axes[k] + "']", entry, "a finite number", cell_text(v));
    }
    table.ids.intern(ids[j]);
  }
  table.positions = positions;
  return table;
}

namespace {

// One length for a side table's columns, and each value finite.
void check_lengths(const std::string& name, std::size_t rows,
                   std::initializer_list<std::pair<const char*, std::size_t>> columns) {
  for (const auto& [column, size] : columns)
    if (size != rows)
      throw InvalidInput(name + "['" + column + "']",
                         "as many entries as the other columns (" + value_text(rows) + ")", value_text(size));
}

double finite_value(const RowNaming& rows, std::size_t i, const char* column, double v) {
  if (!std::isfinite(v)) rows.fail(static_cast<int>(i), 0, column, "a finite number", cell_text(v));
  return v;
}

std::string_view id_of(const IdColumn& column, std::size_t i) {
  const auto code = static_cast<std::size_t>(column.codes[i]);
  return code < column.ids.size() ? std::string_view(column.ids[code]) : std::string_view();
}

}  // namespace

std::vector<double> weights_table(const std::string& name, const AnchorTable& anchors,
                                  const IdColumn& anchor_id, std::span<const double> sigma) {
  const std::size_t n = anchor_id.codes.size();
  check_lengths(name, n, {{"sigma", sigma.size()}});
  const RowNaming naming = RowNaming::table(name);
  WeightRows rows(anchors, naming);
  for (std::size_t i = 0; i < n; ++i) {
    const int where = static_cast<int>(i);
    const int anchor = rows.anchor(where, 0, id_of(anchor_id, i));
    rows.add(where, anchor, 0, finite_value(naming, i, "sigma", sigma[i]), 0, cell_text(sigma[i]));
  }
  return rows.finish();
}

std::vector<AnchorToAnchorRange> anchor_ranges_table(const std::string& name, const IdIndex& anchors,
                                                     const IdColumn& anchor_a, const IdColumn& anchor_b,
                                                     std::span<const double> range) {
  const std::size_t n = anchor_a.codes.size();
  check_lengths(name, n, {{"anchor_b", anchor_b.codes.size()}, {"range", range.size()}});
  AnchorRangeRows rows(anchors, RowNaming::table(name));
  for (std::size_t i = 0; i < n; ++i) {
    const int where = static_cast<int>(i);
    const int first = rows.anchor(where, 0, "anchor_a", id_of(anchor_a, i));
    const int second = rows.anchor(where, 0, "anchor_b", id_of(anchor_b, i));
    rows.add(where, first, second, 0, quote_field(id_of(anchor_b, i)), range[i], 0, cell_text(range[i]));
  }
  return rows.finish();
}

RigidBody rigid_body_table(const std::string& name, IdIndex& tags, const IdColumn& tag_id,
                           std::span<const double> x_body, std::span<const double> y_body) {
  const std::size_t n = tag_id.codes.size();
  check_lengths(name, n, {{"x_body", x_body.size()}, {"y_body", y_body.size()}});
  const RowNaming naming = RowNaming::table(name);
  RigidBodyRows rows(tags, naming);
  for (std::size_t i = 0; i < n; ++i) {
    const int where = static_cast<int>(i);
    rows.check_tag(where, 0, id_of(tag_id, i));
    const Eigen::Vector2d offset{finite_value(naming, i, "x_body", x_body[i]),
                                 finite_value(naming, i, "y_body", y_body[i])};
    rows.add(where, 0, id_of(tag_id, i), offset);
  }
  return rows.finish();
}

RangeBias bias_table(const std::string& name, const AnchorTable& anchors, IdIndex& tags,
                     const IdColumn& anchor_id, const IdColumn& tag_id, std::span<const double> bias) {
  const std::size_t n = anchor_id.codes.size();
  check_lengths(name, n, {{"tag_id", tag_id.codes.size()}, {"bias", bias.size()}});
  const RowNaming naming = RowNaming::table(name);
  BiasRows rows(anchors, tags, naming);
  for (std::size_t i = 0; i < n; ++i) {
    const int where = static_cast<int>(i);
    const std::string_view id = id_of(anchor_id, i);
    if (rows.is_term(id)) {
      const int tag = tags.intern(id_of(tag_id, i));
      rows.add_term(where, 0, id, tag, finite_value(naming, i, "bias", bias[i]));
      continue;
    }
    const int anchor = rows.anchor(where, 0, id);
    const int tag = tags.intern(id_of(tag_id, i));
    rows.add(where, 0, anchor, tag, finite_value(naming, i, "bias", bias[i]));
  }
  return rows.finish();
}

}  // namespace dcoupling::io
