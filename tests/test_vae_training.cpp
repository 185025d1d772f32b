// train_vae end to end on a tiny dataset: the loss drops, the model file and error report appear, and
// the saved model reloads with the same outputs.
#include <catch2/catch.hpp>
#include <fstream>
#include <nlohmann/json.hpp>

#include "haar/core/config.h"
#include "haar/train/vae_training.h"
#include "test_util.h"
#include "tiny_dataset.h"

TEST_CASE("train_vae: a tiny VAE trains on a tiny dataset", "[vae][train]") {
  const auto dir = haar::testing::test_dir("vae_training");
  haar::ConfigReader root = haar::ConfigReader::from_string(
      "data: {dataset: " + haar::testing::tiny_dataset(dir).string() + ", per_hairstyle: 300, max_val_hairstyles: 1, batch_size: 64}\n"
      "model: {encoder: conv, decoder: mlp, encoder_width: 32, decoder_width: 64, decoder_layers: 2}\n"
      "train: {steps: 60, lr: 3.0e-3, log_every: 10, checkpoint_every: 30, lr_schedule: {warmup: 0.9}}\n"
      "head: {scalp_resolution: 64, cache_dir: " + (dir / "cache").string() + "}\n",
      "tiny.yaml");
  const haar::VaeTrainingConfig config = haar::read_vae_training_config(root);
  REQUIRE(haar::train_vae(config, dir / "run", false, torch::kCPU, 2));

  std::ifstream log(dir / "run" / "metrics.jsonl");
  std::vector<double> losses, positions;
  for (std::string line; std::getline(log, line);) {
    const auto j = nlohmann::json::parse(line);
    if (!j.contains("loss")) continue;
    losses.push_back(j["loss"].get<double>());
    positions.push_back(j["position"].get<double>());
  }
  REQUIRE(losses.size() == 6);
  CHECK(losses.back() < 0.8 * losses.front());
  CHECK(positions.back() < 0.2 * positions.front());

  const auto report = nlohmann::json::parse(haar::testing::read_text(dir / "run" / "report.json"));
  CHECK(report["errors_mm"]["all"]["strands"].get<int>() == 300);
  CHECK(report["errors_mm"]["all"]["mean"].get<double>() > 0.0);

  haar::StrandVAE loaded = haar::load_strand_vae(dir / "run" / "vae.safetensors");
  torch::NoGradGuard no_grad;
  const torch::Tensor z = torch::randn({3, 64});
  const torch::Tensor a = loaded->decode(z);
  haar::StrandVAE again = haar::load_strand_vae(dir / "run" / "vae.safetensors");
  CHECK(torch::equal(a, again->decode(z)));
  CHECK_THROWS_WITH(haar::train_vae(config, dir / "run", false, torch::kCPU, 2), Catch::Contains("--resume"));
}

TEST_CASE("train_vae: a pca codec is fitted in closed form, without checkpoints", "[vae][train][pca]") {
  const auto dir = haar::testing::test_dir("vae_training_pca");
  haar::ConfigReader root = haar::ConfigReader::from_string("data: {dataset: " + haar::testing::tiny_dataset(dir).string() +
                                                                ", per_hairstyle: 300, max_val_hairstyles: 1}\n"
                                                                "model: {encoder: pca, decoder: pca, latent: 16}\n"
                                                                "head: {scalp_resolution: 64, cache_dir: " +
                                                                (dir / "cache").string() + "}\n",
                                                            "pca.yaml");
  const haar::VaeTrainingConfig config = haar::read_vae_training_config(root);
  REQUIRE(haar::train_vae(config, dir / "run", false, torch::kCPU, 2));
  CHECK_FALSE(std::filesystem::exists(dir / "run" / "checkpoints"));
  CHECK(std::filesystem::exists(dir / "run" / "preview.png"));
  const auto report = nlohmann::json::parse(haar::testing::read_text(dir / "run" / "report.json"));
  // 16 of 297 directions of a few hundred strands of one tiny dataset: millimetre-level on held-out strands.
  CHECK(report["errors_mm"]["all"]["mean"].get<double>() < 5.0);
  haar::StrandVAE loaded = haar::load_strand_vae(dir / "run" / "vae.safetensors");
  CHECK(loaded->is_pca());
}
