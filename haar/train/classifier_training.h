#pragma once
// The program behind `train_classifier`: an attribute classifier (haar/models/attribute_classifier.h) on
// noisy guide maps in a trained diffusion model's latent space, for classifier guidance at sampling.
// The same jittered, normalised maps the diffusion model was trained on, noised at log-uniform σ, with
// the dataset's attribute labels; the shared Trainer (AdamW, EMA, checkpoints, exact resume, JSONL);
// held-out accuracy per head at fixed noise levels.
#include <filesystem>
#include <string>
#include <vector>

#include "haar/models/attribute_classifier.h"
#include "haar/train/trainer.h"

namespace haar {

class ConfigReader;

struct ClassifierTrainingConfig {
  std::string model;  // diffusion model directory: its latent normalisation, guide resolution and σ_data
  std::string dataset, latents;
  int batch_size = 64;
  int max_train_hairstyles = 0;  // 0 = all
  int max_val_hairstyles = 256;
  double sigma_min = 0.02, sigma_max = 80.0;  // log-uniform training noise
  std::vector<double> val_sigmas = {0.1, 0.5, 2, 8, 32};
  AttributeClassifierOptions classifier;
  TrainConfig train;
  std::string resolved_yaml;
};

ClassifierTrainingConfig read_classifier_training_config(ConfigReader& root);

// σ = exp(ln σ_min + u·(ln σ_max − ln σ_min)) for u ∈ [0, 1).
torch::Tensor log_uniform_sigmas(const torch::Tensor& u, double sigma_min, double sigma_max);

// Trains (or, with `resume`, continues) into run_dir; writes run_dir/classifier.safetensors from the EMA
// weights. Returns false when a signal stopped it.
bool train_classifier(const ClassifierTrainingConfig& config, const std::filesystem::path& run_dir, bool resume, torch::Device device);

}  // namespace haar
