#include "dcoupling/runtime/transport.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <arpa/inet.h>
#include <fcntl.h>
#include <netinet/in.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <termios.h>
#include <unistd.h>

#include <array>
#include <cerrno>
#include <charconv>
#include <chrono>
#include <cmath>
#include <cstring>
#include <stdexcept>

#include "dcoupling/io/input_error.hpp"

namespace dcoupling::runtime {

Channel::Channel(Channel&& other) noexcept
    : fd_(other.fd_), kind_(other.kind_), name_(std::move(other.name_)) {
  other.fd_ = -1;
}

Channel& Channel::operator=(Channel&& other) noexcept {
  if (this != &other) {
    if (fd_ > 2) ::close(fd_);
    fd_ = other.fd_;
    kind_ = other.kind_;
    name_ = std::move(other.name_);
    other.fd_ = -1;
  }
  return *this;
}

Channel::~Channel() {
  if (fd_ > 2) ::close(fd_);
}

void Channel::write_all(std::string_view bytes) const {
  if (kind_ == Kind::udp) {
    if (::send(fd_, bytes.data(), bytes.size(), 0) < 0 && errno != ECONNREFUSED)
      throw std::runtime_error(name_ + ": cannot send (" + std::strerror(errno) + ")");
    return;
  }
  while (!bytes.empty()) {
    const ssize_t n = ::write(fd_, bytes.data(), bytes.size());
    if (n < 0) {
      if (errno == EINTR) continue;
      throw std::runtime_error(name_ + ": cannot write (" + std::strerror(errno) + ")");
    }
    bytes.remove_prefix(static_cast<std::size_t>(n));
  }
}

namespace {

[[noreturn]] void refuse(const std::string& option, const std::string& expected, const std::string& got) {
  throw io::InputError({}, option, expected, got);
}

bool is_udp(const std::string& spec) { return spec.rfind("udp://", 0) == 0; }
bool is_serial(const std::string& spec) { return spec.rfind("/dev/tty", 0) == 0; }

sockaddr_in udp_address(const std::string& spec, const std::string& option) {
  const std::string rest = spec.substr(6);
  const auto colon = rest.rfind(':');
  const char* expected = "udp://A.B.C.D:PORT (an IPv4 address and a port 1-65535)";
  if (colon == std::string::npos) refuse(option, expected, "'" + spec + "'");
  sockaddr_in address{};
  address.sin_family = AF_INET;
  std::string host = rest.substr(0, colon);
  if (host == "localhost") host = "127.0.0.1";
  if (::inet_pton(AF_INET, host.c_str(), &address.sin_addr) != 1) refuse(option, expected, "'" + spec + "'");
  int port = 0;
  const std::string p = rest.substr(colon + 1);
  const auto r = std::from_chars(p.data(), p.data() + p.size(), port);
  if (r.ec != std::errc() || r.ptr != p.data() + p.size() || port < 1 || port > 65535)
    refuse(option, expected, "'" + spec + "'");
  address.sin_port = htons(static_cast<std::uint16_t>(port));
  return address;
}

speed_t baud_constant(int baud, const std::string& option) {
  switch (baud) {
    case 9600: return B9600;
    case 19200: return B19200;
    case 38400: return B38400;
    case 57600: return B57600;
    case 115200: return B115200;
    case 230400: return B230400;
    case 460800: return B460800;
    case 921600: return B921600;
    case 1000000: return B1000000;
    case 2000000: return B2000000;
    default: break;
  }
  refuse("--baud", "one of 9600, 19200, 38400, 57600, 115200, 230400, 460800, 921600, 1000000, 2000000",
         value_text(baud) + " (for " + option + ")");
}

Channel open_serial(const std::string& spec, int baud, const std::string& option) {
  const speed_t speed = baud_constant(baud, option);
  const int fd = ::open(spec.c_str(), O_RDWR | O_NOCTTY | O_CLOEXEC);
  if (fd < 0) refuse(option, "a serial device that opens", spec + " (" + std::strerror(errno) + ")");
  termios tty{};
  if (::tcgetattr(fd, &tty) == 0) {  // a pseudo-terminal or a real port; anything else is read as it is
    ::cfmakeraw(&tty);
    ::cfsetispeed(&tty, speed);
    ::cfsetospeed(&tty, speed);
    tty.c_cflag |= CLOCAL | CREAD;
    tty.c_cc[VMIN] = 1;
    tty.c_cc[VTIME] = 0;
    ::tcsetattr(fd, TCSANOW, &tty);
  }
  return Channel(fd, Channel::Kind::serial, spec);
}

}  // namespace

Channel open_input(const std::string& spec, int baud, const std::string& option) {
  if (spec == "-") return Channel(0, Channel::Kind::standard, "<stdin>");
  if (is_udp(spec)) {
    const sockaddr_in address = udp_address(spec, option);
    const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (fd < 0) throw std::runtime_error(spec + ": cannot open a UDP socket (" + std::strerror(errno) + ")");
    const int big = 4 << 20;  // room for bursts of epochs
    ::setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &big, sizeof big);
    if (::bind(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address) != 0) {
      const int e = errno;
      ::close(fd);
      refuse(option, "a UDP address and port free to bind", spec + " (" + std::strerror(e) + ")");
    }
    return Channel(fd, Channel::Kind::udp, spec);
  }
  if (is_serial(spec)) return open_serial(spec, baud, option);
  const int fd = ::open(spec.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0)
    refuse(option, "a file, FIFO, udp://A.B.C.D:PORT or - that opens",
           spec + " (" + std::strerror(errno) + ")");
  return Channel(fd, Channel::Kind::file, spec);
}

Channel open_output(const std::string& spec, int baud, const std::string& option) {
  if (spec == "-") return Channel(1, Channel::Kind::standard, "<stdout>");
  if (is_udp(spec)) {
    const sockaddr_in address = udp_address(spec, option);
    const int fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (fd < 0) throw std::runtime_error(spec + ": cannot open a UDP socket (" + std::strerror(errno) + ")");
    if (::connect(fd, reinterpret_cast<const sockaddr*>(&address), sizeof address) != 0) {
      const int e = errno;
      ::close(fd);
      refuse(option, "a UDP address to send to", spec + " (" + std::strerror(e) + ")");
    }
    return Channel(fd, Channel::Kind::udp, spec);
  }
  if (is_serial(spec)) return open_serial(spec, baud, option);
  const int fd = ::open(spec.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
  if (fd < 0)
    refuse(option, "a file, FIFO, udp://A.B.C.D:PORT or - that opens",
           spec + " (" + std::strerror(errno) + ")");
  return Channel(fd, Channel::Kind::file, spec);
}

namespace {

int stop_pipe_write = -1;
struct sigaction previous_int {
}, previous_term{};

extern "C" void on_stop_signal(int signal_number) {
  const int saved = errno;
  const unsigned char byte = static_cast<unsigned char>(signal_number);
  if (stop_pipe_write >= 0) (void)!::write(stop_pipe_write, &byte, 1);
  errno = saved;
}

}  // namespace

StopSignals::StopSignals() {
  if (::pipe2(pipe_, O_CLOEXEC | O_NONBLOCK) != 0) throw std::runtime_error("cannot create the signal pipe");
  stop_pipe_write = pipe_[1];
  struct sigaction action {};
  action.sa_handler = on_stop_signal;
  action.sa_flags = SA_RESTART;
  sigemptyset(&action.sa_mask);
  ::sigaction(SIGINT, &action, &previous_int);
  ::sigaction(SIGTERM, &action, &previous_term);
}

StopSignals::~StopSignals() {
  ::sigaction(SIGINT, &previous_int, nullptr);
  ::sigaction(SIGTERM, &previous_term, nullptr);
  stop_pipe_write = -1;
  ::close(pipe_[0]);
  ::close(pipe_[1]);
}

int StopSignals::take() const {
  unsigned char byte = 0;
  return ::read(pipe_[0], &byte, 1) == 1 ? byte : 0;
}

double monotonic_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

int run_live(LiveSession& session, const Channel& input, const StopSignals& stop) {
  std::array<char, 65536> buffer;
  pollfd fds[2] = {{input.fd(), POLLIN, 0}, {stop.fd(), POLLIN, 0}};
  for (;;) {
    const double deadline = session.next_deadline();
    int timeout = -1;
    if (std::isfinite(deadline)) {
      const double wait = deadline - monotonic_seconds();
      timeout = wait <= 0.0 ? 0 : static_cast<int>(std::ceil(wait * 1e3));
    }
    const int ready = ::poll(fds, 2, timeout);
    if (ready < 0 && errno != EINTR) throw std::runtime_error(std::string("poll: ") + std::strerror(errno));
    if (fds[1].revents & POLLIN) {
      if (const int s = stop.take()) {
        session.stop(monotonic_seconds());
        return 128 + s;
      }
    }
    if (ready > 0 && (fds[0].revents & (POLLIN | POLLHUP | POLLERR))) {
      const ssize_t n = input.datagram() ? ::recv(input.fd(), buffer.data(), buffer.size(), 0)
                                         : ::read(input.fd(), buffer.data(), buffer.size());
      if (n < 0 && errno != EINTR && errno != EAGAIN)
        throw std::runtime_error(input.name() + ": cannot read (" + std::strerror(errno) + ")");
      if (n == 0 && !input.datagram()) {
        session.finish(monotonic_seconds());
        return 0;
      }
      if (n > 0) {
        std::string_view bytes(buffer.data(), static_cast<std::size_t>(n));
        session.feed(bytes, monotonic_seconds());
        // A datagram is whole lines: a last line without its newline ends with it.
        if (input.datagram() && bytes.back() != '\n') session.feed("\n", monotonic_seconds());
      }
    }
    session.tick(monotonic_seconds());
  }
}

}  // namespace dcoupling::runtime
