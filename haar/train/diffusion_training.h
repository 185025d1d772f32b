#pragma once
// The diffusion training program behind `train_diffusion`: jittered guide maps from a dataset's latent
// store, a random caption per hairstyle per step with condition dropout, the shared Trainer, validation
// loss, preview renders of samples for fixed prompts, and the final model directory.
#include <filesystem>
#include <memory>
#include <string>
#include <vector>

#include "haar/data/dataset.h"
#include "haar/diffusion/diffusion_model.h"
#include "haar/geometry/head_config.h"
#include "haar/train/trainer.h"

namespace haar {

class ConfigReader;

enum class SigmaDensity { CosineInterpolated, LogNormal };

struct DiffusionDataConfig {
  std::string dataset;
  std::string latents;  // latent store; empty = <dataset stem>.latents.h5
  int batch_size = 16;
  int max_train_hairstyles = 0;  // 0 = all
  int max_val_hairstyles = 64;
  double condition_dropout = 0.1;  // per sample, to the null condition (for CFG)
  SigmaDensity sigma_density = SigmaDensity::CosineInterpolated;
  double sigma_min = 1e-3, sigma_max = 1e3;  // cosine-interpolated range
  double p_mean = -1.2, p_std = 1.2;         // log-normal
};

struct DiffusionPreviewConfig {
  std::vector<std::string> prompts;
  int steps = 25;
  double cfg_scale = 1.5;
};

struct DiffusionTrainingConfig {
  DiffusionDataConfig data;
  DiffusionModelConfig model;
  TrainConfig train;
  DiffusionPreviewConfig preview;
  HeadConfig head;
  // Warm start: a model directory (train_diffusion's run/model) whose weights, latent normalisation and
  // vocabulary a new run starts from; modules the configured model adds keep their initialisation.
  std::string init_from;
  // objective: prior_mean trains only the prior mean (model.prior) and the text encoder, against the clean
  // maps, without evaluating the U-Net: a quick first stage before the full objective (`denoise`).
  bool prior_only = false;
  std::string resolved_yaml;
};

DiffusionTrainingConfig read_diffusion_training_config(ConfigReader& root);

// Draws training noise levels from u ∈ [0, 1) (one per sample): the inverse CDF of the density.
torch::Tensor training_sigmas(const torch::Tensor& u, const DiffusionDataConfig& d, double sigma_data);

// Stratified jitter of a batch of latent maps (haar-python-reference §1.5) on tensors: maps [B, C, T, T],
// mask [T, T] bool, offsets [B, P, P] int64 in [0, k²) with k = T/P. Returns ([B, C, P, P], [B, 1, P, P]).
std::pair<torch::Tensor, torch::Tensor> jitter_maps(const torch::Tensor& maps, const torch::Tensor& mask,
                                                    const torch::Tensor& offsets, int P);

// Runs (or, with `resume`, continues) training into `run_dir`; writes run_dir/model/ (a model directory,
// diffusion_model.h). Returns false when a signal stopped it.
bool train_diffusion(const DiffusionTrainingConfig& config, const std::filesystem::path& run_dir, bool resume,
                     torch::Device device);

}  // namespace haar
