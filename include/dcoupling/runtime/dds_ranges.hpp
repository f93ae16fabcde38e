#pragma once
/// `dcoupling live --input dds://TOPIC`: range records (dcoupling_msgs/msg/Range, IDL
/// src/runtime/idl/range_messages.idl) from a DDS topic, each written as the range line it
/// stands for (append_range_line; an empty anchor_id: append_end_line) into a file descriptor,
/// the write end of a pipe whose read end the live loop reads as any other input. So the
/// fault policy, epochs and counters are those of the line protocol, and a record's numbers
/// reach the session as the same doubles (shortest round-trip decimals).
///
/// The reader: reliable, volatile, keep last 1000 (a writer with ROS 2's defaults matches);
/// samples are taken on Cyclone's listener thread as they arrive. Built only with Cyclone DDS
/// (DCOUPLING_HAVE_DDS); the network is Cyclone's configuration (CYCLONEDDS_URI).
#include <cstdint>
#include <memory>
#include <string>

namespace dcoupling::runtime {

/// What the program holds (through the DDS module): the subscription, until destroyed.
class DdsRangeInput {
 public:
  virtual ~DdsRangeInput() = default;
  /// Records taken so far (any thread).
  virtual std::uint64_t records() const = 0;
};

/// The DDS type name of the range record.
inline constexpr const char* kDdsRangeTypeName = "dcoupling_msgs::msg::dds_::Range_";

/// Subscribes to `topic` (the DDS topic name, e.g. rt/robot1/ranges) in `domain` (-1: Cyclone's
/// default) and writes the lines to `line_fd` (made non-blocking), which it then owns (closed
/// when destroyed, so the reading end sees the end of the input). Throws std::runtime_error
/// when Cyclone DDS cannot create the participant, topic or reader (`line_fd` is then still
/// the caller's).
std::unique_ptr<DdsRangeInput> subscribe_dds_ranges(const std::string& topic, int line_fd, int domain = -1);

}  // namespace dcoupling::runtime
