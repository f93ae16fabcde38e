// Localization file formats: the CSV scanner across buffer boundaries, header-driven
// columns, located messages for every kind of bad row, epoch grouping, and the stream.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <sstream>

#include "dcoupling/core/invalid_input.hpp"
#include "dcoupling/io/detail/localization_json.hpp"
#include "dcoupling/io/localization_pipeline.hpp"
#include "dcoupling/io/number_format.hpp"
#include "eigen_testing.hpp"

using namespace dcoupling;
using namespace dcoupling::io;

namespace {

const char* const kAnchors =
    "anchor_id,x,y\n"
    "A,0,0\n"
    "B,4,0\n"
    "C,0,3\n"
    "D,4,3\n";

AnchorTable anchors_from(std::string_view text) {
  MemorySource source(text);
  return parse_anchors_csv(source, "anchors.csv");
}

struct StreamRun {
  LocateSummary summary;
  std::string out;
  std::vector<std::string> warnings;
};

StreamRun locate_text(std::string_view ranges, LocateStreamSettings settings = {}, bool skip_bad = false,
                      std::size_t chunk = static_cast<std::size_t>(-1)) {
  const AnchorTable anchors = anchors_from(kAnchors);
  IdIndex tags;
  MemorySource source(ranges, chunk);
  CsvScanner scanner(source, "ranges.csv");
  StringSink sink;
  StreamRun run;
  const Warn warn = [&run](const std::string& w) { run.warnings.push_back(w); };
  BadRowPolicy policy(skip_bad, warn);
  run.summary = locate_stream(anchors, tags, settings, scanner, sink, policy, warn);
  run.out = sink.text;
  return run;
}

std::string error_of(std::string_view ranges) {
  try {
    locate_text(ranges);
  } catch (const InputError& e) {
    return e.what();
  }
  return "(no error)";
}

/// Exact ranges from (x, y) to the four anchors above, as rows "t,epoch,anchor,tag,range".
std::string exact_rows(double t, int epoch, const std::string& tag, double x, double y) {
  const double ax[4] = {0, 4, 0, 4}, ay[4] = {0, 0, 3, 3};
  const char* ids[4] = {"A", "B", "C", "D"};
  std::string rows;
  for (int a = 0; a < 4; ++a) {
    rows += format_number(t) + "," + std::to_string(epoch) + "," + ids[a] + "," + tag + "," +
            format_number(std::hypot(x - ax[a], y - ay[a])) + "\n";
  }
  return rows;
}

}  // namespace

TEST(CsvScanner, SplitsLinesAcrossReadsAndBufferRefills) {
  const std::string text =
      "\xEF\xBB\xBF"
      "a, b ,c\r\n\n  \n1,,3\nlast,line,here";
  for (std::size_t chunk : {1u, 2u, 3u, 7u, 100u}) {
    MemorySource source(text, chunk);
    CsvScanner scanner(source, "f.csv", 16);
    ASSERT_TRUE(scanner.next());
    EXPECT_EQ(scanner.line(), 1);
    ASSERT_EQ(scanner.field_count(), 3u);
    EXPECT_EQ(scanner.field(0), "a");
    EXPECT_EQ(scanner.field(1), "b");
    EXPECT_EQ(scanner.field(2), "c");
    EXPECT_EQ(scanner.where(2).column, 7);
    ASSERT_TRUE(scanner.next());
    EXPECT_EQ(scanner.line(), 4);  // blank lines count
    EXPECT_EQ(scanner.field(1), "");
    ASSERT_TRUE(scanner.next());
    EXPECT_EQ(scanner.line(), 5);
    EXPECT_EQ(scanner.field(2), "here");
    EXPECT_FALSE(scanner.next());
    EXPECT_FALSE(scanner.next());
    EXPECT_EQ(scanner.bytes_read(), text.size());
  }
}

TEST(CsvScanner, RefusesALineLongerThanItsBuffer) {
  const std::string text = "ok\n" + std::string(40, 'x') + "\n";
  MemorySource source(text);
  CsvScanner scanner(source, "f.csv", 16);
  ASSERT_TRUE(scanner.next());
  try {
    scanner.next();
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("f.csv:2: expected lines of at most 16 bytes"), std::string::npos)
        << e.what();
  }
}

TEST(CsvScanner, CallsTheHookBeforeEachRead) {
  MemorySource source("a\nb\nc\n", 2);
  CsvScanner scanner(source, "f.csv");
  int reads = 0;
  scanner.set_before_read([&reads] { ++reads; });
  while (scanner.next()) {
  }
  EXPECT_EQ(reads, 4);  // 3 reads with data, 1 that finds the end
}

TEST(NumberParsing, WholeFieldOnly) {
  double v = 0;
  std::int64_t i = 0;
  EXPECT_TRUE(parse_number("+1.5e2", v));
  EXPECT_DOUBLE_EQ(v, 150.0);
  EXPECT_FALSE(parse_number("1.5m", v));
  EXPECT_FALSE(parse_number("", v));
  EXPECT_TRUE(parse_number("1e999", v));
  EXPECT_TRUE(std::isinf(v));
  EXPECT_TRUE(parse_number("1e-999", v));
  EXPECT_EQ(v, 0.0);
  EXPECT_TRUE(parse_integer("42", i));
  EXPECT_FALSE(parse_integer("4.2", i));
}

TEST(AnchorsCsv, ReadsColumnsByNameWithOrWithoutZ) {
  const AnchorTable flat = anchors_from("y,anchor_id,x,note\n1,a,2,first\n3,b,4,\n");
  EXPECT_EQ(flat.dimension(), 2);
  EXPECT_EQ(flat.count(), 2);
  EXPECT_EQ(flat.ids.find("b"), 1);
  EXPECT_DOUBLE_EQ(flat.positions(0, 1), 4.0);
  EXPECT_DOUBLE_EQ(flat.positions(1, 1), 3.0);
  EXPECT_EQ(anchors_from("anchor_id,x,y,z\n1,0,0,1\n").dimension(), 3);
}

TEST(AnchorsCsv, BadFilesNameLineAndColumn) {
  const auto error = [](std::string_view text) {
    try {
      anchors_from(text);
    } catch (const InputError& e) {
      return std::string(e.what());
    }
    return std::string("(no error)");
  };
  EXPECT_EQ(error("anchor_id,x\n"), "anchors.csv:1: header: expected a column 'y', got columns anchor_id,x");
  EXPECT_EQ(error("anchor_id,x,y\n1,0,zero\n"), "anchors.csv:2:5: y: expected a number (metres), got 'zero'");
  EXPECT_EQ(error("anchor_id,x,y\n1,0,nan\n"), "anchors.csv:2:5: y: expected a finite number, got 'nan'");
  EXPECT_EQ(error("anchor_id,x,y\n1,0,0\n1,1,1\n"),
            "anchors.csv:3:1: anchor_id: expected each anchor id once, got '1' again (first on line 2)");
  EXPECT_EQ(error("anchor_id,x,y\n"), "anchors.csv: expected at least one anchor, got none");
  EXPECT_EQ(error(""),
            "anchors.csv: header: expected a header line with columns anchor_id,x,y[,z], got an empty file");
  EXPECT_EQ(error("anchor_id,x,x\n"),
            "anchors.csv:1:13: header: expected each column name once, got 'x' twice");
}

TEST(BiasCsv, RoundTripsWhatCalibrateWrites) {
  const AnchorTable anchors = anchors_from(kAnchors);
  IdIndex tags;
  tags.intern("t1");
  tags.intern("t2");
  std::vector<BiasCalibrator::PairBias> pairs{{2, 0, 0.125, 0.01, 10}, {0, 1, -0.0625, 0.02, 3}};
  const std::string text = format_bias_csv(pairs, anchors, tags);
  EXPECT_EQ(text, "anchor_id,tag_id,bias,n,mad\nC,t1,0.125,10,0.01\nA,t2,-0.0625,3,0.02\n");
  IdIndex tags_again;
  MemorySource source(text);
  const RangeBias bias = parse_bias_csv(source, "bias.csv", anchors, tags_again);
  EXPECT_EQ(bias.size(), 2u);
  EXPECT_DOUBLE_EQ(bias.get(2, tags_again.find("t1")), 0.125);
  EXPECT_DOUBLE_EQ(bias.get(0, tags_again.find("t2")), -0.0625);
}

TEST(WeightsCsv, NeedsASigmaForEveryAnchor) {
  const AnchorTable anchors = anchors_from(kAnchors);
  MemorySource good("anchor_id,sigma\nD,0.4\nA,0.1\nB,0.2\nC,0.3\n");
  EXPECT_EQ(parse_weights_csv(good, "w.csv", anchors), (std::vector<double>{0.1, 0.2, 0.3, 0.4}));
  MemorySource missing("anchor_id,sigma\nA,0.1\nC,0.3\n");
  EXPECT_THROW(
      {
        try {
          parse_weights_csv(missing, "w.csv", anchors);
        } catch (const InputError& e) {
          EXPECT_STREQ(
              e.what(),
              "w.csv: sigma: expected a sigma for every anchor in anchors.csv, got none for anchor(s) B, D");
          throw;
        }
      },
      InputError);
  MemorySource zero("anchor_id,sigma\nA,0\n");
  EXPECT_THROW(parse_weights_csv(zero, "w.csv", anchors), InputError);
}

TEST(EpochWindow, ParsesHalfOpenRanges) {
  EpochWindow w;
  EpochWindow::parse_epochs("645:", w);
  EXPECT_EQ(*w.first, 645);
  EXPECT_FALSE(w.end);
  EXPECT_TRUE(w.contains(645, 0));
  EXPECT_FALSE(w.contains(644, 0));
  EpochWindow v;
  EpochWindow::parse_epochs(":10", v);
  EXPECT_TRUE(v.contains(9, 0));
  EXPECT_FALSE(v.contains(10, 0));
  EpochWindow::parse_times("1.5:2", v);
  EXPECT_FALSE(v.contains(5, 1.4));
  EXPECT_TRUE(v.contains(5, 1.5));
  EXPECT_THROW(EpochWindow::parse_epochs("a:b", w), InvalidInput);
  EXPECT_THROW(EpochWindow::parse_epochs("5", w), InvalidInput);
  try {
    EpochWindow::parse_epochs("5:5", w);
    ADD_FAILURE() << "5:5 accepted";
  } catch (const InvalidInput& e) {
    EXPECT_EQ(e.what(), std::string("epochs: expected FROM < TO, got '5:5'"));
  }
}

TEST(LocateStream, ExactRangesGiveExactPositionsAcrossBufferBoundaries) {
  std::string ranges = "t,epoch,anchor_id,tag_id,range\n";
  ranges += exact_rows(0.0, 0, "t1", 1.0, 1.0) + exact_rows(0.0, 0, "t2", 3.0, 2.5);
  ranges += exact_rows(0.1, 1, "t1", 1.5, 1.25);
  for (std::size_t chunk : {5u, 1000u}) {
    const StreamRun run = locate_text(ranges, {}, false, chunk);
    EXPECT_EQ(run.summary.fixes, 3u);
    EXPECT_EQ(run.summary.located, 3u);
    EXPECT_FALSE(run.summary.has_error);
    std::istringstream lines(run.out);
    std::string header, row;
    std::getline(lines, header);
    EXPECT_EQ(header, "t,epoch,tag_id,x,y,cov_xx,cov_xy,cov_yy,rejected,robust,rejected_anchors");
    const double expected[3][2] = {{1.0, 1.0}, {3.0, 2.5}, {1.5, 1.25}};
    const char* tags[3] = {"t1", "t2", "t1"};
    for (int k = 0; k < 3; ++k) {
      ASSERT_TRUE(std::getline(lines, row));
      std::vector<std::string> f;
      std::stringstream ss(row);
      for (std::string part; std::getline(ss, part, ',');) f.push_back(part);
      ASSERT_EQ(f.size(), 10u) << row;  // the empty rejected_anchors field ends the row
      EXPECT_EQ(f[8], "0") << "exact ranges: nothing rejected";
      EXPECT_EQ(f[9], "consistent") << "4 anchors: the robust test runs, and the fit is consistent";
      EXPECT_EQ(f[2], tags[k]);
      EXPECT_NEAR(std::stod(f[3]), expected[k][0], 1e-9) << row;
      EXPECT_NEAR(std::stod(f[4]), expected[k][1], 1e-9) << row;
    }
  }
}

TEST(LocateStream, WithoutEpochColumnRowsWithEqualTGroup) {
  std::string ranges = "range,anchor_id,t\n";  // no epoch, no tag, reordered
  for (double t : {0.5, 0.75}) {
    std::string rows = exact_rows(t, 0, "x", 2.0, 1.0);
    std::stringstream ss(rows);
    for (std::string line; std::getline(ss, line);) {
      std::vector<std::string> f;
      std::stringstream ls(line);
      for (std::string part; std::getline(ls, part, ',');) f.push_back(part);
      ranges += f[4] + "," + f[2] + "," + f[0] + "\n";
    }
  }
  const StreamRun run = locate_text(ranges);
  EXPECT_EQ(run.summary.epochs, 2u);
  EXPECT_EQ(run.summary.located, 2u);
  // The second t is epoch 1, tag id empty (no tag_id column), position (2, 1).
  const std::size_t row = run.out.find("\n0.75,1,,");
  ASSERT_NE(row, std::string::npos) << run.out;
  double x = 0, y = 0;
  ASSERT_EQ(std::sscanf(run.out.c_str() + row, "\n0.75,1,,%lf,%lf", &x, &y), 2) << run.out;
  EXPECT_NEAR(x, 2.0, 1e-9);
  EXPECT_NEAR(y, 1.0, 1e-9);
}

TEST(LocateStream, GroundTruthGivesErrorAndRefineAddsLinearColumns) {
  std::string ranges = "t,epoch,anchor_id,tag_id,range,gt_x,gt_y\n";
  ranges += "0,0,A,1,1.5,1,1\n0,0,B,1,3.2,1,1\n0,0,C,1,2.2,1,1\n0,0,D,1,3.6,1,1\n";
  LocateStreamSettings settings;
  settings.localizer.refine = true;
  const StreamRun run = locate_text(ranges, settings);
  EXPECT_EQ(run.out.substr(0, run.out.find('\n')),
            "t,epoch,tag_id,x,y,x_linear,y_linear,cov_xx,cov_xy,cov_yy,rejected,robust,rejected_anchors,err,"
            "err_linear");
  ASSERT_TRUE(run.summary.has_error);
  EXPECT_EQ(run.summary.error.count, 1u);
  EXPECT_EQ(run.summary.refine_status.at("converged"), 1u);
  EXPECT_LE(run.summary.error.max, 0.5);
  const nlohmann::json j = to_json(run.summary);
  EXPECT_EQ(j["fixes"]["located"], 1);
  EXPECT_TRUE(j.contains("error_linear"));
}

TEST(LocateStream, VerdictColumnsSayWhatWasRejectedAndWhy) {
  // 5 anchors (A-D and E at the centre); in epoch 1 anchor C's range is 2 m long.
  const char* const anchors = "anchor_id,x,y\nA,0,0\nB,4,0\nC,0,3\nD,4,3\nE,2,1.5\n";
  std::string ranges = "t,epoch,anchor_id,tag_id,range\n";
  const double ax[5] = {0, 4, 0, 4, 2}, ay[5] = {0, 0, 3, 3, 1.5};
  const char* ids[5] = {"A", "B", "C", "D", "E"};
  for (int epoch = 0; epoch < 2; ++epoch)
    for (int a = 0; a < 5; ++a)
      ranges += std::to_string(epoch) + "," + std::to_string(epoch) + "," + ids[a] + ",t," +
                format_number(std::hypot(1.0 - ax[a], 0.8 - ay[a]) + (epoch == 1 && a == 2 ? 2.0 : 0.0)) +
                "\n";
  const AnchorTable table = anchors_from(anchors);
  IdIndex tags;
  MemorySource source(ranges);
  CsvScanner scanner(source, "ranges.csv");
  StringSink sink;
  BadRowPolicy policy(false, {});
  LocateStreamSettings settings;
  locate_stream(table, tags, settings, scanner, sink, policy, {});
  std::istringstream lines(sink.text);
  std::string header, first, second;
  std::getline(lines, header);
  std::getline(lines, first);
  std::getline(lines, second);
  EXPECT_EQ(header, "t,epoch,tag_id,x,y,cov_xx,cov_xy,cov_yy,rejected,robust,rejected_anchors");
  EXPECT_EQ(first.substr(first.rfind(",0,")), ",0,consistent,") << first;
  EXPECT_EQ(second.substr(second.rfind(",1,")), ",1,rejected,C") << second;
  // --robust off: no verdict columns.
  settings.localizer.robust = false;
  MemorySource again(ranges);
  CsvScanner scanner_again(again, "ranges.csv");
  StringSink plain;
  locate_stream(table, tags, settings, scanner_again, plain, policy, {});
  EXPECT_EQ(plain.text.substr(0, plain.text.find('\n')), "t,epoch,tag_id,x,y,cov_xx,cov_xy,cov_yy,rejected");
}

TEST(LocateStream, EpochsAreEmittedOnlyOnceComplete) {
  // Every read hands over one byte; the sink records how much of the input had been
  // consumed when each output chunk went out.
  std::string ranges = "t,epoch,anchor_id,tag_id,range\n";
  ranges += exact_rows(0, 0, "t", 1, 1);
  const std::size_t first_epoch_end = ranges.size();
  ranges += exact_rows(1, 1, "t", 2, 2);
  const AnchorTable anchors = anchors_from(kAnchors);
  IdIndex tags;
  MemorySource source(ranges, 1);
  CsvScanner scanner(source, "ranges.csv");
  struct Recorder : ByteSink {
    const CsvScanner* scanner = nullptr;
    std::vector<std::pair<std::uint64_t, std::string>> chunks;
    void write(std::string_view bytes) override {
      chunks.emplace_back(scanner->bytes_read(), std::string(bytes));
    }
  } sink;
  sink.scanner = &scanner;
  BadRowPolicy policy(false, nullptr);
  locate_stream(anchors, tags, {}, scanner, sink, policy, nullptr);
  // Epoch 0 went out after the first row of epoch 1 was read, before the rest of epoch 1.
  std::size_t epoch0_chunk = sink.chunks.size();
  for (std::size_t k = 0; k < sink.chunks.size(); ++k)
    if (sink.chunks[k].second.find("\n0,0,t,") != std::string::npos ||
        sink.chunks[k].second.rfind("0,0,t,", 0) == 0)
      epoch0_chunk = k;
  ASSERT_LT(epoch0_chunk, sink.chunks.size());
  EXPECT_GT(sink.chunks[epoch0_chunk].first, first_epoch_end);
  EXPECT_LT(sink.chunks[epoch0_chunk].first, ranges.size());
}

TEST(LocateStream, EveryBadRowNamesFileLineAndColumn) {
  const std::string head = "t,epoch,anchor_id,tag_id,range\n0,0,A,1,1.5\n";
  const struct {
    std::string row;
    std::string message;
  } cases[] = {
      {"0,0,B,1,abc\n", "ranges.csv:3:9: range: expected a number (metres), got 'abc'"},
      {"0,0,B,1,-0.5\n", "ranges.csv:3:9: range: expected a range >= 0, got '-0.5'"},
      {"0,0,B,1,inf\n", "ranges.csv:3:9: range: expected a finite number, got 'inf'"},
      {"0,0,B,1,\n", "ranges.csv:3:9: range: expected a number (metres), got an empty field"},
      {"0,0,Q,1,2\n",
       "ranges.csv:3:5: anchor_id: expected one of the anchors in anchors.csv (A, B, C, D), got 'Q'"},
      {"0,0,B,1\n", "ranges.csv:3: expected 5 comma-separated fields (as in the header), got 4 in '0,0,B,1'"},
      {"x,0,B,1,2\n", "ranges.csv:3:1: t: expected a finite number (seconds), got 'x'"},
      {"0,0.5,B,1,2\n", "ranges.csv:3:3: epoch: expected an integer, got '0.5'"},
      {"0,0,A,1,2\n",
       "ranges.csv:3:5: anchor_id: expected each anchor once per epoch and tag, got anchor 'A' again for tag "
       "'1' in "
       "epoch 0 (first on line 2)"},
      {"1,1,A,1,2\n0,0,B,1,2\n",
       "ranges.csv:4:3: epoch: expected epochs in increasing order, the rows of each epoch together, got "
       "epoch 0 after "
       "epoch 1"},
  };
  for (const auto& c : cases) {
    EXPECT_EQ(error_of(head + c.row), c.message);
    // With skip_bad the row becomes one counted warning and the rest goes on.
    const StreamRun run = locate_text(head + c.row, {}, true);
    EXPECT_EQ(run.summary.bad_rows, 1u) << c.row;
    EXPECT_NE(std::find(run.warnings.begin(), run.warnings.end(), c.message + " (row skipped)"),
              run.warnings.end())
        << c.row;
  }
  EXPECT_EQ(error_of("t,epoch,tag_id,range\n"),
            "ranges.csv:1: header: expected a column 'anchor_id', got columns t,epoch,tag_id,range");
  EXPECT_EQ(error_of("t,anchor_id,range,gt_x\n"),
            "ranges.csv:1: header: expected ground truth as gt_x,gt_y or gt_x,gt_y,gt_z, got columns "
            "t,anchor_id,range,gt_x");
  EXPECT_EQ(error_of("t,anchor_id,range,gt_x,gt_y\n0,A,1,2,\n"),
            "ranges.csv:2:9: ground truth: expected gt_x,gt_y all given or all empty, got 1 of 2 given");
}

TEST(LocateStream, SkippedEpochsAreCountedByReasonAndWarned) {
  std::string ranges = "t,epoch,anchor_id,tag_id,range\n0,0,A,1,1\n0,0,B,1,1\n";  // 2 anchors: too few
  ranges += exact_rows(1, 1, "1", 1, 1);
  const StreamRun run = locate_text(ranges);
  EXPECT_EQ(run.summary.fixes, 2u);
  EXPECT_EQ(run.summary.located, 1u);
  EXPECT_EQ(run.summary.skipped_by_reason.at("too_few_anchors"), 1u);
  ASSERT_EQ(run.warnings.size(), 1u);
  EXPECT_EQ(run.warnings[0],
            "ranges.csv:2: epoch 0, tag '1' skipped: 2 anchor(s) reported, a 2-D solve needs at least 3");
}

TEST(LocateStream, BiasIsSubtractedPerPairAndMissingPairsAreReported) {
  // Ranges read 0.25 long on every pair of tag "1": with the bias the position is exact.
  std::string exact = "t,epoch,anchor_id,tag_id,range\n" + exact_rows(0, 0, "1", 1.0, 2.0);
  std::string biased = "t,epoch,anchor_id,tag_id,range\n";
  std::stringstream ss(exact_rows(0, 0, "1", 1.0, 2.0));
  for (std::string line; std::getline(ss, line);) {
    const std::size_t comma = line.rfind(',');
    biased += line.substr(0, comma + 1) + format_number(std::stod(line.substr(comma + 1)) + 0.25) + "\n";
  }
  const AnchorTable anchors = anchors_from(kAnchors);
  RangeBias bias(4);
  LocateStreamSettings settings;
  settings.bias = &bias;
  settings.bias_file = "bias.csv";
  // Tag "1" is interned as index 0 by the reader; an empty table leaves all 4 pairs uncorrected.
  const StreamRun uncorrected = locate_text(biased, settings);
  EXPECT_EQ(uncorrected.summary.pairs_without_bias.size(), 4u);
  EXPECT_EQ(uncorrected.warnings.size(), 4u);
  for (int a = 0; a < 4; ++a) bias.set(a, 0, 0.25);
  const StreamRun corrected = locate_text(biased, settings);
  EXPECT_TRUE(corrected.summary.pairs_without_bias.empty());
  EXPECT_EQ(corrected.out, locate_text(exact).out);
}
