#pragma once
/// `live --dds`: the DDS publisher (Cyclone DDS) is the module libdcoupling_dds_publisher.so,
/// loaded only when --dds is given: linked into the program, libddsc was loaded at every start
/// of every verb (about 4.5 ms; docs/performance.md).
#include <memory>
#include <string>

#include "dcoupling/runtime/dds_publisher.hpp"
#include "dcoupling/runtime/dds_ranges.hpp"

namespace dcoupling::cli {

/// A runtime::DdsPublisher made by the module; `topics` receives agent 0's two topic names.
std::unique_ptr<runtime::CommandObserver> make_dds_publisher(int agent_count, const runtime::DdsOptions& options,
                                                             std::string& topics);

/// `live --input dds://TOPIC`: a runtime::subscribe_dds_ranges made by the module (owning `line_fd`).
std::unique_ptr<runtime::DdsRangeInput> make_dds_range_input(const std::string& topic, int line_fd);

}  // namespace dcoupling::cli

/// The module's entry point (C linkage: found by dlsym by this name).
extern "C" dcoupling::runtime::CommandObserver* dcoupling_dds_publisher_make(
    int agent_count, const dcoupling::runtime::DdsOptions& options, std::string& topics);
extern "C" dcoupling::runtime::DdsRangeInput* dcoupling_dds_ranges_make(const std::string& topic,
                                                                        int line_fd);
