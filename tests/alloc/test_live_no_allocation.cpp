// The live loop allocates nothing per epoch once warm: range lines parsed, epochs assembled,
// the estimate (full set and subsets), the command and its JSON line (runtime/).
#include <gtest/gtest.h>

#include <cmath>
#include <string>

#include "allocation_counter.hpp"
#include "dcoupling/runtime/live_session.hpp"
#include "dcoupling/scenario/scenario.hpp"

using namespace dcoupling;
using namespace dcoupling::runtime;
using dcoupling::testing::allocation_count;

namespace {

struct Discard : CommandSink {
  std::size_t lines = 0;
  void write(std::string_view text) override { lines += !text.empty(); }
};

}  // namespace

TEST(LiveNoAllocation, EpochsInCommandsOutAllocateNothingOnceWarm) {
  if (!dcoupling::testing::allocation_counting()) GTEST_SKIP() << "allocation counting unavailable";
  const scenario::Scenario s = scenario::parse_scenario(scenario::load_yaml_text(R"(task: homing
anchors: [[0, 0, 0], [8, 0, 0], [8, 6, 0], [0, 6, 0], [0, 0, 3], [8, 0, 3], [8, 6, 3], [0, 6, 3]]
controller: {gain: -2, pairs: all}
agents:
  - {start: [2, 2, 1], target: [4, 3, 1.5]}
simulation: {integrator: euler, dt: 0.001, duration: 1}
)"));
  const auto prepared = s.prepared_homing();
  LiveController controller(*prepared, {false, {}, {}, 0.001});
  Discard sink;
  LiveSession session(controller, RangeLineParser(IdList::numbered(8), IdList::numbered(1)), sink, {}, {});
  // Epochs prepared as text beforehand (full, and one with anchor 5 missing and an end line).
  std::string full, partial;
  const double a[8][3] = {{0, 0, 0}, {8, 0, 0}, {8, 6, 0}, {0, 6, 0},
                          {0, 0, 3}, {8, 0, 3}, {8, 6, 3}, {0, 6, 3}};
  std::vector<std::string> texts;
  for (int e = 0; e < 400; ++e) {
    std::string text;
    for (int i = 0; i < 8; ++i)
      if (e % 2 == 0 || i != 5)
        append_range_line(text, e * 1e-3, e, std::to_string(i), "0",
                          std::hypot(3 - a[i][0], 2 - a[i][1], 1 - a[i][2]));
    if (e % 2) append_end_line(text, e * 1e-3, e, "0");
    texts.push_back(text);
  }
  for (int e = 0; e < 4; ++e) session.feed(texts[static_cast<std::size_t>(e)], 0.0);
  const std::size_t before = allocation_count();
  for (std::size_t e = 4; e < texts.size(); ++e) session.feed(texts[e], 0.0);
  EXPECT_EQ(allocation_count() - before, 0u);
  EXPECT_EQ(sink.lines, 400u);
  EXPECT_EQ(session.counters().held, 0u);  // 7 of 8 anchors still fix a position
}

TEST(LiveNoAllocation, FormationEpochsAllocateNothingOnceWarm) {
  if (!dcoupling::testing::allocation_counting()) GTEST_SKIP() << "allocation counting unavailable";
  // A formation: each agent's ranges to the others, the law's command over the group; a
  // formation_schedule switching shapes inside the measured epochs.
  const scenario::Scenario s = scenario::parse_scenario(scenario::load_yaml_text(R"(task: formation
formation_schedule:
  - {t: 0, formation: [[0, 0], [4, 0], [4, 3], [0, 3]]}
  - {t: 0.2, formation: [[0, 0], [5, 0], [2, 3], [1, 1]]}
start: {perturbation: 0.5}
controller: {law: distance-coupled, gain: -2, pairs: all}
simulation: {integrator: euler, dt: 0.001, duration: 1}
)"));
  const auto problem = s.formation_problem();
  LiveController controller(*problem, {false, {}, {}, 0.001});
  Discard sink;
  LiveSession session(controller, RangeLineParser(IdList::numbered(4), IdList::numbered(4)), sink, {}, {});
  const double x[4][2] = {{0.2, 0.1}, {4.1, -0.2}, {3.8, 3.2}, {-0.1, 2.9}};
  std::vector<std::string> texts;
  for (int e = 0; e < 400; ++e) {
    std::string text;
    for (int k = 0; k < 4; ++k) {
      for (int j = 0; j < 4; ++j)
        if (j != k && (e % 3 != 0 || j != (k + 1) % 4))  // every third epoch one range lost
          append_range_line(text, e * 1e-3, e, std::to_string(j), std::to_string(k),
                            std::hypot(x[k][0] - x[j][0], x[k][1] - x[j][1]));
      if (e % 3 == 0) append_end_line(text, e * 1e-3, e, std::to_string(k));
    }
    texts.push_back(text);
  }
  for (int e = 0; e < 4; ++e) session.feed(texts[static_cast<std::size_t>(e)], 0.0);
  const std::size_t before = allocation_count();
  for (std::size_t e = 4; e < texts.size(); ++e) session.feed(texts[e], 0.0);
  EXPECT_EQ(allocation_count() - before, 0u);
  EXPECT_EQ(sink.lines, 4u * 400u);
  EXPECT_EQ(session.counters().held, 0u);  // 2 of 3 others still fix a 2-D position
}
