#include "haar/train/diffusion_training.h"

#include <spdlog/spdlog.h>

#include <cmath>

#include "haar/core/config.h"
#include "haar/core/device_transfer.h"
#include "haar/core/error.h"
#include "haar/core/rng.h"
#include "haar/data/dataset.h"
#include "haar/data/latent_store.h"
#include "haar/core/edm.h"
#include "haar/diffusion/generate.h"
#include "haar/models/module_state.h"
#include "haar/render/contact_sheet.h"
#include "haar/render/image.h"
#include "haar/render/strand_renderer.h"
#include "haar/text/precomputed_embeddings.h"
#include "haar/text/tokenizer.h"
#include "haar/text/minilm.h"
#include "haar/text/torchscript_encoder.h"

namespace fs = std::filesystem;

namespace haar {
namespace {

// Text sources that tokenize with the model directory's own vocab.txt.
bool uses_vocab(TextSource s) { return s == TextSource::Transformer || s == TextSource::TorchScript; }

// One split's captioned hairstyles: raw latent maps [N, C, T, T] float16, their captions flattened
// (caption k of hairstyle i is text[first[i] + k], k < count[i]) and their record indices.
struct CaptionTable {
  std::vector<std::string> text;
  std::vector<std::int64_t> first, count;
};
struct SplitMaps {
  torch::Tensor maps;
  CaptionTable captions;
  std::vector<std::size_t> records;
};


const std::vector<std::string> kDefaultPreviewPrompts = {"short straight hair", "long straight hair", "long curly hair",
                                                         "medium wavy hair with bangs"};

DiffusionDataConfig read_data_config(ConfigReader c) {
  DiffusionDataConfig d;
  d.dataset = c.get<std::string>("dataset");
  d.latents = c.get<std::string>("latents", "");
  d.batch_size = c.get_in_range("batch_size", d.batch_size, 1, 1 << 16);
  d.max_train_hairstyles = c.get_in_range("max_train_hairstyles", d.max_train_hairstyles, 0, 1 << 30);
  d.max_val_hairstyles = c.get_in_range("max_val_hairstyles", d.max_val_hairstyles, 0, 1 << 30);
  d.condition_dropout = c.get_in_range("condition_dropout", d.condition_dropout, 0.0, 1.0);
  d.sigma_density = c.get_choice("sigma_density", "cosine_interpolated", {"cosine_interpolated", "log_normal"}) == "log_normal"
                        ? SigmaDensity::LogNormal
                        : SigmaDensity::CosineInterpolated;
  d.sigma_min = c.get_in_range("sigma_min", d.sigma_min, 1e-6, 1e6);
  d.sigma_max = c.get_in_range("sigma_max", d.sigma_max, 1e-6, 1e6);
  d.p_mean = c.get_in_range("p_mean", d.p_mean, -20.0, 20.0);
  d.p_std = c.get_in_range("p_std", d.p_std, 1e-3, 20.0);
  if (d.sigma_min >= d.sigma_max) c.fail("sigma_min", "must be below sigma_max");
  c.finish();
  return d;
}

DiffusionPreviewConfig read_preview_config(ConfigReader c) {
  DiffusionPreviewConfig p;
  p.prompts = c.get<std::vector<std::string>>("prompts", kDefaultPreviewPrompts);
  p.steps = c.get_in_range("steps", p.steps, 1, 1000);
  p.cfg_scale = c.get_in_range("cfg_scale", p.cfg_scale, -100.0, 100.0);
  if (p.prompts.empty()) c.fail("prompts", "give at least one prompt");
  for (const auto& s : p.prompts)
    if (s.find_first_not_of(" \t") == std::string::npos) c.fail("prompts", "empty prompt");
  c.finish();
  return p;
}

// The conditions of every caption, computed per batch from a table of tokens (transformer: the text
// encoder is trained, so it must run inside the step) or looked up once (frozen sources).
class ConditionSource {
 public:
  // `minilm`: the loaded encoder (text = minilm), shared by every source of a run.
  ConditionSource(const DiffusionModelConfig& m, const CaptionTable& captions, const fs::path& vocab, torch::Device device,
                  MiniLMTextEncoder* minilm = nullptr)
      : source_(m.text), device_(device) {
    if (m.text == TextSource::Precomputed) {
      fixed_ = PrecomputedEmbeddings(m.embeddings).lookup(captions.text);
    } else if (m.text == TextSource::MiniLM) {
      CaptionStates states = encode_captions_cached(*minilm, captions.text);
      fixed_ = states.unique;
      minilm_row_ = states.row;
    } else {
      const WordPieceTokenizer tok(vocab);
      tokens_ = tok.batch(captions.text, m.transformer.max_length);
      if (m.text == TextSource::TorchScript) {
        TorchScriptTextEncoder enc(m.torchscript, device);
        fixed_ = enc.encode(tokens_.ids.to(device), tokens_.mask.to(device));
        if (fixed_.dim() != m.unet.context_dim)
          throw ConfigError(m.torchscript + ": the text encoder gives " + std::to_string(fixed_.dim()) +
                            "-d tokens but unet.context_dim is " + std::to_string(m.unet.context_dim));
      }
    }
    if (fixed_.context.defined()) fixed_ = fixed_.to(device);
  }
  TextCondition rows(HaarDiffusionImpl& net, const torch::Tensor& index) const {
    if (source_ == TextSource::MiniLM) {
      TextCondition c = select_rows(fixed_, minilm_row_.index_select(0, index.cpu()).to(device_));
      const std::int64_t L = c.mask.any(0).nonzero().max().item<std::int64_t>() + 1;  // trim shared padding
      c.context = c.context.slice(1, 0, L);
      c.mask = c.mask.slice(1, 0, L);
      return net.project_text(c);
    }
    if (source_ != TextSource::Transformer) return select_rows(fixed_, index.to(device_));
    torch::Tensor ids = tokens_.ids.index_select(0, index), mask = tokens_.mask.index_select(0, index);
    const std::int64_t L = mask.any(0).nonzero().max().item<std::int64_t>() + 1;  // trim shared padding
    return net.encode_tokens(ids.slice(1, 0, L).to(device_), mask.slice(1, 0, L).to(device_));
  }

 private:
  TextSource source_;
  torch::Device device_;
  TokenBatch tokens_;
  TextCondition fixed_;
  torch::Tensor minilm_row_;  // minilm: caption n's row of fixed_ (each distinct caption encoded once)
};

// In-scalp latents [M, C] of at most 128 hairstyles: what the latent normalisation is measured on.
torch::Tensor in_scalp_latents(const torch::Tensor& maps, const torch::Tensor& mask) {
  const torch::Tensor m = maps.slice(0, 0, 128).to(torch::kFloat);
  return m.permute({0, 2, 3, 1}).index({torch::indexing::Slice(), mask}).reshape({-1, m.size(1)});
}

Image preview_sheet(HaarDiffusionImpl& ema, const DiffusionTrainingConfig& c, const ConditionSource& prompts, StrandVAEImpl& vae,
                    const Head& head, const ScalpMap& guides, torch::Device device, std::int64_t step) {
  torch::NoGradGuard no_grad;
  const auto n = static_cast<std::int64_t>(c.preview.prompts.size());
  const TextCondition cond = prompts.rows(ema, torch::arange(n, torch::kLong));
  GenerateOptions g;
  g.steps = c.preview.steps;
  g.cfg_scale = c.preview.cfg_scale;
  g.seed = c.train.seed;
  std::vector<std::uint64_t> ids(c.preview.prompts.size());
  for (std::size_t i = 0; i < ids.size(); ++i) ids[i] = i;
  const torch::Tensor z = sample_latents(ema, cond, ids, g);
  std::vector<Image> cells;
  const RenderOptions ro = preview_render_options(320);
  for (std::int64_t i = 0; i < z.size(0); ++i) {
    const Strands s = decode_latent_map(vae, guides, guide_latent_map(z[i], c.model.normalizer, guides), device);
    cells.push_back(render_hair(s, &head.mesh, ro));
  }
  std::vector<std::string> labels = c.preview.prompts;
  labels.front() = "step " + std::to_string(step) + ": " + labels.front();
  return contact_sheet(cells, labels, {});
}

bool same_tensors(const TensorMap& a, const TensorMap& b) {
  if (a.size() != b.size()) return false;
  for (const auto& [name, t] : a) {
    const auto it = b.find(name);
    if (it == b.end() || !t.sizes().equals(it->second.sizes()) || !torch::equal(t, it->second)) return false;
  }
  return true;
}

// A warm start (c.init_from) takes over what the source's weights were trained against: its normalised
// latent space and its vocabulary (the rows of its token embedding), which it writes into c.model. Returns
// the new model's initial weights: the source's, plus fresh ones for modules the configured model adds.
// Everything is checked here, before the run directory is written.
struct WarmStart {
  TensorMap state;          // empty = no warm start
  bool fresh_prior = true;  // the prior mean (if configured) is new: it starts at the data mean
};

WarmStart warm_start_state(DiffusionTrainingConfig& c, const LatentStore& store) {
  DiffusionModel source(c.init_from, torch::kCPU);
  const DiffusionModelConfig& s = source.config();
  // A warm start onto the frozen encoder keeps the U-Net (its cross-attention then learns the new
  // encoder's tokens through context_proj) and leaves the source's own text encoders behind.
  const bool new_text = s.text != c.model.text && c.model.text == TextSource::MiniLM;
  if (s.normalization != c.model.normalization || (s.text != c.model.text && !new_text) || s.guide_resolution != c.model.guide_resolution)
    throw ConfigError(
        "init_from " + c.init_from +
        ": the source model's latents (normalise, guide_resolution) or text encoder differ from model:; a warm start may only add modules "
        "(or move onto text.encoder: minilm)");
  if (!same_tensors(named_state(*source.vae()), read_safetensors(store.vae_file())))
    throw ConfigError("init_from " + c.init_from + ": its VAE differs from " + store.vae_file() +
                      ", which encoded the latent store; encode the dataset with the source model's vae.safetensors");
  c.model.normalizer = s.normalizer;
  c.model.latent_scale = s.latent_scale;
  if (uses_vocab(c.model.text) && c.model.vocab.empty()) c.model.vocab = (source.dir() / "vocab.txt").string();
  HaarDiffusion net(c.model, uses_vocab(c.model.text) ? WordPieceTokenizer(c.model.vocab).size() : 0);
  TensorMap from = named_state(*source.net());
  if (new_text) {
    std::size_t left = 0;
    for (auto it = from.begin(); it != from.end();)
      if (it->first.rfind("text.", 0) == 0 || it->first.rfind("prior_text.", 0) == 0) {
        it = from.erase(it);
        ++left;
      } else {
        ++it;
      }
    spdlog::info("warm start onto {}: the source's text encoder{} ({} tensors) left behind", MiniLMTextEncoder::kName,
                 s.prior.own_text ? "s" : "", left);
  }
  const std::vector<std::string> fresh = restore_state_keeping_new(*net, from, source.dir() / "diffusion.safetensors");
  spdlog::info("warm start from {}: {} tensors copied, {} newly initialised{}{}", c.init_from, from.size(), fresh.size(),
               fresh.empty() ? "" : ", e.g. ", fresh.empty() ? "" : fresh.front());
  TensorMap state = named_state(*net);
  // A new prior encoder starts as the source's text encoder: the features the prior's loss then moves
  // for the prior alone (model.prior.text: own).
  int seeded = 0;
  for (const std::string& name : fresh) {
    if (name.rfind("prior_text.", 0) != 0) continue;
    const auto it = from.find(name.substr(std::string("prior_").size()));
    if (it == from.end() || !it->second.sizes().equals(state.at(name).sizes())) continue;
    state[name] = it->second;
    ++seeded;
  }
  if (seeded > 0) spdlog::info("warm start: the prior's text encoder starts as the source's ({} tensors)", seeded);
  return {state, std::find(fresh.begin(), fresh.end(), "prior.mean") != fresh.end()};
}

// The data's per-texel mean of the normalised guide maps, jittered as training draws them: where a fresh
// prior mean starts, so that its basis has only the conditional shifts to learn.
torch::Tensor data_mean_map(const torch::Tensor& maps, const torch::Tensor& mask, const LatentNormalizer& n, int P, std::uint64_t seed) {
  torch::NoGradGuard no_grad;
  torch::manual_seed(seed);  // each training step reseeds for itself
  const std::int64_t N = maps.size(0), k = mask.size(0) / P;
  torch::Tensor sum, count;
  for (std::int64_t s = 0; s < N; s += 256) {
    const std::int64_t e = std::min(N, s + 256);
    const auto [x0, m] = jitter_maps(maps.slice(0, s, e), mask, torch::randint(k * k, {e - s, P, P}, torch::kLong), P);
    const torch::Tensor mf = m.to(torch::kFloat);
    const torch::Tensor x = n.normalise(x0.to(torch::kFloat), m) * mf;
    sum = sum.defined() ? sum + x.sum(0) : x.sum(0);
    count = count.defined() ? count + mf.sum(0) : mf.sum(0);
  }
  return sum / count.clamp_min(1.0);
}

}  // namespace

DiffusionTrainingConfig read_diffusion_training_config(ConfigReader& root) {
  DiffusionTrainingConfig c;
  c.data = read_data_config(root.section("data", true));
  c.model = read_diffusion_model_config(root.section("model", true));
  if (c.model.text == TextSource::None)
    throw ConfigError("model.text.encoder: none is for imported models sampled from condition files; train with minilm, "
                      "transformer, precomputed or torchscript");
  c.train = read_train_config(root.section("train"));
  c.preview = read_preview_config(root.section("preview"));
  c.head = read_head_config(root.section("head"));
  c.init_from = root.get<std::string>("init_from", "");
  c.prior_only = root.get_choice("objective", "denoise", {"denoise", "prior_mean"}) == "prior_mean";
  if (c.prior_only && c.model.prior.rank <= 0) root.fail("objective", "prior_mean trains the prior mean: set model.prior.rank > 0");
  root.finish();
  c.resolved_yaml = root.resolved_yaml();
  return c;
}

namespace {

// At most max_count hairstyles (0 = all).
SplitMaps load_split(const Dataset& dataset, const LatentStore& store, Split split, int max_count) {
  SplitMaps s;
  std::vector<torch::Tensor> maps;
  for (std::size_t i = 0; i < dataset.size(); ++i) {
    const DatasetRecord& r = dataset.record(i);
    if (r.split != split || r.captions.empty()) continue;
    if (max_count > 0 && static_cast<int>(maps.size()) >= max_count) break;
    maps.push_back(store.map(i).latents.to(torch::kHalf));
    s.records.push_back(i);
    s.captions.first.push_back(static_cast<std::int64_t>(s.captions.text.size()));
    s.captions.count.push_back(static_cast<std::int64_t>(r.captions.size()));
    s.captions.text.insert(s.captions.text.end(), r.captions.begin(), r.captions.end());
  }
  if (!maps.empty()) s.maps = torch::stack(maps);
  return s;
}

// The latent store of `dataset` (`latents`, or beside it when empty), checked against the dataset's size,
// the guide resolution P (must divide its T) and the channel count.
std::unique_ptr<LatentStore> open_latent_store(const Dataset& dataset, const std::string& latents, int P, int channels) {
  const fs::path path = latents.empty() ? latent_store_path(dataset.path()) : fs::path(latents);
  if (!fs::exists(path))
    throw IoError(path.string() + ": no latent store; make it with `haar_data encode --vae VAE " + dataset.path().string() + "`");
  auto store = std::make_unique<LatentStore>(path);
  if (store->size() != dataset.size())
    throw IoError(path.string() + " holds " + std::to_string(store->size()) + " maps for " + std::to_string(dataset.size()) +
                  " hairstyles; re-run haar_data encode");
  if (store->T() % P)
    throw ConfigError("model.latents.guide_resolution " + std::to_string(P) + " must divide the latent store's T = " + std::to_string(store->T()));
  if (store->channels() != channels)
    throw ConfigError("the model has " + std::to_string(channels) + " latent channels but the latent store " + path.string() + " has " +
                      std::to_string(store->channels()));
  return store;
}

}  // namespace

torch::Tensor training_sigmas(const torch::Tensor& u, const DiffusionDataConfig& d, double sigma_data) {
  // u = 0 or 1 exactly would give σ = 0 or ∞ under the log-normal.
  const torch::Tensor uu = u.to(torch::kDouble).clamp(1e-12, 1 - 1e-12);
  if (d.sigma_density == SigmaDensity::LogNormal) {
    // z = Φ⁻¹(u) = √2·erfinv(2u − 1)
    const torch::Tensor z = torch::erfinv(uu * 2 - 1) * std::sqrt(2.0);
    return edm::sigma_log_normal(z, d.p_mean, d.p_std).to(torch::kFloat);
  }
  return edm::sigma_cosine_interpolated(uu, sigma_data, d.sigma_min, d.sigma_max).to(torch::kFloat);
}

std::pair<torch::Tensor, torch::Tensor> jitter_maps(const torch::Tensor& maps, const torch::Tensor& mask, const torch::Tensor& offsets,
                                                    int P) {
  if (maps.dim() != 4 || offsets.dim() != 3)
    throw ShapeError("jitter_maps: expected maps [B, C, T, T] and offsets [B, P, P]; got " + c10::str(maps.sizes()) + ", " +
                     c10::str(offsets.sizes()));
  const std::int64_t B = maps.size(0), C = maps.size(1), T = maps.size(2);
  if (maps.size(3) != T || T % P != 0 || mask.sizes() != torch::IntArrayRef{T, T} ||
      offsets.sizes() != torch::IntArrayRef{B, P, P})
    throw ShapeError("jitter_maps: expected maps [B, C, T, T], mask [T, T], offsets [B, P, P] with P dividing T; got " +
                     c10::str(maps.sizes()) + ", " + c10::str(mask.sizes()) + ", " + c10::str(offsets.sizes()));
  const std::int64_t k = T / P;
  const torch::Tensor a = torch::arange(P, offsets.options()).view({1, P, 1}), col = torch::arange(P, offsets.options()).view({1, 1, P});
  const torch::Tensor texel = ((a * k + offsets.div(k, "floor")) * T + col * k + offsets.remainder(k)).view({B, 1, P * P});
  const torch::Tensor latents = maps.flatten(2).gather(2, texel.to(maps.device()).expand({B, C, P * P})).view({B, C, P, P});
  const torch::Tensor m = mask.flatten().to(texel.device()).index({texel.flatten()}).view({B, 1, P, P});
  return {latents, m};
}

bool train_diffusion(const DiffusionTrainingConfig& c0, const fs::path& run_dir, bool resume, torch::Device device) {
  DiffusionTrainingConfig c = c0;
  const std::string fingerprint = c.resolved_yaml + "\ndata " + c.data.dataset + " " + c.data.latents + "\nsteps " +
                                  std::to_string(c.train.steps) + "\nseed " + std::to_string(c.train.seed) + "\nout " + run_dir.string();
  const std::shared_ptr<ProcessGroup> group = join_training_group(c.train, device, fingerprint, c.data.batch_size, "data.batch_size");
  refuse_existing_run(run_dir, resume);
  const Dataset dataset(c.data.dataset);
  const int P = c.model.guide_resolution;
  const std::unique_ptr<LatentStore> store_ptr = open_latent_store(dataset, c.data.latents, P, c.model.unet.in_channels);
  const LatentStore& store = *store_ptr;
  const int T = store.T();

  const WarmStart warm = c.init_from.empty() ? WarmStart{} : warm_start_state(c, store);
  start_run_dir(run_dir, c.resolved_yaml, group.get());
  const SplitMaps train = load_split(dataset, store, Split::Train, c.data.max_train_hairstyles);
  const SplitMaps val = load_split(dataset, store, Split::Val, c.data.max_val_hairstyles);
  if (!train.maps.defined()) throw IoError(c.data.dataset + ": no captioned training hairstyles");
  const torch::Tensor mask = store.map(0).mask;

  fs::path vocab = c.model.vocab;
  if (uses_vocab(c.model.text) && vocab.empty()) {
    vocab = run_dir / "vocab.txt";
    // Rank 0 writes it; another rank without a shared filesystem writes the same one (a function of the captions).
    if ((!group || group->is_main()) && !fs::exists(vocab)) WordPieceTokenizer::write_vocab(train.captions.text, vocab);
    if (group) group->barrier("waiting for rank 0's vocabulary");
    if (!fs::exists(vocab)) WordPieceTokenizer::write_vocab(train.captions.text, vocab);
  }
  std::int64_t vocab_size = uses_vocab(c.model.text) ? WordPieceTokenizer(vocab).size() : 0;
  std::unique_ptr<MiniLMTextEncoder> minilm;
  if (c.model.text == TextSource::MiniLM) {
    minilm = std::make_unique<MiniLMTextEncoder>(MiniLMTextEncoder::default_dir(), device, c.model.encoder_sha256);
    c.model.encoder_sha256 = minilm->sha256();
  }
  {
    const torch::Tensor texels = in_scalp_latents(train.maps, mask);
    if (c.model.latent_scale <= 0) c.model.latent_scale = c.model.denoiser.sigma_data / texels.std().item<double>();
    if (warm.state.empty())
      c.model.normalizer = c.model.normalization == LatentNormalization::Whiten
                            ? LatentNormalizer::whiten(texels, c.model.denoiser.sigma_data, c.model.whiten_floor)
                            : LatentNormalizer::scale(store.channels(), c.model.latent_scale);
  }
  spdlog::info("hairstyles: {} for training, {} held out; latents T={} → guides {}×{}, scale {:.4f}{}", train.maps.size(0),
               val.maps.defined() ? val.maps.size(0) : 0, T, P, P, c.model.latent_scale,
               c.model.normalization == LatentNormalization::Whiten ? ", whitened" : "");

  const torch::Tensor prior_mean_init = c.model.prior.rank > 0 && warm.fresh_prior
                                            ? data_mean_map(train.maps, mask, c.model.normalizer, P, derive_seed(c.train.seed, "diffusion/prior_mean"))
                                            : torch::Tensor();
  const ConditionSource conditions(c.model, train.captions, vocab, device, minilm.get());
  Trainer trainer(
      [&] {
        HaarDiffusion net(c.model, vocab_size);
        if (!warm.state.empty()) restore_state(*net, warm.state, "", c.init_from);
        if (prior_mean_init.defined()) net->prior->set_mean(prior_mean_init);
        return std::static_pointer_cast<torch::nn::Module>(net.ptr());
      },
      c.train, run_dir, device, group);
  trainer.set_run_info(c.resolved_yaml + "\n# measured latent scale: " + std::to_string(c.model.latent_scale) + "\n");
  if (resume && !trainer.resume()) spdlog::info("no checkpoint in {}; starting a new run", run_dir.string());
  auto* model = dynamic_cast<HaarDiffusionImpl*>(&trainer.model());
  auto* ema = dynamic_cast<HaarDiffusionImpl*>(&trainer.ema());
  const torch::Tensor first = torch::tensor(train.captions.first), count = torch::tensor(train.captions.count);
  const std::int64_t N = train.maps.size(0), B = c.data.batch_size, k2 = (T / P) * (T / P);
  const double sd = c.model.denoiser.sigma_data;

  // The random draws of a global batch of b hairstyles after their choice (jitter, σ, noise), in one
  // order whatever the number of ranks; a rank takes the rows of its shard.
  struct NoiseDraws {
    torch::Tensor offsets, sigma, noise;
    NoiseDraws rows(const torch::indexing::Slice& r) const { return {offsets.index({r}), sigma.index({r}), noise.index({r})}; }
  };
  const std::int64_t C = train.maps.size(1);
  const auto draw_noise = [&](std::int64_t b) {
    NoiseDraws d;
    d.offsets = torch::randint(k2, {b, P, P}, torch::kLong);
    // Stratified u: one draw per 1/b-wide stratum, in random order (lower variance than i.i.d.).
    const torch::Tensor u = ((torch::arange(b, torch::kDouble) + torch::rand({b}, torch::kDouble)) / b).index({torch::randperm(b)});
    d.sigma = to_device(training_sigmas(u, c.data, sd), device);
    d.noise = torch::randn({b, C, P, P}, torch::TensorOptions().device(device));
    return d;
  };
  const auto batch_loss = [&](HaarDiffusionImpl& net, const torch::Tensor& maps, const NoiseDraws& d, const TextCondition& cond) {
    const auto [x0, m] = jitter_maps(maps, mask, d.offsets, P);
    const torch::Tensor m_dev = to_device(m, device);
    const torch::Tensor x = c.model.normalizer.normalise(to_device(x0, device), m_dev);  // jittered on the CPU: only [B, C, P, P] moves
    return net.losses(x, d.noise, d.sigma, cond, m_dev, c.prior_only);
  };
  // What a step logs beside `loss` (the objective): its terms, when there are several.
  const auto add_terms = [&](auto& out, const DiffusionLoss& l, auto value) {
    if (l.prior.defined() && l.denoising.defined()) out["denoising"] = value(l.denoising);
    if (l.prior.defined()) out["prior"] = value(l.prior);
  };

  std::unique_ptr<ConditionSource> val_conditions;
  if (val.maps.defined()) val_conditions = std::make_unique<ConditionSource>(c.model, val.captions, vocab, device, minilm.get());
  // Held-out loss at fixed noise: comparable between steps because the seed is fixed.
  trainer.set_validation([&](torch::nn::Module&, std::int64_t) -> std::map<std::string, double> {
    if (!val.maps.defined()) return {};
    torch::NoGradGuard no_grad;
    torch::manual_seed(derive_seed(c.train.seed, "diffusion/val"));  // the next step reseeds for itself
    std::map<std::string, double> total;
    const std::int64_t n = val.maps.size(0);
    for (std::int64_t s = 0; s < n; s += B) {
      const std::int64_t e = std::min(n, s + B);
      const torch::Tensor rows = torch::tensor(std::vector<std::int64_t>(val.captions.first.begin() + s, val.captions.first.begin() + e));
      const DiffusionLoss l = batch_loss(*ema, val.maps.slice(0, s, e), draw_noise(e - s), val_conditions->rows(*ema, rows));
      const double w = static_cast<double>(e - s) / static_cast<double>(n);
      std::map<std::string, double> part{{"loss", l.total.item<double>()}};
      add_terms(part, l, [](const torch::Tensor& t) { return t.item<double>(); });
      for (const auto& [name, v] : part) total[name] += v * w;
    }
    return total;
  });

  const Head head = load_configured_head(c.head);
  const ScalpMap guides = guide_scalp(head, P);
  StrandVAE vae = load_strand_vae(store.vae_file());
  vae->to(device);
  // Precomputed embeddings exist only for the captions someone encoded: preview training captions then.
  if (c.model.text == TextSource::Precomputed) {
    const PrecomputedEmbeddings table(c.model.embeddings);
    for (auto& p : c.preview.prompts)
      if (!table.contains(p)) {
        spdlog::warn("preview prompt \"{}\" has no precomputed embedding; previewing training captions instead", p);
        c.preview.prompts.assign(train.captions.text.begin(), train.captions.text.begin() + std::min<std::size_t>(4, train.captions.text.size()));
        break;
      }
  }
  CaptionTable preview_captions;
  preview_captions.text = c.preview.prompts;
  const ConditionSource preview_conditions(c.model, preview_captions, vocab, device, minilm.get());
  trainer.set_preview([&](torch::nn::Module&, std::int64_t step) {
    write_png(run_dir / "preview.png", preview_sheet(*ema, c, preview_conditions, *vae, head, guides, device, step));
    return std::map<std::string, double>{};
  });

  const bool finished = trainer.run([&](std::int64_t, int) {
    // The trainer seeded LibTorch for this step: hairstyles, captions, jitter, σ and noise of the global
    // batch are a function of (seed, step); this rank computes its shard of it.
    const torch::Tensor idx = torch::randint(N, {B}, torch::kLong);
    const torch::Tensor caption = first.index({idx}) + (torch::rand({B}, torch::kDouble) * count.index({idx}).to(torch::kDouble)).to(torch::kLong);
    const torch::Tensor drop = torch::rand({B}) < c.data.condition_dropout;
    const NoiseDraws draws = draw_noise(B);
    const auto rows = trainer.shard(B);
    const TextCondition cond = drop_condition(conditions.rows(*model, caption.index({rows})), drop.index({rows}).to(device));
    const DiffusionLoss l = batch_loss(*model, train.maps.index_select(0, idx.index({rows})), draws.rows(rows), cond);
    LossTerms terms{{"loss", l.total}};
    add_terms(terms, l, [](const torch::Tensor& t) { return t.detach(); });
    return terms;
  });
  if (!finished) return false;
  if (!trainer.is_main()) return true;  // rank 0 writes the model
  // The guidance the previews were judged at is the one the model is meant to be sampled with.
  save_diffusion_model(run_dir / "model", c.model, *ema, store.vae_file(), vocab, c.preview.cfg_scale);
  spdlog::info("model {}", (run_dir / "model").string());
  return true;
}

}  // namespace haar
