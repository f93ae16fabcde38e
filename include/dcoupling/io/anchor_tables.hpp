#pragma once
/// The side tables of range-only localization: anchors `anchor_id,x,y[,z]`, per-pair bias
/// `anchor_id,tag_id,bias[,n,mad]` (`dcoupling calibrate` writes all five, the reader needs
/// the first three), per-anchor weights `anchor_id,sigma`, anchor-to-anchor ranges
/// `anchor_a,anchor_b,range`; and the id tables they share with the ranges reader.
/// Columns are looked up by header name (any order, extra columns ignored); bad input is an
/// InputError "FILE:LINE:COL: column: expected ..., got ..." (docs/localization.md).
#include <Eigen/Core>
#include <array>
#include <functional>
#include <map>
#include <span>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "dcoupling/io/csv_stream.hpp"
#include "dcoupling/io/input_error.hpp"
#include "dcoupling/localization/anchor_survey.hpp"
#include "dcoupling/localization/range_bias.hpp"
#include "dcoupling/localization/rigid_body_tracker.hpp"

namespace dcoupling::io {

/// Exact-text id -> index lookup (ids are compared as written: "7" and "07" differ).
class IdIndex {
 public:
  /// Index of `id`, or -1.
  int find(std::string_view id) const;
  /// Adds `id` if new; returns its index.
  int intern(std::string_view id);
  const std::string& id(int index) const { return ids_[static_cast<std::size_t>(index)]; }
  int size() const { return static_cast<int>(ids_.size()); }

 private:
  struct Hash {
    using is_transparent = void;
    std::size_t operator()(std::string_view s) const noexcept { return std::hash<std::string_view>{}(s); }
  };
  std::vector<std::string> ids_;
  std::unordered_map<std::string, int, Hash, std::equal_to<>> index_;
};

struct AnchorTable {
  std::string file;
  IdIndex ids;
  Eigen::MatrixXd positions;  ///< 2 or 3 rows (3 when the file has a z column), one column per anchor
  int dimension() const { return static_cast<int>(positions.rows()); }
  int count() const { return static_cast<int>(positions.cols()); }
  /// "0, 1, 2, ..., 7" for messages.
  std::string describe_ids() const;
  /// No anchors: what the range readers' open mode (ids interned as they come) starts from.
  static const AnchorTable& none();
};

AnchorTable read_anchors_csv(const std::string& path);
AnchorTable parse_anchors_csv(ByteSource& source, const std::string& name);

/// Bias per (anchor, tag); tags are interned into `tags` (shared with the ranges reader).
/// A tag's bearing pattern (BearingPattern) is four extra rows whose anchor_id is a term
/// name, @cos1, @sin1, @cos2, @sin2 (a1, b1, a2, b2), and whose bias is the coefficient; a
/// tag has all four or none. An anchor whose id is a term name is read as that anchor.
RangeBias read_bias_csv(const std::string& path, const AnchorTable& anchors, IdIndex& tags);
RangeBias parse_bias_csv(ByteSource& source, const std::string& name, const AnchorTable& anchors,
                         IdIndex& tags);

/// A rigid platform's tag offsets `tag_id,x_body,y_body[,z_body]` (metres, body frame; z is
/// not used by the planar tracker): each tag once, at least two. Tags are interned into `tags`.
RigidBody read_rigid_body_csv(const std::string& path, IdIndex& tags);
RigidBody parse_rigid_body_csv(ByteSource& source, const std::string& name, IdIndex& tags);

/// One sigma per anchor, in anchor order; every anchor must have one.
std::vector<double> read_weights_csv(const std::string& path, const AnchorTable& anchors);
std::vector<double> parse_weights_csv(ByteSource& source, const std::string& name,
                                      const AnchorTable& anchors);

/// Anchor-to-anchor ranges `anchor_a,anchor_b,range` (dcoupling survey --anchor-ranges);
/// ids must be in `anchors`.
std::vector<AnchorToAnchorRange> read_anchor_ranges_csv(const std::string& path, const IdIndex& anchors);
std::vector<AnchorToAnchorRange> parse_anchor_ranges_csv(ByteSource& source, const std::string& name,
                                                         const IdIndex& anchors);

/// `anchor_id,tag_id,bias,n,mad` rows (bias and mad in metres, shortest round-trip text).
std::string format_bias_csv(std::span<const BiasCalibrator::PairBias> pairs, const AnchorTable& anchors,
                            const IdIndex& tags);
/// The anchor_id of the pattern rows, in the order of BearingPattern::coefficients.
inline constexpr const char* kBiasPatternTerms[4] = {"@cos1", "@sin1", "@cos2", "@sin2"};
/// The pattern rows to append to format_bias_csv's: per tag @cos1,@sin1,@cos2,@sin2 with the
/// coefficient as bias, the samples of the fit as n and mad empty. Throws
/// std::invalid_argument when an anchor id is a term name (the rows would read as ranges to it).
std::string format_bias_pattern_csv(std::span<const BearingPatternFitter::TagPattern> patterns,
                                    const AnchorTable& anchors, const IdIndex& tags);

/// The rules of the side tables row by row, shared by their file readers (parse_*_csv) and by
/// columns in memory (range_table.hpp): each reader hands a row's values here as it reads them;
/// errors name the row through `rows` (a file's line and column, a table's row).
class WeightRows {
 public:
  WeightRows(const AnchorTable& anchors, RowNaming rows);
  /// The anchor `id` names (row `where`, column `column`): an error unless one of the anchors.
  int anchor(int where, int column, std::string_view id) const;
  /// sigma > 0 (`got`: the value as the row shows it), each anchor once.
  void add(int where, int anchor, int anchor_column, double sigma, int sigma_column, const std::string& got);
  /// One sigma per anchor, in anchor order: an error unless every anchor has one.
  std::vector<double> finish() const;

 private:
  const AnchorTable& anchors_;
  RowNaming rows_;
  std::vector<double> sigma_;
  std::vector<int> where_;
  std::vector<bool> given_;
};

/// Anchor-to-anchor ranges row by row: both ends among the anchors, two different anchors, a
/// finite range >= 0.
class AnchorRangeRows {
 public:
  AnchorRangeRows(const IdIndex& anchors, RowNaming rows);
  /// The anchor `id` names in column `key` (anchor_a or anchor_b): an error unless one of them.
  int anchor(int where, int column, const char* key, std::string_view id) const;
  /// `got`: the values as the row shows them.
  void add(int where, int first, int second, int second_column, const std::string& second_got, double range,
           int range_column, const std::string& range_got);
  std::vector<AnchorToAnchorRange> finish() { return std::move(ranges_); }

 private:
  const IdIndex& anchors_;
  RowNaming rows_;
  std::string known_;  // the anchors' ids, for the message
  std::vector<AnchorToAnchorRange> ranges_;
};

class RigidBodyRows {
 public:
  RigidBodyRows(IdIndex& tags, RowNaming rows) : tags_(tags), rows_(std::move(rows)) {}
  /// A row's tag: an id, each tag once (interned into the tags).
  void check_tag(int where, int tag_column, std::string_view id);
  /// A tag's offset (check_tag's checks, then the offset).
  void add(int where, int tag_column, std::string_view id, const Eigen::Vector2d& offset);
  /// At least two tags.
  RigidBody finish() const;

 private:
  IdIndex& tags_;
  RowNaming rows_;
  RigidBody body_;
  std::vector<int> where_;  // per tag: its row, -1 none yet
};

class BiasRows {
 public:
  BiasRows(const AnchorTable& anchors, const IdIndex& tags, RowNaming rows)
      : anchors_(anchors), tags_(tags), rows_(std::move(rows)), bias_(anchors.count()) {}
  /// A pattern row: the anchor id is a term (kBiasPatternTerms) that is no anchor's id.
  bool is_term(std::string_view anchor_id) const;
  /// The anchor of a constant row: an error unless one of the anchors (or a term).
  int anchor(int where, int column, std::string_view id) const;
  void add(int where, int anchor_column, int anchor, int tag, double bias);
  void add_term(int where, int anchor_column, std::string_view term, int tag, double coefficient);
  /// Every pattern with its four terms.
  RangeBias finish();

 private:
  const AnchorTable& anchors_;
  const IdIndex& tags_;
  RowNaming rows_;
  RangeBias bias_;
  std::map<std::pair<int, int>, int> first_;
  struct Pattern {
    BearingPattern pattern;
    std::array<bool, 4> given{};
    std::array<int, 4> where{};
    int first_where = 0, first_column = 0;
  };
  std::map<int, Pattern> patterns_;
};

}  // namespace dcoupling::io
