#include "haar/train/local_launch.h"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <spdlog/spdlog.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <csignal>
#include <cstdlib>
#include <cstring>
#include <thread>

#include "haar/core/error.h"

namespace haar {
namespace {

std::atomic<int> g_pending_signal{0};

extern "C" void on_launcher_signal(int sig) { g_pending_signal.store(sig); }

std::string describe_status(int status) {
  if (WIFSIGNALED(status)) return "was killed by signal " + std::to_string(WTERMSIG(status)) + " (" + strsignal(WTERMSIG(status)) + ")";
  return "exited with code " + std::to_string(WEXITSTATUS(status));
}

}  // namespace

int free_tcp_port(const std::string& addr) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  if (fd < 0) throw ConfigError(std::string("haar_launch: cannot open a socket: ") + std::strerror(errno));
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = 0;
  if (::inet_pton(AF_INET, addr == "localhost" ? "127.0.0.1" : addr.c_str(), &a.sin_addr) != 1) {
    ::close(fd);
    throw ConfigError("haar_launch: --addr " + addr + " is not an IPv4 address of this machine");
  }
  socklen_t len = sizeof a;
  const bool ok = ::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0 && ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &len) == 0;
  const int err = errno;
  ::close(fd);
  if (!ok) throw ConfigError("haar_launch: no free port at " + addr + ": " + std::strerror(err) + "; give one with --port");
  return ntohs(a.sin_port);
}

int launch_local_ranks(const LocalLaunchOptions& o, const std::vector<std::string>& command) {
  if (command.empty()) throw ConfigError("haar_launch: give the command after --, e.g. haar_launch -n 2 -- build/train_vae --config configs/vae/cpu.yaml");
  const int n = o.processes;
  const int port = o.port > 0 ? o.port : free_tcp_port(o.addr);
  struct sigaction sa {};
  sa.sa_handler = on_launcher_signal;
  sigemptyset(&sa.sa_mask);
  struct sigaction old_int {}, old_term {};
  g_pending_signal.store(0);
  sigaction(SIGINT, &sa, &old_int);
  sigaction(SIGTERM, &sa, &old_term);

  std::vector<char*> argv;
  for (const std::string& a : command) argv.push_back(const_cast<char*>(a.c_str()));
  argv.push_back(nullptr);
  std::vector<pid_t> pids(static_cast<std::size_t>(n), -1);
  for (int r = 0; r < n; ++r) {
    const pid_t pid = ::fork();
    if (pid < 0) {
      spdlog::error("haar_launch: cannot start rank {}: {}", r, std::strerror(errno));
      for (const pid_t p : pids)
        if (p > 0) ::kill(p, SIGKILL);
      while (::wait(nullptr) > 0) {
      }
      sigaction(SIGINT, &old_int, nullptr);
      sigaction(SIGTERM, &old_term, nullptr);
      return 1;
    }
    if (pid == 0) {
      std::signal(SIGINT, SIG_DFL);
      std::signal(SIGTERM, SIG_DFL);
      ::setenv("RANK", std::to_string(r).c_str(), 1);
      ::setenv("LOCAL_RANK", std::to_string(r).c_str(), 1);
      ::setenv("GROUP_RANK", "0", 1);
      ::setenv("WORLD_SIZE", std::to_string(n).c_str(), 1);
      ::setenv("LOCAL_WORLD_SIZE", std::to_string(n).c_str(), 1);
      ::setenv("MASTER_ADDR", o.addr.c_str(), 1);
      ::setenv("MASTER_PORT", std::to_string(port).c_str(), 1);
      ::execvp(argv[0], argv.data());
      std::fprintf(stderr, "haar_launch: cannot run %s: %s\n", argv[0], std::strerror(errno));
      std::_Exit(127);
    }
    pids[static_cast<std::size_t>(r)] = pid;
  }
  spdlog::info("haar_launch: {} ranks of {} meeting at {}:{}", n, command.front(), o.addr, port);

  int remaining = n, result = 0;
  bool forwarded = false, stopping = false;
  std::chrono::steady_clock::time_point kill_at;
  const auto signal_alive = [&](int sig) {
    for (const pid_t p : pids)
      if (p > 0) ::kill(p, sig);
  };
  while (remaining > 0) {
    if (const int sig = g_pending_signal.exchange(0)) {
      forwarded = true;
      signal_alive(sig);
    }
    int status = 0;
    const pid_t pid = ::waitpid(-1, &status, WNOHANG);
    if (pid == 0 || (pid < 0 && errno == EINTR)) {
      if (stopping && std::chrono::steady_clock::now() >= kill_at) {
        spdlog::warn("haar_launch: ranks still running {:.0f} s after SIGTERM; killing them", o.grace_s);
        signal_alive(SIGKILL);
        stopping = false;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(20));
      continue;
    }
    if (pid < 0) break;  // no children left
    const auto it = std::find(pids.begin(), pids.end(), pid);
    if (it == pids.end()) continue;
    const int rank = static_cast<int>(it - pids.begin());
    *it = -1;
    --remaining;
    const int code = WIFSIGNALED(status) ? 128 + WTERMSIG(status) : WEXITSTATUS(status);
    if (code == 0 || result != 0) continue;
    result = code;
    if (forwarded) {
      spdlog::info("haar_launch: rank {} {} after the signal", rank, describe_status(status));
      continue;
    }
    spdlog::error("haar_launch: rank {} (pid {}) {}; stopping the other ranks", rank, pid, describe_status(status));
    signal_alive(SIGTERM);
    stopping = true;
    kill_at = std::chrono::steady_clock::now() + std::chrono::milliseconds(static_cast<std::int64_t>(o.grace_s * 1000.0));
  }
  sigaction(SIGINT, &old_int, nullptr);
  sigaction(SIGTERM, &old_term, nullptr);
  return result;
}

}  // namespace haar
