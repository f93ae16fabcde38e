#include "dcoupling/runtime/plant.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <fcntl.h>
#include <poll.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <stdexcept>
#include <thread>

#include "dcoupling/io/detail/interrupt_cleanup.hpp"
#include "dcoupling/io/number_format.hpp"
#include "dcoupling/io/output_files.hpp"

namespace dcoupling::runtime {

std::string PlantCounters::describe() const {
  return "epochs " + value_text(epochs) + ", ranges sent " + value_text(ranges) + ", ranges lost " +
         value_text(lost_ranges) + ", commands " + value_text(commands) + ", bad command lines " +
         value_text(bad_commands) + ", evaluations without a fresh command " + value_text(without_fresh) +
         ", stale/stopped commands " + value_text(stale_commands);
}

namespace {

Eigen::MatrixXd first_targets(int dimension, const std::vector<HomingAgent>& agents) {
  Eigen::MatrixXd targets(dimension, static_cast<Eigen::Index>(agents.size()));
  for (std::size_t k = 0; k < agents.size(); ++k)
    targets.col(static_cast<Eigen::Index>(k)) =
        agents[k].waypoints.empty() ? agents[k].target : agents[k].waypoints.front().target;
  return targets;
}

}  // namespace

PlantLink::PlantLink(const Channel& ranges_out, const Channel& commands_in, int dimension,
                     const std::vector<HomingAgent>& agents, PlantOptions options)
    : PlantLink(ranges_out, commands_in, first_targets(dimension, agents), std::move(options)) {}

PlantLink::PlantLink(const Channel& ranges_out, const Channel& commands_in,
                     const Eigen::MatrixXd& first_estimates, PlantOptions options)
    : out_(ranges_out),
      in_(commands_in),
      n_(static_cast<int>(first_estimates.rows())),
      options_(std::move(options)) {
  const auto count = first_estimates.cols();
  if (options_.tags.size() == 0) options_.tags = IdList::numbered(static_cast<int>(count));
  if (options_.formation) options_.anchors = options_.tags;  // the others' tags
  latest_.resize(static_cast<std::size_t>(count));
  for (Eigen::Index k = 0; k < count; ++k) {
    latest_[static_cast<std::size_t>(k)].estimate = first_estimates.col(k);
    latest_[static_cast<std::size_t>(k)].command = Eigen::VectorXd::Zero(n_);
  }
}

void PlantLink::take_line(std::string_view line) {
  while (!line.empty() && (line.back() == '\r' || line.back() == ' ')) line.remove_suffix(1);
  if (line.empty()) return;
  std::string why;
  if (!parse_command_json(line, parsed_, why) || parsed_.agent < 0 ||
      parsed_.agent >= static_cast<int>(latest_.size())) {
    ++counters_.bad_commands;
    return;
  }
  if (static_cast<int>(parsed_.command.size()) != n_ || static_cast<int>(parsed_.estimate.size()) != n_)
    throw std::runtime_error(in_.name() + ": a command of " + value_text(parsed_.command.size()) +
                             " components for a scenario in " + value_text(n_) + "-D");
  ++counters_.commands;
  if (parsed_.status == CommandStatus::stale || parsed_.status == CommandStatus::stopped) {
    ++counters_.stale_commands;
    if (options_.lockstep) return;  // lockstep waits for the epoch's own answer
  }
  Latest& l = latest_[static_cast<std::size_t>(parsed_.agent)];
  for (int i = 0; i < n_; ++i) {
    l.estimate[i] = parsed_.estimate[static_cast<std::size_t>(i)];
    l.command[i] = parsed_.command[static_cast<std::size_t>(i)];
  }
  l.t = parsed_.t;
  l.any = true;
  if (parsed_.status == CommandStatus::ok || parsed_.status == CommandStatus::held) ++answers_;
}

bool PlantLink::read_some(double timeout) {
  pollfd fd{in_.fd(), POLLIN, 0};
  const int ready = ::poll(&fd, 1, timeout < 0 ? -1 : static_cast<int>(std::ceil(timeout * 1e3)));
  if (ready < 0) {
    if (errno == EINTR) return true;
    throw std::runtime_error(std::string("poll: ") + std::strerror(errno));
  }
  if (ready == 0) return true;
  char buffer[65536];
  const ssize_t got =
      in_.datagram() ? ::recv(in_.fd(), buffer, sizeof buffer, 0) : ::read(in_.fd(), buffer, sizeof buffer);
  if (got < 0) {
    if (errno == EINTR || errno == EAGAIN) return true;
    throw std::runtime_error(in_.name() + ": cannot read commands (" + std::strerror(errno) + ")");
  }
  if (got == 0 && !in_.datagram()) return false;
  std::string_view bytes(buffer, static_cast<std::size_t>(got));
  while (!bytes.empty()) {
    const auto nl = bytes.find('\n');
    if (nl == std::string_view::npos) {
      partial_.append(bytes);
      if (in_.datagram()) {
        take_line(partial_);
        partial_.clear();
      }
      break;
    }
    if (partial_.empty()) {
      take_line(bytes.substr(0, nl));
    } else {
      partial_.append(bytes.substr(0, nl));
      take_line(partial_);
      partial_.clear();
    }
    bytes.remove_prefix(nl + 1);
  }
  return true;
}

void PlantLink::exchange(double t, int agent, const Eigen::VectorXd& ranges, Eigen::VectorXd& estimate,
                         Eigen::VectorXd* command) {
  if (!options_.lockstep) {
    // Real time: step k is taken at k dt after the first on the monotonic clock.
    const double now = monotonic_seconds();
    if (!started_) {
      started_ = true;
      start_ = now - t;
    }
    if (t > last_t_) {
      const double wait = start_ + t - now;
      if (wait > 0) std::this_thread::sleep_for(std::chrono::duration<double>(wait));
      last_t_ = t;
    }
  }
  const std::string& tag = options_.tags[agent];
  lines_.clear();
  int lost = 0;
  const Eigen::Index own = options_.formation ? agent : -1;  // its distance to itself: no range
  for (Eigen::Index i = 0; i < ranges.size(); ++i) {
    if (i == own) continue;
    if (std::isnan(ranges[i])) {
      ++lost;
      continue;
    }
    const int a = static_cast<int>(i);
    append_range_line(
        lines_, t, epoch_,
        options_.anchors.size() ? std::string_view(options_.anchors[a]) : std::string_view(value_text(a)),
        tag, ranges[i]);
  }
  if (lost > 0) append_end_line(lines_, t, epoch_, tag);
  ++epoch_;
  ++counters_.epochs;
  counters_.ranges += static_cast<std::uint64_t>(ranges.size() - lost - (own >= 0 ? 1 : 0));
  counters_.lost_ranges += static_cast<std::uint64_t>(lost);
  out_.write_all(lines_);
  Latest& l = latest_[static_cast<std::size_t>(agent)];
  if (options_.lockstep) {
    const std::uint64_t wanted = answers_ + 1;
    const double deadline = monotonic_seconds() + options_.timeout;
    while (answers_ < wanted || !l.any) {
      const double left = deadline - monotonic_seconds();
      if (left <= 0)
        throw std::runtime_error("no command from the controller for agent " + value_text(agent) +
                                 " at t = " + io::format_number(t) + " within " +
                                 io::format_number(options_.timeout) + " s (--timeout)");
      if (!read_some(left))
        throw std::runtime_error(in_.name() +
                                 ": the controller closed its output at t = " + io::format_number(t));
    }
  } else {
    while (true) {  // drain what has come, without waiting
      pollfd fd{in_.fd(), POLLIN, 0};
      if (::poll(&fd, 1, 0) <= 0 || !read_some(0)) break;
    }
    if (!l.any || l.t < t) ++counters_.without_fresh;
  }
  estimate = l.estimate;
  if (command) *command = l.command;
}

SpawnedController spawn_controller(const std::string& command) {
  int to_child[2], from_child[2];
  if (::pipe2(to_child, O_CLOEXEC) != 0 || ::pipe2(from_child, O_CLOEXEC) != 0)
    throw std::runtime_error(std::string("cannot create pipes: ") + std::strerror(errno));
  const pid_t pid = ::fork();
  if (pid < 0) throw std::runtime_error(std::string("fork: ") + std::strerror(errno));
  if (pid == 0) {
    ::dup2(to_child[0], 0);
    ::dup2(from_child[1], 1);
    // The child gets the default signal dispositions back.
    ::signal(SIGINT, SIG_DFL);
    ::signal(SIGTERM, SIG_DFL);
    ::signal(SIGPIPE, SIG_DFL);
    ::execl("/bin/sh", "sh", "-c", command.c_str(), static_cast<char*>(nullptr));
    ::_exit(127);
  }
  ::close(to_child[0]);
  ::close(from_child[1]);
  io::register_child(pid);
  SpawnedController child;
  child.pid = pid;
  child.to_child = Channel(to_child[1], Channel::Kind::pipe, "the controller's input");
  child.from_child = Channel(from_child[0], Channel::Kind::pipe, "the controller's output");
  return child;
}

int wait_controller(SpawnedController& child) {
  child.to_child = Channel();  // the end of its input: it finishes and exits
  int status = 0;
  while (::waitpid(child.pid, &status, 0) < 0 && errno == EINTR) {
  }
  child.from_child = Channel();
  if (WIFSIGNALED(status)) return 128 + WTERMSIG(status);
  return WIFEXITED(status) ? WEXITSTATUS(status) : 1;
}

}  // namespace dcoupling::runtime
