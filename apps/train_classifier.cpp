// train_classifier: train the attribute classifier that haar_sample's classifier guidance uses, in a
// trained diffusion model's latent space, from a YAML config (configs/classifier/cpu.yaml).
#include <spdlog/spdlog.h>

#include "haar/core/app.h"
#include "haar/core/config.h"
#include "haar/core/runtime.h"
#include "haar/train/classifier_training.h"

using namespace haar;

int main(int argc, char** argv) {
  CLI::App app{"train_classifier: train a noisy-map attribute classifier (length, texture, bangs) for classifier guidance"};
  CommonOptions common;
  add_common_options(app, common);
  TrainingFlags t;
  t.out = "runs/classifier";
  add_training_options(app, t, "Training config (configs/classifier/cpu.yaml)", "Run directory: checkpoints, metrics.jsonl, classifier.safetensors",
                       "Dataset (.h5) with attribute labels and its latent store; overrides data.dataset");
  std::string latents, model;
  app.add_option("--latents", latents, "Latent store (haar_data encode --out); overrides data.latents");
  app.add_option("--model", model, "Diffusion model directory whose latent space it works in; overrides model");
  return run_app(app, argc, argv, [&] {
    apply_common_options(common);
    ConfigReader root = ConfigReader::from_file(t.config);
    ClassifierTrainingConfig config = read_classifier_training_config(root);
    if (!model.empty()) config.model = model;
    if (!t.dataset.empty()) config.dataset = t.dataset;
    if (!latents.empty()) config.latents = latents;
    if (t.steps) config.train.steps = t.steps;
    config.train.seed = common.seed;
    const torch::Device device(device_name(select_device(common.device)));
    return train_classifier(config, t.out, t.resume, device) ? 0 : 130;
  });
}
