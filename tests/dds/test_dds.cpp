// `dcoupling live --dds`: a Cyclone DDS subscriber in the test reads what the publisher wrote
// and checks every field against the command records, and the ROS 2 type and topic names.
// Pinned to loopback: the test refuses to run without CYCLONEDDS_URI naming
// tests/dds/cyclonedds-loopback.xml (127.0.0.1 only, no multicast, 127.0.0.1 the only peer).
#include <dds/dds.h>
#include <fcntl.h>
#include <gtest/gtest.h>
#include <poll.h>
#include <signal.h>
#include <sys/stat.h>
#include <sys/wait.h>
#include <unistd.h>

#include <filesystem>
#include <fstream>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <string>
#include <thread>

#include "dcoupling/runtime/dds_publisher.hpp"
#include "dcoupling/runtime/dds_ranges.hpp"
#include "dcoupling/runtime/live_session.hpp"
#include "dcoupling/scenario/scenario.hpp"

extern "C" {
#include "range_messages.h"
#include "ros2_messages.h"
}

#include "test_paths.hpp"

using namespace dcoupling;
using namespace dcoupling::runtime;

namespace {

struct Lines : CommandSink {
  void write(std::string_view) override {}
};

// Every command record, to compare with what came over DDS.
struct Records : CommandObserver {
  std::vector<LiveCommand> all;
  void on_command(const LiveCommand& c) override { all.push_back(c); }
};

int test_domain() { return 100 + static_cast<int>(::getpid() % 100); }

template <class Sample>
bool take_one(dds_entity_t reader, Sample& out) {
  void* samples[1] = {&out};
  dds_sample_info_t info[1];
  for (int i = 0; i < 500; ++i) {
    const dds_return_t n = dds_take(reader, samples, info, 1, 1);
    if (n > 0 && info[0].valid_data) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

bool matched(dds_entity_t reader) {
  for (int i = 0; i < 1000; ++i) {
    dds_subscription_matched_status_t status{};
    dds_get_subscription_matched_status(reader, &status);
    if (status.current_count > 0) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

bool writer_matched(dds_entity_t writer) {
  for (int i = 0; i < 1000; ++i) {
    dds_publication_matched_status_t status{};
    dds_get_publication_matched_status(writer, &status);
    if (status.current_count > 0) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  return false;
}

// A writer of range records on `topic`, with ROS 2's default QoS (reliable, volatile, keep last 10).
dds_entity_t range_writer(dds_entity_t participant, const std::string& topic) {
  const dds_entity_t t =
      dds_create_topic(participant, &dcoupling_msgs_msg_dds__Range__desc, topic.c_str(), nullptr, nullptr);
  if (t < 0) return t;
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 10);
  const dds_entity_t writer = dds_create_writer(participant, t, qos, nullptr);
  dds_delete_qos(qos);
  return writer;
}

dds_return_t write_range(dds_entity_t writer, double t, std::int64_t epoch, const char* anchor,
                         const char* tag, double range) {
  dcoupling_msgs_msg_dds__Range_ r{};
  r.t = t;
  r.epoch = epoch;
  r.anchor_id = const_cast<char*>(anchor);
  r.tag_id = const_cast<char*>(tag);
  r.range = range;
  return dds_write(writer, &r);
}

// Reads `fd` (bounded wait) until it holds `wanted` bytes or ends.
std::string read_bytes(int fd, std::size_t wanted) {
  std::string text;
  char buffer[4096];
  for (int i = 0; i < 500 && text.size() < wanted; ++i) {
    pollfd in{fd, POLLIN, 0};
    if (::poll(&in, 1, 10) <= 0) continue;
    const ssize_t n = ::read(fd, buffer, sizeof buffer);
    if (n <= 0) break;
    text.append(buffer, static_cast<std::size_t>(n));
  }
  return text;
}

}  // namespace

TEST(Dds, TheTestsArePinnedToLoopback) {
  const char* uri = std::getenv("CYCLONEDDS_URI");
  ASSERT_NE(uri, nullptr) << "every DDS test runs with the loopback configuration";
  EXPECT_NE(std::string(uri).find("cyclonedds-loopback.xml"), std::string::npos) << uri;
}

TEST(Dds, PosesAndTwistsCarryEveryFieldUnderTheRos2Names) {
  ASSERT_NE(std::getenv("CYCLONEDDS_URI"), nullptr);
  const scenario::Scenario s = scenario::parse_scenario(scenario::load_yaml_text(R"(task: homing
anchors: [[-5, -5], [5, -5], [0, 5]]
controller: {gain: -5, pairs: all}
agents:
  - {start: [3, 4], target: [0, 0]}
  - {start: [-6, 2], target: [1, -1]}
noise: {model: gaussian, magnitude: 0.05}
simulation: {integrator: euler, dt: 0.01, duration: 1}
)"));
  const auto prepared = s.prepared_homing();
  const int domain = test_domain();
  const dds_entity_t participant =
      dds_create_participant(static_cast<dds_domainid_t>(domain), nullptr, nullptr);
  ASSERT_GT(participant, 0);
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 10);
  const std::string pose_name = DdsPublisher::pose_topic("test_live", 1),
                    twist_name = DdsPublisher::twist_topic("test_live", 1);
  EXPECT_EQ(pose_name, "rt/test_live/agent1/pose");
  EXPECT_EQ(twist_name, "rt/test_live/agent1/cmd_vel");
  const dds_entity_t pose_topic =
      dds_create_topic(participant, &geometry_msgs_msg_dds__PoseWithCovarianceStamped__desc,
                       pose_name.c_str(), nullptr, nullptr);
  const dds_entity_t twist_topic = dds_create_topic(participant, &geometry_msgs_msg_dds__Twist__desc,
                                                    twist_name.c_str(), nullptr, nullptr);
  const dds_entity_t pose_reader = dds_create_reader(participant, pose_topic, qos, nullptr);
  const dds_entity_t twist_reader = dds_create_reader(participant, twist_topic, qos, nullptr);
  dds_delete_qos(qos);
  char type_name[128];
  ASSERT_GE(dds_get_type_name(pose_topic, type_name, sizeof type_name), 0);
  EXPECT_STREQ(type_name, "geometry_msgs::msg::dds_::PoseWithCovarianceStamped_");
  ASSERT_GE(dds_get_type_name(twist_topic, type_name, sizeof type_name), 0);
  EXPECT_STREQ(type_name, "geometry_msgs::msg::dds_::Twist_");

  LiveOptions options;
  options.track = true;  // the covariance is the tracker's
  LiveController controller(*prepared, options);
  Lines lines;
  LiveSession session(controller, RangeLineParser(IdList::numbered(3), IdList::numbered(2)), lines, {}, {});
  Records records;
  DdsPublisher publisher(2, {"test_live", "room", domain});
  session.add_observer(records);
  session.add_observer(publisher);
  ASSERT_TRUE(matched(pose_reader) && matched(twist_reader)) << "no DDS match on loopback";

  // Agent 1 at (2, 1): exact ranges at t = 1.25 (the pose's stamp 1 s + 250 000 000 ns).
  std::string text;
  const double a[3][2] = {{-5, -5}, {5, -5}, {0, 5}};
  for (int i = 0; i < 3; ++i)
    append_range_line(text, 1.25, 0, std::to_string(i), "1", std::hypot(2 - a[i][0], 1 - a[i][1]));
  session.feed(text, 0.0);
  ASSERT_EQ(records.all.size(), 1u);
  const LiveCommand& c = records.all[0];
  ASSERT_TRUE(c.has_covariance);

  geometry_msgs_msg_dds__PoseWithCovarianceStamped_ pose{};
  ASSERT_TRUE(take_one(pose_reader, pose));
  EXPECT_EQ(pose.header.stamp.sec, 1);
  EXPECT_EQ(pose.header.stamp.nanosec, 250000000u);
  EXPECT_STREQ(pose.header.frame_id, "room");
  EXPECT_EQ(pose.pose.pose.position.x, c.estimate[0]);
  EXPECT_EQ(pose.pose.pose.position.y, c.estimate[1]);
  EXPECT_EQ(pose.pose.pose.position.z, 0.0);
  EXPECT_NEAR(pose.pose.pose.position.x, 2.0, 1e-9);
  EXPECT_EQ(pose.pose.pose.orientation.x, 0.0);
  EXPECT_EQ(pose.pose.pose.orientation.y, 0.0);
  EXPECT_EQ(pose.pose.pose.orientation.z, 0.0);
  EXPECT_EQ(pose.pose.pose.orientation.w, 1.0);
  for (int i = 0; i < 6; ++i)
    for (int j = 0; j < 6; ++j)
      EXPECT_EQ(pose.pose.covariance[6 * i + j], i < 2 && j < 2 ? c.covariance(i, j) : 0.0) << i << "," << j;
  EXPECT_GT(pose.pose.covariance[0], 0.0);
  dds_sample_free(&pose, &geometry_msgs_msg_dds__PoseWithCovarianceStamped__desc, DDS_FREE_CONTENTS);

  geometry_msgs_msg_dds__Twist_ twist{};
  ASSERT_TRUE(take_one(twist_reader, twist));
  EXPECT_EQ(twist.linear.x, c.command[0]);
  EXPECT_EQ(twist.linear.y, c.command[1]);
  EXPECT_NEAR(twist.linear.x, -5.0 * (2.0 - 1.0), 1e-8);
  EXPECT_EQ(twist.linear.z, 0.0);
  EXPECT_EQ(twist.angular.x, 0.0);
  EXPECT_EQ(twist.angular.y, 0.0);
  EXPECT_EQ(twist.angular.z, 0.0);
  dds_delete(participant);
}

TEST(Dds, DcouplingLiveInAnotherProcessPublishesOverLoopback) {
  ASSERT_NE(std::getenv("CYCLONEDDS_URI"), nullptr);
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("dcoupling_dds_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "s.yaml") << R"(task: homing
anchors: [[-5, -5], [5, -5], [0, 5]]
controller: {gain: -5, pairs: all}
agents:
  - {start: [3, 4], target: [0, 0]}
simulation: {integrator: euler, dt: 0.01, duration: 1}
)";
  const std::string fifo = (dir / "in").string();
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  const dds_entity_t participant = dds_create_participant(DDS_DOMAIN_DEFAULT, nullptr, nullptr);
  ASSERT_GT(participant, 0);
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  const std::string name = "cli" + std::to_string(::getpid());
  const dds_entity_t topic = dds_create_topic(participant, &geometry_msgs_msg_dds__Twist__desc,
                                              DdsPublisher::twist_topic(name, 0).c_str(), nullptr, nullptr);
  const dds_entity_t reader = dds_create_reader(participant, topic, qos, nullptr);
  dds_delete_qos(qos);
  const pid_t pid = ::fork();
  if (pid == 0) {
    const std::string scenario = (dir / "s.yaml").string(), out = (dir / "out").string();
    std::freopen(out.c_str(), "w", stdout);
    ::execl(dcoupling::testing::test_program(), dcoupling::testing::test_program(), "live", scenario.c_str(),
            "--input", fifo.c_str(), "--dds", name.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  const int in = ::open(fifo.c_str(), O_WRONLY);
  ASSERT_GE(in, 0);
  ASSERT_TRUE(matched(reader)) << "dcoupling live's writer not matched over loopback";
  // The reader has matched the writer; the writer's side of the discovery (it sends only to
  // readers it has matched: volatile, reliable) may still be on its way, more so under load.
  std::this_thread::sleep_for(std::chrono::milliseconds(500));
  const std::string epoch = "0.5,0,0,0,5\n0.5,0,1,0,7\n0.5,0,2,0,6\n";
  ASSERT_EQ(::write(in, epoch.data(), epoch.size()), static_cast<ssize_t>(epoch.size()));
  geometry_msgs_msg_dds__Twist_ twist{};
  const bool got = take_one(reader, twist);
  ::kill(pid, SIGINT);
  int status = 0;
  ::waitpid(pid, &status, 0);
  ::close(in);
  ASSERT_TRUE(got) << "no Twist from dcoupling live";
  // The same command as its JSON line (the first line; the rest are the stop's zero commands).
  std::ifstream lines(dir / "out");
  std::string first;
  std::getline(lines, first);
  const auto number = [](const std::string& line, const char* key) {
    const auto at = line.find(key);
    return std::strtod(line.c_str() + line.find('[', at) + 1, nullptr);
  };
  EXPECT_EQ(twist.linear.x, number(first, "\"command\"")) << first;
  EXPECT_NE(twist.linear.x, 0.0);
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 130);
  dds_delete(participant);
  std::filesystem::remove_all(dir);
}

TEST(Dds, RangeRecordsBecomeTheRangeLinesTheyStandFor) {
  ASSERT_NE(std::getenv("CYCLONEDDS_URI"), nullptr);
  const int domain = test_domain();
  int fds[2];
  ASSERT_EQ(::pipe(fds), 0);
  const std::string topic = "rt/ranges" + std::to_string(::getpid());
  auto input = subscribe_dds_ranges(topic, fds[1], domain);
  const dds_entity_t participant =
      dds_create_participant(static_cast<dds_domainid_t>(domain), nullptr, nullptr);
  ASSERT_GT(participant, 0);
  const dds_entity_t writer = range_writer(participant, topic);
  ASSERT_GT(writer, 0);
  char type_name[128];
  ASSERT_GE(dds_get_type_name(dds_get_topic(writer), type_name, sizeof type_name), 0);
  EXPECT_STREQ(type_name, kDdsRangeTypeName);
  ASSERT_TRUE(writer_matched(writer)) << "no DDS match on loopback";
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // the reader's side of discovery
  // Numbers whose shortest decimals are long (0.1 + 0.2, 1/3), an epoch past 2^32, text ids, an end record.
  const double t = 0.1 + 0.2, range = 1.0 / 3.0;
  ASSERT_EQ(write_range(writer, t, 5000000000LL, "0x1a", "tag-7", range), DDS_RETCODE_OK);
  ASSERT_EQ(write_range(writer, t, 5000000000LL, "b", "tag-7", 12.5), DDS_RETCODE_OK);
  ASSERT_EQ(write_range(writer, t, 5000000000LL, "", "tag-7", 0.0), DDS_RETCODE_OK);
  std::string expected;
  append_range_line(expected, t, 5000000000LL, "0x1a", "tag-7", range);
  append_range_line(expected, t, 5000000000LL, "b", "tag-7", 12.5);
  append_end_line(expected, t, 5000000000LL, "tag-7");
  EXPECT_EQ(read_bytes(fds[0], expected.size()), expected);
  EXPECT_EQ(input->records(), 3u);
  // Parsed back, the numbers are the records' bits.
  RangeLineParser parser(IdList({"0x1a", "b"}), IdList({"tag-7"}));
  RangeLine line;
  LineFault fault;
  ASSERT_EQ(parser.parse(expected.substr(0, expected.find('\n')), line, fault), LineKind::range);
  EXPECT_EQ(line.t, t);
  EXPECT_EQ(line.range, range);
  EXPECT_EQ(line.epoch, 5000000000LL);
  input.reset();  // unsubscribed: the write end is closed, the reader sees the end
  char byte;
  EXPECT_EQ(::read(fds[0], &byte, 1), 0);
  ::close(fds[0]);
  dds_delete(participant);
}

TEST(Dds, LiveReadsRangesFromATopicAndAnswersWithCommands) {
  ASSERT_NE(std::getenv("CYCLONEDDS_URI"), nullptr);
  const std::filesystem::path dir =
      std::filesystem::temp_directory_path() / ("dcoupling_dds_in_" + std::to_string(::getpid()));
  std::filesystem::create_directories(dir);
  std::ofstream(dir / "s.yaml") << R"(task: homing
anchors: [[-5, -5], [5, -5], [0, 5]]
controller: {gain: -5, pairs: all}
agents:
  - {start: [3, 4], target: [0, 0]}
simulation: {integrator: euler, dt: 0.01, duration: 1}
)";
  const std::string topic = "rt/robot" + std::to_string(::getpid()) + "/ranges";
  const dds_entity_t participant = dds_create_participant(DDS_DOMAIN_DEFAULT, nullptr, nullptr);
  ASSERT_GT(participant, 0);
  const dds_entity_t writer = range_writer(participant, topic);
  ASSERT_GT(writer, 0);
  const pid_t pid = ::fork();
  if (pid == 0) {
    const std::string scenario = (dir / "s.yaml").string(), out = (dir / "out").string(),
                      err = (dir / "err").string(), input = "dds://" + topic;
    std::freopen(out.c_str(), "w", stdout);
    std::freopen(err.c_str(), "w", stderr);
    ::execl(dcoupling::testing::test_program(), dcoupling::testing::test_program(), "live", scenario.c_str(),
            "--input", input.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  const bool matched_live = writer_matched(writer);
  std::this_thread::sleep_for(std::chrono::milliseconds(500));  // the reader's side of discovery
  // Agent 0 at (2, 1): exact ranges to the three anchors, epoch 0 at t = 0.5.
  const double a[3][2] = {{-5, -5}, {5, -5}, {0, 5}};
  for (int i = 0; i < 3 && matched_live; ++i)
    write_range(writer, 0.5, 0, std::to_string(i).c_str(), "0", std::hypot(2 - a[i][0], 1 - a[i][1]));
  std::string first;
  for (int i = 0; i < 500 && first.empty(); ++i) {
    std::ifstream lines(dir / "out");
    std::getline(lines, first);
    if (first.empty()) std::this_thread::sleep_for(std::chrono::milliseconds(10));
  }
  ::kill(pid, SIGINT);
  int status = 0;
  ::waitpid(pid, &status, 0);
  std::ifstream err_file(dir / "err");
  const std::string err((std::istreambuf_iterator<char>(err_file)), std::istreambuf_iterator<char>());
  ASSERT_TRUE(matched_live) << "dcoupling live's reader not matched over loopback; " << err;
  ASSERT_FALSE(first.empty()) << "no command from dcoupling live; " << err;
  const auto number = [](const std::string& line, const char* key, int index) {
    const char* at = line.c_str() + line.find('[', line.find(key)) + 1;
    char* end = nullptr;
    double v = std::strtod(at, &end);
    for (int i = 0; i < index; ++i) v = std::strtod(end + 1, &end);
    return v;
  };
  EXPECT_NE(first.find("\"t\": 0.5, \"agent\": 0"), std::string::npos) << first;
  EXPECT_NE(first.find("\"status\": \"ok\""), std::string::npos) << first;
  EXPECT_NEAR(number(first, "\"estimate\"", 0), 2.0, 1e-9) << first;
  EXPECT_NEAR(number(first, "\"estimate\"", 1), 1.0, 1e-9) << first;
  // u = C (x - x*) with C = -5 I and x* = 0.
  EXPECT_NEAR(number(first, "\"command\"", 0), -10.0, 1e-8) << first;
  EXPECT_NEAR(number(first, "\"command\"", 1), -5.0, 1e-8) << first;
  EXPECT_NE(err.find("live: listening on dds://" + topic), std::string::npos) << err;
  EXPECT_NE(err.find("live: lines 3, ranges 3, epochs 1, commands 2"), std::string::npos)
      << err;  // + the stop's
  EXPECT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 130) << err;
  dds_delete(participant);
  std::filesystem::remove_all(dir);
}
