#include "haar/train/classifier_training.h"

#include <spdlog/spdlog.h>

#include <cmath>

#include "haar/core/config.h"
#include "haar/core/error.h"
#include "haar/core/rng.h"
#include "haar/data/dataset.h"
#include "haar/data/latent_store.h"
#include "haar/diffusion/diffusion_model.h"
#include "haar/train/diffusion_training.h"

namespace fs = std::filesystem;

namespace haar {
namespace {

void read_data_section(ConfigReader c, ClassifierTrainingConfig& t) {
  t.dataset = c.get<std::string>("dataset");
  t.latents = c.get<std::string>("latents", "");
  t.batch_size = c.get_in_range("batch_size", t.batch_size, 1, 1 << 16);
  t.max_train_hairstyles = c.get_in_range("max_train_hairstyles", t.max_train_hairstyles, 0, 1 << 30);
  t.max_val_hairstyles = c.get_in_range("max_val_hairstyles", t.max_val_hairstyles, 0, 1 << 30);
  t.sigma_min = c.get_in_range("sigma_min", t.sigma_min, 1e-6, 1e6);
  t.sigma_max = c.get_in_range("sigma_max", t.sigma_max, 1e-6, 1e6);
  t.val_sigmas = c.get<std::vector<double>>("val_sigmas", t.val_sigmas);
  if (t.sigma_min >= t.sigma_max) c.fail("sigma_min", "must be below sigma_max");
  for (double s : t.val_sigmas)
    if (!(s > 0)) c.fail("val_sigmas", "noise levels must be positive");
  c.finish();
}

// Attribute labels [N, heads] of the split's hairstyles and the rows that have them.
std::pair<torch::Tensor, torch::Tensor> labels_of(const Dataset& dataset, const SplitMaps& split) {
  std::vector<std::int64_t> labels, rows;
  for (std::size_t i = 0; i < split.records.size(); ++i) {
    const auto& a = dataset.record(split.records[i]).attributes;
    if (!a) continue;
    rows.push_back(static_cast<std::int64_t>(i));
    labels.insert(labels.end(), {static_cast<std::int64_t>(a->length), static_cast<std::int64_t>(a->texture), static_cast<std::int64_t>(a->bangs)});
  }
  const auto n = static_cast<std::int64_t>(rows.size());
  return {torch::tensor(labels, torch::kLong).view({n, static_cast<std::int64_t>(attribute_heads().size())}), torch::tensor(rows, torch::kLong)};
}

std::string sigma_label(double s) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%g", s);
  return buf;
}

}  // namespace

ClassifierTrainingConfig read_classifier_training_config(ConfigReader& root) {
  ClassifierTrainingConfig c;
  c.model = root.get<std::string>("model");
  read_data_section(root.section("data", true), c);
  c.classifier = read_attribute_classifier_options(root.section("classifier"));
  c.train = read_train_config(root.section("train"));
  root.finish();
  c.resolved_yaml = root.resolved_yaml();
  return c;
}

torch::Tensor log_uniform_sigmas(const torch::Tensor& u, double sigma_min, double sigma_max) {
  const double a = std::log(sigma_min), b = std::log(sigma_max);
  return (u.to(torch::kDouble) * (b - a) + a).exp().to(torch::kFloat);
}

bool train_classifier(const ClassifierTrainingConfig& c0, const fs::path& run_dir, bool resume, torch::Device device) {
  ClassifierTrainingConfig c = c0;
  refuse_existing_run(run_dir, resume);
  const DiffusionModel model(c.model, torch::kCPU);
  const DiffusionModelConfig& mc = model.config();
  c.classifier.in_channels = mc.unet.in_channels;
  c.classifier.sigma_data = mc.denoiser.sigma_data;
  const int P = mc.guide_resolution;
  const Dataset dataset(c.dataset);
  const std::unique_ptr<LatentStore> store = open_latent_store(dataset, c.latents, P, c.classifier.in_channels);
  const int T = store->T();
  const std::int64_t k2 = (T / P) * (T / P);

  const SplitMaps train = load_split(dataset, *store, Split::Train, c.max_train_hairstyles);
  const SplitMaps val = load_split(dataset, *store, Split::Val, c.max_val_hairstyles);
  if (!train.maps.defined()) throw IoError(c.dataset + ": no captioned training hairstyles");
  const auto [train_labels, train_rows] = labels_of(dataset, train);
  if (train_rows.numel() == 0) throw IoError(c.dataset + ": no training hairstyle has attribute labels to learn");
  const torch::Tensor train_maps = train.maps.index_select(0, train_rows);
  torch::Tensor val_labels, val_maps;
  if (val.maps.defined()) {
    const auto [labels, rows] = labels_of(dataset, val);
    if (rows.numel()) val_labels = labels, val_maps = val.maps.index_select(0, rows);
  }
  const torch::Tensor mask = store->map(0).mask;
  spdlog::info("classifier: {} labelled hairstyles for training, {} held out; guides {}×{} in {}'s latent space", train_maps.size(0),
               val_maps.defined() ? val_maps.size(0) : 0, P, P, c.model);

  start_run_dir(run_dir, c.resolved_yaml);
  Trainer trainer([&] { return std::static_pointer_cast<torch::nn::Module>(AttributeClassifier(c.classifier).ptr()); }, c.train, run_dir, device);
  trainer.set_run_info(c.resolved_yaml);
  if (resume && !trainer.resume()) spdlog::info("no checkpoint in {}; starting a new run", run_dir.string());
  auto* net = dynamic_cast<AttributeClassifierImpl*>(&trainer.model());
  auto* ema = dynamic_cast<AttributeClassifierImpl*>(&trainer.ema());

  // Noisy normalised maps of `maps` at σ [B], with their masks; draws from LibTorch's seeded generator.
  const auto noisy = [&](const torch::Tensor& maps, const torch::Tensor& sigma) {
    const auto [x0, m] = jitter_maps(maps, mask, torch::randint(k2, {maps.size(0), P, P}, torch::kLong), P);
    const torch::Tensor x = mc.latents.normalise(x0.to(device), m.to(device));
    return std::make_pair(x + torch::randn_like(x) * sigma.to(device).view({-1, 1, 1, 1}), m.to(device));
  };

  trainer.set_validation([&](torch::nn::Module&, std::int64_t) -> std::map<std::string, double> {
    if (!val_maps.defined()) return {};
    torch::NoGradGuard no_grad;
    torch::manual_seed(derive_seed(c.train.seed, "classifier/val"));  // the next step reseeds for itself
    std::map<std::string, double> out;
    const auto& heads = attribute_heads();
    const std::int64_t n = val_maps.size(0), B = c.batch_size;
    double loss = 0;
    for (double s : c.val_sigmas) {
      std::vector<double> correct(heads.size(), 0.0);
      for (std::int64_t i = 0; i < n; i += B) {
        const std::int64_t e = std::min(n, i + B);
        const torch::Tensor sigma = torch::full({e - i}, s, torch::kFloat);
        const auto [x, m] = noisy(val_maps.slice(0, i, e), sigma);
        const torch::Tensor logits = ema->forward(x, sigma.to(device), m).cpu(), labels = val_labels.slice(0, i, e);
        loss += attribute_cross_entropy(logits, labels).item<double>() * static_cast<double>(e - i);
        for (std::size_t k = 0; k < heads.size(); ++k)
          correct[k] +=
              logits.narrow(1, heads[k].offset, heads[k].classes).argmax(1).eq(labels.select(1, static_cast<std::int64_t>(k))).sum().item<double>();
      }
      for (std::size_t k = 0; k < heads.size(); ++k) out[heads[k].name + "_acc@" + sigma_label(s)] = correct[k] / static_cast<double>(n);
    }
    out["loss"] = loss / static_cast<double>(n * static_cast<std::int64_t>(c.val_sigmas.size()));
    return out;
  });

  const std::int64_t N = train_maps.size(0), B = c.batch_size;
  const bool finished = trainer.run([&](std::int64_t, int) {
    // The trainer seeded LibTorch for this step: hairstyles, jitter, σ and noise are a function of (seed, step).
    const torch::Tensor idx = torch::randint(N, {B}, torch::kLong);
    const torch::Tensor u = (torch::arange(B, torch::kDouble) + torch::rand({B}, torch::kDouble)) / static_cast<double>(B);
    const torch::Tensor sigma = log_uniform_sigmas(u.index({torch::randperm(B)}), c.sigma_min, c.sigma_max);
    const auto [x, m] = noisy(train_maps.index_select(0, idx), sigma);
    LossTerms terms;
    terms["loss"] = attribute_cross_entropy(net->forward(x, sigma.to(device), m), train_labels.index_select(0, idx).to(device));
    return terms;
  });
  if (!finished) return false;
  save_attribute_classifier(run_dir / "classifier.safetensors", *ema, mc.latents.fingerprint());
  spdlog::info("classifier {}", (run_dir / "classifier.safetensors").string());
  return true;
}

}  // namespace haar
