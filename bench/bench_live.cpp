// `dcoupling live`'s latency and memory (docs/performance.md, "Live"):
//  - BM_LiveUdpLoopback: 8-anchor epochs at 1 kHz over UDP on 127.0.0.1, each a datagram of
//    8 range lines; the time from the epoch's datagram read (recv returned) to its command
//    line sent (send returned), p50 and p99 as counters (manual time: that span alone).
//  - BM_LiveHourOfInput: an hour of 1 kHz epochs (3.6 million) fed through the session in
//    process; resident memory after the first minute and after the hour.
#include <arpa/inet.h>
#include <benchmark/benchmark.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "dcoupling/runtime/live_session.hpp"
#include "dcoupling/runtime/transport.hpp"
#include "dcoupling/scenario/scenario.hpp"

using namespace dcoupling;
using namespace dcoupling::runtime;

namespace {

const char* kRoom = R"(task: homing
anchors: [[0, 0, 0], [8, 0, 0], [8, 6, 0], [0, 6, 0], [0, 0, 3], [8, 0, 3], [8, 6, 3], [0, 6, 3]]
controller: {gain: -2, pairs: all}
agents:
  - {start: [2, 2, 1], target: [4, 3, 1.5]}
noise: {model: gaussian, magnitude: 0.05}
simulation: {integrator: euler, dt: 0.001, duration: 3600}
)";

// Epoch e's 8 range lines for a tag wandering in the room (seeded noise).
struct EpochSource {
  std::mt19937_64 rng{31};
  std::normal_distribution<double> noise{0.0, 0.05};
  const double a[8][3] = {{0, 0, 0}, {8, 0, 0}, {8, 6, 0}, {0, 6, 0},
                          {0, 0, 3}, {8, 0, 3}, {8, 6, 3}, {0, 6, 3}};
  const char* ids[8] = {"0", "1", "2", "3", "4", "5", "6", "7"};
  void epoch(std::int64_t e, std::string& text) {
    text.clear();
    const double s = static_cast<double>(e) * 1e-3;
    const double x = 4 + 2 * std::sin(s), y = 3 + 1.5 * std::cos(1.3 * s), z = 1.2;
    for (int i = 0; i < 8; ++i)
      append_range_line(text, s, e, ids[i], "0",
                        std::hypot(x - a[i][0], y - a[i][1], z - a[i][2]) + noise(rng));
  }
};

struct Discard : CommandSink {
  void write(std::string_view lines) override { benchmark::DoNotOptimize(lines.data()); }
};

// Sends each command line to a connected UDP socket.
struct UdpSink : CommandSink {
  explicit UdpSink(int socket) : fd(socket) {}
  int fd;
  void write(std::string_view lines) override { (void)!::send(fd, lines.data(), lines.size(), 0); }
};

int udp_socket(int port, bool bind_it) {
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in address{};
  address.sin_family = AF_INET;
  address.sin_port = htons(static_cast<std::uint16_t>(port));
  address.sin_addr.s_addr = htonl(INADDR_LOOPBACK);  // 127.0.0.1 only
  if (bind_it)
    ::bind(fd, reinterpret_cast<sockaddr*>(&address), sizeof address);
  else
    ::connect(fd, reinterpret_cast<sockaddr*>(&address), sizeof address);
  return fd;
}

double percentile(std::vector<double> v, double q) {
  std::sort(v.begin(), v.end());
  return v[static_cast<std::size_t>(q * static_cast<double>(v.size() - 1))];
}

long resident_kib() {
  long pages = 0, resident = 0;
  if (FILE* f = std::fopen("/proc/self/statm", "r")) {
    if (std::fscanf(f, "%ld %ld", &pages, &resident) != 2) resident = 0;
    std::fclose(f);
  }
  return resident * (::sysconf(_SC_PAGESIZE) / 1024);
}

void BM_LiveUdpLoopback(benchmark::State& state) {
  const scenario::Scenario scenario = scenario::parse_scenario(scenario::load_yaml_text(kRoom));
  const auto prepared = scenario.prepared_homing();
  LiveController controller(*prepared, {false, {}, {}, scenario.simulation.dt});
  const int port = 41000 + static_cast<int>(::getpid() % 1000) * 3;
  const int in = udp_socket(port, true), to_live = udp_socket(port, false);
  const int commands = udp_socket(port + 1, true);
  UdpSink sink(udp_socket(port + 1, false));
  LiveSession session(controller, RangeLineParser(IdList::numbered(8), IdList::numbered(1)), sink, {}, {});
  EpochSource source;
  std::string epoch;
  std::vector<double> spans;
  char buffer[4096];
  auto next = std::chrono::steady_clock::now();
  std::size_t e = 0;
  for (auto _ : state) {
    next += std::chrono::milliseconds(1);  // 1 kHz
    std::this_thread::sleep_until(next);
    source.epoch(static_cast<std::int64_t>(e++), epoch);
    (void)!::send(to_live, epoch.data(), epoch.size(), 0);
    const ssize_t n = ::recv(in, buffer, sizeof buffer, 0);
    const auto read = std::chrono::steady_clock::now();
    session.feed(std::string_view(buffer, static_cast<std::size_t>(n)), 0.0);
    const auto written = std::chrono::steady_clock::now();
    const double span = std::chrono::duration<double>(written - read).count();
    state.SetIterationTime(span);
    spans.push_back(span);
    (void)!::recv(commands, buffer, sizeof buffer, 0);  // the command arrived at the other end
  }
  state.counters["p50_us"] = percentile(spans, 0.5) * 1e6;
  state.counters["p99_us"] = percentile(spans, 0.99) * 1e6;
  state.counters["max_us"] = percentile(spans, 1.0) * 1e6;
  state.counters["commands"] = static_cast<double>(session.counters().commands);
  for (const int fd : {in, to_live, commands, sink.fd}) ::close(fd);
}
BENCHMARK(BM_LiveUdpLoopback)->UseManualTime()->Iterations(5000)->Unit(benchmark::kMicrosecond);

void BM_LiveHourOfInput(benchmark::State& state) {
  const scenario::Scenario scenario = scenario::parse_scenario(scenario::load_yaml_text(kRoom));
  const auto prepared = scenario.prepared_homing();
  for (auto _ : state) {
    LiveController controller(*prepared, {false, {}, {}, scenario.simulation.dt});
    Discard sink;
    LiveSession session(controller, RangeLineParser(IdList::numbered(8), IdList::numbered(1)), sink, {}, {});
    EpochSource source;
    long after_minute = 0;
    std::string text;
    for (std::int64_t e = 0; e < 3'600'000; ++e) {
      source.epoch(e, text);
      session.feed(text, static_cast<double>(e) * 1e-3);
      if (e == 60'000) after_minute = resident_kib();
    }
    state.counters["rss_after_1_min_kib"] = static_cast<double>(after_minute);
    state.counters["rss_after_1_h_kib"] = static_cast<double>(resident_kib());
    state.counters["epochs"] = static_cast<double>(session.counters().epochs);
  }
}
BENCHMARK(BM_LiveHourOfInput)->Iterations(1)->Unit(benchmark::kSecond);

}  // namespace

BENCHMARK_MAIN();
