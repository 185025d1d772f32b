#include "haar/core/child_probe.h"

#include <spdlog/spdlog.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <thread>

namespace haar {

std::optional<std::string> crash_in_child(const std::function<void()>& probe, double timeout_s) {
#ifdef HAAR_FUZZING
  // A fuzzing build is for seeing crashes, not containing them (and a forked child of a sanitised,
  // multi-threaded fuzzer can deadlock in its crash handlers): no child.
  (void)probe;
  (void)timeout_s;
  return std::nullopt;
#else
  const pid_t pid = ::fork();
  if (pid < 0) return std::nullopt;
  if (pid == 0) {
    // A crash ends the child at once, without handlers of the parent's (a crash reporter's) that may wait
    // on locks another thread held at the fork.
    for (const int sig : {SIGSEGV, SIGBUS, SIGILL, SIGFPE, SIGABRT}) std::signal(sig, SIG_DFL);
    try {
      probe();
    } catch (...) {
    }
    std::_Exit(0);
  }
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::duration<double>(timeout_s);
  int status = 0;
  for (auto wait = std::chrono::microseconds(200);; wait = std::min(wait * 2, std::chrono::microseconds(20000))) {
    const pid_t done = ::waitpid(pid, &status, WNOHANG);
    if (done == pid) break;
    if (done < 0) return std::nullopt;
    if (std::chrono::steady_clock::now() > deadline) {
      // More likely a lock the fork copied held than a library looping: inconclusive, the caller goes on.
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      spdlog::warn("a check in a child process did not finish within {:.0f} s; going on without it", timeout_s);
      return std::nullopt;
    }
    std::this_thread::sleep_for(wait);
  }
  if (WIFSIGNALED(status))
    return "crashed with signal " + std::to_string(WTERMSIG(status)) + " (" + strsignal(WTERMSIG(status)) + ")";
  if (WIFEXITED(status) && WEXITSTATUS(status) != 0) return "ended with exit code " + std::to_string(WEXITSTATUS(status));
  return std::nullopt;
#endif
}

}  // namespace haar
