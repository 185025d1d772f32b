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
  std::string config_path, out = "runs/diffusion", dataset, latents;
  bool resume = false;
  std::int64_t steps = 0;
  app.add_option("--config", config_path, "Training config (configs/diffusion/cpu.yaml or paper.yaml)")->required();
  app.add_option("--out", out, "Run directory: checkpoints, metrics.jsonl, preview.png, model/")->capture_default_str();
  app.add_option("--data", dataset, "Dataset (.h5) with its latent store; overrides data.dataset");
  app.add_option("--latents", latents, "Latent store (haar_data encode --out); overrides data.latents");
  app.add_option("--steps", steps, "Overrides train.steps")->check(CLI::PositiveNumber);
  app.add_flag("--resume", resume, "Continue the run in --out from its newest checkpoint");
  return run_app(app, argc, argv, [&] {
    apply_common_options(common);
    ConfigReader root = ConfigReader::from_file(config_path);
    DiffusionTrainingConfig config = read_diffusion_training_config(root);
    if (!dataset.empty()) config.data.dataset = dataset;
    if (!latents.empty()) config.data.latents = latents;
    if (steps) config.train.steps = steps;
    config.train.seed = common.seed;
    const torch::Device device(device_name(select_device(common.device)));
    return train_diffusion(config, out, resume, device) ? 0 : 130;
  });
}
