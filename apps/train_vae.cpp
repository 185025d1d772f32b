// train_vae: train the strand VAE from a YAML config (configs/vae/cpu.yaml, configs/vae/paper.yaml).
#include <spdlog/spdlog.h>

#include "haar/core/app.h"
#include "haar/core/config.h"
#include "haar/core/runtime.h"
#include "haar/train/vae_training.h"

using namespace haar;

int main(int argc, char** argv) {
  CLI::App app{"train_vae: train the strand VAE (strand <-> 64-d latent) on a hairstyle dataset"};
  CommonOptions common;
  add_common_options(app, common);
  TrainingFlags t;
  t.out = "runs/vae";
  add_training_options(app, t, "Training config (configs/vae/cpu.yaml or paper.yaml)",
                       "Run directory: checkpoints, metrics.jsonl, preview.png, vae.safetensors, report.md", "Dataset (.h5); overrides data.dataset");
  return run_app(app, argc, argv, [&] {
    apply_common_options(common);
    ConfigReader root = read_training_config(t);
    VaeTrainingConfig config = read_vae_training_config(root);
    if (!t.dataset.empty()) config.data.dataset = t.dataset;
    if (t.steps) config.train.steps = t.steps;
    config.train.time_limit_s = 60.0 * t.time_limit_minutes;
    config.train.dist_timeout_s = t.dist_timeout_s;
    config.train.seed = common.seed;
    const torch::Device device(select_device(common.device));
    const bool finished = train_vae(config, t.out, t.resume, device, common.threads);
    return finished ? 0 : 130;
  });
}
