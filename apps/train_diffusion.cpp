// train_diffusion: train the text-conditioned latent diffusion model from a YAML config
// (configs/diffusion/cpu.yaml, configs/diffusion/paper.yaml).
#include <spdlog/spdlog.h>

#include "haar/core/app.h"
#include "haar/core/config.h"
#include "haar/core/runtime.h"
#include "haar/train/diffusion_training.h"

using namespace haar;

int main(int argc, char** argv) {
  CLI::App app{"train_diffusion: train the text-conditioned diffusion model on a dataset's latent hair maps"};
  CommonOptions common;
  add_common_options(app, common);
  TrainingFlags t;
  t.out = "runs/diffusion";
  add_training_options(app, t, "Training config (configs/diffusion/cpu.yaml or paper.yaml)",
                       "Run directory: checkpoints, metrics.jsonl, preview.png, model/",
                       "Dataset (.h5) with its latent store; overrides data.dataset");
  std::string latents;
  app.add_option("--latents", latents, "Latent store (haar_data encode --out); overrides data.latents");
  return run_app(app, argc, argv, [&] {
    apply_common_options(common);
    ConfigReader root = read_training_config(t);
    DiffusionTrainingConfig config = read_diffusion_training_config(root);
    if (!t.dataset.empty()) config.data.dataset = t.dataset;
    if (!latents.empty()) config.data.latents = latents;
    if (t.steps) config.train.steps = t.steps;
    config.train.time_limit_s = 60.0 * t.time_limit_minutes;
    config.train.dist_timeout_s = t.dist_timeout_s;
    config.train.seed = common.seed;
    const torch::Device device(select_device(common.device));
    return train_diffusion(config, t.out, t.resume, device) ? 0 : 130;
  });
}
