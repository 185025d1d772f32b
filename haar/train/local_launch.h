#pragma once
// haar_launch's engine: the ranks of a data-parallel run on this machine, started the way torchrun's
// standalone mode starts them. Each rank is `command` with torchrun's environment (RANK, WORLD_SIZE,
// LOCAL_RANK, LOCAL_WORLD_SIZE, MASTER_ADDR, MASTER_PORT); SIGINT and SIGTERM reach every rank; when one
// fails the others are stopped (SIGTERM, then SIGKILL after a grace period), and the launch fails with it.
#include <string>
#include <vector>

namespace haar {

struct LocalLaunchOptions {
  int processes = 2;
  int port = 0;  // MASTER_PORT; 0: a port free on this machine at start
  std::string addr = "127.0.0.1";
  double grace_s = 30;  // after a rank failed: seconds the others get to stop after SIGTERM, before SIGKILL
};

// Runs `command` (argv; command[0] is looked up on PATH) once per rank and waits for all of them. Returns 0
// when every rank succeeded, else the exit status of the first rank that failed (128 + N for one killed
// by signal N). ConfigError for an empty command or a port that cannot be found.
int launch_local_ranks(const LocalLaunchOptions& options, const std::vector<std::string>& command);

// A TCP port that nothing listens on at `addr` now (the kernel's choice).
int free_tcp_port(const std::string& addr);

}  // namespace haar
