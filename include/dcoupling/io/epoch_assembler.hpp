#pragma once
/// Ranges rows grouped into epochs, one set of ranges per (epoch, tag), inside an epoch or
/// time window: what `locate` and `calibrate` solve from.
#include <Eigen/Core>
#include <cstdint>
#include <functional>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "dcoupling/io/anchor_tables.hpp"
#include "dcoupling/io/ranges_reader.hpp"
#include "dcoupling/localization/locate_pipeline.hpp"

namespace dcoupling::io {

/// Epochs to keep: number in [first, end), and first-row t in [t_from, t_to); unset = open.
struct EpochWindow {
  std::optional<std::int64_t> first, end;
  std::optional<double> t_from, t_to;
  bool contains(std::int64_t epoch, double t) const {
    return (!first || epoch >= *first) && (!end || epoch < *end) && (!t_from || t >= *t_from) &&
           (!t_to || t < *t_to);
  }
  /// "FROM:TO" with either side optional ("645:", ":645"). Throws std::invalid_argument.
  static void parse_epochs(std::string_view text, EpochWindow& window);
  static void parse_times(std::string_view text, EpochWindow& window);
};

/// The rows of one (epoch, tag) and one epoch's fixes: the pipeline's input types.
using dcoupling::CompletedEpoch;
using dcoupling::TagFix;

/// Groups rows into epochs. An epoch is complete when a row of a later epoch arrives (or at
/// finish()): rows of one epoch must be contiguous and epochs increasing. A row that breaks
/// that order, or repeats an (anchor, tag) within its epoch (a TDoA row: an (anchor pair,
/// tag)), goes to the policy.
class EpochAssembler {
 public:
  using OnEpoch = std::function<void(const CompletedEpoch&)>;
  /// anchors and tags name the ids in messages, `rows` the rows (the source's naming); anchors
  /// and tags must outlive the assembler.
  EpochAssembler(const AnchorTable& anchors, const IdIndex& tags, bool epoch_column, RowNaming rows,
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
  RowNaming rows_;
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
    std::uint64_t mask = 0;  ///< anchors seen (non-zero: the tag is in this epoch)
    std::vector<int> line_of_anchor;
    std::vector<int> tdoa_lines;  ///< line of each of fix.tdoas
  };
  void start_slot(const RangeRow& row, Slot& slot);
  void add_difference(const RangeRow& row, Slot& slot);
  std::vector<Slot> slots_;  // by tag index
  CompletedEpoch current_;
  std::vector<int> active_;  // tags in this epoch
  std::uint64_t epochs_seen_ = 0, epochs_outside_ = 0, rows_outside_ = 0;
};

}  // namespace dcoupling::io
