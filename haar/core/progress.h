#pragma once
// A progress bar with rate and ETA on a terminal; when stderr is not a terminal (CI, nohup, pipes) it
// logs one line every `log_interval` seconds instead, so logs stay readable.
#include <chrono>
#include <cstdint>
#include <string>

namespace haar {

class Progress {
 public:
  Progress(std::string label, std::int64_t total, double log_interval_s = 10.0);
  ~Progress();  // finishes the line if done() was not called

  void tick(std::int64_t n = 1);
  void set(std::int64_t current);
  // Starts from `current` already done (a resumed job): the rate and ETA count only the work from here.
  void resume_at(std::int64_t current);
  // Extra text shown after the bar, e.g. "loss 0.0123".
  void set_postfix(std::string text) { postfix_ = std::move(text); }
  void done();

  // "1h02m", "3m07s", "12.3s": human durations for ETAs and summaries.
  static std::string format_duration(double seconds);
  // The line as it would be printed (exposed for tests).
  std::string render_line(double elapsed_s) const;

 private:
  void maybe_draw(bool force);

  std::string label_, postfix_;
  std::int64_t total_, current_ = 0, base_ = 0;
  double log_interval_s_;
  bool tty_, finished_ = false;
  std::chrono::steady_clock::time_point start_, last_draw_;
};

}  // namespace haar
