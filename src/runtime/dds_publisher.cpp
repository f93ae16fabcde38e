#include "dcoupling/runtime/dds_publisher.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <dds/dds.h>

#include <cmath>
#include <stdexcept>
#include <vector>

extern "C" {
#include "ros2_messages.h"
}

namespace dcoupling::runtime {

struct DdsPublisher::Impl {
  dds_entity_t participant = 0;
  std::vector<dds_entity_t> pose_writers, twist_writers;
  DdsOptions options;
  std::string frame_id;  ///< the sample's frame_id points here
};

namespace {

dds_entity_t checked(dds_entity_t entity, const std::string& what) {
  if (entity < 0)
    throw std::runtime_error("DDS: cannot create " + what + " (" + dds_strretcode(entity) + ")");
  return entity;
}

}  // namespace

std::string DdsPublisher::pose_topic(const std::string& name, int agent) {
  return "rt/" + name + "/agent" + value_text(agent) + "/pose";
}
std::string DdsPublisher::twist_topic(const std::string& name, int agent) {
  return "rt/" + name + "/agent" + value_text(agent) + "/cmd_vel";
}

DdsPublisher::DdsPublisher(int agent_count, DdsOptions options) : impl_(std::make_unique<Impl>()) {
  impl_->options = std::move(options);
  impl_->frame_id = impl_->options.frame_id;
  const dds_domainid_t domain =
      impl_->options.domain < 0 ? DDS_DOMAIN_DEFAULT : static_cast<dds_domainid_t>(impl_->options.domain);
  impl_->participant = checked(dds_create_participant(domain, nullptr, nullptr), "a participant");
  dds_qos_t* qos = dds_create_qos();
  dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
  dds_qset_durability(qos, DDS_DURABILITY_VOLATILE);
  dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 10);
  try {
    for (int k = 0; k < agent_count; ++k) {
      const std::string pose = pose_topic(impl_->options.name, k),
                        twist = twist_topic(impl_->options.name, k);
      const dds_entity_t pose_topic_entity = checked(
          dds_create_topic(impl_->participant, &geometry_msgs_msg_dds__PoseWithCovarianceStamped__desc,
                           pose.c_str(), nullptr, nullptr),
          "topic " + pose);
      const dds_entity_t twist_topic_entity =
          checked(dds_create_topic(impl_->participant, &geometry_msgs_msg_dds__Twist__desc, twist.c_str(),
                                   nullptr, nullptr),
                  "topic " + twist);
      impl_->pose_writers.push_back(checked(
          dds_create_writer(impl_->participant, pose_topic_entity, qos, nullptr), "a writer of " + pose));
      impl_->twist_writers.push_back(checked(
          dds_create_writer(impl_->participant, twist_topic_entity, qos, nullptr), "a writer of " + twist));
    }
  } catch (...) {
    dds_delete_qos(qos);
    dds_delete(impl_->participant);
    throw;
  }
  dds_delete_qos(qos);
}

DdsPublisher::~DdsPublisher() {
  if (impl_ && impl_->participant > 0) dds_delete(impl_->participant);
}

void DdsPublisher::on_command(const LiveCommand& c) {
  const auto k = static_cast<std::size_t>(c.agent);
  if (k >= impl_->pose_writers.size()) return;
  const Eigen::Index n = c.estimate.size();
  auto at = [](const Eigen::VectorXd& v, Eigen::Index i) { return i < v.size() ? v[i] : 0.0; };
  geometry_msgs_msg_dds__PoseWithCovarianceStamped_ pose{};
  const double seconds = std::floor(c.t);
  pose.header.stamp.sec = static_cast<int32_t>(seconds);
  auto nanos = static_cast<uint32_t>(std::llround((c.t - seconds) * 1e9));
  if (nanos >= 1000000000u) {  // rounding up to the next second
    nanos -= 1000000000u;
    ++pose.header.stamp.sec;
  }
  pose.header.stamp.nanosec = nanos;
  pose.header.frame_id = impl_->frame_id.data();
  pose.pose.pose.position.x = at(c.estimate, 0);
  pose.pose.pose.position.y = at(c.estimate, 1);
  pose.pose.pose.position.z = at(c.estimate, 2);
  pose.pose.pose.orientation.w = 1.0;
  if (c.has_covariance)
    for (Eigen::Index i = 0; i < n && i < 3; ++i)
      for (Eigen::Index j = 0; j < n && j < 3; ++j) pose.pose.covariance[6 * i + j] = c.covariance(i, j);
  geometry_msgs_msg_dds__Twist_ twist{};
  twist.linear.x = at(c.command, 0);
  twist.linear.y = at(c.command, 1);
  twist.linear.z = at(c.command, 2);
  dds_write(impl_->pose_writers[k], &pose);
  dds_write(impl_->twist_writers[k], &twist);
}

}  // namespace dcoupling::runtime
