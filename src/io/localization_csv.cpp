#include "dcoupling/io/localization_csv.hpp"

#include <cmath>
#include <limits>
#include <stdexcept>

#include "dcoupling/io/number_format.hpp"

namespace dcoupling::io {

int IdIndex::find(std::string_view id) const {
  const auto it = index_.find(id);
  return it == index_.end() ? -1 : it->second;
}

int IdIndex::intern(std::string_view id) {
  const auto it = index_.find(id);
  if (it != index_.end()) return it->second;
  const int index = size();
  ids_.emplace_back(id);
  index_.emplace(ids_.back(), index);
  return index;
}

std::string AnchorTable::describe_ids() const {
  std::string s;
  const int n = count();
  for (int i = 0; i < n; ++i) {
    if (n > 12 && i == 10) {
      s += ", ..., " + ids.id(n - 1);
      break;
    }
    s += (i ? ", " : "") + ids.id(i);
  }
  return s;
}

namespace {

/// Column name -> field index of a header line.
class Header {
 public:
  Header(CsvScanner& scanner, const std::string& expected_columns) : scanner_(scanner) {
    if (!scanner.next())
      throw InputError(SourceLocation{scanner.file_name(), 0, 0}, "header",
                       "a header line with columns " + expected_columns, "an empty file");
    line_ = scanner.line();
    count_ = scanner.field_count();
    for (std::size_t i = 0; i < count_; ++i) {
      const std::string name(scanner.field(i));
      names_ += (i ? "," : "") + name;
      if (!columns_.emplace(name, static_cast<int>(i)).second)
        throw InputError(scanner.where(i), "header", "each column name once", "'" + name + "' twice");
    }
  }
  int find(const std::string& name) const {
    const auto it = columns_.find(name);
    return it == columns_.end() ? -1 : it->second;
  }
  int require(const std::string& name) const {
    const int i = find(name);
    if (i < 0)
      throw InputError(SourceLocation{scanner_.file_name(), line_, 0}, "header", "a column '" + name + "'",
                       "columns " + names_);
    return i;
  }
  std::size_t count() const { return count_; }
  const std::string& names() const { return names_; }
  int line() const { return line_; }

 private:
  CsvScanner& scanner_;
  std::map<std::string, int> columns_;
  std::size_t count_ = 0;
  std::string names_;
  int line_ = 0;
};

InputError wrong_field_count(const CsvScanner& scanner, std::size_t expected) {
  return InputError(scanner.where_line(), "",
                    std::to_string(expected) + " comma-separated fields (as in the header)",
                    std::to_string(scanner.field_count()) + " in '" +
                        std::string(scanner.line_text().substr(0, 60)) +
                        (scanner.line_text().size() > 60 ? "...'" : "'"));
}

/// A finite number from field i, or an InputError naming the column.
double finite_number(const CsvScanner& scanner, int i, const std::string& column) {
  double value = 0.0;
  const auto field = static_cast<std::size_t>(i);
  const std::string_view text = scanner.field(field);
  if (!parse_number(text, value)) throw InputError(scanner.where(field), column, "a number (metres)", quote_field(text));
  if (!std::isfinite(value)) throw InputError(scanner.where(field), column, "a finite number", quote_field(text));
  return value;
}

int known_anchor(const CsvScanner& scanner, int i, const AnchorTable& anchors) {
  const std::string_view id = scanner.field(static_cast<std::size_t>(i));
  const int index = anchors.ids.find(id);
  if (index < 0)
    throw InputError(scanner.where(static_cast<std::size_t>(i)), "anchor_id",
                     "one of the anchors in " + anchors.file + " (" + anchors.describe_ids() + ")", quote_field(id));
  return index;
}

}  // namespace

AnchorTable read_anchors_csv(const std::string& path) {
  FileSource source(path);
  return parse_anchors_csv(source, path);
}

AnchorTable parse_anchors_csv(ByteSource& source, const std::string& name) {
  CsvScanner scanner(source, name);
  const Header header(scanner, "anchor_id,x,y[,z]");
  const int id_col = header.require("anchor_id");
  const int coord[3] = {header.require("x"), header.require("y"), header.find("z")};
  const int dimension = coord[2] >= 0 ? 3 : 2;
  AnchorTable table;
  table.file = name;
  std::vector<Eigen::Vector3d> points;
  std::vector<int> lines;
  while (scanner.next()) {
    if (scanner.field_count() != header.count()) throw wrong_field_count(scanner, header.count());
    const std::string_view id = scanner.field(static_cast<std::size_t>(id_col));
    if (id.empty()) throw InputError(scanner.where(static_cast<std::size_t>(id_col)), "anchor_id", "an id", "an empty field");
    const int existing = table.ids.find(id);
    if (existing >= 0)
      throw InputError(scanner.where(static_cast<std::size_t>(id_col)), "anchor_id", "each anchor id once",
                       quote_field(id) + " again (first on line " + std::to_string(lines[static_cast<std::size_t>(existing)]) + ")");
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    static const char* const names[3] = {"x", "y", "z"};
    for (int k = 0; k < dimension; ++k) p[k] = finite_number(scanner, coord[k], names[k]);
    table.ids.intern(id);
    points.push_back(p);
    lines.push_back(scanner.line());
  }
  if (points.empty()) throw InputError(SourceLocation{name, 0, 0}, "", "at least one anchor", "none");
  table.positions.resize(dimension, static_cast<Eigen::Index>(points.size()));
  for (std::size_t j = 0; j < points.size(); ++j)
    table.positions.col(static_cast<Eigen::Index>(j)) = points[j].head(dimension);
  return table;
}

RangeBias read_bias_csv(const std::string& path, const AnchorTable& anchors, IdIndex& tags) {
  FileSource source(path);
  return parse_bias_csv(source, path, anchors, tags);
}

RangeBias parse_bias_csv(ByteSource& source, const std::string& name, const AnchorTable& anchors, IdIndex& tags) {
  CsvScanner scanner(source, name);
  const Header header(scanner, "anchor_id,tag_id,bias");
  const int anchor_col = header.require("anchor_id");
  const int tag_col = header.require("tag_id");
  const int bias_col = header.require("bias");
  RangeBias bias(anchors.count());
  std::map<std::pair<int, int>, int> first_line;
  while (scanner.next()) {
    if (scanner.field_count() != header.count()) throw wrong_field_count(scanner, header.count());
    const int anchor = known_anchor(scanner, anchor_col, anchors);
    const int tag = tags.intern(scanner.field(static_cast<std::size_t>(tag_col)));
    const double value = finite_number(scanner, bias_col, "bias");
    const auto [it, fresh] = first_line.emplace(std::make_pair(anchor, tag), scanner.line());
    if (!fresh)
      throw InputError(scanner.where(static_cast<std::size_t>(anchor_col)), "anchor_id",
                       "each (anchor_id, tag_id) once",
                       "anchor '" + anchors.ids.id(anchor) + "', tag '" + tags.id(tag) + "' again (first on line " +
                           std::to_string(it->second) + ")");
    bias.set(anchor, tag, value);
  }
  return bias;
}

std::vector<double> read_weights_csv(const std::string& path, const AnchorTable& anchors) {
  FileSource source(path);
  return parse_weights_csv(source, path, anchors);
}

std::vector<double> parse_weights_csv(ByteSource& source, const std::string& name, const AnchorTable& anchors) {
  CsvScanner scanner(source, name);
  const Header header(scanner, "anchor_id,sigma");
  const int anchor_col = header.require("anchor_id");
  const int sigma_col = header.require("sigma");
  std::vector<double> sigma(static_cast<std::size_t>(anchors.count()), std::numeric_limits<double>::quiet_NaN());
  std::vector<int> line_of(sigma.size(), 0);
  while (scanner.next()) {
    if (scanner.field_count() != header.count()) throw wrong_field_count(scanner, header.count());
    const int anchor = known_anchor(scanner, anchor_col, anchors);
    const double value = finite_number(scanner, sigma_col, "sigma");
    if (!(value > 0))
      throw InputError(scanner.where(static_cast<std::size_t>(sigma_col)), "sigma", "a standard deviation > 0",
                       quote_field(scanner.field(static_cast<std::size_t>(sigma_col))));
    auto& line = line_of[static_cast<std::size_t>(anchor)];
    if (line)
      throw InputError(scanner.where(static_cast<std::size_t>(anchor_col)), "anchor_id", "each anchor once",
                       "anchor '" + anchors.ids.id(anchor) + "' again (first on line " + std::to_string(line) + ")");
    line = scanner.line();
    sigma[static_cast<std::size_t>(anchor)] = value;
  }
  std::string missing;
  for (std::size_t a = 0; a < sigma.size(); ++a)
    if (std::isnan(sigma[a])) missing += (missing.empty() ? "" : ", ") + anchors.ids.id(static_cast<int>(a));
  if (!missing.empty())
    throw InputError(SourceLocation{name, 0, 0}, "sigma", "a sigma for every anchor in " + anchors.file,
                     "none for anchor(s) " + missing);
  return sigma;
}

std::string format_bias_csv(std::span<const BiasCalibrator::PairBias> pairs, const AnchorTable& anchors,
                            const IdIndex& tags) {
  std::string out = "anchor_id,tag_id,bias,n,mad\n";
  for (const auto& p : pairs) {
    out += anchors.ids.id(p.anchor);
    out += ',';
    out += tags.id(p.tag);
    out += ',';
    append_number(out, p.bias);
    out += ',';
    out += std::to_string(p.samples);
    out += ',';
    append_number(out, p.spread);
    out += '\n';
  }
  return out;
}

void BadRowPolicy::reject(const InputError& error, std::string_view reason) {
  if (!skip_bad_) throw error;
  ++skipped_;
  const auto it = by_reason_.find(reason);
  if (it == by_reason_.end())
    by_reason_.emplace(std::string(reason), 1);
  else
    ++it->second;
  if (warn_ && skipped_ <= max_warnings_) warn_(std::string(error.what()) + " (row skipped)");
}

namespace {
const AnchorTable& no_anchors() {
  static const AnchorTable empty;
  return empty;
}
}  // namespace

RangesReader::RangesReader(CsvScanner& scanner, const AnchorTable& anchors, IdIndex& tags, BadRowPolicy& policy)
    : scanner_(scanner), anchors_(anchors), tags_(tags), policy_(policy) {
  read_header();
}

RangesReader::RangesReader(CsvScanner& scanner, IdIndex& anchor_ids, IdIndex& tags, BadRowPolicy& policy)
    : scanner_(scanner), anchors_(no_anchors()), open_anchors_(&anchor_ids), tags_(tags), policy_(policy) {
  read_header();
}

void RangesReader::read_header() {
  CsvScanner& scanner = scanner_;
  const Header header(scanner, "t,anchor_id,range (and optional epoch,tag_id,gt_x,gt_y,gt_z)");
  field_count_ = header.count();
  t_ = header.require("t");
  anchor_ = header.require("anchor_id");
  range_ = header.require("range");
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
  const auto field = [&s](int i) { return s.field(static_cast<std::size_t>(i)); };
  const auto where = [&s](int i) { return s.where(static_cast<std::size_t>(i)); };
  row.line = s.line();
  row.anchor_column = where(anchor_).column;
  row.key_column = where(epoch_ >= 0 ? epoch_ : t_).column;

  if (!parse_number(field(t_), row.t) || !std::isfinite(row.t)) {
    policy_.reject(InputError(where(t_), "t", "a finite number (seconds)", quote_field(field(t_))), "bad_time");
    return false;
  }
  if (epoch_ >= 0 && !parse_integer(field(epoch_), row.epoch)) {
    policy_.reject(InputError(where(epoch_), "epoch", "an integer", quote_field(field(epoch_))), "bad_epoch");
    return false;
  }
  row.anchor = open_anchors_ ? 0 : anchors_.ids.find(field(anchor_));
  if (row.anchor < 0) {
    policy_.reject(InputError(where(anchor_), "anchor_id",
                              "one of the anchors in " + anchors_.file + " (" + anchors_.describe_ids() + ")",
                              quote_field(field(anchor_))),
                   "unknown_anchor");
    return false;
  }
  const std::string_view range_text = field(range_);
  if (!parse_number(range_text, row.range)) {
    policy_.reject(InputError(where(range_), "range", "a number (metres)", quote_field(range_text)), "bad_range");
    return false;
  }
  if (!std::isfinite(row.range)) {
    policy_.reject(InputError(where(range_), "range", "a finite number", quote_field(range_text)), "bad_range");
    return false;
  }
  if (row.range < 0) {
    policy_.reject(InputError(where(range_), "range", "a range >= 0", quote_field(range_text)), "bad_range");
    return false;
  }
  row.has_truth = false;
  if (gt_x_ >= 0) {
    const int cols[3] = {gt_x_, gt_y_, gt_z_};
    const int given = gt_z_ >= 0 ? 3 : 2;
    int empty = 0;
    for (int k = 0; k < given; ++k) empty += field(cols[k]).empty() ? 1 : 0;
    if (empty != 0 && empty != given) {
      const int first_empty = field(cols[0]).empty() ? cols[0] : field(cols[1]).empty() ? cols[1] : cols[2];
      policy_.reject(InputError(where(first_empty), "ground truth",
                                "gt_x,gt_y" + std::string(given == 3 ? ",gt_z" : "") + " all given or all empty",
                                std::to_string(given - empty) + " of " + std::to_string(given) + " given"),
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
  // Interned last, so a rejected row adds no tag (or anchor).
  row.tag = tag_ >= 0 ? tags_.intern(field(tag_)) : 0;
  if (open_anchors_) row.anchor = open_anchors_->intern(field(anchor_));
  return true;
}

namespace {
void parse_window(std::string_view text, const char* what, auto parse_one, auto& from, auto& to) {
  const std::size_t colon = text.find(':');
  const auto fail = [&] {
    throw std::invalid_argument(std::string(what) + ": expected FROM:TO (either side may be empty, TO excluded), got '" +
                                std::string(text) + "'");
  };
  if (colon == std::string_view::npos || text.find(':', colon + 1) != std::string_view::npos) fail();
  const std::string_view a = text.substr(0, colon), b = text.substr(colon + 1);
  if (!a.empty()) {
    if (!parse_one(a, from)) fail();
  }
  if (!b.empty()) {
    if (!parse_one(b, to)) fail();
  }
  if (from && to && !(*from < *to))
    throw std::invalid_argument(std::string(what) + ": expected FROM < TO, got '" + std::string(text) + "'");
}
}  // namespace

void EpochWindow::parse_epochs(std::string_view text, EpochWindow& window) {
  parse_window(text, "epochs",
               [](std::string_view s, std::optional<std::int64_t>& out) {
                 std::int64_t v = 0;
                 if (!parse_integer(s, v)) return false;
                 out = v;
                 return true;
               },
               window.first, window.end);
}

void EpochWindow::parse_times(std::string_view text, EpochWindow& window) {
  parse_window(text, "time",
               [](std::string_view s, std::optional<double>& out) {
                 double v = 0;
                 if (!parse_number(s, v) || !std::isfinite(v)) return false;
                 out = v;
                 return true;
               },
               window.t_from, window.t_to);
}

EpochAssembler::EpochAssembler(const AnchorTable& anchors, const IdIndex& tags, bool epoch_column, std::string file,
                               BadRowPolicy& policy, EpochWindow window, OnEpoch on_epoch)
    : anchors_(anchors),
      tags_(tags),
      epoch_column_(epoch_column),
      file_(std::move(file)),
      policy_(policy),
      window_(window),
      on_epoch_(std::move(on_epoch)) {
  if (anchors_.count() > kMaxLocalizerAnchors)
    throw std::invalid_argument("anchors: expected at most " + std::to_string(kMaxLocalizerAnchors) + ", got " +
                                std::to_string(anchors_.count()));
}

void EpochAssembler::add(const RangeRow& row) {
  bool later;
  if (epoch_column_) {
    later = !started_ || row.epoch > epoch_key_;
    if (!later && row.epoch < epoch_key_) {
      policy_.reject(InputError(SourceLocation{file_, row.line, row.key_column}, "epoch",
                                "epochs in increasing order, the rows of each epoch together",
                                "epoch " + std::to_string(row.epoch) + " after epoch " + std::to_string(epoch_key_)),
                     "out_of_order");
      return;
    }
  } else {
    later = !started_ || row.t > t_key_;
    if (!later && row.t < t_key_) {
      policy_.reject(InputError(SourceLocation{file_, row.line, row.key_column}, "t",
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
  const std::uint64_t bit = std::uint64_t{1} << row.anchor;
  if (slot.mask & bit) {
    policy_.reject(
        InputError(SourceLocation{file_, row.line, row.anchor_column}, "anchor_id", "each anchor once per epoch and tag",
                   "anchor '" + anchors_.ids.id(row.anchor) + "' again for tag '" + tags_.id(row.tag) + "' in epoch " +
                       std::to_string(epoch_number_) + " (first on line " +
                       std::to_string(slot.line_of_anchor[static_cast<std::size_t>(row.anchor)]) + ")"),
        "duplicate_anchor");
    return;
  }
  if (slot.mask == 0) {
    active_.push_back(row.tag);
    slot.fix.tag = row.tag;
    slot.fix.t = row.t;
    slot.fix.line = row.line;
    slot.fix.ranges.clear();
    slot.fix.has_truth = false;
    if (slot.line_of_anchor.empty()) slot.line_of_anchor.assign(static_cast<std::size_t>(anchors_.count()), 0);
  }
  slot.mask |= bit;
  slot.line_of_anchor[static_cast<std::size_t>(row.anchor)] = row.line;
  slot.fix.ranges.push_back({row.anchor, row.range});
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

namespace dcoupling::io {

std::vector<AnchorToAnchorRange> read_anchor_ranges_csv(const std::string& path, const IdIndex& anchors) {
  FileSource source(path);
  return parse_anchor_ranges_csv(source, path, anchors);
}

std::vector<AnchorToAnchorRange> parse_anchor_ranges_csv(ByteSource& source, const std::string& name,
                                                        const IdIndex& anchors) {
  CsvScanner scanner(source, name);
  const Header header(scanner, "anchor_a,anchor_b,range");
  const int a = header.require("anchor_a"), b = header.require("anchor_b"), r = header.require("range");
  std::vector<AnchorToAnchorRange> out;
  std::string known;
  for (int i = 0; i < anchors.size(); ++i) known += (i ? ", " : "") + anchors.id(i);
  while (scanner.next()) {
    if (scanner.field_count() != header.count()) throw wrong_field_count(scanner, header.count());
    AnchorToAnchorRange row;
    int* ends[2] = {&row.first, &row.second};
    const int cols[2] = {a, b};
    const char* names[2] = {"anchor_a", "anchor_b"};
    for (int k = 0; k < 2; ++k) {
      const auto i = static_cast<std::size_t>(cols[k]);
      *ends[k] = anchors.find(scanner.field(i));
      if (*ends[k] < 0)
        throw InputError(scanner.where(i), names[k], "one of the anchors in the ranges (" + known + ")",
                         quote_field(scanner.field(i)));
    }
    if (row.first == row.second)
      throw InputError(scanner.where(static_cast<std::size_t>(b)), "anchor_b", "an anchor other than anchor_a",
                       quote_field(scanner.field(static_cast<std::size_t>(b))));
    const auto ri = static_cast<std::size_t>(r);
    if (!parse_number(scanner.field(ri), row.range) || !std::isfinite(row.range) || row.range < 0)
      throw InputError(scanner.where(ri), "range", "a finite number >= 0 (metres)", quote_field(scanner.field(ri)));
    out.push_back(row);
  }
  return out;
}

}  // namespace dcoupling::io
