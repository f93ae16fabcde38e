#include "dcoupling/estimation/pair_set.hpp"
#include "dcoupling/core/shape_text.hpp"

#include "dcoupling/core/invalid_input.hpp"

#include <algorithm>
#include <set>
#include <stdexcept>

namespace dcoupling {

std::vector<std::pair<int, int>> PairSet::expand(int anchor_count) const {
  std::vector<std::pair<int, int>> out;
  switch (kind) {
    case Kind::all:
      out.reserve(static_cast<std::size_t>(anchor_count) * (anchor_count - 1) / 2);
      for (int i = 0; i < anchor_count; ++i)
        for (int j = i + 1; j < anchor_count; ++j) out.emplace_back(i, j);
      break;
    case Kind::reference:
      for (int j = 0; j < anchor_count; ++j)
        if (j != reference_anchor) out.emplace_back(reference_anchor, j);
      break;
    case Kind::explicit_list: out = pairs; break;
  }
  return out;
}

std::string PairSet::describe() const {
  switch (kind) {
    case Kind::all: return "all";
    case Kind::reference: return "reference(" + value_text(reference_anchor) + ")";
    case Kind::explicit_list: return "list of " + value_text(pairs.size()) + " pairs";
  }
  return "?";
}

void check_index_pairs(const std::vector<std::pair<int, int>>& pairs, int count, std::string_view list,
                       std::string_view item, std::string_view entry) {
  const auto text = [](int i, int j) { return "[" + value_text(i) + ", " + value_text(j) + "]"; };
  std::set<std::pair<int, int>> seen;
  for (std::size_t r = 0; r < pairs.size(); ++r) {
    const auto [i, j] = pairs[r];
    const auto fail = [&](const std::string& expected, const std::string& got) {
      throw InvalidInput(std::string(list), {r}, expected, got);
    };
    if (i < 0 || i >= count || j < 0 || j >= count)
      fail(std::string(item) + " indices in [0, " + value_text(count - 1) + "]", text(i, j));
    if (i == j) fail("two different " + std::string(item) + "s", text(i, j));
    if (!seen.insert({std::min(i, j), std::max(i, j)}).second)
      fail("each " + std::string(entry) + " once", text(i, j) + " again");
  }
}

}  // namespace dcoupling
