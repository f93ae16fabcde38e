#include "dcoupling/io/anchor_tables.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <algorithm>
#include <array>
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

const AnchorTable& AnchorTable::none() {
  static const AnchorTable empty;
  return empty;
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
    if (id.empty())
      throw InputError(scanner.where(static_cast<std::size_t>(id_col)), "anchor_id", "an id",
                       "an empty field");
    const int existing = table.ids.find(id);
    if (existing >= 0)
      throw InputError(scanner.where(static_cast<std::size_t>(id_col)), "anchor_id", "each anchor id once",
                       quote_field(id) + " again (first on line " +
                           value_text(lines[static_cast<std::size_t>(existing)]) + ")");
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

RangeBias parse_bias_csv(ByteSource& source, const std::string& name, const AnchorTable& anchors,
                         IdIndex& tags) {
  CsvScanner scanner(source, name);
  const Header header(scanner, "anchor_id,tag_id,bias");
  const int anchor_col = header.require("anchor_id");
  const int tag_col = header.require("tag_id");
  const int bias_col = header.require("bias");
  BiasRows rows(anchors, tags, RowNaming::file(name));
  const auto column = [&](int i) { return scanner.where(static_cast<std::size_t>(i)).column; };
  while (scanner.next()) {
    if (scanner.field_count() != header.count()) throw wrong_field_count(scanner, header.count());
    const std::string_view anchor_id = scanner.field(static_cast<std::size_t>(anchor_col));
    if (rows.is_term(anchor_id)) {
      const int tag = tags.intern(scanner.field(static_cast<std::size_t>(tag_col)));
      rows.add_term(scanner.line(), column(anchor_col), anchor_id, tag,
                    finite_number(scanner, bias_col, "bias"));
      continue;
    }
    const int anchor = rows.anchor(scanner.line(), column(anchor_col), anchor_id);
    const int tag = tags.intern(scanner.field(static_cast<std::size_t>(tag_col)));
    rows.add(scanner.line(), column(anchor_col), anchor, tag, finite_number(scanner, bias_col, "bias"));
  }
  return rows.finish();
}

bool BiasRows::is_term(std::string_view anchor_id) const {
  return std::find(std::begin(kBiasPatternTerms), std::end(kBiasPatternTerms), anchor_id) !=
             std::end(kBiasPatternTerms) &&
         anchors_.ids.find(anchor_id) < 0;
}

int BiasRows::anchor(int where, int column, std::string_view id) const {
  const int anchor = anchors_.ids.find(id);
  if (anchor >= 0) return anchor;
  rows_.fail(where, column, "anchor_id",
             "one of the anchors in " + anchors_.file + " (" + anchors_.describe_ids() + ")" +
                 (!id.empty() && id.front() == '@' ? " or a pattern term (@cos1, @sin1, @cos2, @sin2)" : ""),
             quote_field(id));
}

void BiasRows::add(int where, int anchor_column, int anchor, int tag, double bias) {
  const auto [it, fresh] = first_.emplace(std::make_pair(anchor, tag), where);
  if (!fresh)
    rows_.fail(where, anchor_column, "anchor_id", "each (anchor_id, tag_id) once",
               "anchor '" + anchors_.ids.id(anchor) + "', tag '" + tags_.id(tag) + "' again (first on " +
                   rows_.row(it->second) + ")");
  bias_.set(anchor, tag, bias);
}

void BiasRows::add_term(int where, int anchor_column, std::string_view term, int tag, double coefficient) {
  const auto k =
      static_cast<std::size_t>(std::find(std::begin(kBiasPatternTerms), std::end(kBiasPatternTerms), term) -
                               std::begin(kBiasPatternTerms));
  Pattern& p = patterns_[tag];
  if (p.given[k])
    rows_.fail(where, anchor_column, "anchor_id", "each pattern term once per tag",
               "'" + std::string(term) + "' for tag '" + tags_.id(tag) + "' again (first on " +
                   rows_.row(p.where[k]) + ")");
  if (std::none_of(p.given.begin(), p.given.end(), [](bool g) { return g; }))
    p.first_where = where, p.first_column = anchor_column;
  p.given[k] = true;
  p.where[k] = where;
  p.pattern.coefficients[k] = coefficient;
}

RangeBias BiasRows::finish() {
  for (const auto& [tag, p] : patterns_) {
    std::string have, missing;
    for (std::size_t k = 0; k < 4; ++k) {
      std::string& list = p.given[k] ? have : missing;
      list += (list.empty() ? "" : ", ") + std::string(kBiasPatternTerms[k]);
    }
    if (!missing.empty())
      rows_.fail(p.first_where, p.first_column, "anchor_id",
                 "all four pattern terms @cos1, @sin1, @cos2, @sin2 for tag '" + tags_.id(tag) + "'",
                 "only " + have + " (missing " + missing + ")");
    bias_.set_pattern(tag, p.pattern);
  }
  return bias_;
}

RigidBody read_rigid_body_csv(const std::string& path, IdIndex& tags) {
  FileSource source(path);
  return parse_rigid_body_csv(source, path, tags);
}

RigidBody parse_rigid_body_csv(ByteSource& source, const std::string& name, IdIndex& tags) {
  CsvScanner scanner(source, name);
  const Header header(scanner, "tag_id,x_body,y_body[,z_body]");
  const int tag_col = header.require("tag_id");
  const int x_col = header.require("x_body"), y_col = header.require("y_body");
  RigidBodyRows rows(tags, RowNaming::file(name));
  while (scanner.next()) {
    if (scanner.field_count() != header.count()) throw wrong_field_count(scanner, header.count());
    const auto tag_field = static_cast<std::size_t>(tag_col);
    // The id's checks come before the offset's numbers, as they always did.
    const std::string_view id = scanner.field(tag_field);
    rows.check_tag(scanner.line(), scanner.where(tag_field).column, id);
    const Eigen::Vector2d offset{finite_number(scanner, x_col, "x_body"),
                                 finite_number(scanner, y_col, "y_body")};
    rows.add(scanner.line(), scanner.where(tag_field).column, id, offset);
  }
  return rows.finish();
}

void RigidBodyRows::check_tag(int where, int tag_column, std::string_view id) {
  if (id.empty()) rows_.fail(where, tag_column, "tag_id", "an id", "an empty field");
  const int tag = tags_.intern(id);
  if (static_cast<std::size_t>(tag) >= where_.size()) where_.resize(static_cast<std::size_t>(tag) + 1, -1);
  const int first = where_[static_cast<std::size_t>(tag)];
  if (first >= 0)
    rows_.fail(where, tag_column, "tag_id", "each tag once",
               quote_field(id) + " again (first on " + rows_.row(first) + ")");
}

void RigidBodyRows::add(int where, int tag_column, std::string_view id, const Eigen::Vector2d& offset) {
  check_tag(where, tag_column, id);
  const int tag = tags_.find(id);
  where_[static_cast<std::size_t>(tag)] = where;
  body_.set(tag, offset);
}

RigidBody RigidBodyRows::finish() const {
  if (body_.count() < 2)
    rows_.fail_table("tag_id", "at least two tags (the platform's heading comes from their offsets)",
                     value_text(body_.count()));
  return body_;
}

std::vector<double> read_weights_csv(const std::string& path, const AnchorTable& anchors) {
  FileSource source(path);
  return parse_weights_csv(source, path, anchors);
}

std::vector<double> parse_weights_csv(ByteSource& source, const std::string& name,
                                      const AnchorTable& anchors) {
  CsvScanner scanner(source, name);
  const Header header(scanner, "anchor_id,sigma");
  const int anchor_col = header.require("anchor_id");
  const int sigma_col = header.require("sigma");
  WeightRows rows(anchors, RowNaming::file(name));
  const auto column = [&](int i) { return scanner.where(static_cast<std::size_t>(i)).column; };
  while (scanner.next()) {
    if (scanner.field_count() != header.count()) throw wrong_field_count(scanner, header.count());
    const int anchor =
        rows.anchor(scanner.line(), column(anchor_col), scanner.field(static_cast<std::size_t>(anchor_col)));
    const double value = finite_number(scanner, sigma_col, "sigma");
    rows.add(scanner.line(), anchor, column(anchor_col), value, column(sigma_col),
             quote_field(scanner.field(static_cast<std::size_t>(sigma_col))));
  }
  return rows.finish();
}

WeightRows::WeightRows(const AnchorTable& anchors, RowNaming rows)
    : anchors_(anchors),
      rows_(std::move(rows)),
      sigma_(static_cast<std::size_t>(anchors.count()), std::numeric_limits<double>::quiet_NaN()),
      where_(sigma_.size(), 0),
      given_(sigma_.size(), false) {}

int WeightRows::anchor(int where, int column, std::string_view id) const {
  const int anchor = anchors_.ids.find(id);
  if (anchor < 0)
    rows_.fail(where, column, "anchor_id",
               "one of the anchors in " + anchors_.file + " (" + anchors_.describe_ids() + ")",
               quote_field(id));
  return anchor;
}

void WeightRows::add(int where, int anchor, int anchor_column, double sigma, int sigma_column,
                     const std::string& got) {
  if (!(sigma > 0)) rows_.fail(where, sigma_column, "sigma", "a standard deviation > 0", got);
  const auto a = static_cast<std::size_t>(anchor);
  if (given_[a])
    rows_.fail(where, anchor_column, "anchor_id", "each anchor once",
               "anchor '" + anchors_.ids.id(anchor) + "' again (first on " + rows_.row(where_[a]) + ")");
  given_[a] = true;
  where_[a] = where;
  sigma_[a] = sigma;
}

std::vector<double> WeightRows::finish() const {
  std::string missing;
  for (std::size_t a = 0; a < sigma_.size(); ++a)
    if (!given_[a]) missing += (missing.empty() ? "" : ", ") + anchors_.ids.id(static_cast<int>(a));
  if (!missing.empty())
    rows_.fail_table("sigma", "a sigma for every anchor in " + anchors_.file,
                     "none for anchor(s) " + missing);
  return sigma_;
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
    out += value_text(p.samples);
    out += ',';
    append_number(out, p.spread);
    out += '\n';
  }
  return out;
}

std::string format_bias_pattern_csv(std::span<const BearingPatternFitter::TagPattern> patterns,
                                    const AnchorTable& anchors, const IdIndex& tags) {
  std::string out;
  for (const char* term : kBiasPatternTerms)
    if (anchors.ids.find(term) >= 0)
      throw InvalidInput(
          anchors.file + ": anchor_id",
          "ids other than the pattern terms (@cos1, @sin1, @cos2, @sin2) to write a bearing pattern",
          "'" + std::string(term) + "'");
  for (const auto& p : patterns)
    for (std::size_t k = 0; k < 4; ++k) {
      out += kBiasPatternTerms[k];
      out += ',';
      out += tags.id(p.tag);
      out += ',';
      append_number(out, p.pattern.coefficients[k]);
      out += ',';
      out += value_text(p.samples);
      out += ",\n";
    }
  return out;
}

std::vector<AnchorToAnchorRange> read_anchor_ranges_csv(const std::string& path, const IdIndex& anchors) {
  FileSource source(path);
  return parse_anchor_ranges_csv(source, path, anchors);
}

std::vector<AnchorToAnchorRange> parse_anchor_ranges_csv(ByteSource& source, const std::string& name,
                                                         const IdIndex& anchors) {
  CsvScanner scanner(source, name);
  const Header header(scanner, "anchor_a,anchor_b,range");
  const int a = header.require("anchor_a"), b = header.require("anchor_b"), r = header.require("range");
  AnchorRangeRows rows(anchors, RowNaming::file(name));
  const auto column = [&](int i) { return scanner.where(static_cast<std::size_t>(i)).column; };
  const auto field = [&](int i) { return scanner.field(static_cast<std::size_t>(i)); };
  while (scanner.next()) {
    if (scanner.field_count() != header.count()) throw wrong_field_count(scanner, header.count());
    const int first = rows.anchor(scanner.line(), column(a), "anchor_a", field(a));
    const int second = rows.anchor(scanner.line(), column(b), "anchor_b", field(b));
    double range = 0;
    if (!parse_number(field(r), range)) range = std::numeric_limits<double>::quiet_NaN();
    rows.add(scanner.line(), first, second, column(b), quote_field(field(b)), range, column(r),
             quote_field(field(r)));
  }
  return rows.finish();
}

AnchorRangeRows::AnchorRangeRows(const IdIndex& anchors, RowNaming rows)
    : anchors_(anchors), rows_(std::move(rows)) {
  for (int i = 0; i < anchors.size(); ++i) known_ += (i ? ", " : "") + anchors.id(i);
}

int AnchorRangeRows::anchor(int where, int column, const char* key, std::string_view id) const {
  const int anchor = anchors_.find(id);
  if (anchor < 0)
    rows_.fail(where, column, key, "one of the anchors in the ranges (" + known_ + ")", quote_field(id));
  return anchor;
}

void AnchorRangeRows::add(int where, int first, int second, int second_column, const std::string& second_got,
                          double range, int range_column, const std::string& range_got) {
  if (first == second)
    rows_.fail(where, second_column, "anchor_b", "an anchor other than anchor_a", second_got);
  if (!std::isfinite(range) || range < 0)
    rows_.fail(where, range_column, "range", "a finite number >= 0 (metres)", range_got);
  ranges_.push_back({first, second, range});
}

}  // namespace dcoupling::io
