#pragma once
/// File formats of range-only localization (docs/localization.md):
///   anchors  `anchor_id,x,y[,z]`
///   ranges   `t,epoch,anchor_id,tag_id,range[,gt_x,gt_y[,gt_z]]`, one range per row,
///            epoch and tag_id optional (without epoch, rows with equal t form an epoch)
///   bias     `anchor_id,tag_id,bias[,n,mad]`: `dcoupling calibrate` writes all five, the
///            reader needs the first three
///   weights  `anchor_id,sigma` (range standard deviation per anchor)
/// Every reader looks columns up by header name (any order, extra columns ignored) and
/// reports bad input as an InputError "FILE:LINE:COL: column: expected ..., got ...".
#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <unordered_map>
#include <vector>

#include "dcoupling/io/csv_stream.hpp"
#include "dcoupling/localization/anchor_survey.hpp"
#include "dcoupling/localization/range_bias.hpp"
#include "dcoupling/localization/range_localizer.hpp"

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
};

AnchorTable read_anchors_csv(const std::string& path);
AnchorTable parse_anchors_csv(ByteSource& source, const std::string& name);

/// Bias per (anchor, tag); tags are interned into `tags` (shared with the ranges reader).
RangeBias read_bias_csv(const std::string& path, const AnchorTable& anchors, IdIndex& tags);
RangeBias parse_bias_csv(ByteSource& source, const std::string& name, const AnchorTable& anchors, IdIndex& tags);

/// One sigma per anchor, in anchor order; every anchor must have one.
std::vector<double> read_weights_csv(const std::string& path, const AnchorTable& anchors);
std::vector<double> parse_weights_csv(ByteSource& source, const std::string& name, const AnchorTable& anchors);

/// Anchor-to-anchor ranges `anchor_a,anchor_b,range` (dcoupling survey --anchor-ranges);
/// ids must be in `anchors`.
std::vector<AnchorToAnchorRange> read_anchor_ranges_csv(const std::string& path, const IdIndex& anchors);
std::vector<AnchorToAnchorRange> parse_anchor_ranges_csv(ByteSource& source, const std::string& name,
                                                        const IdIndex& anchors);

/// `anchor_id,tag_id,bias,n,mad` rows (bias and mad in metres, shortest round-trip text).
std::string format_bias_csv(std::span<const BiasCalibrator::PairBias> pairs, const AnchorTable& anchors,
                            const IdIndex& tags);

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
  bool skip_bad() const { return skip_bad_; }
  std::size_t skipped() const { return skipped_; }
  std::size_t unreported() const { return skipped_ > max_warnings_ ? skipped_ - max_warnings_ : 0; }
  const std::map<std::string, std::size_t, std::less<>>& by_reason() const { return by_reason_; }

 private:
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
};

/// One valid ranges row. Text is not kept: ids are resolved to indices.
struct RangeRow {
  int line = 0;
  int anchor_column = 0;  ///< 1-based, for messages about the anchor
  int key_column = 0;     ///< 1-based column of epoch (or t without epoch)
  double t = 0.0;
  std::int64_t epoch = 0;  ///< valid when the file has an epoch column
  int anchor = 0;
  int tag = 0;
  double range = 0.0;
  bool has_truth = false;  ///< gt fields given (empty gt fields: no truth for this row)
  Eigen::Vector3d truth = Eigen::Vector3d::Zero();  ///< z is NaN without gt_z
};

/// Streams a ranges file row by row. Bad rows go to the policy (error or counted skip).
class RangesReader {
 public:
  /// Reads the header. Throws InputError for an empty input, a missing required column
  /// (t, anchor_id, range) or half of the truth columns (gt_x without gt_y).
  RangesReader(CsvScanner& scanner, const AnchorTable& anchors, IdIndex& tags, BadRowPolicy& policy);
  /// Without an anchors file (dcoupling survey): anchor ids are interned into `anchor_ids`
  /// in order of first appearance instead of looked up.
  RangesReader(CsvScanner& scanner, IdIndex& anchor_ids, IdIndex& tags, BadRowPolicy& policy);

  const RangeColumns& columns() const { return columns_; }
  /// The next valid row; false at the end of input.
  bool next(RangeRow& row);
  /// Data lines seen (valid and bad).
  std::uint64_t rows_read() const { return rows_read_; }

 private:
  bool parse(RangeRow& row);

  CsvScanner& scanner_;
  void read_header();

  const AnchorTable& anchors_;
  IdIndex* open_anchors_ = nullptr;
  IdIndex& tags_;
  BadRowPolicy& policy_;
  RangeColumns columns_;
  std::size_t field_count_ = 0;
  int t_ = -1, epoch_ = -1, anchor_ = -1, tag_ = -1, range_ = -1, gt_x_ = -1, gt_y_ = -1, gt_z_ = -1;
  std::uint64_t rows_read_ = 0;
};

/// Epochs to keep: number in [first, end), and first-row t in [t_from, t_to); unset = open.
struct EpochWindow {
  std::optional<std::int64_t> first, end;
  std::optional<double> t_from, t_to;
  bool contains(std::int64_t epoch, double t) const {
    return (!first || epoch >= *first) && (!end || epoch < *end) && (!t_from || t >= *t_from) && (!t_to || t < *t_to);
  }
  /// "FROM:TO" with either side optional ("645:", ":645"). Throws std::invalid_argument.
  static void parse_epochs(std::string_view text, EpochWindow& window);
  static void parse_times(std::string_view text, EpochWindow& window);
};

/// The rows of one (epoch, tag).
struct TagFix {
  int tag = 0;
  double t = 0.0;     ///< t of its first row
  int line = 0;       ///< line of its first row
  std::vector<RangeMeasurement> ranges;
  bool has_truth = false;
  Eigen::Vector3d truth = Eigen::Vector3d::Zero();
};

struct CompletedEpoch {
  std::int64_t epoch = 0;  ///< the epoch column, or the 0-based count of distinct t
  std::vector<const TagFix*> fixes;  ///< tags in order of first appearance
};

/// Groups rows into epochs. An epoch is complete when a row of a later epoch arrives (or at
/// finish()): rows of one epoch must be contiguous and epochs increasing. A row that breaks
/// that order, or repeats an (anchor, tag) within its epoch, goes to the policy.
class EpochAssembler {
 public:
  using OnEpoch = std::function<void(const CompletedEpoch&)>;
  /// anchors and tags name the ids in messages; both must outlive the assembler.
  EpochAssembler(const AnchorTable& anchors, const IdIndex& tags, bool epoch_column, std::string file,
                 BadRowPolicy& policy, EpochWindow window, OnEpoch on_epoch);

  void add(const RangeRow& row);
  /// Completes the last epoch.
  void finish();

  std::uint64_t epochs_seen() const { return epochs_seen_; }
  std::uint64_t epochs_outside_window() const { return epochs_outside_; }
  std::uint64_t rows_outside_window() const { return rows_outside_; }

 private:
  void complete();

  const AnchorTable& anchors_;
  const IdIndex& tags_;
  bool epoch_column_;
  std::string file_;
  BadRowPolicy& policy_;
  EpochWindow window_;
  OnEpoch on_epoch_;
  bool started_ = false;
  bool in_window_ = false;
  std::int64_t epoch_key_ = 0;  // with an epoch column
  double t_key_ = 0.0;          // without
  std::int64_t epoch_number_ = -1;
  struct Slot {
    TagFix fix;
    std::uint64_t mask = 0;
    std::vector<int> line_of_anchor;
  };
  std::vector<Slot> slots_;  // by tag index
  CompletedEpoch current_;
  std::vector<int> active_;  // tags in this epoch
  std::uint64_t epochs_seen_ = 0, epochs_outside_ = 0, rows_outside_ = 0;
};

}  // namespace dcoupling::io
