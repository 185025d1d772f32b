#pragma once
// The strand VAE training program behind `train_vae`: strands from a dataset's hair maps, the shared
// Trainer, validation (point error per texture class), previews, and the final model + error report.
#include <filesystem>
#include <map>
#include <string>

#include "haar/geometry/head_config.h"
#include "haar/models/strand_loss.h"
#include "haar/models/strand_vae.h"
#include "haar/train/trainer.h"

namespace haar {

class ConfigReader;

struct VaeDataConfig {
  std::string dataset;
  int per_hairstyle = 400;
  int max_train_hairstyles = 0;
  int max_val_hairstyles = 40;
  int batch_size = 256;
};

struct VaeTrainingConfig {
  VaeDataConfig data;
  StrandVAEOptions model;
  StrandLossWeights loss;
  TrainConfig train;
  HeadConfig head;
  std::string resolved_yaml;  // the whole config as read, stored with checkpoints and the model
};

// Reads every section of a configs/vae/*.yaml file and rejects unknown keys.
VaeTrainingConfig read_vae_training_config(ConfigReader& root);

// Point error of reconstructions (decode(μ)), millimetres, over all points but the root.
struct ReconstructionError {
  double mean_mm = 0, p95_mm = 0;
  std::int64_t strands = 0;
};
// Per texture name ("straight", …) and "all".
using ErrorTable = std::map<std::string, ReconstructionError>;

// Runs (or, with `resume`, continues) training into `run_dir`; writes run_dir/vae.safetensors (EMA
// weights) and run_dir/report.{json,md} (error table on held-out hairstyles). Returns false when a
// signal stopped it (a checkpoint was written; run again with resume).
bool train_vae(const VaeTrainingConfig& config, const std::filesystem::path& run_dir, bool resume,
               torch::Device device, int threads);

}  // namespace haar
