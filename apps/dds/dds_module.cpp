// The module libdcoupling_dds_publisher.so: the one function the program calls through dlsym.
#include "dds_module.hpp"

extern "C" __attribute__((visibility("default"))) dcoupling::runtime::CommandObserver* dcoupling_dds_publisher_make(
    int agent_count, const dcoupling::runtime::DdsOptions& options, std::string& topics) {
  using dcoupling::runtime::DdsPublisher;
  auto publisher = std::make_unique<DdsPublisher>(agent_count, options);
  topics = DdsPublisher::pose_topic(options.name, 0) + ", " + DdsPublisher::twist_topic(options.name, 0);
  return publisher.release();
}
