#include "console.hpp"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <memory>

namespace dcoupling::cli {
namespace {
bool quiet_flag = false;
}  // namespace

bool quiet() { return quiet_flag; }
void set_quiet(bool q) { quiet_flag = q; }

std::string scenario_stem(const std::string& path) {
  return path == "-" ? std::string("stdin") : std::filesystem::path(path).stem().string();
}

std::string format_seconds(double seconds) {
  const long s = std::lround(std::max(0.0, seconds));
  if (s < 60) return std::to_string(s) + " s";
  const long sec = s % 60;
  return std::to_string(s / 60) + " min " + (sec < 10 ? "0" : "") + std::to_string(sec) + " s";
}

ProgressLine::ProgressLine(std::string label, double show_after_seconds)
    : label_(std::move(label)),
      show_after_(show_after_seconds),
      enabled_(!quiet() && ::isatty(STDERR_FILENO)),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {}

// A job that ends early (a run that converged) takes its unfinished line away.
ProgressLine::~ProgressLine() { clear(); }

void ProgressLine::update(std::size_t done, std::size_t total) {
  if (!enabled_ || total == 0) return;
  done_ = std::min(done, total);
  total_ = total;
  const auto now = std::chrono::steady_clock::now();
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  if (!shown_) {
    // Show a long job once its projected length is known well enough (after 0.3 s).
    if (show_after_ > 0 && (elapsed < 0.3 || done_ == 0 || elapsed * total_ / done_ < show_after_)) return;
    shown_ = true;
  } else if (done_ != total_ && std::chrono::duration<double>(now - last_draw_).count() < 0.1) {
    return;  // at most ten redraws a second
  }
  last_draw_ = now;
  draw();
  if (done_ == total_) {
    std::cerr << "\n" << std::flush;
    drawn_ = false;
    enabled_ = false;
  }
}

void ProgressLine::draw() {
  const double elapsed = std::chrono::duration<double>(std::chrono::steady_clock::now() - start_).count();
  const int width = 30;
  const int filled = static_cast<int>(width * done_ / total_);
  std::string text = "\r\033[K" + label_ + " [" + std::string(filled, '#') +
                     std::string(width - filled, '.') + "] " + std::to_string(done_) + "/" +
                     std::to_string(total_);
  if (done_ > 0 && done_ < total_)
    text += ", " +
            format_seconds(elapsed * static_cast<double>(total_ - done_) / static_cast<double>(done_)) +
            " left";
  std::cerr << text << std::flush;
  drawn_ = true;
}

void ProgressLine::clear() {
  if (!drawn_) return;
  std::cerr << "\r\033[K" << std::flush;
  drawn_ = false;
}

void ProgressLine::redraw() {
  if (enabled_ && shown_ && !drawn_) draw();
}

std::function<void(std::size_t, std::size_t)> terminal_progress(const char* label) {
  auto line = std::make_shared<ProgressLine>(label);
  if (!line->enabled()) return {};
  return [line](std::size_t done, std::size_t total) { line->update(done, total); };
}

AboveProgress::AboveProgress(std::ostream& target, ProgressLine& line)
    : buffer_(target.rdbuf(), line), stream_(&buffer_) {}

AboveProgress::~AboveProgress() { stream_.flush(); }

int AboveProgress::Buffer::overflow(int c) {
  if (c == traits_type::eof()) return traits_type::not_eof(c);
  if (at_line_start_) line_.clear();
  at_line_start_ = c == '\n';
  return target_->sputc(static_cast<char>(c));
}

int AboveProgress::Buffer::sync() {
  const int r = target_->pubsync();
  if (at_line_start_) line_.redraw();
  return r;
}

}  // namespace dcoupling::cli
