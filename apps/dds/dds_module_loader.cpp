#include "../modules/program_module.hpp"
#include "dds_module.hpp"

namespace dcoupling::cli {

std::unique_ptr<runtime::CommandObserver> make_dds_publisher(int agent_count, const runtime::DdsOptions& options,
                                                             std::string& topics) {
  using Entry = decltype(&dcoupling_dds_publisher_make);
  static const auto entry = reinterpret_cast<Entry>(
      program_module_entry("libdcoupling_dds_publisher.so", "dcoupling_dds_publisher_make", "DDS publisher"));
  return std::unique_ptr<runtime::CommandObserver>(entry(agent_count, options, topics));
}

std::unique_ptr<runtime::DdsRangeInput> make_dds_range_input(const std::string& topic, int line_fd) {
  using Entry = decltype(&dcoupling_dds_ranges_make);
  static const auto entry = reinterpret_cast<Entry>(
      program_module_entry("libdcoupling_dds_publisher.so", "dcoupling_dds_ranges_make", "DDS range input"));
  return std::unique_ptr<runtime::DdsRangeInput>(entry(topic, line_fd));
}

}  // namespace dcoupling::cli
