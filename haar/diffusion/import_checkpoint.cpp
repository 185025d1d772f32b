#include "haar/diffusion/import_checkpoint.h"

#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>
#include <set>

#include "haar/core/atomic_file.h"
#include "haar/core/error.h"
#include "haar/io/checkpoint_torch.h"
#include "haar/text/precomputed_embeddings.h"
#include "haar/text/tokenizer.h"
#include "haar/text/torchscript_encoder.h"

namespace fs = std::filesystem;

namespace haar {
namespace {

using TensorTable = std::map<std::string, CheckpointTensor>;

const CheckpointTensor& need(const TensorTable& sd, const std::string& key, const std::string& source) {
  const auto it = sd.find(key);
  if (it == sd.end()) throw IoError(source + ": no '" + key + "'; is this a UNetModel state dict of HAAR's layout?");
  return it->second;
}

int dim_of(const CheckpointTensor& t, std::size_t i, const std::string& key, const std::string& source) {
  if (t.shape.size() <= i) throw IoError(source + ": '" + key + "' has " + std::to_string(t.shape.size()) + " dimensions, expected more than " + std::to_string(i));
  return static_cast<int>(t.shape[i]);
}

// The largest N of keys `prefix`N.… (−1 when there is none).
int last_index(const TensorTable& sd, const std::string& prefix) {
  int last = -1;
  for (auto it = sd.lower_bound(prefix); it != sd.end() && it->first.compare(0, prefix.size(), prefix) == 0; ++it) {
    const std::string rest = it->first.substr(prefix.size());
    const std::size_t dot = rest.find('.');
    try {
      last = std::max(last, std::stoi(rest.substr(0, dot)));
    } catch (const std::exception&) {  // not an index: left to the strict load to name
    }
  }
  return last;
}

std::optional<std::string> scalar(const std::map<std::string, std::string>& config, const std::string& key) {
  const auto it = config.find("config.model." + key);
  if (it == config.end()) return std::nullopt;
  return it->second;
}

std::optional<int> scalar_int(const std::map<std::string, std::string>& config, const std::string& key, const std::string& source) {
  const auto s = scalar(config, key);
  if (!s) return std::nullopt;
  try {
    return std::stoi(*s);
  } catch (const std::exception&) {
    throw IoError(source + ": config.model." + key + " is '" + *s + "', not an integer");
  }
}

std::vector<int> scalar_ints(const std::map<std::string, std::string>& config, const std::string& key, const std::string& source) {
  std::vector<int> out;
  for (int i = 0;; ++i) {
    const auto v = scalar_int(config, key + "." + std::to_string(i), source);
    if (!v) return out;
    out.push_back(*v);
  }
}

void agree(const std::string& source, const std::string& key, const std::string& recorded, const std::string& weights) {
  if (recorded != weights)
    throw IoError(source + ": config.model." + key + " says " + recorded + " but the weights were built with " + weights);
}

std::string list_text(const std::vector<int>& v) {
  std::string s = "[";
  for (std::size_t i = 0; i < v.size(); ++i) s += (i ? ", " : "") + std::to_string(v[i]);
  return s + "]";
}

// The output directory, "DIR/" read as DIR; refused when it exists and is not empty.
fs::path new_output_dir(const fs::path& dir) {
  const fs::path out = dir.filename().empty() ? dir.parent_path() : dir;
  if (out.empty()) throw ConfigError("import-checkpoint: give the output directory (-o DIR)");
  if (fs::exists(out) && !(fs::is_directory(out) && fs::is_empty(out)))
    throw IoError(out.string() + ": exists; give -o a new directory or remove it first");
  return out;
}

}  // namespace

UNetOptions reference_unet_options(const TensorTable& sd, const std::map<std::string, std::string>& config, const std::string& source,
                                   std::optional<int> num_heads) {
  UNetOptions o;
  const std::string conv_in = "input_blocks.0.0.weight";
  o.model_channels = dim_of(need(sd, conv_in, source), 0, conv_in, source);
  o.in_channels = dim_of(need(sd, conv_in, source), 1, conv_in, source);
  o.out_channels = dim_of(need(sd, "out.2.weight", source), 0, "out.2.weight", source);
  if (o.model_channels <= 0 || o.in_channels <= 0)
    throw IoError(source + ": '" + conv_in + "' has an empty dimension; not a UNetModel layout");
  // Input blocks after the first: a ResBlock (`N.0.in_layers`) with an optional SpatialTransformer
  // (`N.1.proj_in`), or a Downsample (`N.0.op`) that closes a level.
  o.channel_mult.clear();
  o.attention_resolutions.clear();
  std::set<int> attention;
  std::vector<int> blocks_per_level = {0};
  int ds = 1;
  const int last = last_index(sd, "input_blocks.");
  for (int n = 1; n <= last; ++n) {
    const std::string p = "input_blocks." + std::to_string(n) + ".";
    if (sd.count(p + "0.op.weight")) {
      blocks_per_level.push_back(0);
      ds *= 2;
      continue;
    }
    const std::string key = p + "0.in_layers.2.weight";
    const int ch = dim_of(need(sd, key, source), 0, key, source);
    if (ch % o.model_channels)
      throw IoError(source + ": '" + key + "' has " + std::to_string(ch) + " channels, not a multiple of model_channels " + std::to_string(o.model_channels));
    if (blocks_per_level.back() == 0) o.channel_mult.push_back(ch / o.model_channels);
    ++blocks_per_level.back();
    if (sd.count(p + "1.proj_in.weight")) attention.insert(ds);
  }
  if (o.channel_mult.size() != blocks_per_level.size() || blocks_per_level.front() == 0)
    throw IoError(source + ": the input blocks end in a downsample or begin with one; not a UNetModel layout");
  for (int b : blocks_per_level)
    if (b != blocks_per_level.front())
      throw IoError(source + ": levels with different numbers of ResBlocks; not a UNetModel layout");
  o.num_res_blocks = blocks_per_level.front();
  o.attention_resolutions.assign(attention.begin(), attention.end());
  std::sort(o.attention_resolutions.rbegin(), o.attention_resolutions.rend());
  // Cross-attention width and depth from the middle block's SpatialTransformer, which every layout has.
  const std::string to_k = "middle_block.1.transformer_blocks.0.attn2.to_k.weight";
  o.context_dim = dim_of(need(sd, to_k, source), 1, to_k, source);
  o.transformer_depth = last_index(sd, "middle_block.1.transformer_blocks.") + 1;
  o.quarter_log_sigma = false;  // c_noise = σ
  o.norm_groups = 32;
  o.texel_mlp_width = 0;
  o.texel_mlp_text = false;

  const auto heads_in_config = scalar_int(config, "num_heads", source);
  if (const auto head_channels = scalar_int(config, "num_head_channels", source); head_channels && *head_channels != -1)
    throw IoError(source + ": config.model.num_head_channels " + std::to_string(*head_channels) +
                  " sets the heads per level; haar's U-Net takes one num_heads (the published model has num_head_channels -1, num_heads 8)");
  if (heads_in_config && *heads_in_config <= 0 && !num_heads)
    throw IoError(source + ": config.model.num_heads is " + std::to_string(*heads_in_config) + "; give the head count (--num-heads; the published model has 8)");
  if (num_heads && *num_heads <= 0) throw ConfigError("--num-heads " + std::to_string(*num_heads) + ": give a positive head count");
  if (num_heads) {
    o.num_heads = *num_heads;
    if (heads_in_config && *heads_in_config != *num_heads)
      spdlog::warn("{}: config.model.num_heads is {}; using --num-heads {}", source, *heads_in_config, *num_heads);
  } else if (heads_in_config) {
    o.num_heads = *heads_in_config;
  } else {
    throw IoError(source + ": no config.model.num_heads in the checkpoint; give the head count (--num-heads; the published model has 8)");
  }
  for (int m : o.channel_mult)
    if ((m * o.model_channels) % o.num_heads)
      throw IoError(source + ": " + std::to_string(o.num_heads) + " heads do not divide " + std::to_string(m * o.model_channels) + " channels");

  // Where the checkpoint records its settings, the weights must agree with them.
  const auto check = [&](const std::string& key, int weights) {
    if (const auto v = scalar_int(config, key, source)) agree(source, key, std::to_string(*v), std::to_string(weights));
  };
  check("model_channels", o.model_channels);
  check("input_channels", o.in_channels);
  check("num_res_blocks", o.num_res_blocks);
  check("context_dim", o.context_dim);
  check("transformer_depth", o.transformer_depth);
  if (const auto mult = scalar_ints(config, "channel_mult", source); !mult.empty())
    agree(source, "channel_mult", list_text(mult), list_text(o.channel_mult));
  if (auto attn = scalar_ints(config, "attention_resolutions", source); !attn.empty()) {
    // Downsampling factors past the deepest level never get a transformer; the weights cannot show them.
    attn.erase(std::remove_if(attn.begin(), attn.end(), [&](int f) { return f > ds; }), attn.end());
    std::sort(attn.rbegin(), attn.rend());
    agree(source, "attention_resolutions", list_text(attn), list_text(o.attention_resolutions));
  }
  return o;
}

StrandVAEOptions strand_prior_options(const Checkpoint& prior, const std::string& source) {
  const auto encoder = prior.sub("encoder");
  const auto decoder = prior.sub("decoder");
  if (encoder.empty() || decoder.empty())
    throw IoError(source + ": no '" + std::string(encoder.empty() ? "encoder" : "decoder") + "' state dict; is this Neural Haircut's strand_ckpt.pth?");
  StrandVAEOptions o;
  o.encoder = "resnet50";
  o.decoder = "siren";
  const auto fc = encoder.find("encoder.fc.weight");
  const auto grid = decoder.find("wrapper.grid");
  if (fc == encoder.end() || grid == decoder.end() || fc->second.shape.size() != 2 || grid->second.shape.size() != 2 || fc->second.shape[0] % 2)
    throw IoError(source + ": no encoder.fc.weight [2·latent, 2048] or decoder wrapper.grid [points−1, 1]; is this Neural Haircut's strand_ckpt.pth?");
  o.latent = static_cast<int>(fc->second.shape[0] / 2);
  o.points = static_cast<int>(grid->second.shape[0] + 1);
  o.input_scale = 1.0;  // the prior was trained on strands in metres
  return o;
}

void import_checkpoints(const Checkpoint& unet, const std::string& unet_source, const Checkpoint& prior, const std::string& prior_source,
                        const CheckpointImportOptions& o, const fs::path& out_dir) {
  const fs::path out = new_output_dir(out_dir);
  if (!o.embeddings.empty() && !o.text_encoder.empty())
    throw ConfigError("give the text side as precomputed embeddings or as a TorchScript encoder, not both");
  if (!o.text_encoder.empty() && o.vocab.empty()) throw ConfigError(o.text_encoder.string() + ": a TorchScript text encoder needs its vocab.txt (--vocab)");
  if (!o.vocab.empty() && o.text_encoder.empty()) throw ConfigError("--vocab goes with a TorchScript text encoder (--text-encoder)");

  const TensorTable sd = reference_unet_state_dict(unet, unet_source, o.use_ema);
  const std::string unet_name = unet_source + (o.use_ema ? " [model_ema]" : " [model]");

  DiffusionModelConfig c;
  c.unet = reference_unet_options(sd, unet.scalars, unet_name, o.num_heads);
  c.guide_resolution = scalar_int(unet.scalars, "input_size.0", unet_name).value_or(32);
  const int levels = static_cast<int>(c.unet.channel_mult.size());
  if (c.guide_resolution < 4 || c.guide_resolution > 256 || c.guide_resolution % (1 << (levels - 1)))
    throw IoError(unet_name + ": config.model.input_size " + std::to_string(c.guide_resolution) + " is not a latent map size in [4, 256] divisible by 2^" +
                  std::to_string(levels - 1));
  c.denoiser.sigma_data = 0.5;
  c.denoiser.weighting = edm::Weighting::SoftMinSnr;
  c.normalization = LatentNormalization::Scale;
  c.latent_scale = 1.0;
  c.normalizer = LatentNormalizer::scale(c.unet.in_channels, 1.0);
  c.prior.rank = 0;
  c.text = TextSource::None;
  if (!o.embeddings.empty()) {
    const PrecomputedEmbeddings e(o.embeddings);
    if (e.dim() != c.unet.context_dim)
      throw ConfigError(o.embeddings.string() + ": " + std::to_string(e.dim()) + "-d embeddings, the U-Net cross-attends to " +
                        std::to_string(c.unet.context_dim) + "-d context");
    c.text = TextSource::Precomputed;
    c.embeddings = o.embeddings.string();
  } else if (!o.text_encoder.empty()) {
    TorchScriptTextEncoder enc(o.text_encoder);
    if (enc.dim() != c.unet.context_dim)
      throw ConfigError(o.text_encoder.string() + ": the encoder gives " + std::to_string(enc.dim()) + "-d tokens, the U-Net cross-attends to " +
                        std::to_string(c.unet.context_dim) + "-d context");
    WordPieceTokenizer tokenizer(o.vocab);  // checks the vocabulary reads
    c.text = TextSource::TorchScript;
    c.torchscript = o.text_encoder.string();
    c.vocab = o.vocab.string();
  }

  HaarDiffusion net(c, 0);
  load_state_dict(*net->unet, sd, unet_name);
  StrandVAE vae(strand_prior_options(prior, prior_source));
  load_strand_prior(vae, prior, prior_source);

  write_path_atomic(out, [&](const fs::path& tmp) {
    fs::create_directories(tmp);
    save_strand_vae(tmp / "vae.safetensors", vae);
    save_diffusion_model(tmp, c, *net, tmp / "vae.safetensors", o.vocab, o.cfg_scale,
                         "written by haar_data import-checkpoint from " + unet_name + " and " + prior_source);
  });
  spdlog::info("imported {} ({} U-Net parameters, {} levels, context {}) and {} ({} + {}, latent {}) into {}", unet_name,
               unet_parameter_count(c.unet), c.unet.channel_mult.size(), c.unet.context_dim, prior_source, vae->options().encoder,
               vae->options().decoder, vae->options().latent, out.string());
}

void import_checkpoint_files(const fs::path& unet, const fs::path& prior, const CheckpointImportOptions& o, const fs::path& out) {
  new_output_dir(out);  // refused before reading hundreds of MB
  import_checkpoints(read_torch_checkpoint(unet), unet.string(), read_torch_checkpoint(prior), prior.string(), o, out);
}

}  // namespace haar
