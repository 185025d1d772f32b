#include "haar/diffusion/diffusion_model.h"

#include <spdlog/spdlog.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <sstream>

#include "haar/core/atomic_file.h"
#include "haar/core/config.h"
#include "haar/core/error.h"
#include "haar/core/runtime.h"
#include "haar/core/safetensors.h"
#include "haar/core/utf8.h"
#include "haar/models/module_state.h"
#include "haar/text/minilm.h"
#include "haar/text/precomputed_embeddings.h"
#include "haar/text/tokenizer.h"
#include "haar/text/torchscript_encoder.h"

namespace fs = std::filesystem;

namespace haar {
namespace {

const std::vector<std::string> kTextSources = {"transformer", "precomputed", "torchscript", "none", "minilm"};
const std::vector<std::string> kWeightings = {"soft_min_snr", "min_snr", "snr", "uniform"};

std::string text_source_name(TextSource s) { return kTextSources[static_cast<std::size_t>(s)]; }

edm::Weighting weighting_from(const std::string& s) {
  if (s == "min_snr") return edm::Weighting::MinSnr;
  if (s == "snr") return edm::Weighting::Snr;
  if (s == "uniform") return edm::Weighting::Uniform;
  return edm::Weighting::SoftMinSnr;
}

YAML::Node ints(const std::vector<int>& v) {
  YAML::Node n(YAML::NodeType::Sequence);
  for (int x : v) n.push_back(x);
  n.SetStyle(YAML::EmitterStyle::Flow);
  return n;
}

}  // namespace

DiffusionModelConfig read_diffusion_model_config(ConfigReader c) {
  DiffusionModelConfig m;
  m.unet = read_unet_options(c.section("unet"));
  {
    ConfigReader t = c.section("text");
    const std::string source = t.get_choice("encoder", "transformer", kTextSources);
    m.text = static_cast<TextSource>(std::find(kTextSources.begin(), kTextSources.end(), source) - kTextSources.begin());
    m.vocab = t.get<std::string>("vocab", "");
    m.transformer = read_text_transformer_options(t);
    m.embeddings = t.get<std::string>("embeddings", "");
    m.torchscript = t.get<std::string>("module", "");
    m.max_tokens = m.transformer.max_length;
    m.encoder_sha256 = t.get<std::string>("encoder_sha256", "");
    if (!m.encoder_sha256.empty() && (m.encoder_sha256.size() != 64 || m.encoder_sha256.find_first_not_of("0123456789abcdef") != std::string::npos))
      t.fail("encoder_sha256", "must be 64 lower-case hex digits (what sha256sum prints)");
    if (m.text == TextSource::Transformer && m.transformer.width != m.unet.context_dim)
      t.fail("width", "the text transformer's width " + std::to_string(m.transformer.width) +
                          " must equal unet.context_dim " + std::to_string(m.unet.context_dim));
    if (m.text == TextSource::Precomputed && m.embeddings.empty())
      t.fail("embeddings", "the precomputed text source needs an embeddings file (docs/dataset.md)");
    if (m.text == TextSource::TorchScript && (m.torchscript.empty() || m.vocab.empty()))
      t.fail("module", "the torchscript text source needs `module` (a scripted encoder) and `vocab`");
    t.finish();
  }
  {
    ConfigReader d = c.section("denoiser");
    m.denoiser.sigma_data = d.get_in_range("sigma_data", m.denoiser.sigma_data, 1e-6, 1e6);
    m.denoiser.weighting = weighting_from(d.get_choice("weighting", "soft_min_snr", kWeightings));
    m.denoiser.min_snr_gamma = d.get_in_range("min_snr_gamma", m.denoiser.min_snr_gamma, 1e-6, 1e6);
    d.retired("loss_metric", "normalised", "the latent loss metric was removed (issue 37); use a model trained without it");
    d.finish();
  }
  {
    ConfigReader l = c.section("latents");
    m.guide_resolution = l.get_in_range("guide_resolution", m.guide_resolution, 4, 256);
    m.normalization = l.get_choice("normalise", "scale", {"scale", "whiten"}) == "whiten" ? LatentNormalization::Whiten
                                                                                          : LatentNormalization::Scale;
    m.latent_scale = l.get_in_range("scale", 0.0, 0.0, 1e6);
    m.whiten_floor = l.get_in_range("whiten_floor", m.whiten_floor, 0.0, 1.0);
    l.finish();
  }
  m.prior = read_prior_mean_options(c.section("prior"));
  if (c.has("codec")) m.codec = read_strand_vae_options(c.section("codec"));
  if (m.unet.in_channels != m.unet.out_channels) c.fail("unet", "in_channels and out_channels must both be the VAE's latent size");
  const int levels = static_cast<int>(m.unet.channel_mult.size());
  if (m.guide_resolution % (1 << (levels - 1)))
    c.fail("latents", "guide_resolution " + std::to_string(m.guide_resolution) + " must be divisible by 2^(levels−1) = " +
                          std::to_string(1 << (levels - 1)));
  c.finish();
  return m;
}

std::string diffusion_model_yaml(const DiffusionModelConfig& m) {
  YAML::Node root;
  YAML::Node u = root["unet"];
  u["in_channels"] = m.unet.in_channels;
  u["out_channels"] = m.unet.out_channels;
  u["model_channels"] = m.unet.model_channels;
  u["num_res_blocks"] = m.unet.num_res_blocks;
  u["attention_resolutions"] = ints(m.unet.attention_resolutions);
  u["channel_mult"] = ints(m.unet.channel_mult);
  u["num_heads"] = m.unet.num_heads;
  u["transformer_depth"] = m.unet.transformer_depth;
  u["context_dim"] = m.unet.context_dim;
  u["sigma_embedding"] = m.unet.quarter_log_sigma ? "quarter_log" : "raw";
  u["norm_groups"] = m.unet.norm_groups;
  u["texel_mlp_width"] = m.unet.texel_mlp_width;
  u["texel_mlp_depth"] = m.unet.texel_mlp_depth;
  u["texel_mlp_text"] = m.unet.texel_mlp_text;
  YAML::Node t = root["text"];
  t["encoder"] = text_source_name(m.text);
  t["vocab"] = m.vocab;
  t["width"] = m.transformer.width;
  t["layers"] = m.transformer.layers;
  t["heads"] = m.transformer.heads;
  t["max_length"] = m.transformer.max_length;
  t["frozen"] = m.transformer.frozen;
  t["embeddings"] = m.embeddings;
  t["module"] = m.torchscript;
  if (m.text == TextSource::MiniLM) t["encoder_sha256"] = m.encoder_sha256;
  YAML::Node d = root["denoiser"];
  d["sigma_data"] = m.denoiser.sigma_data;
  d["weighting"] = kWeightings[static_cast<std::size_t>(m.denoiser.weighting)];
  d["min_snr_gamma"] = m.denoiser.min_snr_gamma;
  YAML::Node p = root["prior"];
  p["rank"] = m.prior.rank;
  p["width"] = m.prior.width;
  p["loss_weight"] = m.prior.loss_weight;
  p["text"] = m.prior.own_text ? "own" : "shared";
  YAML::Node l = root["latents"];
  l["guide_resolution"] = m.guide_resolution;
  l["normalise"] = m.normalization == LatentNormalization::Whiten ? "whiten" : "scale";
  l["scale"] = m.latent_scale;
  l["whiten_floor"] = m.whiten_floor;
  if (m.codec) {
    YAML::Node v = root["codec"];
    v["encoder"] = m.codec->encoder;
    v["decoder"] = m.codec->decoder;
    v["latent"] = m.codec->latent;
    v["points"] = m.codec->points;
    v["encoder_width"] = m.codec->encoder_width;
    v["decoder_width"] = m.codec->decoder_width;
    v["decoder_layers"] = m.codec->decoder_layers;
    v["input_scale"] = m.codec->input_scale;
  }
  YAML::Emitter out;
  out << root;
  return out.c_str();
}

HaarDiffusionImpl::HaarDiffusionImpl(const DiffusionModelConfig& c, std::int64_t vocab_size) : config_(c) {
  unet = register_module("unet", UNet(c.unet));
  if (c.prior.rank > 0) prior = register_module("prior", PriorMean(c.prior, c.unet.context_dim, c.unet.in_channels, c.guide_resolution));
  if (c.text == TextSource::Transformer) {
    TextTransformerOptions o = c.transformer;
    o.vocab_size = vocab_size;
    text = register_module("text", TextTransformer(o));
    // Without gradients AdamW, clipping and weight decay all pass these parameters by.
    if (o.frozen)
      for (auto& p : text->parameters()) p.requires_grad_(false);
    if (prior && c.prior.own_text) prior_text = register_module("prior_text", TextTransformer(o));  // trains with the prior
  } else if (prior && c.prior.own_text) {
    throw ConfigError("model.prior.text: own needs model.text.encoder: transformer (the prior's encoder is a copy of it)");
  }
  if (c.text == TextSource::MiniLM && c.unet.context_dim != BertOptions{}.hidden)
    context_proj = register_module("context_proj", torch::nn::Linear(BertOptions{}.hidden, c.unet.context_dim));
}

TextCondition HaarDiffusionImpl::project_text(const TextCondition& c) {
  if (!context_proj) return c;
  TextCondition out = c;
  out.context = context_proj(c.context).masked_fill(~c.mask.unsqueeze(-1), 0.0f);
  return out;
}

TextCondition HaarDiffusionImpl::encode_tokens(const torch::Tensor& ids, const torch::Tensor& mask) {
  TextCondition c = text->forward(ids, mask);
  if (prior_text) {
    const TextCondition p = prior_text->forward(ids, mask);
    c.prior_context = p.context;
    c.prior_mask = p.mask;
  }
  return c;
}

torch::Tensor HaarDiffusionImpl::prior_mean(const TextCondition& c) {
  const TextCondition v = c.prior_view();
  return prior->forward(v.context, v.mask);
}

torch::Tensor HaarDiffusionImpl::denoise(const torch::Tensor& x, const torch::Tensor& sigma, const TextCondition& c) {
  return haar::denoise(*unet, x, sigma, c.context, c.mask, config_.denoiser);
}

DiffusionLoss HaarDiffusionImpl::losses(const torch::Tensor& x0, const torch::Tensor& noise, const torch::Tensor& sigma, const TextCondition& c,
                                        const torch::Tensor& mask, bool prior_only) {
  if (prior_only && !prior) throw ConfigError("training only the prior mean needs one: set model.prior.rank > 0");
  DiffusionLoss l;
  if (prior) l.prior = prior_mean_loss(x0, prior_mean(c), mask);
  if (prior_only) {
    l.total = l.prior;
    return l;
  }
  l.denoising = denoiser_loss(*unet, x0, noise, sigma, c.context, c.mask, mask, config_.denoiser);
  l.total = prior ? l.denoising + config_.prior.loss_weight * l.prior : l.denoising;
  return l;
}

TextCondition encode_with_transformer(HaarDiffusionImpl& net, const WordPieceTokenizer& tokenizer, const std::vector<std::string>& prompts,
                                      torch::Device device) {
  const TokenBatch b = tokenizer.batch(prompts, net.text->options().max_length);
  return net.encode_tokens(b.ids.to(device), b.mask.to(device));
}

DiffusionModel::DiffusionModel(const fs::path& dir, torch::Device device) : dir_(dir), device_(device) {
  const fs::path yaml = dir / "model.yaml";
  if (!fs::exists(yaml))
    throw IoError(dir.string() + ": not a haar diffusion model directory (no model.yaml); train one with train_diffusion");
  ConfigReader root = ConfigReader::from_file(yaml);
  config_ = read_diffusion_model_config(root.section("model", true));
  ConfigReader sampling = root.section("sampling");
  cfg_scale_ = sampling.get_in_range("cfg_scale", cfg_scale_, -100.0, 100.0);
  if (sampling.has("prior_cfg_scale")) prior_cfg_scale_ = sampling.get_in_range("prior_cfg_scale", 1.0, -100.0, 100.0);
  prior_sigma_min_ = sampling.get_in_range("prior_sigma_min", prior_sigma_min_, 0.0, 1e4);
  sampling.retired("prior_shift", "add", "prior_shift: replace was removed (issue 37); the prior's shift is added to the CFG-guided D");
  sampling.finish();
  root.finish();
  if (config_.normalization == LatentNormalization::Whiten) {
    const fs::path file = dir / "latents.safetensors";
    if (!fs::exists(file)) throw IoError(file.string() + ": missing (model.latents.normalise is whiten); re-export the model with train_diffusion");
    config_.normalizer = LatentNormalizer::load(file, config_.unet.in_channels);
  } else {
    if (config_.latent_scale <= 0) throw IoError(yaml.string() + ": model.latents.scale must be positive");
    config_.normalizer = LatentNormalizer::scale(config_.unet.in_channels, config_.latent_scale);
  }
  std::int64_t vocab_size = 0;
  if (config_.text == TextSource::Transformer || config_.text == TextSource::TorchScript) {
    tokenizer_ = std::make_unique<WordPieceTokenizer>(dir / "vocab.txt");
    vocab_size = tokenizer_->size();
  }
  if (config_.text == TextSource::Precomputed)
    embeddings_ = std::make_unique<PrecomputedEmbeddings>(dir / "embeddings.safetensors");
  if (config_.text == TextSource::TorchScript)
    torchscript_ = std::make_unique<TorchScriptTextEncoder>(dir / "text_encoder.pt", device);
  if (config_.text == TextSource::MiniLM)
    minilm_ = std::make_unique<MiniLMTextEncoder>(MiniLMTextEncoder::default_dir(dir), device, config_.encoder_sha256);
  net_ = HaarDiffusion(config_, vocab_size);
  const fs::path weights = dir / "diffusion.safetensors";
  restore_state(*net_, read_safetensors(weights), "", weights);
  net_->to(device);
  net_->eval();
  vae_ = load_strand_vae(dir / "vae.safetensors");
  vae_->to(device);
  vae_->eval();
  if (config_.codec)
    if (const std::string d = strand_vae_options_difference(*config_.codec, vae_->options()); !d.empty())
      throw IoError((dir / "vae.safetensors").string() + ": " + d + " in the file but model.yaml's model.codec records otherwise; " +
                    "this VAE does not belong to the model (restore its own vae.safetensors or re-export the model)");
  if (vae_->options().latent != config_.unet.in_channels)
    throw IoError(dir.string() + ": the VAE's latent size " + std::to_string(vae_->options().latent) +
                  " differs from the U-Net's " + std::to_string(config_.unet.in_channels) + " channels");
}

void DiffusionModel::set_precision(Precision p) {
  if (p == Precision::BF16 && device_.is_cpu() && !cpu_bf16_accumulates_in_fp32())
    spdlog::warn("--precision bf16: this CPU's bfloat16 products accumulate in bfloat16 (no AVX512-BF16/AMX), so samples drift "
                 "about 10 % from fp32; use --precision fp32 here");
  net_->unet->set_precision(p);
  vae_->set_decoder_precision(p);
}

DiffusionModel::~DiffusionModel() = default;
DiffusionModel::DiffusionModel(DiffusionModel&&) noexcept = default;

TextCondition DiffusionModel::encode(const std::vector<std::string>& prompts) {
  for (const auto& p : prompts) {
    if (p.find_first_not_of(" \t\r\n") == std::string::npos) throw ConfigError("empty prompt; describe the hairstyle, e.g. \"long wavy hair\"");
    if (const auto bad = invalid_utf8_offset(p))
      throw ConfigError("prompt is not valid UTF-8 (byte " + std::to_string(*bad) + "); write it in UTF-8 text");
  }
  torch::NoGradGuard no_grad;
  switch (config_.text) {
    case TextSource::Transformer:
      return encode_with_transformer(*net_, *tokenizer_, prompts, device_);
    case TextSource::Precomputed: return embeddings_->lookup(prompts).to(device_);
    case TextSource::TorchScript: {
      const TokenBatch b = tokenizer_->batch(prompts, config_.max_tokens);
      return torchscript_->encode(b.ids.to(device_), b.mask.to(device_));
    }
    case TextSource::MiniLM: return net_->project_text(minilm_->encode(prompts));
    case TextSource::None:
      throw ConfigError(dir_.string() + ": this model has no text encoder (model.text.encoder: none); sample it from a condition file "
                        "(haar_sample --condition FILE, docs/published_weights.md)");
  }
  throw ShapeError("unknown text source");
}

void save_diffusion_model(const fs::path& dir, const DiffusionModelConfig& c, HaarDiffusionImpl& ema, const fs::path& vae_file,
                          const fs::path& vocab_file, double cfg_scale, const std::string& origin) {
  fs::create_directories(dir);
  write_safetensors(dir / "diffusion.safetensors", named_state(ema), {{"haar.kind", "diffusion"}});
  if (c.normalization == LatentNormalization::Whiten) c.normalizer.save(dir / "latents.safetensors");
  const auto copy_in = [&](const fs::path& from, const std::string& name) {
    const fs::path to = dir / name;
    if (fs::exists(to) && fs::equivalent(from, to)) return;
    write_path_atomic(to, [&](const fs::path& tmp) { fs::copy_file(from, tmp, fs::copy_options::overwrite_existing); });
  };
  // The directory is self-contained: the stored config names its own copies.
  DiffusionModelConfig stored = c;
  stored.codec = load_strand_vae(vae_file)->options();
  copy_in(vae_file, "vae.safetensors");
  if (c.text == TextSource::Transformer || c.text == TextSource::TorchScript) copy_in(vocab_file, stored.vocab = "vocab.txt");
  if (c.text == TextSource::Precomputed) copy_in(c.embeddings, stored.embeddings = "embeddings.safetensors");
  if (c.text == TextSource::TorchScript) copy_in(c.torchscript, stored.torchscript = "text_encoder.pt");
  write_file_atomic(dir / "model.yaml", [&](std::ostream& out) {
    out << "# haar diffusion model (" << origin << "). Keys: docs/config.md#diffusion\nmodel:\n";
    std::istringstream body(diffusion_model_yaml(stored));
    for (std::string line; std::getline(body, line);) out << "  " << line << '\n';
    out << "sampling:\n  cfg_scale: " << YAML::Node(cfg_scale).as<std::string>() << '\n';
  }, false);
}

}  // namespace haar
