#include "dcoupling/runtime/live_session.hpp"
#include "dcoupling/core/shape_text.hpp"

#include <cmath>
#include <limits>

#include "dcoupling/core/invalid_input.hpp"

namespace dcoupling::runtime {

std::string LiveCounters::describe() const {
  return "lines " + value_text(lines) + ", ranges " + value_text(ranges) + ", epochs " + value_text(epochs) +
         ", commands " + value_text(commands) + ", malformed " + value_text(malformed) +
         ", late epochs dropped " + value_text(late_epochs) + " (" + value_text(late_lines) +
         " lines), duplicate ranges " + value_text(duplicate_ranges) + ", other tags " +
         value_text(foreign_lines) + ", held " + value_text(held) + ", stale " + value_text(stale) +
         ", stopped " + value_text(stopped);
}

LiveSession::LiveSession(LiveController& controller, RangeLineParser parser, CommandSink& sink,
                         LiveSessionOptions options, Report report)
    : controller_(controller),
      parser_(std::move(parser)),
      sink_(sink),
      options_(std::move(options)),
      report_(std::move(report)) {
  const int n = controller_.dimension(), p = controller_.anchor_count();
  agents_.resize(static_cast<std::size_t>(controller_.agent_count()));
  const SampledControl& control = controller_.control();
  if (options_.period) {
    if (!control.sampled())
      throw InvalidInput("control.period", "a control.period in the scenario for commands at the period");
    period_ = control.period;
    delay_ = control.delay;
  }
  for (std::size_t k = 0; k < agents_.size(); ++k) {
    agents_[k].ranges.assign(static_cast<std::size_t>(p), std::numeric_limits<double>::quiet_NaN());
    // A formation agent's own entry is its distance to itself: 0, never missing (as measured in the
    // simulator).
    if (controller_.formation()) agents_[k].ranges[k] = 0.0;
    agents_[k].issued = Eigen::MatrixXd::Zero(n, delay_ + 1);
  }
  period_command_.estimate.resize(n);
  period_command_.command.resize(n);
  partial_.reserve(256);
  out_.reserve(256);
}

void LiveSession::feed(std::string_view bytes, double now) {
  while (!bytes.empty()) {
    const auto nl = bytes.find('\n');
    if (nl == std::string_view::npos) {
      partial_.append(bytes.data(), bytes.size());
      return;
    }
    if (partial_.empty()) {
      line(bytes.substr(0, nl), now);
    } else {
      partial_.append(bytes.data(), nl);
      line(partial_, now);
      partial_.clear();
    }
    bytes.remove_prefix(nl + 1);
  }
}

void LiveSession::finish(double now) {
  if (!partial_.empty()) {
    line(partial_, now);
    partial_.clear();
  }
  for (std::size_t k = 0; k < agents_.size(); ++k)
    if (agents_[k].open) complete(static_cast<int>(k), now);
}

void LiveSession::line(std::string_view text, double now) {
  ++line_number_;
  RangeLine r;
  LineFault fault;
  const LineKind kind = parser_.parse(text, r, fault);
  if (kind == LineKind::blank || kind == LineKind::header) return;
  ++counters_.lines;
  if (kind == LineKind::malformed) {
    ++counters_.malformed;
    const io::SourceLocation where{options_.source, static_cast<int>(line_number_), fault.column};
    const io::InputError error(where, fault.field, fault.expected, "'" + std::string(fault.got) + "'");
    if (options_.strict) throw error;
    if (counters_.malformed <= options_.max_reports)
      report_(
          std::string("warning: ") + error.what() + "; line skipped" +
          (counters_.malformed == options_.max_reports ? " (further malformed lines are only counted)" : ""));
    return;
  }
  if (kind == LineKind::foreign_tag) {
    ++counters_.foreign_lines;
    return;
  }
  Agent& a = agents_[static_cast<std::size_t>(r.agent)];
  if (controller_.formation() && r.anchor == r.agent) {
    ++counters_.malformed;
    const io::InputError error({options_.source, static_cast<int>(line_number_), 0}, "anchor_id",
                               "another agent's tag (a range to itself is no measurement)",
                               "'" + parser_.tags()[r.agent] + "'");
    if (options_.strict) throw error;
    if (counters_.malformed <= options_.max_reports)
      report_(std::string("warning: ") + error.what() + "; line skipped");
    return;
  }
  // An end line for the epoch that just completed with every range: nothing left to do.
  if (r.anchor < 0 && a.completed_any && r.epoch == a.completed && !a.open) return;
  if (a.completed_any && r.epoch <= a.completed) {
    ++counters_.late_lines;
    if (!a.late_any || a.late_epoch != r.epoch) ++counters_.late_epochs;
    a.late_any = true;
    a.late_epoch = r.epoch;
    return;
  }
  if (a.open && r.epoch < a.epoch) {  // older than the open one: out of order
    ++counters_.late_lines;
    if (!a.late_any || a.late_epoch != r.epoch) ++counters_.late_epochs;
    a.late_any = true;
    a.late_epoch = r.epoch;
    return;
  }
  if (a.open && r.epoch > a.epoch) complete(r.agent, now);
  if (!a.open) {
    a.open = true;
    a.epoch = r.epoch;
    a.t = r.t;
    a.arrived = 0;
  }
  a.last_range = now;
  a.seen = true;
  a.stale = false;
  if (r.anchor < 0) {  // end of the epoch
    complete(r.agent, now);
    return;
  }
  ++counters_.ranges;
  double& slot = a.ranges[static_cast<std::size_t>(r.anchor)];
  if (!std::isnan(slot)) {
    ++counters_.duplicate_ranges;
    return;
  }
  slot = r.range;
  if (++a.arrived == controller_.ranges_per_epoch()) complete(r.agent, now);
}

void LiveSession::complete(int agent, double now) {
  Agent& a = agents_[static_cast<std::size_t>(agent)];
  a.open = false;
  a.completed_any = true;
  a.completed = a.epoch;
  a.last_t = a.t;
  ++counters_.epochs;
  const LiveCommand& command = controller_.step(agent, a.t, a.ranges);
  for (double& r : a.ranges) r = std::numeric_limits<double>::quiet_NaN();
  if (controller_.formation()) a.ranges[static_cast<std::size_t>(agent)] = 0.0;
  a.arrived = 0;
  if (period_ > 0.0) {
    if (!clock_started_) {
      clock_started_ = true;
      clock_start_ = now;
    }
    return;
  }
  emit(command);
}

void LiveSession::emit(const LiveCommand& command) {
  ++counters_.commands;
  if (command.status == CommandStatus::held) ++counters_.held;
  if (command.status == CommandStatus::stale) ++counters_.stale;
  if (command.status == CommandStatus::stopped) ++counters_.stopped;
  out_.clear();
  append_command_json(out_, command);
  sink_.write(out_);
  for (CommandObserver* o : observers_) o->on_command(command);
}

double LiveSession::next_deadline() const {
  double next = std::numeric_limits<double>::infinity();
  if (options_.watchdog > 0.0)
    for (const auto& a : agents_)
      if (a.seen && !a.stale) next = std::min(next, a.last_range + options_.watchdog);
  if (period_ > 0.0 && clock_started_)
    next = std::min(next, clock_start_ + static_cast<double>(sample_) * period_);
  return next;
}

void LiveSession::tick(double now) {
  if (options_.watchdog > 0.0)
    for (std::size_t k = 0; k < agents_.size(); ++k) {
      Agent& a = agents_[k];
      if (a.seen && !a.stale && now >= a.last_range + options_.watchdog) {
        a.stale = true;
        emit(controller_.zero(static_cast<int>(k), a.last_t + (now - a.last_range), CommandStatus::stale));
      }
    }
  if (!(period_ > 0.0) || !clock_started_) return;
  // Every sample due (a late wake-up catches up: each sample's command is computed and queued).
  while (now >= clock_start_ + static_cast<double>(sample_) * period_) {
    const auto ring = static_cast<std::int64_t>(delay_) + 1;
    for (std::size_t k = 0; k < agents_.size(); ++k) {
      Agent& a = agents_[k];
      if (!a.seen || a.stale) continue;
      const int agent = static_cast<int>(k);
      const double t = a.last_t + (now - a.last_range);
      controller_.command_at(agent, t, a.issued.col(sample_ % ring));
      const LiveCommand& last = controller_.last(agent);
      period_command_.t = t;
      period_command_.agent = agent;
      period_command_.estimate = last.estimate;
      period_command_.command = a.issued.col((sample_ + 1) % ring);  // computed at (sample - d) T
      period_command_.status = last.status;
      emit(period_command_);
    }
    ++sample_;
  }
}

void LiveSession::stop(double now) {
  for (std::size_t k = 0; k < agents_.size(); ++k) {
    const Agent& a = agents_[k];
    emit(controller_.zero(static_cast<int>(k), a.seen ? a.last_t + (now - a.last_range) : 0.0,
                          CommandStatus::stopped));
  }
}

}  // namespace dcoupling::runtime
