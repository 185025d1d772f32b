#pragma once
// The ranks of a data-parallel run and PyTorch's c10d collectives between them.
//
// A launcher describes the run in the environment, as torchrun does (RANK, WORLD_SIZE, LOCAL_RANK,
// LOCAL_WORLD_SIZE, MASTER_ADDR, MASTER_PORT) or SLURM's srun (SLURM_PROCID, SLURM_NTASKS, SLURM_LOCALID,
// SLURM_NTASKS_PER_NODE, with MASTER_ADDR and MASTER_PORT exported by the batch script). The ranks meet at
// a c10d TCPStore (hosted by rank 0, or by torchrun's agent), check that they are WORLD_SIZE distinct ranks
// running the same config, and connect c10d's backend for their device: Gloo for CPU tensors, NCCL for
// CUDA ones (LibTorch 2.x built with CUDA). Every rank publishes a heartbeat (time and step) to the store,
// so that a rank whose collective fails or times out can say which rank is gone or behind.
#include <torch/torch.h>
#include <torch/csrc/distributed/c10d/Work.hpp>

#include <chrono>
#include <cstdint>
#include <functional>
#include <memory>
#include <optional>
#include <string>

namespace haar {

struct LaunchEnvironment {
  int rank = 0, world_size = 1;
  int local_rank = 0, local_world_size = 1;
  std::string master_addr;
  int master_port = 29500;
  bool agent_store = false;   // torchrun's agent hosts the store (TORCHELASTIC_USE_AGENT_STORE=True)
  std::string launcher;       // "torchrun" (any RANK/WORLD_SIZE launcher) or "SLURM", for messages
  std::string restart = "0";  // TORCHELASTIC_RESTART_COUNT: a restarted group uses fresh store keys
};

// The launch environment read through `getenv` (std::getenv when empty). nullopt where no launcher set
// one (neither RANK and WORLD_SIZE nor SLURM_PROCID and SLURM_NTASKS): the trainers then run as one
// process. A launcher's WORLD_SIZE=1 is a group of one, as in PyTorch (torchrun --nproc-per-node 1); a
// single SLURM task is one process.
// ConfigError naming the variable for a partial or inconsistent set. Without LOCAL_RANK /
// LOCAL_WORLD_SIZE every rank is taken to be on one machine.
std::optional<LaunchEnvironment> launch_environment(const std::function<const char*(const char*)>& getenv = {});

// Bit-level fingerprint of tensors (the sum of their bytes read as int32 words, in int64, on their device):
// equal on two ranks exactly when, barring a collision, their values are bit-identical.
std::int64_t tensor_checksum(const std::vector<torch::Tensor>& tensors);

enum class Reduction { Sum, Max };

class ProcessGroup {
 public:
  // Joins the run described by `env` for tensors on `device` (CPU: Gloo; CUDA: NCCL). `timeout` bounds
  // every wait for the other ranks: the rendezvous, each collective, and the time rank 0 alone spends on
  // checkpoints, validation and previews. `fingerprint` identifies the config; ranks that differ refuse to
  // start. DistributedError (or ConfigError for a port in use) naming the rank and the fix.
  ProcessGroup(const LaunchEnvironment& env, torch::Device device, std::chrono::milliseconds timeout,
               const std::string& fingerprint);
  ~ProcessGroup();
  ProcessGroup(const ProcessGroup&) = delete;
  ProcessGroup& operator=(const ProcessGroup&) = delete;

  int rank() const { return env_.rank; }
  int size() const { return env_.world_size; }
  bool is_main() const { return env_.rank == 0; }
  const LaunchEnvironment& environment() const { return env_; }
  const char* backend_name() const;
  std::chrono::milliseconds timeout() const { return timeout_; }

  // Collectives: every rank makes the same calls in the same order, with dense tensors on the group's
  // device. `what` names the collective in errors ("the gradient all-reduce").
  void broadcast(torch::Tensor& tensor, const char* what);  // rank 0's values, in place
  void all_reduce(torch::Tensor& tensor, Reduction op, const char* what);
  c10::intrusive_ptr<c10d::Work> all_reduce_async(torch::Tensor& tensor);  // Sum
  void wait(const c10::intrusive_ptr<c10d::Work>& work, const char* what);
  void barrier(const char* what);

  // The step this rank works on, published with its heartbeat and named in errors.
  void set_step(std::int64_t step);

 private:
  struct Impl;
  [[noreturn]] void fail(const std::string& what, const std::string& cause, bool timed_out) const;
  std::string describe_peers() const;
  // Starts a collective and waits for it; any failure becomes fail(what, …).
  void complete(const char* what, const std::function<c10::intrusive_ptr<c10d::Work>()>& start);

  LaunchEnvironment env_;
  std::chrono::milliseconds timeout_;
  std::unique_ptr<Impl> impl_;
};

}  // namespace haar
