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
  std::string config_path, out = "runs/vae", dataset;
  bool resume = false;
  std::int64_t steps = 0;
  app.add_option("--config", config_path, "Training config (configs/vae/cpu.yaml or paper.yaml)")->required();
  app.add_option("--out", out, "Run directory: checkpoints, metrics.jsonl, preview.png, vae.safetensors, report.md")
      ->capture_default_str();
  app.add_option("--data", dataset, "Dataset (.h5); overrides data.dataset");
  app.add_option("--steps", steps, "Overrides train.steps")->check(CLI::PositiveNumber);
  app.add_flag("--resume", resume, "Continue the run in --out from its newest checkpoint");
  return run_app(app, argc, argv, [&] {
    apply_common_options(common);
    ConfigReader root = ConfigReader::from_file(config_path);
    VaeTrainingConfig config = read_vae_training_config(root);
    if (!dataset.empty()) config.data.dataset = dataset;
    if (steps) config.train.steps = steps;
    config.train.seed = common.seed;
    const torch::Device device(device_name(select_device(common.device)));
    const bool finished = train_vae(config, out, resume, device, common.threads);
    return finished ? 0 : 130;
  });
}
