#include "haar/core/progress.h"

#include <spdlog/spdlog.h>
#include <unistd.h>

#include <algorithm>
#include <cstdio>

namespace haar {

Progress::Progress(std::string label, std::int64_t total, double log_interval_s)
    : label_(std::move(label)),
      total_(std::max<std::int64_t>(total, 0)),
      log_interval_s_(log_interval_s),
      // A bar is info: below the log level (--log-level warn, the other ranks of a data-parallel run) there is none.
      tty_(::isatty(STDERR_FILENO) != 0 && spdlog::should_log(spdlog::level::info)),
      start_(std::chrono::steady_clock::now()),
      last_draw_(start_) {}

Progress::~Progress() {
  if (!finished_) done();
}

void Progress::tick(std::int64_t n) { set(current_ + n); }

void Progress::resume_at(std::int64_t current) {
  current_ = base_ = std::min(current, total_ > 0 ? total_ : current);
}

void Progress::set(std::int64_t current) {
  current_ = std::min(current, total_ > 0 ? total_ : current);
  maybe_draw(false);
}

std::string Progress::format_duration(double s) {
  char buf[32];
  if (!(s >= 0) || s > 1e7) return "?";
  if (s < 60) std::snprintf(buf, sizeof buf, "%.1fs", s);
  else if (s < 3600) std::snprintf(buf, sizeof buf, "%dm%02ds", int(s) / 60, int(s) % 60);
  else std::snprintf(buf, sizeof buf, "%dh%02dm", int(s) / 3600, (int(s) % 3600) / 60);
  return buf;
}

std::string Progress::render_line(double elapsed) const {
  const double frac = total_ > 0 ? double(current_) / double(total_) : 0.0;
  // Work done before the first update (a resumed run) does not count toward the rate.
  const double rate = elapsed > 0 ? double(current_ - base_) / elapsed : 0.0;
  const double eta = rate > 0 ? double(total_ - current_) / rate : -1.0;
  constexpr int kWidth = 24;
  const int filled = static_cast<int>(frac * kWidth + 1e-9);
  std::string bar(static_cast<std::size_t>(filled), '#');
  bar.resize(kWidth, '.');
  char buf[256];
  std::snprintf(buf, sizeof buf, "%s [%s] %3d%% %lld/%lld %.3g it/s elapsed %s ETA %s", label_.c_str(), bar.c_str(),
                static_cast<int>(frac * 100), static_cast<long long>(current_), static_cast<long long>(total_), rate,
                format_duration(elapsed).c_str(), current_ >= total_ ? "0s" : format_duration(eta).c_str());
  std::string line = buf;
  if (!postfix_.empty()) line += " | " + postfix_;
  return line;
}

void Progress::maybe_draw(bool force) {
  const auto now = std::chrono::steady_clock::now();
  const double since = std::chrono::duration<double>(now - last_draw_).count();
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  if (tty_) {
    // Redraw at most 10 times a second: terminal writes are slow next to a fast loop.
    if (!force && since < 0.1) return;
    std::fprintf(stderr, "\r\033[K%s", render_line(elapsed).c_str());
    std::fflush(stderr);
  } else {
    if (!force && since < log_interval_s_) return;
    spdlog::info("{}", render_line(elapsed));
  }
  last_draw_ = now;
}

void Progress::done() {
  if (finished_) return;
  finished_ = true;
  maybe_draw(true);
  if (tty_) std::fprintf(stderr, "\n");
}

}  // namespace haar
