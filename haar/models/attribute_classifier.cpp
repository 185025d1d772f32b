#include "haar/models/attribute_classifier.h"

#include <cmath>
#include <limits>

#include "haar/core/config.h"
#include "haar/core/error.h"
#include "haar/core/safetensors.h"
#include "haar/data/attributes.h"
#include "haar/models/module_state.h"
#include "haar/models/unet.h"

namespace haar {
namespace {

namespace F = torch::nn::functional;

constexpr int kEmbedDim = 64;

torch::nn::Conv2d conv(int in, int out, int k) { return torch::nn::Conv2d(torch::nn::Conv2dOptions(in, out, k).padding(k / 2)); }

// FiLM: h·(1 + scale) + shift, with (scale, shift) from the σ embedding.
torch::Tensor film(const torch::Tensor& h, torch::nn::Linear& layer, const torch::Tensor& emb) {
  const auto ss = layer->forward(emb).unsqueeze(-1).unsqueeze(-1).chunk(2, 1);
  return h * (1 + ss[0]) + ss[1];
}

// Mean of h [B, W, s, s] over the texels whose s×s cell holds any scalp; mask [B, 1, P, P] float.
torch::Tensor masked_mean(const torch::Tensor& h, const torch::Tensor& mask) {
  const torch::Tensor m = (F::adaptive_max_pool2d(mask, F::AdaptiveMaxPool2dFuncOptions({h.size(2), h.size(3)})) > 0).to(h.dtype());
  return (h * m).sum({2, 3}) / m.sum({2, 3}).clamp_min(1.0);
}

}  // namespace

AttributeClassifierOptions read_attribute_classifier_options(ConfigReader c) {
  AttributeClassifierOptions o;
  o.width = c.get_in_range("width", o.width, 4, 4096);
  c.finish();
  return o;
}

const std::vector<AttributeHead>& attribute_heads() {
  static const std::vector<AttributeHead> heads = [] {
    std::vector<AttributeHead> h;
    std::int64_t offset = 0;
    for (const auto& [name, n] : {std::pair<const char*, std::size_t>{"length", all_length_classes().size()},
                                  {"texture", all_textures().size()},
                                  {"bangs", all_bangs().size()}}) {
      h.push_back({name, offset, static_cast<std::int64_t>(n)});
      offset += static_cast<std::int64_t>(n);
    }
    return h;
  }();
  return heads;
}

std::int64_t attribute_logits() { return attribute_heads().back().offset + attribute_heads().back().classes; }

AttributeClassifierImpl::AttributeClassifierImpl(const AttributeClassifierOptions& o) : options_(o) {
  const int W = o.width, W2 = 2 * o.width;
  embed = register_module("embed", torch::nn::Linear(kEmbedDim, kEmbedDim));
  stem1 = register_module("stem1", conv(o.in_channels, W, 1));
  stem2 = register_module("stem2", conv(W, W, 1));
  half1 = register_module("half1", conv(W, W, 3));
  half2 = register_module("half2", conv(W, W, 3));
  quarter1 = register_module("quarter1", conv(W, W2, 3));
  quarter2 = register_module("quarter2", conv(W2, W2, 3));
  film_stem = register_module("film_stem", torch::nn::Linear(kEmbedDim, 2 * W));
  film_half = register_module("film_half", torch::nn::Linear(kEmbedDim, 2 * W));
  film_quarter = register_module("film_quarter", torch::nn::Linear(kEmbedDim, 2 * W2));
  hidden = register_module("hidden", torch::nn::Linear(W2, W2));
  logits = register_module("logits", torch::nn::Linear(W2, attribute_logits()));
}

torch::Tensor AttributeClassifierImpl::forward(const torch::Tensor& x, const torch::Tensor& sigma, const torch::Tensor& mask) {
  if (x.dim() != 4 || x.size(1) != options_.in_channels || sigma.dim() != 1 || sigma.size(0) != x.size(0))
    throw ShapeError("attribute classifier: expected x [B, " + std::to_string(options_.in_channels) + ", P, P] and sigma [B]; got " +
                     c10::str(x.sizes()) + ", " + c10::str(sigma.sizes()));
  const torch::Tensor s = sigma.to(x.dtype()).view({-1, 1, 1, 1});
  const torch::Tensor m = (mask.dim() == 2 ? mask.view({1, 1, mask.size(0), mask.size(1)}).expand({x.size(0), 1, -1, -1}) : mask).to(x.dtype());
  const torch::Tensor emb = F::silu(embed->forward(sigma_embedding(sigma.log() * 0.25, kEmbedDim).to(x.dtype())));
  torch::Tensor h = x / (s * s + options_.sigma_data * options_.sigma_data).sqrt();
  h = F::silu(film(stem1->forward(h), film_stem, emb));
  h = F::silu(stem2->forward(h)) * m;  // off-scalp texels carry no strand
  h = torch::avg_pool2d(h, 2);
  h = F::silu(film(half1->forward(h), film_half, emb));
  h = h + F::silu(half2->forward(h));
  h = torch::avg_pool2d(h, 2);
  h = F::silu(film(quarter1->forward(h), film_quarter, emb));
  h = h + F::silu(quarter2->forward(h));
  return logits->forward(F::silu(hidden->forward(masked_mean(h, m))));
}

torch::Tensor allowed_log_prob(const torch::Tensor& logits, const torch::Tensor& allowed) {
  if (logits.sizes() != allowed.sizes() || logits.size(-1) != attribute_logits())
    throw ShapeError("allowed_log_prob: logits " + c10::str(logits.sizes()) + " and allowed " + c10::str(allowed.sizes()) + " must both be [B, " +
                     std::to_string(attribute_logits()) + "]");
  torch::Tensor total = torch::zeros({logits.size(0)}, logits.options());
  const double neg_inf = -std::numeric_limits<double>::infinity();
  for (const AttributeHead& h : attribute_heads()) {
    const torch::Tensor l = logits.narrow(1, h.offset, h.classes), a = allowed.narrow(1, h.offset, h.classes);
    total = total + l.masked_fill(a.logical_not(), neg_inf).logsumexp(1) - l.logsumexp(1);
  }
  return total;
}

torch::Tensor attribute_cross_entropy(const torch::Tensor& logits, const torch::Tensor& labels) {
  const auto& heads = attribute_heads();
  if (labels.dim() != 2 || labels.size(0) != logits.size(0) || labels.size(1) != static_cast<std::int64_t>(heads.size()))
    throw ShapeError("attribute_cross_entropy: labels " + c10::str(labels.sizes()) + " must be [" + std::to_string(logits.size(0)) + ", " +
                     std::to_string(heads.size()) + "]");
  torch::Tensor total = torch::zeros({}, logits.options());
  for (std::size_t k = 0; k < heads.size(); ++k)
    total = total + F::cross_entropy(logits.narrow(1, heads[k].offset, heads[k].classes), labels.select(1, static_cast<std::int64_t>(k)));
  return total / static_cast<double>(heads.size());
}

void save_attribute_classifier(const std::filesystem::path& path, AttributeClassifierImpl& net, const std::string& latents_fingerprint) {
  const AttributeClassifierOptions& o = net.options();
  write_safetensors(path, named_state(net),
                    {{"haar.kind", "attribute_classifier"},
                     {"in_channels", std::to_string(o.in_channels)},
                     {"width", std::to_string(o.width)},
                     {"sigma_data", std::to_string(o.sigma_data)},
                     {"latents", latents_fingerprint}});
}

LoadedClassifier load_attribute_classifier(const std::filesystem::path& path) {
  if (!std::filesystem::exists(path)) throw IoError(path.string() + ": no such classifier file (train one with train_classifier)");
  Metadata meta;
  const TensorMap tensors = read_safetensors(path, &meta);
  if (meta["haar.kind"] != "attribute_classifier")
    throw IoError(path.string() + ": not a haar attribute classifier (no haar.kind = attribute_classifier)");
  AttributeClassifierOptions o;
  LoadedClassifier c;
  try {
    o.in_channels = std::stoi(meta.at("in_channels"));
    o.width = std::stoi(meta.at("width"));
    o.sigma_data = std::stod(meta.at("sigma_data"));
    c.latents_fingerprint = meta.at("latents");
  } catch (const std::exception& e) {
    throw IoError(path.string() + ": incomplete attribute classifier metadata (" + e.what() + ")");
  }
  c.net = AttributeClassifier(o);
  restore_state(*c.net, tensors, "", path);
  c.net->eval();
  return c;
}

}  // namespace haar
