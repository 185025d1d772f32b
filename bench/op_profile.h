#pragma once
// Self time per ATen operator on the calling thread, through RecordFunction callbacks (the same hooks
// the autograd profiler uses, stable across LibTorch 1.13 and 2.x). Kernels that fan out to the intra-op
// pool are timed as a whole on the thread that called them, which is what a forward's wall clock sees.
#include <ATen/record_function.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <map>
#include <string>
#include <vector>

namespace haar::bench {

class OpProfile {
 public:
  OpProfile() {
    current() = this;
    handle_ = at::addThreadLocalCallback(at::RecordFunctionCallback(&on_start, &on_end).scopes({at::RecordScope::FUNCTION}));
  }
  ~OpProfile() {
    at::removeCallback(handle_);
    current() = nullptr;
  }
  OpProfile(const OpProfile&) = delete;
  OpProfile& operator=(const OpProfile&) = delete;

  // The `top` operators by self time, with their share of the total and calls per `passes` forwards.
  void print(int top, int passes) const {
    std::vector<std::pair<std::string, Entry>> rows(entries_.begin(), entries_.end());
    std::sort(rows.begin(), rows.end(), [](const auto& a, const auto& b) { return a.second.self_s > b.second.self_s; });
    double total = 0;
    for (const auto& r : rows) total += r.second.self_s;
    std::printf("%-40s %12s %8s %10s\n", "operator (self time)", "ms/forward", "share", "calls/fwd");
    for (int i = 0; i < std::min<int>(top, static_cast<int>(rows.size())); ++i) {
      const Entry& e = rows[i].second;
      std::printf("%-40s %12.1f %7.1f%% %10.0f\n", rows[i].first.c_str(), 1e3 * e.self_s / passes, 100 * e.self_s / total,
                  static_cast<double>(e.calls) / passes);
    }
    std::printf("%-40s %12.1f\n", "all operators", 1e3 * total / passes);
  }

 private:
  using Clock = std::chrono::steady_clock;
  struct Entry {
    double self_s = 0;
    long calls = 0;
  };
  struct Frame {
    Clock::time_point start;
    double children_s = 0;
  };

  static OpProfile*& current() {
    static thread_local OpProfile* p = nullptr;
    return p;
  }
  static std::unique_ptr<at::ObserverContext> on_start(const at::RecordFunction&) {
    if (OpProfile* p = current()) p->stack_.push_back({Clock::now(), 0.0});
    return nullptr;
  }
  static void on_end(const at::RecordFunction& fn, at::ObserverContext*) {
    OpProfile* p = current();
    if (!p || p->stack_.empty()) return;
    const Frame f = p->stack_.back();
    p->stack_.pop_back();
    const double elapsed = std::chrono::duration<double>(Clock::now() - f.start).count();
    Entry& e = p->entries_[fn.name()];
    e.self_s += elapsed - f.children_s;
    ++e.calls;
    if (!p->stack_.empty()) p->stack_.back().children_s += elapsed;
  }

  at::CallbackHandle handle_;
  std::vector<Frame> stack_;
  std::map<std::string, Entry> entries_;
};

}  // namespace haar::bench
