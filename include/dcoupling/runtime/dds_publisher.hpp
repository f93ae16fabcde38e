#pragma once
/// `dcoupling live --dds NAME`: each agent's estimate as geometry_msgs/msg/PoseWithCovarianceStamped
/// on `rt/NAME/agent<k>/pose` and its command as geometry_msgs/msg/Twist on
/// `rt/NAME/agent<k>/cmd_vel`, written with Cyclone DDS under the ROS 2 type names
/// (`geometry_msgs::msg::dds_::PoseWithCovarianceStamped_`, src/runtime/idl/ros2_messages.idl),
/// so ROS 2 tools see ordinary topics `/NAME/agent<k>/pose` and `/NAME/agent<k>/cmd_vel`.
///  - header.stamp: the epoch's t (seconds of the range lines' clock); frame_id: `frame_id`.
///  - pose: the estimate (z = 0 in 2-D), orientation the identity (not estimated); covariance
///    (6 x 6 row-major, x y z rot_x rot_y rot_z): the tracker's position covariance with --track
///    (z's 0 in 2-D), zero without; the rotation variances 0 (the orientation is not estimated).
///  - twist: linear = the command (z = 0 in 2-D), angular 0.
/// QoS as ROS 2's default: reliable, volatile, keep last 10. Built only when Cyclone DDS is
/// found (DCOUPLING_HAVE_DDS); the network it uses is Cyclone's configuration
/// (CYCLONEDDS_URI; README "On a robot" gives a loopback-only one).
#include <memory>
#include <string>

#include "dcoupling/runtime/live_session.hpp"

namespace dcoupling::runtime {

struct DdsOptions {
  std::string name = "dcoupling";  ///< the topics' namespace: rt/<name>/agent<k>/...
  std::string frame_id = "anchors";
  int domain = -1;  ///< -1: Cyclone's default domain (the configuration's, or 0)
};

class DdsPublisher : public CommandObserver {
 public:
  /// Throws std::runtime_error when Cyclone DDS cannot create the participant or a topic.
  DdsPublisher(int agent_count, DdsOptions options = {});
  ~DdsPublisher() override;
  DdsPublisher(const DdsPublisher&) = delete;
  DdsPublisher& operator=(const DdsPublisher&) = delete;
  void on_command(const LiveCommand& command) override;
  /// The DDS topic names of agent k (with the rt/ prefix).
  static std::string pose_topic(const std::string& name, int agent);
  static std::string twist_topic(const std::string& name, int agent);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace dcoupling::runtime
