#pragma once
// Data-parallel gradient averaging as PyTorch's DDP does it, on a ProcessGroup: the parameters are grouped
// into buckets of about `bucket_bytes` (one dtype each), in reverse order of registration, roughly the
// order in which backward produces their gradients. While armed (the backward of a step's last
// micro-batch), a hook on each parameter copies its finished gradient into its bucket, and a full bucket's
// all-reduce starts at once, overlapping the rest of backward; buckets start in index order on every rank,
// so the collectives match. finish() starts the rest, waits, and writes the averaged gradients back.
#include <torch/torch.h>

#include <cstdint>
#include <mutex>
#include <vector>

#include "haar/train/process_group.h"

namespace haar {

class GradientBuckets {
 public:
  GradientBuckets(std::vector<torch::Tensor> parameters, ProcessGroup& group, std::int64_t bucket_bytes);
  ~GradientBuckets();  // removes the hooks: the model may outlive the trainer
  GradientBuckets(const GradientBuckets&) = delete;
  GradientBuckets& operator=(const GradientBuckets&) = delete;

  // Hooks copy gradients only while armed: earlier micro-batches of a step accumulate locally.
  void arm(bool armed);
  // After the armed backward: every parameter's gradient becomes its mean over the ranks. A parameter no
  // rank used keeps its gradient as it was (undefined stays undefined, as in one process).
  void finish();
  std::size_t size() const { return buckets_.size(); }

 private:
  struct Bucket {
    std::vector<std::size_t> members;  // indices into parameters_
    torch::Tensor flat;                // [sum of numel], the members' gradients back to back
    std::size_t pending = 0;           // members whose gradient has not arrived
    c10::intrusive_ptr<c10d::Work> work;
  };
  struct Slot {
    std::size_t bucket = 0;
    std::int64_t offset = 0;
    bool ready = false;
    unsigned hook = 0;
  };
  void on_gradient(std::size_t index, const torch::Tensor& grad);
  void copy_in(std::size_t index, const torch::Tensor& grad);
  void launch_ready();  // under mutex_

  std::vector<torch::Tensor> parameters_;
  std::vector<Slot> slots_;
  std::vector<Bucket> buckets_;
  ProcessGroup& group_;
  std::size_t next_launch_ = 0;
  bool armed_ = false;
  std::mutex mutex_;
};

}  // namespace haar
