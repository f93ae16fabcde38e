// The module libdcoupling_dds_publisher.so: the functions the program calls through dlsym.
#include "dds_module.hpp"

extern "C" __attribute__((visibility("default"))) dcoupling::runtime::CommandObserver* dcoupling_dds_publisher_make(
    int agent_count, const dcoupling::runtime::DdsOptions& options, std::string& topics) {
  using dcoupling::runtime::DdsPublisher;
  auto publisher = std::make_unique<DdsPublisher>(agent_count, options);
  topics = DdsPublisher::pose_topic(options.name, 0) + ", " + DdsPublisher::twist_topic(options.name, 0);
  return publisher.release();
}

extern "C" __attribute__((visibility("default"))) dcoupling::runtime::DdsRangeInput*
dcoupling_dds_ranges_make(const std::string& topic, int line_fd) {
  return dcoupling::runtime::subscribe_dds_ranges(topic, line_fd).release();
}
