#pragma once
/// Ranges as columns in memory (Python's numpy arrays): the rows a ranges file holds, typed, read
/// by the same pipeline as the file (RangeSource). A bad value is an InvalidInput naming the
/// column and the 0-based row, `ranges['range'][17]: expected a range >= 0, got -2`, or with
/// skip_bad a counted skip, as a bad line of the file is.
#include <cstdint>
#include <functional>
#include <span>
#include <string>
#include <vector>

#include "dcoupling/io/anchor_tables.hpp"
#include "dcoupling/io/ranges_reader.hpp"

namespace dcoupling::io {

/// An id column: per row an index into `ids`, the ids as text (what a file's field would hold).
struct IdColumn {
  std::vector<std::int32_t> codes;
  std::vector<std::string> ids;
  bool given() const { return !ids.empty() || !codes.empty(); }
};

/// The columns of a ranges file (ranges_reader.hpp), one entry per row. Empty spans are
/// columns not given (all empty: no rows): t, anchor (anchor_id; TDoA anchor_a) and range
/// (TDoA: tdoa, with anchor_b) are required; gt_x and gt_y come together, gt_z only with them. NaN in every
/// truth column of a row is no truth there (a file's empty fields).
struct RangeTable {
  std::string name = "ranges";  ///< for messages
  bool tdoa = false;
  std::span<const double> t;
  std::span<const std::int64_t> epoch;
  /// An epoch column of floats instead (each must be a whole number).
  std::span<const double> epoch_real;
  IdColumn anchor, anchor_b, tag;
  std::span<const double> range;
  std::span<const double> gt_x, gt_y, gt_z;
  /// Called every 4096 rows (Python: Ctrl-C throws from here).
  std::function<void()> poll;
};

/// Throws InvalidInput for columns missing or of different lengths, like the file's header.
class RangeTableSource final : public RangeSource {
 public:
  RangeTableSource(const RangeTable& table, const AnchorTable& anchors, IdIndex& tags, BadRowPolicy& policy);
  /// Without an anchors table (survey): anchor ids are interned into `anchor_ids` in order of
  /// first appearance, as RangesReader's open mode does.
  RangeTableSource(const RangeTable& table, IdIndex& anchor_ids, IdIndex& tags, BadRowPolicy& policy);

  const RangeColumns& columns() const override { return columns_; }
  bool next(RangeRow& row) override;
  std::uint64_t rows_read() const override { return next_; }
  std::uint64_t bytes_read() const override { return 0; }
  const RowNaming& naming() const override { return naming_; }

 private:
  bool parse(std::size_t i, RangeRow& row);
  // The parts of parse(): row i's truth (false: rejected), its tag and open anchor interned.
  bool parse_truth(std::size_t i, RangeRow& row);
  void intern_ids(std::size_t i, RangeRow& row);
  /// Rejects row i (policy_) for `column`; returns false.
  bool reject(std::size_t i, const std::string& column, const std::string& expected, const std::string& got,
              std::string_view reason);
  int anchor_index(const IdColumn& column, std::size_t i, std::vector<int>& cache);

  const RangeTable& table_;
  const AnchorTable& anchors_;
  IdIndex* open_anchors_ = nullptr;
  IdIndex& tags_;
  BadRowPolicy& policy_;
  RangeColumns columns_;
  RowNaming naming_;
  std::size_t rows_ = 0, next_ = 0;
  std::vector<int> anchor_of_, anchor_b_of_, tag_of_;  // per code: index, -1 unknown, -2 not looked up
};

/// An anchors table from columns: ids (as text) and points (one per column, 2 or 3 rows), with
/// the file reader's rules (an id, each once, finite coordinates, at least one anchor) as
/// InvalidInput naming `name['column'][row]`.
AnchorTable anchor_table(const std::string& name, const std::vector<std::string>& ids,
                         const Eigen::MatrixXd& positions);

/// The side tables from columns (one entry per row, `ids` and values of one length), with the
/// file readers' rules (WeightRows, AnchorRangeRows, RigidBodyRows, BiasRows) as InvalidInput naming
/// `name['column'][row]`, and a non-finite value named so.
std::vector<double> weights_table(const std::string& name, const AnchorTable& anchors,
                                  const IdColumn& anchor_id, std::span<const double> sigma);
/// Anchor-to-anchor ranges (AnchorRangeRows' rules) between anchors already in `anchors`.
std::vector<AnchorToAnchorRange> anchor_ranges_table(const std::string& name, const IdIndex& anchors,
                                                     const IdColumn& anchor_a, const IdColumn& anchor_b,
                                                     std::span<const double> range);
RigidBody rigid_body_table(const std::string& name, IdIndex& tags, const IdColumn& tag_id,
                           std::span<const double> x_body, std::span<const double> y_body);
RangeBias bias_table(const std::string& name, const AnchorTable& anchors, IdIndex& tags,
                     const IdColumn& anchor_id, const IdColumn& tag_id, std::span<const double> bias);

}  // namespace dcoupling::io
