// RangeTableSource: ranges as columns in memory give the pipeline the rows a ranges file gives
// it (the same records to the bit), and a bad value is an InvalidInput naming column and row.
#include <gtest/gtest.h>

#include <bit>
#include <cmath>
#include <fstream>
#include <limits>
#include <sstream>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/io/detail/localization_json.hpp"
#include "dcoupling/io/localization_pipeline.hpp"
#include "dcoupling/io/range_table.hpp"
#include "test_paths.hpp"

using namespace dcoupling;
using namespace dcoupling::io;

namespace {

std::string read_text(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

// The columns of a ranges CSV split here by hand (std::strtod, ids as their text), independent
// of the reader under comparison.
struct Columns {
  std::vector<double> t, range, gt_x, gt_y, gt_z;
  std::vector<std::int64_t> epoch;
  IdColumn anchor, tag;
  RangeTable table() const {
    RangeTable r;
    r.t = t, r.range = range, r.epoch = epoch, r.gt_x = gt_x, r.gt_y = gt_y, r.gt_z = gt_z;
    r.anchor = anchor, r.tag = tag;
    return r;
  }
};

void add_id(IdColumn& column, const std::string& text) {
  for (std::size_t k = 0; k < column.ids.size(); ++k)
    if (column.ids[k] == text) {
      column.codes.push_back(static_cast<std::int32_t>(k));
      return;
    }
  column.codes.push_back(static_cast<std::int32_t>(column.ids.size()));
  column.ids.push_back(text);
}

Columns split_ranges(const std::string& text) {
  std::istringstream in(text);
  std::string line;
  std::getline(in, line);  // t,epoch,anchor_id,tag_id,range,gt_x,gt_y,gt_z,...
  Columns c;
  while (std::getline(in, line)) {
    std::vector<std::string> f;
    std::stringstream fields(line);
    for (std::string cell; std::getline(fields, cell, ',');) f.push_back(cell);
    const auto real = [](const std::string& s) {
      return s.empty() ? std::numeric_limits<double>::quiet_NaN() : std::strtod(s.c_str(), nullptr);
    };
    c.t.push_back(real(f[0]));
    c.epoch.push_back(std::stoll(f[1]));
    add_id(c.anchor, f[2]);
    add_id(c.tag, f[3]);
    c.range.push_back(real(f[4]));
    c.gt_x.push_back(real(f[5]));
    c.gt_y.push_back(real(f[6]));
    c.gt_z.push_back(real(f[7]));
  }
  return c;
}

struct TableRun {
  std::vector<FixRecord> records;
  LocateSummary summary;
  std::vector<std::string> tags, warnings;
};

TableRun run_on(RangeSource& source, const AnchorTable& anchors, IdIndex& tags,
                const LocateStreamSettings& settings, BadRowPolicy& policy,
                std::vector<std::string>& warnings) {
  TableRun run;
  const Warn warn = [&](const std::string& w) { warnings.push_back(w); };
  run.summary =
      locate_records(anchors, tags, settings, source, policy, warn,
                     [&](const FixRecord& r, const LocateStatistics&) { run.records.push_back(r); });
  for (int k = 0; k < tags.size(); ++k) run.tags.push_back(tags.id(k));
  return run;
}

bool same_bits(double a, double b) {
  return std::bit_cast<std::uint64_t>(a) == std::bit_cast<std::uint64_t>(b);
}

void expect_same_records(const TableRun& a, const TableRun& b) {
  ASSERT_EQ(a.records.size(), b.records.size());
  ASSERT_GT(a.records.size(), 0u);
  EXPECT_EQ(a.tags, b.tags);
  for (std::size_t i = 0; i < a.records.size(); ++i) {
    const FixRecord &p = a.records[i], &q = b.records[i];
    ASSERT_TRUE(same_bits(p.t, q.t)) << i;
    ASSERT_EQ(p.epoch, q.epoch) << i;
    ASSERT_EQ(p.tag, q.tag) << i;
    ASSERT_EQ(p.x.size(), q.x.size());
    for (Eigen::Index k = 0; k < p.x.size(); ++k) ASSERT_TRUE(same_bits(p.x[k], q.x[k])) << i;
    for (Eigen::Index k = 0; k < p.cov.size(); ++k)
      ASSERT_TRUE(same_bits(p.cov.data()[k], q.cov.data()[k])) << i;
    ASSERT_EQ(p.used_mask, q.used_mask) << i;
    ASSERT_EQ(p.has_truth, q.has_truth) << i;
    ASSERT_TRUE(same_bits(p.err, q.err)) << i;
  }
}

}  // namespace

TEST(RangeTable, GivesThePipelineTheRowsOfTheFile) {
  const std::string data = std::string(dcoupling::testing::test_source_dir()) + "/data/uwb-planar/";
  const AnchorTable anchors = read_anchors_csv(data + "anchors.csv");
  const std::string text = read_text(data + "static_0814_ranges.csv");
  LocateRequest request;
  request.height = 0.964;
  for (const bool track : {false, true}) {
    request.track = track;
    const LocateStreamSettings settings = locate_settings(request, anchors);
    std::vector<std::string> warnings_file, warnings_table;
    IdIndex tags_file, tags_table;
    BadRowPolicy policy_file(false, {}), policy_table(false, {});
    MemorySource bytes(text);
    CsvScanner scanner(bytes, "ranges");
    RangesReader reader(scanner, anchors, tags_file, policy_file);
    const TableRun from_file = run_on(reader, anchors, tags_file, settings, policy_file, warnings_file);
    const Columns columns = split_ranges(text);
    const RangeTable table = columns.table();
    RangeTableSource source(table, anchors, tags_table, policy_table);
    const TableRun from_table = run_on(source, anchors, tags_table, settings, policy_table, warnings_table);
    expect_same_records(from_file, from_table);
    // The summaries agree but for the bytes of the file.
    nlohmann::json a = to_json(from_file.summary), b = to_json(from_table.summary);
    EXPECT_EQ(a["bytes"], text.size());
    EXPECT_EQ(b["bytes"], 0);
    a.erase("bytes"), b.erase("bytes");
    EXPECT_EQ(a, b);
    EXPECT_EQ(from_table.summary.rows_read, 720u);
  }
}

TEST(RangeTable, ABadValueNamesColumnAndRowAndSkipBadCountsItAsTheFileDoes) {
  AnchorTable anchors =
      anchor_table("anchors", {"A", "B", "C"}, (Eigen::MatrixXd(2, 3) << 0, 4, 0, 0, 0, 3).finished());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const struct {
    std::vector<double> t, range, gt_x, gt_y;
    std::vector<std::string> anchor;
    std::string message, reason;
  } cases[] = {
      {{0, 0, 0},
       {1, -2, 1},
       {},
       {},
       {"A", "B", "C"},
       "ranges['range'][1]: expected a range >= 0, got -2",
       "bad_range"},
      {{0, nan, 0},
       {1, 2, 1},
       {},
       {},
       {"A", "B", "C"},
       "ranges['t'][1]: expected a finite number (seconds), got nan",
       "bad_time"},
      {{0, 0, 0},
       {1, 2, INFINITY},
       {},
       {},
       {"A", "B", "C"},
       "ranges['range'][2]: expected a finite number, got inf",
       "bad_range"},
      {{0, 0, 0},
       {1, 2, 1},
       {},
       {},
       {"A", "Q", "C"},
       "ranges['anchor_id'][1]: expected one of the anchors in anchors (A, B, C), got 'Q'",
       "unknown_anchor"},
      {{0, 0, 0},
       {1, 2, 1},
       {},
       {},
       {"A", "A", "C"},
       "ranges['anchor_id'][1]: expected each anchor once per epoch and tag, got anchor 'A' again for tag '' "
       "in "
       "epoch 0 (first on row 0)",
       "duplicate_anchor"},
      {{1, 0, 1},
       {1, 2, 1},
       {},
       {},
       {"A", "B", "C"},
       "ranges['t'][1]: expected t non-decreasing, the rows of each t together (no epoch column), got 0 "
       "after 1",
       "out_of_order"},
      {{0, 0, 0},
       {1, 2, 1},
       {1, nan, 1},
       {1, 1, 1},
       {"A", "B", "C"},
       "ranges['gt_x'][1]: expected gt_x, gt_y all numbers or all NaN, got 1 of 2 given",
       "bad_truth"},
  };
  for (const auto& c : cases) {
    for (const bool skip_bad : {false, true}) {
      IdIndex tags;
      std::vector<std::string> warnings;
      BadRowPolicy policy(skip_bad, [&](const std::string& w) { warnings.push_back(w); });
      RangeTable table;
      table.t = c.t, table.range = c.range, table.gt_x = c.gt_x, table.gt_y = c.gt_y;
      for (const auto& id : c.anchor) add_id(table.anchor, id);
      RangeTableSource source(table, anchors, tags, policy);
      const LocateStreamSettings settings = locate_settings(LocateRequest{}, anchors);
      if (!skip_bad) {
        try {
          run_on(source, anchors, tags, settings, policy, warnings);
          ADD_FAILURE() << "no error for " << c.message;
        } catch (const InvalidInput& e) {
          EXPECT_EQ(std::string(e.what()), c.message);
          EXPECT_EQ(e.entries().size(), 1u);
        }
        continue;
      }
      const TableRun run = run_on(source, anchors, tags, settings, policy, warnings);
      EXPECT_EQ(run.summary.bad_rows, 1u) << c.message;
      EXPECT_EQ(run.summary.bad_rows_by_reason.at(c.reason), 1u) << c.message;
      EXPECT_NE(std::find(warnings.begin(), warnings.end(), c.message + " (row skipped)"), warnings.end())
          << c.message;
    }
  }
}

TEST(RangeTable, RefusesColumnsLikeTheFileRefusesAHeader) {
  AnchorTable anchors =
      anchor_table("anchors", {"A", "B", "C"}, (Eigen::MatrixXd(2, 3) << 0, 4, 0, 0, 0, 3).finished());
  IdIndex tags;
  BadRowPolicy policy(false, {});
  const std::vector<double> t = {0, 0}, range = {1};
  RangeTable table;
  table.t = t, table.range = range;
  EXPECT_THROW(RangeTableSource(table, anchors, tags, policy), InvalidInput);  // no anchor_id
  add_id(table.anchor, "A"), add_id(table.anchor, "B");
  try {
    RangeTableSource source(table, anchors, tags, policy);
    ADD_FAILURE();
  } catch (const InvalidInput& e) {
    EXPECT_EQ(std::string(e.what()),
              "ranges['range']: expected as many entries as the other columns (2), got 1");
  }
}

TEST(RangeTable, AnchorTableFromColumnsKeepsTheFileRules) {
  const Eigen::MatrixXd points = (Eigen::MatrixXd(2, 3) << 0, 4, 0, 0, 0, 3).finished();
  const AnchorTable a = anchor_table("anchors", {"A", "B", "C"}, points);
  EXPECT_EQ(a.count(), 3);
  EXPECT_EQ(a.ids.id(2), "C");
  EXPECT_EQ(a.positions, points);
  const auto message = [&](const std::vector<std::string>& ids, Eigen::MatrixXd p) {
    try {
      anchor_table("anchors", ids, p);
    } catch (const InvalidInput& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_EQ(message({"A", "B", "A"}, points),
            "anchors['anchor_id'][2]: expected each anchor id once, got 'A' again (first in row 0)");
  EXPECT_EQ(message({"A", "", "C"}, points), "anchors['anchor_id'][1]: expected an id, got an empty id");
  Eigen::MatrixXd bad = points;
  bad(1, 2) = INFINITY;
  EXPECT_EQ(message({"A", "B", "C"}, bad), "anchors['y'][2]: expected a finite number, got inf");
}

TEST(RangeTable, SideTablesFromColumnsKeepTheFileRules) {
  const AnchorTable anchors =
      anchor_table("anchors", {"A", "B", "C"}, (Eigen::MatrixXd(2, 3) << 0, 4, 0, 0, 0, 3).finished());
  const auto ids = [](std::initializer_list<const char*> texts) {
    IdColumn c;
    for (const char* t : texts) add_id(c, t);
    return c;
  };
  const auto message = [](auto&& make) {
    try {
      make();
    } catch (const InvalidInput& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  // Weights: one sigma per anchor, in anchor order, whatever the rows' order.
  const std::vector<double> sigma = {0.2, 0.1, 0.3};
  EXPECT_EQ(weights_table("weights", anchors, ids({"C", "A", "B"}), sigma),
            (std::vector<double>{0.1, 0.3, 0.2}));
  EXPECT_EQ(message([&] {
              weights_table("weights", anchors, ids({"C", "A", "C"}), sigma);
            }),
            "weights['anchor_id'][2]: expected each anchor once, got anchor 'C' again (first on row 0)");
  EXPECT_EQ(message([&] {
              weights_table("weights", anchors, ids({"C", "A"}), std::vector<double>{0.2, 0.1});
            }),
            "weights['sigma']: expected a sigma for every anchor in anchors, got none for anchor(s) B");
  EXPECT_EQ(message([&] {
              weights_table("weights", anchors, ids({"C", "A", "B"}), std::vector<double>{1, 0, 1});
            }),
            "weights['sigma'][1]: expected a standard deviation > 0, got 0");
  // Bias: constants per pair and a tag's pattern from its four term rows.
  IdIndex tags;
  const RangeBias bias =
      bias_table("bias", anchors, tags, ids({"A", "@cos1", "@sin1", "@cos2", "@sin2", "B"}),
                 ids({"t1", "t1", "t1", "t1", "t1", "t2"}), std::vector<double>{0.25, 1, 2, 3, 4, -0.5});
  EXPECT_EQ(tags.id(0), "t1");
  EXPECT_EQ(bias.get(0, 0), 0.25);
  EXPECT_EQ(bias.get(1, 1), -0.5);
  ASSERT_NE(bias.pattern(0), nullptr);
  EXPECT_EQ(bias.pattern(0)->coefficients[3], 4.0);
  IdIndex more;
  EXPECT_EQ(message([&] {
              bias_table("bias", anchors, more, ids({"A", "@cos1"}), ids({"t1", "t1"}),
                         std::vector<double>{0.25, 1});
            }),
            "bias['anchor_id'][1]: expected all four pattern terms @cos1, @sin1, @cos2, @sin2 for tag 't1', "
            "got only "
            "@cos1 (missing @sin1, @cos2, @sin2)");
  EXPECT_EQ(
      message([&] {
        bias_table("bias", anchors, more, ids({"A", "Z"}), ids({"t1", "t1"}), std::vector<double>{0.25, NAN});
      }),
      "bias['anchor_id'][1]: expected one of the anchors in anchors (A, B, C), got 'Z'");
  EXPECT_EQ(
      message([&] {
        bias_table("bias", anchors, more, ids({"A", "B"}), ids({"t1", "t1"}), std::vector<double>{0.25, NAN});
      }),
      "bias['bias'][1]: expected a finite number, got nan");
  // Rigid body: an offset per tag, at least two.
  IdIndex body_tags;
  const RigidBody body = rigid_body_table("rigid_body", body_tags, ids({"p", "q"}),
                                          std::vector<double>{0.1, -0.1}, std::vector<double>{0.2, 0.3});
  ASSERT_NE(body.offset(1), nullptr);
  EXPECT_EQ(*body.offset(1), Eigen::Vector2d(-0.1, 0.3));
  EXPECT_EQ(message([&] {
              rigid_body_table("rigid_body", body_tags, ids({"p", "p"}), std::vector<double>{0, 1},
                               std::vector<double>{0, 1});
            }),
            "rigid_body['tag_id'][1]: expected each tag once, got 'p' again (first on row 0)");
  EXPECT_EQ(message([&] {
              rigid_body_table("rigid_body", body_tags, ids({"p"}), std::vector<double>{0},
                               std::vector<double>{0});
            }),
            "rigid_body['tag_id']: expected at least two tags (the platform's heading comes from their "
            "offsets), got 1");
}

TEST(RangeTable, AnchorRangesFromColumnsAreTheFilesRowsWithItsRules) {
  IdIndex anchors;
  for (const char* id : {"A", "B", "C"}) anchors.intern(id);
  const auto ids = [](std::initializer_list<const char*> texts) {
    IdColumn c;
    for (const char* t : texts) add_id(c, t);
    return c;
  };
  const auto from_file = [&](const std::string& text) {
    MemorySource bytes(text);
    return parse_anchor_ranges_csv(bytes, "aa.csv", anchors);
  };
  const auto same = [](const std::vector<AnchorToAnchorRange>& a, const std::vector<AnchorToAnchorRange>& b) {
    if (a.size() != b.size()) return false;
    for (std::size_t k = 0; k < a.size(); ++k)
      if (a[k].first != b[k].first || a[k].second != b[k].second || a[k].range != b[k].range) return false;
    return true;
  };
  const auto table =
      anchor_ranges_table("aa", anchors, ids({"B", "A"}), ids({"C", "C"}), std::vector<double>{5, 0.25});
  EXPECT_TRUE(same(table, from_file("anchor_a,anchor_b,range\nB,C,5\nA,C,0.25\n")));
  ASSERT_EQ(table.size(), 2u);
  EXPECT_EQ(table[0].first, 1);
  EXPECT_EQ(table[0].second, 2);
  // Each rule: the table names column and row, the file line and column.
  const auto table_error = [&](IdColumn a, IdColumn b, std::vector<double> r) {
    try {
      anchor_ranges_table("aa", anchors, a, b, r);
    } catch (const InvalidInput& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  const auto file_error = [&](const std::string& row) {
    try {
      from_file("anchor_a,anchor_b,range\nA,B,1\n" + row + "\n");
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_EQ(table_error(ids({"A", "Z"}), ids({"B", "C"}), {1, 2}),
            "aa['anchor_a'][1]: expected one of the anchors in the ranges (A, B, C), got 'Z'");
  EXPECT_EQ(file_error("Z,C,2"),
            "aa.csv:3:1: anchor_a: expected one of the anchors in the ranges (A, B, C), got 'Z'");
  EXPECT_EQ(table_error(ids({"A", "C"}), ids({"B", "C"}), {1, 2}),
            "aa['anchor_b'][1]: expected an anchor other than anchor_a, got 'C'");
  EXPECT_EQ(file_error("C,C,2"), "aa.csv:3:3: anchor_b: expected an anchor other than anchor_a, got 'C'");
  EXPECT_EQ(table_error(ids({"A", "B"}), ids({"B", "C"}), {1, -2}),
            "aa['range'][1]: expected a finite number >= 0 (metres), got -2");
  EXPECT_EQ(file_error("B,C,-2"), "aa.csv:3:5: range: expected a finite number >= 0 (metres), got '-2'");
  EXPECT_EQ(table_error(ids({"A", "B"}), ids({"B", "C"}), {1, NAN}),
            "aa['range'][1]: expected a finite number >= 0 (metres), got nan");
  EXPECT_EQ(table_error(ids({"A", "B"}), ids({"B"}), {1, 2}),
            "aa['anchor_b']: expected as many entries as the other columns (2), got 1");
}
