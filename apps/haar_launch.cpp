// haar_launch: run a trainer as N data-parallel ranks on this machine (torchrun's environment, Gloo or NCCL).
//   haar_launch -n 2 -- build/train_diffusion --config configs/diffusion/cpu.yaml --steps 50
#include "haar/core/app.h"
#include "haar/core/logging.h"
#include "haar/train/local_launch.h"

using namespace haar;

int main(int argc, char** argv) {
  CLI::App app{"haar_launch: start a trainer as N data-parallel ranks on this machine, with torchrun's environment "
               "(RANK, WORLD_SIZE, LOCAL_RANK, LOCAL_WORLD_SIZE, MASTER_ADDR, MASTER_PORT); the run fails if a rank fails"};
  LocalLaunchOptions o;
  std::vector<std::string> command;
  std::string log_level = "info";
  app.add_option("-n,--nproc-per-node", o.processes, "Ranks to start (one per GPU with --device cuda)")
      ->capture_default_str()
      ->check(CLI::Range(1, 4096));
  app.add_option("--port", o.port, "MASTER_PORT (0 = a free port)")->capture_default_str()->check(CLI::Range(0, 65535));
  app.add_option("--grace", o.grace_s, "Seconds the other ranks get to stop after one failed, before SIGKILL")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 3600.0));
  app.add_option("--log-level", log_level, "trace|debug|info|warn|error|off")->capture_default_str();
  app.add_option("command", command, "The trainer and its flags, after --")->required();
  return run_app(app, argc, argv, [&] {
    init_logging(log_level);
    return launch_local_ranks(o, command);
  });
}
