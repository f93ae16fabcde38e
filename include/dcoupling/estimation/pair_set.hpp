#pragma once
/// Which anchor pairs (i, j) enter the distance-coupled estimate (the paper's set I).
#include <string>
#include <string_view>
#include <utility>
#include <vector>

namespace dcoupling {

struct PairSet {
  enum class Kind {
    all,        ///< every pair i < j (the paper's choice), |I| = p(p-1)/2
    reference,  ///< one reference anchor against every other, |I| = p-1
    explicit_list
  };
  Kind kind = Kind::all;
  int reference_anchor = 0;                ///< used by Kind::reference
  std::vector<std::pair<int, int>> pairs;  ///< used by Kind::explicit_list

  static PairSet all_pairs() { return {}; }
  static PairSet reference_to(int anchor) { return {Kind::reference, anchor, {}}; }
  static PairSet from_list(std::vector<std::pair<int, int>> list) {
    return {Kind::explicit_list, 0, std::move(list)};
  }

  /// The pairs this set stands for over p anchors (validated by the estimator).
  std::vector<std::pair<int, int>> expand(int anchor_count) const;
  std::string describe() const;
  bool operator==(const PairSet&) const = default;
};

/// Checks index pairs over `count` items (the estimator's anchor pairs, the gradient law's
/// edges): each index in [0, count - 1], two different items, each unordered pair once.
/// Throws std::invalid_argument "<list>[r]: expected <item> indices in [0, count - 1], got
/// [i, j]" (likewise "two different <item>s", "each <entry> once ... again").
void check_index_pairs(const std::vector<std::pair<int, int>>& pairs, int count, std::string_view list,
                       std::string_view item, std::string_view entry);

}  // namespace dcoupling
