#include "haar/text/minilm.h"

#include <spdlog/spdlog.h>

#include <cmath>
#include <cstdio>
#include <map>
#include <set>

#include "haar/core/cache_file.h"
#include "haar/core/error.h"
#include "haar/core/paths.h"
#include "haar/core/safetensors.h"
#include "haar/core/sha256.h"
#include "haar/core/torch_compat.h"
#include "haar/models/module_state.h"
#include "haar/text/precomputed_embeddings.h"
#include "haar/text/tokenizer.h"

namespace haar {
namespace {

namespace fs = std::filesystem;
namespace nn = torch::nn;

// A bare module: a level of Hugging Face's name tree (attention.self.…) that holds no computation of its own.
std::shared_ptr<nn::Module> level(nn::Module& parent, const std::string& name) {
  return parent.register_module(name, std::make_shared<nn::Module>());
}

nn::LayerNorm layer_norm(int width, double eps) { return nn::LayerNorm(nn::LayerNormOptions({width}).eps(eps)); }

const char* const kInstall = "run scripts/install_deps.sh, which fetches it";

}  // namespace

BertLayerImpl::BertLayerImpl(const BertOptions& o) : heads(o.heads) {
  const auto attention = level(*this, "attention");
  const auto self = level(*attention, "self");
  query = self->register_module("query", nn::Linear(o.hidden, o.hidden));
  key = self->register_module("key", nn::Linear(o.hidden, o.hidden));
  value = self->register_module("value", nn::Linear(o.hidden, o.hidden));
  const auto attention_output = level(*attention, "output");
  attention_dense = attention_output->register_module("dense", nn::Linear(o.hidden, o.hidden));
  attention_norm = attention_output->register_module("LayerNorm", layer_norm(o.hidden, o.layer_norm_eps));
  intermediate_dense = level(*this, "intermediate")->register_module("dense", nn::Linear(o.hidden, o.intermediate));
  const auto output = level(*this, "output");
  output_dense = output->register_module("dense", nn::Linear(o.intermediate, o.hidden));
  output_norm = output->register_module("LayerNorm", layer_norm(o.hidden, o.layer_norm_eps));
}

torch::Tensor BertLayerImpl::forward(const torch::Tensor& x, const torch::Tensor& bias) {
  const auto B = x.size(0), L = x.size(1), H = x.size(2), d = H / heads;
  const auto split = [&](const torch::Tensor& t) { return t.view({B, L, heads, d}).transpose(1, 2); };
  const torch::Tensor context = scaled_dot_product_attention(split(query(x)), split(key(x)), split(value(x)), bias);
  const torch::Tensor attended = attention_norm(x + attention_dense(context.transpose(1, 2).reshape({B, L, H})));
  // BERT's "gelu" is the exact, erf-based one (torch's default).
  return output_norm(attended + output_dense(torch::gelu(intermediate_dense(attended))));
}

BertModelImpl::BertModelImpl(const BertOptions& o) : options_(o) {
  const auto embeddings = level(*this, "embeddings");
  word_embeddings = embeddings->register_module("word_embeddings", nn::Embedding(o.vocab_size, o.hidden));
  position_embeddings = embeddings->register_module("position_embeddings", nn::Embedding(o.max_positions, o.hidden));
  token_type_embeddings = embeddings->register_module("token_type_embeddings", nn::Embedding(o.type_vocab, o.hidden));
  embedding_norm = embeddings->register_module("LayerNorm", layer_norm(o.hidden, o.layer_norm_eps));
  const auto list = level(*this, "encoder")->register_module("layer", nn::ModuleList());
  for (int i = 0; i < o.layers; ++i) {
    layers_.emplace_back(o);
    list->push_back(layers_.back());
  }
}

torch::Tensor BertModelImpl::forward(const torch::Tensor& ids, const torch::Tensor& mask) {
  if (ids.dim() != 2 || mask.sizes() != ids.sizes() || ids.size(1) > options_.max_positions)
    throw ShapeError("BertModel: ids [B, L ≤ " + std::to_string(options_.max_positions) + "] and a mask of the same shape expected");
  const auto B = ids.size(0), L = ids.size(1);
  const torch::Tensor positions = torch::arange(L, ids.options().dtype(torch::kInt64));
  torch::Tensor x = word_embeddings(ids) + position_embeddings(positions).unsqueeze(0) + token_type_embeddings->weight[0];
  x = embedding_norm(x);
  const torch::Tensor bias = torch::zeros({B, 1, 1, L}, x.options()).masked_fill(~mask.view({B, 1, 1, L}), -INFINITY);
  for (auto& layer : layers_) x = layer(x, bias);
  return x;
}

torch::Tensor mean_pooled_sentence(const torch::Tensor& states, const torch::Tensor& mask) {
  const torch::Tensor m = mask.unsqueeze(-1).to(states.scalar_type());
  const torch::Tensor mean = (states * m).sum(1) / m.sum(1).clamp_min(1e-9);
  return torch::nn::functional::normalize(mean, torch::nn::functional::NormalizeFuncOptions().p(2).dim(-1).eps(1e-12));
}

fs::path MiniLMTextEncoder::default_dir(const fs::path& model_dir) {
  const fs::path configured = text_encoder_dir() / kName;
  std::error_code ec;
  if (model_dir.empty() || fs::is_directory(configured, ec)) return configured;
  const fs::path models = fs::absolute(model_dir, ec).parent_path();  // PREFIX/share/haar/data/models
  if (models.filename() == "models" && models.parent_path().filename() == "data")
    if (const fs::path beside = models.parent_path().parent_path() / "text-encoders" / kName; fs::is_directory(beside, ec)) return beside;
  return configured;
}

MiniLMTextEncoder::MiniLMTextEncoder(const fs::path& dir, torch::Device device, const std::string& expected_sha256)
    : dir_(dir), device_(device) {
  const fs::path weights = dir / "model.safetensors", vocab = dir / "vocab.txt";
  std::error_code ec;
  if (!fs::is_directory(dir, ec))
    throw IoError(dir.string() + ": the text encoder " + kName + " is not installed (" + kInstall +
                  "; HAAR_TEXT_ENCODER_DIR names another folder holding it)");
  for (const fs::path& f : {weights, vocab})
    if (!fs::is_regular_file(f, ec)) throw IoError(f.string() + ": missing from the text encoder " + kName + " (" + kInstall + " again)");
  sha256_ = sha256_file(weights);
  if (!expected_sha256.empty() && sha256_ != expected_sha256)
    throw IoError(weights.string() + ": sha256 " + sha256_ + " is not the " + expected_sha256 +
                  " this model was trained with (a damaged or different encoder; " + kInstall + " again)");
  tokenizer_ = std::make_unique<WordPieceTokenizer>(vocab);
  model_ = BertModel(BertOptions{});
  if (tokenizer_->size() != model_->options().vocab_size)
    throw IoError(vocab.string() + ": " + std::to_string(tokenizer_->size()) + " tokens, the encoder's embedding has " +
                  std::to_string(model_->options().vocab_size) + " (" + kInstall + " again)");
  restore_state(*model_, read_safetensors(weights), "", weights);
  model_->eval();
  model_->to(device_);
  for (auto& p : model_->parameters()) p.set_requires_grad(false);
}

MiniLMTextEncoder::~MiniLMTextEncoder() = default;
MiniLMTextEncoder::MiniLMTextEncoder(MiniLMTextEncoder&&) noexcept = default;
MiniLMTextEncoder& MiniLMTextEncoder::operator=(MiniLMTextEncoder&&) noexcept = default;

TextCondition MiniLMTextEncoder::encode(const std::vector<std::string>& prompts) {
  if (prompts.empty()) throw ShapeError("MiniLMTextEncoder::encode: no prompts");
  const TokenBatch batch = tokenizer_->batch(prompts, kMaxLength);
  // A prompt of nothing but spaces or invisible characters is [CLS] [SEP] alone.
  const torch::Tensor blank = (batch.mask.sum(1) <= 2).nonzero();
  if (blank.numel() > 0)
    throw ConfigError((prompts.size() > 1 ? "prompt " + std::to_string(blank[0][0].item<std::int64_t>() + 1) + ": " : std::string()) +
                      "empty prompt (nothing but spaces or invisible characters); describe the hairstyle, e.g. \"long wavy hair\"");
  const torch::Tensor ids = batch.ids.to(device_), mask = batch.mask.to(device_);
  torch::Tensor states;
  {
    torch::InferenceMode guard;
    states = model_(ids, mask).masked_fill(~mask.unsqueeze(-1), 0.0f);
  }
  return TextCondition{states.clone(), mask};  // the clone leaves inference mode; the mask was made outside it
}

CaptionStates encode_captions_cached(MiniLMTextEncoder& encoder, const std::vector<std::string>& captions) {
  if (captions.empty()) throw ShapeError("encode_captions_cached: no captions");
  const std::set<std::string> unique_set(captions.begin(), captions.end());
  const std::vector<std::string> unique(unique_set.begin(), unique_set.end());
  for (const std::string& c : unique)
    if (encoder.tokenizer().encode(c).size() <= 2)
      throw ConfigError("caption \"" + c + "\" is empty (nothing but spaces or invisible characters); fix or drop it in the dataset");
  CaptionStates out;
  std::map<std::string, std::int64_t> row;
  for (std::size_t i = 0; i < unique.size(); ++i) row[unique[i]] = static_cast<std::int64_t>(i);
  std::vector<std::int64_t> index;
  for (const std::string& c : captions) index.push_back(row.at(c));
  out.row = torch::tensor(index, torch::kLong);

  // Keyed by what the states depend on: the weights, the tokenizer (its table's version), the length limit, the captions.
  constexpr std::uint64_t kTokenizerVersion = 2;
  std::uint64_t key = fnv1a(encoder.sha256().data(), encoder.sha256().size());
  const std::uint64_t settings[2] = {kTokenizerVersion, static_cast<std::uint64_t>(MiniLMTextEncoder::kMaxLength)};
  key = fnv1a(settings, sizeof settings, key);
  for (const std::string& c : unique) key = fnv1a(c.c_str(), c.size() + 1, key);  // with its NUL: "ab","c" ≠ "a","bc"
  char name[64];
  std::snprintf(name, sizeof name, "minilm-%016llx.safetensors", static_cast<unsigned long long>(key));
  const fs::path file = default_cache_dir() / "text-embeddings" / name;
  std::error_code ec;
  if (fs::exists(file, ec)) {
    try {
      out.unique = PrecomputedEmbeddings(file).lookup(unique);
      return out;
    } catch (const Error& e) {
      spdlog::warn("{}; recomputing it", e.what());
    }
  }
  spdlog::info("encoding {} distinct captions with {} (once; cached in {})", unique.size(), MiniLMTextEncoder::kName, file.string());
  std::vector<TextCondition> parts;
  constexpr std::size_t kBatch = 64;
  for (std::size_t s = 0; s < unique.size(); s += kBatch) {
    const std::vector<std::string> chunk(unique.begin() + static_cast<std::ptrdiff_t>(s),
                                         unique.begin() + static_cast<std::ptrdiff_t>(std::min(unique.size(), s + kBatch)));
    parts.push_back(encoder.encode(chunk).to(torch::kCPU));
  }
  out.unique = concat_conditions(parts);
  fs::create_directories(file.parent_path(), ec);
  try {
    PrecomputedEmbeddings::write(file, unique, out.unique.context, out.unique.mask);
  } catch (const Error& e) {  // a cache is an optimisation: an unwritable one costs time, not the run
    spdlog::warn("{}; the caption encodings are not cached", e.what());
  }
  return out;
}

}  // namespace haar
