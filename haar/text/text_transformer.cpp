#include "haar/text/text_transformer.h"

#include "haar/core/config.h"
#include "haar/core/error.h"
#include "haar/models/attention.h"

namespace haar {
namespace {

namespace nn = torch::nn;

struct TextBlockImpl : nn::Module {
  TextBlockImpl(int width, int heads) {
    norm1 = register_module("norm1", nn::LayerNorm(nn::LayerNormOptions({width})));
    attn = register_module("attn", CrossAttention(width, width, heads));
    norm2 = register_module("norm2", nn::LayerNorm(nn::LayerNormOptions({width})));
    ff = register_module("ff", FeedForward(width));
  }
  torch::Tensor forward(torch::Tensor x, const torch::Tensor& mask) {
    const torch::Tensor h = norm1(x);
    x = x + attn->forward(h, h, mask);
    return x + ff(norm2(x));
  }
  nn::LayerNorm norm1{nullptr}, norm2{nullptr};
  CrossAttention attn{nullptr};
  FeedForward ff{nullptr};
};
TORCH_MODULE(TextBlock);

}  // namespace

TextTransformerOptions read_text_transformer_options(ConfigReader& c) {
  TextTransformerOptions o;
  o.width = c.get_in_range("width", o.width, 8, 4096);
  o.layers = c.get_in_range("layers", o.layers, 1, 48);
  o.heads = c.get_in_range("heads", o.heads, 1, 64);
  o.max_length = c.get_in_range("max_length", o.max_length, 3, 512);
  o.frozen = c.get("frozen", o.frozen);
  if (o.width % o.heads != 0) c.fail("heads", "width " + std::to_string(o.width) + " is not divisible by heads " + std::to_string(o.heads));
  return o;
}

TextTransformerImpl::TextTransformerImpl(const TextTransformerOptions& o) : options_(o) {
  if (o.vocab_size <= 0) throw ShapeError("text transformer: vocab_size must be positive (no vocabulary given)");
  token_embedding = register_module("token_embedding", nn::Embedding(o.vocab_size, o.width));
  position_embedding = register_module("position_embedding", nn::Embedding(o.max_length, o.width));
  {
    // GPT-2-style small init keeps the residual stream well scaled at the start.
    torch::NoGradGuard no_grad;
    token_embedding->weight.normal_(0.0, 0.02);
    position_embedding->weight.normal_(0.0, 0.01);
  }
  blocks = register_module("blocks", nn::ModuleList());
  for (int i = 0; i < o.layers; ++i) blocks->push_back(TextBlock(o.width, o.heads));
  final_norm = register_module("final_norm", nn::LayerNorm(nn::LayerNormOptions({o.width})));
}

TextCondition TextTransformerImpl::forward(const torch::Tensor& ids, const torch::Tensor& mask) {
  if (ids.dim() != 2 || !mask.defined() || mask.sizes() != ids.sizes())
    throw ShapeError("text transformer: expected ids [B, L] with a mask of the same shape");
  const auto L = ids.size(1);
  if (L > options_.max_length)
    throw ShapeError("text transformer: " + std::to_string(L) + " tokens exceed max_length " + std::to_string(options_.max_length));
  torch::Tensor x = token_embedding(ids) + position_embedding(torch::arange(L, ids.options().dtype(torch::kLong))).unsqueeze(0);
  for (auto& b : *blocks) x = b->as<TextBlock>()->forward(x, mask);
  x = final_norm(x);
  x = x * mask.unsqueeze(-1).to(x.dtype());
  return {x, mask};
}

}  // namespace haar
