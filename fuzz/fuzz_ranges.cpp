// libFuzzer target: any bytes as a ranges CSV (through locate and calibrate), an anchors
// CSV, a bias CSV or a weights CSV. Each reader must accept the bytes or throw InputError
// (a located message); anything else (a crash, another exception, a hang) is a bug.
// The first byte picks the reader and options, so the corpus reaches every path.
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string_view>

#include "dcoupling/io/localization_pipeline.hpp"

namespace {

using namespace dcoupling;

const io::AnchorTable& anchors() {
  static const io::AnchorTable table = [] {
    io::MemorySource source(
        "anchor_id,x,y,z\n0,-3.4,3.0,1.04\n1,0,3.0,1.05\n2,3.6,3.0,1.04\n3,3.6,0,1.05\n"
        "4,3.6,-3.0,1.04\n5,0,-3.0,2.0\n");
    return io::parse_anchors_csv(source, "anchors.csv");
  }();
  return table;
}

struct NullSink final : io::ByteSink {
  void write(std::string_view) override {}
};

void run(std::uint8_t mode, std::string_view text) {
  io::MemorySource source(text, 1 + mode % 7 * 5);  // cut reads at varying places
  io::IdIndex tags;
  switch (mode % 5) {
    case 0:
    case 1: {
      io::CsvScanner scanner(source, "ranges.csv", 4096);
      io::LocateStreamSettings settings;
      // Bits 64 and 128: the tracker, and the smoother on top (both exclude --refine), so
      // the cov_* / vx,vy / rejected columns and the gate are reached too.
      settings.track = (mode & 64) != 0;
      settings.smooth = settings.track && (mode & 128) != 0;
      settings.localizer.refine = !settings.track && (mode & 8);
      // Bit 4, independent of the others here (each value of bits 8-128 has modes with
      // mode % 5 in {0, 1} with bit 4 set and clear): robust on and off with every mode.
      settings.localizer.robust = (mode & 4) == 0;
      if (mode & 16) {  // planar with known height; else a free 3-D solve (anchor 5 is high)
        settings.localizer.dimension = 2;
        settings.localizer.tag_height = 0.96;
      }
      if (mode & 32) settings.window.first = 2;
      NullSink sink;
      io::BadRowPolicy policy(mode % 5 == 1, [](const std::string&) {});  // case 1: --skip-bad
      io::locate_stream(anchors(), tags, settings, scanner, sink, policy, [](const std::string&) {});
      break;
    }
    case 2: {
      io::CsvScanner scanner(source, "ranges.csv", 4096);
      io::CalibrateSettings settings;
      if (mode & 8) settings.calibration.tag_height = 0.96;
      io::BadRowPolicy policy((mode & 16) != 0, nullptr);
      io::calibrate_stream(anchors(), tags, settings, scanner, policy);
      break;
    }
    case 3: io::parse_anchors_csv(source, "anchors.csv"); break;
    case 4:
      if (mode & 8)
        io::parse_weights_csv(source, "weights.csv", anchors());
      else
        io::parse_bias_csv(source, "bias.csv", anchors(), tags);
      break;
  }
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  if (size == 0) return 0;
  try {
    run(data[0], std::string_view(reinterpret_cast<const char*>(data) + 1, size - 1));
  } catch (const io::InputError&) {
    // expected for bad input
  } catch (const std::exception& e) {
    std::fprintf(stderr, "unexpected exception: %s\n", e.what());
    std::abort();
  }
  return 0;
}
