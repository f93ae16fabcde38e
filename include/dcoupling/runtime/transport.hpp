#pragma once
/// Thin adapters between byte streams and the live session: standard input/output, a file
/// or FIFO, a UDP socket (`udp://ADDRESS:PORT`, IPv4; input binds the address, output sends
/// to it; one or more whole lines per datagram) and a serial device (`/dev/tty*`, raw 8N1 at
/// `baud` through termios). Plus the SIGINT/SIGTERM pipe and the loop that runs a session.
#include <string>
#include <string_view>

#include "dcoupling/runtime/live_session.hpp"

namespace dcoupling::runtime {

/// An open file descriptor and what it is; closes it (but for standard input/output).
class Channel {
 public:
  enum class Kind { standard, file, udp, serial, pipe };
  Channel() = default;
  Channel(int fd, Kind kind, std::string name) : fd_(fd), kind_(kind), name_(std::move(name)) {}
  Channel(Channel&& other) noexcept;
  Channel& operator=(Channel&& other) noexcept;
  Channel(const Channel&) = delete;
  Channel& operator=(const Channel&) = delete;
  ~Channel();

  int fd() const { return fd_; }
  Kind kind() const { return kind_; }
  bool datagram() const { return kind_ == Kind::udp; }
  const std::string& name() const { return name_; }
  /// Writes all of `bytes` (one datagram for UDP); throws std::runtime_error on failure.
  void write_all(std::string_view bytes) const;

 private:
  int fd_ = -1;
  Kind kind_ = Kind::standard;
  std::string name_;
};

/// `-` (standard input), `udp://A.B.C.D:PORT` (bound), `/dev/tty*` (serial at baud), else a
/// file or FIFO. Throws io::InputError (key `--input`) naming what is wrong.
Channel open_input(const std::string& spec, int baud, const std::string& option = "--input");
/// `-` (standard output), `udp://A.B.C.D:PORT` (sent to), `/dev/tty*` (serial), else a file
/// (created or truncated) or FIFO.
Channel open_output(const std::string& spec, int baud, const std::string& option = "--output");

/// Writes each command line to a channel at once.
class ChannelSink : public CommandSink {
 public:
  explicit ChannelSink(const Channel& channel) : channel_(channel) {}
  void write(std::string_view lines) override { channel_.write_all(lines); }

 private:
  const Channel& channel_;
};

/// SIGINT and SIGTERM written to a pipe (replacing the output-folder cleanup's handlers for
/// them while it lives): the loop sees them between reads.
class StopSignals {
 public:
  StopSignals();
  ~StopSignals();
  int fd() const { return pipe_[0]; }
  /// The signal that came (0: none), read from the pipe.
  int take() const;

 private:
  int pipe_[2] = {-1, -1};
};

/// Seconds on the monotonic clock.
double monotonic_seconds();

/// Reads `input` into the session until its end (finish()) or a signal (stop(): zero commands);
/// ticks the watchdog and the period between reads. Returns 0 at the end of the input, or
/// 128 + the signal.
int run_live(LiveSession& session, const Channel& input, const StopSignals& stop);

}  // namespace dcoupling::runtime
