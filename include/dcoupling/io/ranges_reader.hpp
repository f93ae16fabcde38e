#pragma once
/// The ranges file `t,epoch,anchor_id,tag_id,range[,gt_x,gt_y[,gt_z]]`, one range per row
/// (epoch and tag_id optional: without epoch, rows with equal t form an epoch), or the TDoA
/// file `t,epoch,anchor_a,anchor_b,tag_id,tdoa[,gt_...]` (tdoa = d_b - d_a, metres), streamed
/// row by row, and what happens to a bad row (docs/localization.md).
#include <Eigen/Core>
#include <cstdint>
#include <exception>
#include <functional>
#include <map>
#include <string>
#include <string_view>

#include "dcoupling/io/anchor_tables.hpp"
#include "dcoupling/io/csv_stream.hpp"
#include "dcoupling/io/input_error.hpp"

namespace dcoupling::io {

/// A bad data row: stop with its InputError, or (skip_bad) count it by reason, warn, go on.
/// Header problems (a missing column) always stop.
class BadRowPolicy {
 public:
  using Warn = std::function<void(const std::string&)>;
  /// `warn` receives at most `max_warnings` messages; the rest are only counted.
  BadRowPolicy(bool skip_bad, Warn warn, std::size_t max_warnings = 10)
      : skip_bad_(skip_bad), warn_(std::move(warn)), max_warnings_(max_warnings) {}

  /// Throws `error` unless skipping bad rows.
  void reject(const InputError& error, std::string_view reason);
  /// The same for an error of any type (RowNaming::error).
  void reject(const std::exception_ptr& error, std::string_view reason);
  bool skip_bad() const { return skip_bad_; }
  std::size_t skipped() const { return skipped_; }
  std::size_t unreported() const { return skipped_ > max_warnings_ ? skipped_ - max_warnings_ : 0; }
  const std::map<std::string, std::size_t, std::less<>>& by_reason() const { return by_reason_; }

 private:
  void count_and_warn(const char* message, std::string_view reason);
  bool skip_bad_;
  Warn warn_;
  std::size_t max_warnings_;
  std::size_t skipped_ = 0;
  std::map<std::string, std::size_t, std::less<>> by_reason_;
};

struct RangeColumns {
  bool epoch = false;    ///< an `epoch` column (else rows with equal t group)
  bool tag = false;      ///< a `tag_id` column (else one tag with the empty id)
  bool truth = false;    ///< gt_x and gt_y
  bool truth_z = false;  ///< and gt_z
  bool tdoa = false;     ///< anchor_a,anchor_b,tdoa instead of anchor_id,range
};

/// One valid ranges row. Text is not kept: ids are resolved to indices.
struct RangeRow {
  int line = 0;           ///< a file's line, or a table's 0-based row (RowNaming)
  int anchor_column = 0;  ///< 1-based, for messages about the anchor
  int key_column = 0;     ///< 1-based column of epoch (or t without epoch)
  double t = 0.0;
  std::int64_t epoch = 0;  ///< valid when the file has an epoch column
  int anchor = 0;          ///< TDoA: anchor_a
  int anchor_b = -1;       ///< TDoA: anchor_b (else -1)
  int anchor_b_column = 0;  ///< 1-based
  int tag = 0;
  double range = 0.0;      ///< TDoA: the difference d_b - d_a
  bool has_truth = false;  ///< gt fields given (empty gt fields: no truth for this row)
  Eigen::Vector3d truth = Eigen::Vector3d::Zero();  ///< z is NaN without gt_z
};

/// Valid ranges rows one by one, from a file (RangesReader) or from columns in memory
/// (RangeTableSource): what the pipeline's readers (locate_records, calibrate, simulate) take.
class RangeSource {
 public:
  virtual ~RangeSource() = default;
  virtual const RangeColumns& columns() const = 0;
  /// The next valid row; false at the end of input. Bad rows go to the policy.
  virtual bool next(RangeRow& row) = 0;
  /// Rows seen (valid and bad).
  virtual std::uint64_t rows_read() const = 0;
  /// Bytes of a file read so far (0 for columns).
  virtual std::uint64_t bytes_read() const = 0;
  virtual const RowNaming& naming() const = 0;
};

/// Streams a ranges file row by row. Bad rows go to the policy (error or counted skip).
class RangesReader final : public RangeSource {
 public:
  /// Reads the header. Throws InputError for an empty input, a missing required column
  /// (t, anchor_id, range) or half of the truth columns (gt_x without gt_y).
  RangesReader(CsvScanner& scanner, const AnchorTable& anchors, IdIndex& tags, BadRowPolicy& policy);
  /// The TDoA file (tdoa true): required columns t, anchor_a, anchor_b, tdoa.
  RangesReader(CsvScanner& scanner, const AnchorTable& anchors, IdIndex& tags, BadRowPolicy& policy,
               bool tdoa);
  /// Without an anchors file (dcoupling survey): anchor ids are interned into `anchor_ids`
  /// in order of first appearance instead of looked up.
  RangesReader(CsvScanner& scanner, IdIndex& anchor_ids, IdIndex& tags, BadRowPolicy& policy);

  const RangeColumns& columns() const override { return columns_; }
  /// The next valid row; false at the end of input.
  bool next(RangeRow& row) override;
  /// Data lines seen (valid and bad).
  std::uint64_t rows_read() const override { return rows_read_; }
  std::uint64_t bytes_read() const override { return scanner_.bytes_read(); }
  const RowNaming& naming() const override { return naming_; }

 private:
  bool parse(RangeRow& row);
  // The parts of a row parse() reads; each rejects its field (policy_) and returns false.
  bool parse_second_anchor_and_tdoa(RangeRow& row);
  bool parse_range(RangeRow& row);
  bool parse_truth(RangeRow& row);
  std::string_view field(int i) const { return scanner_.field(static_cast<std::size_t>(i)); }
  auto where(int i) const { return scanner_.where(static_cast<std::size_t>(i)); }

  CsvScanner& scanner_;
  void read_header();

  const AnchorTable& anchors_;
  IdIndex* open_anchors_ = nullptr;
  IdIndex& tags_;
  BadRowPolicy& policy_;
  RangeColumns columns_;
  std::size_t field_count_ = 0;
  bool tdoa_ = false;
  int anchor_b_ = -1;
  int t_ = -1, epoch_ = -1, anchor_ = -1, tag_ = -1, range_ = -1, gt_x_ = -1, gt_y_ = -1, gt_z_ = -1;
  std::uint64_t rows_read_ = 0;
  RowNaming naming_;
};

}  // namespace dcoupling::io
