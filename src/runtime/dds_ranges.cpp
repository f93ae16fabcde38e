#include "dcoupling/runtime/dds_ranges.hpp"

#include <dds/dds.h>
#include <fcntl.h>
#include <poll.h>
#include <unistd.h>

#include <atomic>
#include <cerrno>
#include <stdexcept>
#include <string>

#include "dcoupling/runtime/range_lines.hpp"

extern "C" {
#include "range_messages.h"
}

namespace dcoupling::runtime {
namespace {

constexpr std::uint32_t kTakeAtOnce = 64;

class Subscription : public DdsRangeInput {
 public:
  Subscription(const std::string& topic, int line_fd, int domain) : fd_(line_fd) {
    ::fcntl(fd_, F_SETFL, ::fcntl(fd_, F_GETFL) | O_NONBLOCK);
    const dds_domainid_t id = domain < 0 ? DDS_DOMAIN_DEFAULT : static_cast<dds_domainid_t>(domain);
    participant_ = dds_create_participant(id, nullptr, nullptr);
    if (participant_ < 0) fail("a participant", participant_);
    const dds_entity_t topic_entity =
        dds_create_topic(participant_, &dcoupling_msgs_msg_dds__Range__desc, topic.c_str(), nullptr, nullptr);
    if (topic_entity < 0) fail("topic " + topic, topic_entity);
    dds_qos_t* qos = dds_create_qos();
    dds_qset_reliability(qos, DDS_RELIABILITY_RELIABLE, DDS_MSECS(100));
    dds_qset_durability(qos, DDS_DURABILITY_VOLATILE);
    dds_qset_history(qos, DDS_HISTORY_KEEP_LAST, 1000);
    dds_listener_t* listener = dds_create_listener(this);
    dds_lset_data_available(listener, &Subscription::on_data);
    reader_ = dds_create_reader(participant_, topic_entity, qos, listener);
    dds_delete_listener(listener);
    dds_delete_qos(qos);
    if (reader_ < 0) fail("a reader of " + topic, reader_);
    lines_.reserve(4096);
  }
  ~Subscription() override {
    stopping_ = true;          // a callback waiting for room in the pipe gives up
    dds_delete(participant_);  // waits for a running callback: none after this
    if (fd_ >= 0) ::close(fd_);
  }
  std::uint64_t records() const override { return records_.load(); }

 private:
  [[noreturn]] void fail(const std::string& what, dds_return_t code) {
    if (participant_ > 0) dds_delete(participant_);
    fd_ = -1;  // the caller's again
    throw std::runtime_error("DDS: cannot create " + what + " (" + dds_strretcode(code) + ")");
  }

  static void on_data(dds_entity_t reader, void* self) { static_cast<Subscription*>(self)->take(reader); }

  // On Cyclone's listener thread: every record there, as lines, in one write.
  void take(dds_entity_t reader) {
    void* samples[kTakeAtOnce] = {nullptr};
    dds_sample_info_t infos[kTakeAtOnce];
    for (;;) {
      const dds_return_t n = dds_take(reader, samples, infos, kTakeAtOnce, kTakeAtOnce);
      if (n <= 0) return;
      lines_.clear();
      for (dds_return_t i = 0; i < n; ++i) {
        if (!infos[i].valid_data) continue;
        const auto& r = *static_cast<const dcoupling_msgs_msg_dds__Range_*>(samples[i]);
        const char* anchor = r.anchor_id ? r.anchor_id : "";
        const char* tag = r.tag_id ? r.tag_id : "";
        if (*anchor == '\0')
          append_end_line(lines_, r.t, r.epoch, tag);
        else
          append_range_line(lines_, r.t, r.epoch, anchor, tag, r.range);
        ++records_;
      }
      dds_return_loan(reader, samples, n);
      write_all();
      if (static_cast<std::uint32_t>(n) < kTakeAtOnce) return;
    }
  }

  // The pipe is non-blocking: a full one is waited for in slices, so that the destructor (which
  // waits for this callback) is never stuck behind a reader that stopped reading.
  void write_all() {
    std::size_t from = 0;
    while (from < lines_.size() && !stopping_) {
      const ssize_t w = ::write(fd_, lines_.data() + from, lines_.size() - from);
      if (w >= 0) {
        from += static_cast<std::size_t>(w);
        continue;
      }
      if (errno == EINTR) continue;
      if (errno != EAGAIN) return;  // the reading end is gone (live is stopping)
      pollfd out{fd_, POLLOUT, 0};
      ::poll(&out, 1, 50);
    }
  }

  int fd_ = -1;
  dds_entity_t participant_ = 0, reader_ = 0;
  std::string lines_;
  std::atomic<std::uint64_t> records_{0};
  std::atomic<bool> stopping_{false};
};

}  // namespace

std::unique_ptr<DdsRangeInput> subscribe_dds_ranges(const std::string& topic, int line_fd, int domain) {
  return std::make_unique<Subscription>(topic, line_fd, domain);
}

}  // namespace dcoupling::runtime
