#pragma once
// The training loop shared by the strand VAE and the diffusion model: AdamW, InverseLR warm-up, EMA
// warm-up, gradient clipping and accumulation, atomic checkpoints (every N steps, at the end, on
// SIGINT/SIGTERM; last K kept), exact resume, a JSONL metrics log, progress, validation and preview hooks.
//
// Randomness is stateless: before the work of step k the trainer seeds LibTorch's generator with
// derive_seed(seed, "train/step", k), and batch functions draw their data from (seed, k) the same way,
// so a resumed run repeats exactly what the uninterrupted run would have done — no RNG state to save.
//
// Data parallel (a ProcessGroup given): every rank starts from rank 0's parameters, draws the random
// numbers of each whole global batch and computes the rows of its shard (shard()), so that the run does not
// depend on the number of ranks; gradients are averaged in buckets during backward (GradientBuckets), loss
// terms averaged before logging, and a stop (signal, time limit) agreed on by all ranks. Rank 0 alone writes
// checkpoints, metrics and previews; at each checkpoint the ranks check that their parameters are
// bit-identical.
#include <torch/torch.h>

#include <filesystem>
#include <functional>
#include <map>
#include <memory>
#include <optional>
#include <set>
#include <string>

#include "haar/core/precision.h"
#include "haar/train/gradient_buckets.h"
#include "haar/train/process_group.h"
#include "haar/train/schedules.h"

namespace haar {

class ConfigReader;

struct TrainConfig {
  std::int64_t steps = 1000;
  int grad_accumulation = 1;  // micro-batches per optimizer step
  double lr = 1e-4;
  double beta1 = 0.95, beta2 = 0.999, eps = 1e-6, weight_decay = 1e-3;
  double grad_clip = 1.0;  // global L2 norm; 0 = off
  InverseLrParams lr_schedule;
  EmaWarmupParams ema;
  std::int64_t log_every = 10;
  std::int64_t checkpoint_every = 500;
  int keep_checkpoints = 3;
  std::int64_t validate_every = 0;  // 0 = only at the end
  std::int64_t preview_every = 0;   // 0 = only at the end
  std::uint64_t seed = 0;
  // bf16: the loss is computed under autocast (matrix products and convolutions in bfloat16; weights,
  // gradients, optimizer state and EMA stay float32). For GPUs with bf16 tensor cores.
  Precision precision = Precision::FP32;
  // Seconds of training after which run() ends at the next finished step as if it were the last (a
  // checkpoint, validation, preview, and the caller writes its model); 0 = none. Set by --time-limit.
  double time_limit_s = 0;
  // Data parallel: the gradient all-reduce's bucket size (PyTorch DDP's bucket_cap_mb), and how long a rank
  // waits for the others before it stops with an error naming them (set by --dist-timeout).
  double bucket_mb = 25;
  double dist_timeout_s = 1800;
};

// Reads (and finishes) a `train:` section.
TrainConfig read_train_config(ConfigReader section);

// A new run refuses a directory that already holds checkpoints (ConfigError naming --resume).
void refuse_existing_run(const std::filesystem::path& run_dir, bool resume);
// Creates the run directory with the resolved config as config.yaml; call it once the inputs are
// checked, so a bad path leaves no run directory behind. In a data-parallel run (group) rank 0 writes it
// and the others wait for it.
void start_run_dir(const std::filesystem::path& run_dir, const std::string& resolved_yaml, ProcessGroup* group = nullptr);

// The process group of a data-parallel run where a launcher's environment describes one (nullptr
// otherwise), for `device` (CUDA: this rank's LOCAL_RANK device). The ranks check that they run the
// same `fingerprint` (the resolved config and the flags that change the run) and that `global_batch`
// splits evenly over them (ConfigError naming `batch_key`). Non-zero ranks log warnings and errors only.
std::shared_ptr<ProcessGroup> join_training_group(const TrainConfig& config, torch::Device& device, const std::string& fingerprint,
                                                  std::int64_t global_batch, const std::string& batch_key);

// Loss terms of one micro-batch: "loss" (required, with a graph) plus any others to log.
using LossTerms = std::map<std::string, torch::Tensor>;

class Trainer {
 public:
  using ModelFactory = std::function<std::shared_ptr<torch::nn::Module>()>;
  // (step, micro-batch index) -> loss terms computed with `model` (the trainable one).
  using LossFn = std::function<LossTerms(std::int64_t step, int micro)>;
  // Called with the EMA model (eval mode, no grad) and the step; returns metrics to log.
  using HookFn = std::function<std::map<std::string, double>(torch::nn::Module& ema, std::int64_t step)>;

  // Builds the trained model and its EMA copy from `make_model` (same architecture, EMA starts equal).
  Trainer(const ModelFactory& make_model, const TrainConfig& config, const std::filesystem::path& run_dir,
          torch::Device device, std::shared_ptr<ProcessGroup> group = nullptr);
  ~Trainer();

  torch::nn::Module& model() { return *model_; }
  torch::nn::Module& ema() { return *ema_; }
  std::shared_ptr<torch::nn::Module> model_ptr() { return model_; }
  std::shared_ptr<torch::nn::Module> ema_ptr() { return ema_; }
  std::int64_t step() const { return step_; }
  // Rank 0 of a data-parallel run, or the only process: the one that writes files.
  bool is_main() const { return !group_ || group_->is_main(); }
  // This rank's rows [start, end) of a global batch of `global` samples (all of them in one process).
  torch::indexing::Slice shard(std::int64_t global) const;

  void set_validation(HookFn f) { validate_ = std::move(f); }
  void set_preview(HookFn f) { preview_ = std::move(f); }
  // Text stored with every checkpoint (e.g. the resolved YAML config), so a run documents itself.
  void set_run_info(std::string text) { run_info_ = std::move(text); }

  // Restores the newest complete checkpoint in the run directory (model, EMA, optimizer, step, EMA
  // count), after removing the temporaries of checkpoints whose writer was killed. Returns false when
  // there is none. Throws IoError for a damaged one.
  bool resume();

  // Trains up to config.steps. Returns true when it reached the end, false when a signal stopped it
  // (after writing a checkpoint of the last finished step).
  bool run(const LossFn& loss);

  // Writes a checkpoint of the current state now.
  std::filesystem::path save_checkpoint();

  // Checkpoint directories in the run directory, oldest first.
  std::vector<std::filesystem::path> checkpoints() const;

 private:
  void remove_stale_temporaries() const;
  // Data parallel: the ranks agree on the step and take rank 0's parameters, buffers and EMA.
  void synchronise_ranks();
  // Data parallel: averages the loss terms over the ranks (in place).
  void reduce_metrics(std::map<std::string, double>& logged);
  // Whether any rank saw each of two conditions (a stop signal, the time limit).
  std::pair<bool, bool> any_rank(bool a, bool b);
  // Drops metrics.jsonl lines of steps after step_ and notes which hooks logged at step_.
  void trim_metrics_log();
  void optimizer_step(const LossFn& loss, std::map<std::string, double>& logged);
  void update_ema();
  void log_metrics(const std::map<std::string, double>& metrics);
  void run_hook(const HookFn& hook, const char* what);

  TrainConfig config_;
  std::filesystem::path run_dir_;
  torch::Device device_;
  std::shared_ptr<torch::nn::Module> model_, ema_;
  std::unique_ptr<torch::optim::AdamW> optimizer_;
  std::shared_ptr<ProcessGroup> group_;
  std::unique_ptr<GradientBuckets> buckets_;
  std::int64_t step_ = 0, ema_updates_ = 0;
  HookFn validate_, preview_;
  std::string run_info_;
  // Set by resume(): the hooks ("val", "preview") that logged at the resumed step.
  std::optional<std::set<std::string>> hooks_logged_;
};

}  // namespace haar
