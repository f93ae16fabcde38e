#include "dcoupling/estimation/pair_set.hpp"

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
    case Kind::explicit_list:
      out = pairs;
      break;
  }
  return out;
}

std::string PairSet::describe() const {
  switch (kind) {
    case Kind::all: return "all";
    case Kind::reference: return "reference(" + std::to_string(reference_anchor) + ")";
    case Kind::explicit_list: return "list of " + std::to_string(pairs.size()) + " pairs";
  }
  return "?";
}

}  // namespace dcoupling
