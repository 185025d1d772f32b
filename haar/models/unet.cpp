#include "haar/models/unet.h"

#include <algorithm>
#include <cmath>

#include "haar/core/config.h"
#include "haar/core/edm.h"
#include "haar/core/error.h"
#include "haar/core/runtime.h"
#include "haar/io/checkpoint_torch.h"
#include "haar/io/torch_checkpoint.h"
#include "haar/models/attention.h"
#include "haar/models/norm32.h"
#include "haar/models/packed_conv.h"
#include "haar/models/token_mean.h"

namespace haar {
namespace {

namespace nn = torch::nn;

GroupNorm32 group_norm(int groups, int channels, double eps = 1e-5) { return GroupNorm32(groups, channels, eps); }

PackedConv2d conv(int in, int out, int k, int stride = 1) { return PackedConv2d(in, out, k, stride); }

template <class M>
void zero_parameters(M& m) {
  torch::NoGradGuard no_grad;
  for (auto& p : m->parameters()) p.zero_();
}

// Keys: in_layers.{0: GN, 2: conv}, emb_layers.1, out_layers.{0: GN, 3: conv (zero-init)}, skip_connection.
struct ResBlockImpl : nn::Module {
  ResBlockImpl(int in, int out, int emb_dim, int groups) {
    in_layers = register_module("in_layers", nn::Sequential(group_norm(groups, in), nn::SiLU(), conv(in, out, 3)));
    emb_layers = register_module("emb_layers", nn::Sequential(nn::SiLU(), nn::Linear(emb_dim, out)));
    auto last = conv(out, out, 3);
    zero_parameters(last);
    out_layers = register_module("out_layers", nn::Sequential(group_norm(groups, out), nn::SiLU(), nn::Dropout(0.0), last));
    if (in != out) skip = register_module("skip_connection", conv(in, out, 1));
  }
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& emb) {
    torch::Tensor h = in_layers->forward(x) + emb_layers->forward(emb).unsqueeze(-1).unsqueeze(-1);
    // The sum stays in x's dtype: float32 for the residual stream of bf16 inference.
    return (skip ? skip->forward(x).to(x.scalar_type()) : x) + out_layers->forward(h);
  }
  nn::Sequential in_layers{nullptr}, emb_layers{nullptr}, out_layers{nullptr};
  PackedConv2d skip{nullptr};
};
TORCH_MODULE(ResBlock);

struct BasicTransformerBlockImpl : nn::Module {
  BasicTransformerBlockImpl(int dim, int heads, int context_dim) {
    attn1 = register_module("attn1", CrossAttention(dim, dim, heads));
    ff = register_module("ff", FeedForward(dim));
    attn2 = register_module("attn2", CrossAttention(dim, context_dim, heads));
    norm1 = register_module("norm1", LayerNorm32(dim));
    norm2 = register_module("norm2", LayerNorm32(dim));
    norm3 = register_module("norm3", LayerNorm32(dim));
  }
  torch::Tensor forward(torch::Tensor x, const torch::Tensor& context, const torch::Tensor& mask) {
    const torch::Tensor h = norm1(x);
    x = x + attn1->forward(h, h, torch::Tensor());
    x = x + attn2->forward(norm2(x), context, mask);
    return x + ff(norm3(x));
  }
  CrossAttention attn1{nullptr}, attn2{nullptr};
  FeedForward ff{nullptr};
  LayerNorm32 norm1{nullptr}, norm2{nullptr}, norm3{nullptr};
};
TORCH_MODULE(BasicTransformerBlock);

// Keys norm (GroupNorm eps 1e-6), proj_in (1x1 conv), transformer_blocks.N, proj_out (1x1 conv, zero-init).
struct SpatialTransformerImpl : nn::Module {
  SpatialTransformerImpl(int channels, int heads, int depth, int context_dim, int groups) {
    norm = register_module("norm", group_norm(groups, channels, 1e-6));
    proj_in = register_module("proj_in", conv(channels, channels, 1));
    transformer_blocks = register_module("transformer_blocks", nn::ModuleList());
    for (int i = 0; i < depth; ++i) transformer_blocks->push_back(BasicTransformerBlock(channels, heads, context_dim));
    proj_out = register_module("proj_out", conv(channels, channels, 1));
    zero_parameters(proj_out);
  }
  torch::Tensor forward(const torch::Tensor& x, const torch::Tensor& context, const torch::Tensor& mask) {
    const auto B = x.size(0), C = x.size(1), H = x.size(2), W = x.size(3);
    // [B, H·W, C], h outer, w inner; in x's dtype, the transformer blocks' residual stream.
    torch::Tensor h = proj_in(norm(x)).to(x.scalar_type()).flatten(2).transpose(1, 2);
    for (auto& block : *transformer_blocks) h = block->as<BasicTransformerBlock>()->forward(h, context, mask);
    return x + proj_out(h.to(proj_out->weight.scalar_type()).transpose(1, 2).reshape({B, C, H, W}));
  }
  GroupNorm32 norm{nullptr};
  PackedConv2d proj_in{nullptr}, proj_out{nullptr};
  nn::ModuleList transformer_blocks{nullptr};
};
TORCH_MODULE(SpatialTransformer);

struct DownsampleImpl : nn::Module {
  explicit DownsampleImpl(int channels) { op = register_module("op", conv(channels, channels, 3, 2)); }
  torch::Tensor forward(const torch::Tensor& x) { return op(x); }
  PackedConv2d op{nullptr};
};
TORCH_MODULE(Downsample);

struct UpsampleImpl : nn::Module {
  explicit UpsampleImpl(int channels) { conv_ = register_module("conv", conv(channels, channels, 3)); }
  torch::Tensor forward(const torch::Tensor& x) {
    // Cast before the 4× larger upsampled map (nearest: the same values either way).
    return conv_(torch::upsample_nearest2d(x.to(conv_->weight.scalar_type()), std::vector<int64_t>{2 * x.size(2), 2 * x.size(3)}));
  }
  PackedConv2d conv_{nullptr};
};
TORCH_MODULE(Upsample);

using Ctx = const torch::Tensor&;

void add_resblock(EmbedSequential& seq, const UNetOptions& o, int in, int out, int emb_dim) {
  ResBlock rb(in, out, emb_dim, o.norm_groups);
  seq->add(rb.ptr(), [rb](Ctx x, Ctx emb, Ctx, Ctx) mutable { return rb->forward(x, emb); });
}

void add_transformer(EmbedSequential& seq, const UNetOptions& o, int channels) {
  SpatialTransformer st(channels, o.num_heads, o.transformer_depth, o.context_dim, o.norm_groups);
  seq->add(st.ptr(), [st](Ctx x, Ctx, Ctx c, Ctx m) mutable { return st->forward(x, c, m); });
}

}  // namespace

void EmbedSequentialImpl::add(const std::shared_ptr<torch::nn::Module>& layer, Call call) {
  register_module(std::to_string(calls_.size()), layer);
  calls_.push_back(std::move(call));
}

torch::Tensor EmbedSequentialImpl::forward(torch::Tensor x, const torch::Tensor& emb, const torch::Tensor& context,
                                           const torch::Tensor& context_mask) {
  // Every layer's output returns to the stream's dtype (float32 in bf16 inference: only the layers' own
  // activations are bf16, so rounding does not pile up along the skips and residual sums).
  const auto stream = x.scalar_type();
  for (auto& call : calls_) x = call(x, emb, context, context_mask).to(stream);
  return x;
}

torch::Tensor sigma_embedding(const torch::Tensor& sigma, int dim) {
  const int half = dim / 2;
  const torch::Tensor freqs = torch::exp(-std::log(10000.0) * torch::arange(half, sigma.options().dtype(torch::kFloat)) / static_cast<double>(half));
  const torch::Tensor args = sigma.to(torch::kFloat).unsqueeze(1) * freqs.unsqueeze(0);
  return torch::cat({torch::cos(args), torch::sin(args)}, 1);
}

std::int64_t unet_parameter_count(const UNetOptions& o) {
  // The constructor's layers, counted without allocating them; a test holds the two equal.
  using I = std::int64_t;
  const auto conv_n = [](I in, I out, I k) { return in * out * k * k + out; };
  const auto linear = [](I in, I out, bool bias = true) { return in * out + (bias ? out : 0); };
  const auto norm = [](I c) { return 2 * c; };
  const I mc = o.model_channels, emb = 4 * mc, ctx = o.context_dim;
  const auto resblock = [&](I in, I out) {
    return norm(in) + conv_n(in, out, 3) + linear(emb, out) + norm(out) + conv_n(out, out, 3) + (in != out ? conv_n(in, out, 1) : 0);
  };
  const auto attention = [&](I dim, I context) { return linear(dim, dim, false) + 2 * linear(context, dim, false) + linear(dim, dim); };
  const auto transformer = [&](I c) {
    const I block = attention(c, c) + linear(c, 8 * c) + linear(4 * c, c) + attention(c, ctx) + 3 * norm(c);
    return norm(c) + 2 * conv_n(c, c, 1) + o.transformer_depth * block;
  };
  const auto attends = [&](int ds) {
    return std::find(o.attention_resolutions.begin(), o.attention_resolutions.end(), ds) != o.attention_resolutions.end();
  };
  I n = linear(mc, emb) + linear(emb, emb) + conv_n(o.in_channels, mc, 3);
  std::vector<I> skips{mc};
  I ch = mc;
  int ds = 1;
  const int levels = static_cast<int>(o.channel_mult.size());
  for (int level = 0; level < levels; ++level) {
    for (int r = 0; r < o.num_res_blocks; ++r) {
      const I out = o.channel_mult[static_cast<std::size_t>(level)] * mc;
      n += resblock(ch, out) + (attends(ds) ? transformer(out) : 0);
      skips.push_back(ch = out);
    }
    if (level + 1 < levels) {
      n += conv_n(ch, ch, 3);
      skips.push_back(ch);
      ds *= 2;
    }
  }
  n += 2 * resblock(ch, ch) + transformer(ch);
  for (int level = levels - 1; level >= 0; --level) {
    for (int r = 0; r <= o.num_res_blocks; ++r) {
      const I out = o.channel_mult[static_cast<std::size_t>(level)] * mc;
      n += resblock(ch + skips.back(), out) + (attends(ds) ? transformer(out) : 0);
      skips.pop_back();
      ch = out;
      if (level > 0 && r == o.num_res_blocks) {
        n += conv_n(ch, ch, 3);
        ds /= 2;
      }
    }
  }
  n += norm(mc) + conv_n(mc, o.out_channels, 3);
  if (o.texel_mlp_width > 0) {
    I in = o.in_channels + mc + kTexelSigmaFeatures;
    for (int i = 0; i <= o.texel_mlp_depth; ++i) {
      const I out = i < o.texel_mlp_depth ? o.texel_mlp_width : o.out_channels;
      n += linear(in, out);
      in = out;
    }
    if (o.texel_mlp_text) n += linear(ctx, o.texel_mlp_width);
  }
  return n;
}

UNetOptions read_unet_options(ConfigReader c) {
  UNetOptions o;
  o.in_channels = c.get_in_range("in_channels", o.in_channels, 1, 4096);
  o.out_channels = c.get_in_range("out_channels", o.out_channels, 1, 4096);
  o.model_channels = c.get_in_range("model_channels", o.model_channels, 32, 8192);
  o.num_res_blocks = c.get_in_range("num_res_blocks", o.num_res_blocks, 1, 16);
  o.attention_resolutions = c.get<std::vector<int>>("attention_resolutions", o.attention_resolutions);
  o.channel_mult = c.get<std::vector<int>>("channel_mult", o.channel_mult);
  o.num_heads = c.get_in_range("num_heads", o.num_heads, 1, 256);
  o.transformer_depth = c.get_in_range("transformer_depth", o.transformer_depth, 1, 64);
  o.context_dim = c.get_in_range("context_dim", o.context_dim, 1, 16384);
  o.quarter_log_sigma = c.get_choice("sigma_embedding", "raw", {"raw", "quarter_log"}) == "quarter_log";
  o.norm_groups = c.get_in_range("norm_groups", o.norm_groups, 1, 32);
  // Written (at false / 0) by every model.yaml before the redesign of issue 37, which removed them.
  c.retired("pooled_context", "false", "the pooled-text embedding label_emb was removed (issue 37); use a model trained without it");
  c.retired("texel_mlp_words", "0", "the word channels of the per-texel MLP were removed (issue 37); use a model trained without them");
  o.texel_mlp_width = c.get_in_range("texel_mlp_width", o.texel_mlp_width, 0, 16384);
  o.texel_mlp_depth = c.get_in_range("texel_mlp_depth", o.texel_mlp_depth, 1, 16);
  o.texel_mlp_text = c.get("texel_mlp_text", o.texel_mlp_text);
  if (o.texel_mlp_text && o.texel_mlp_width == 0) c.fail("texel_mlp_text", "needs a per-texel MLP: set texel_mlp_width > 0 as well");
  if (32 % o.norm_groups) c.fail("norm_groups", "must divide 32 (every channel count is a multiple of 32): 1, 2, 4, 8, 16 or 32");
  if (o.channel_mult.empty() || o.channel_mult.size() > 8) c.fail("channel_mult", "give 1 to 8 multipliers, e.g. [1, 2, 4]");
  for (int m : o.channel_mult)
    if (m < 1 || m > 64 || (m * o.model_channels) % 32)
      c.fail("channel_mult", "each multiplier must be in [1, 64] and make model_channels × multiplier a multiple of 32 (GroupNorm)");
  for (int r : o.attention_resolutions)
    if (r < 1 || r > 1024) c.fail("attention_resolutions", "each downsampling factor must be in [1, 1024], e.g. [4, 2, 1]");
  // Refused before anything is allocated: a U-Net whose float32 weights alone exceed this machine's memory.
  const std::int64_t parameters = unet_parameter_count(o);
  const double bytes = 4.0 * static_cast<double>(parameters), limit = static_cast<double>(memory_limit_bytes());
  if (bytes > limit)
    c.fail("model_channels", "with channel_mult, num_res_blocks, transformer_depth and texel_mlp_width this U-Net has " +
                                 std::to_string(parameters) + " parameters, " + format_bytes(bytes) +
                                 " of weights, more than the " + format_bytes(limit) + " of memory this process may use");
  c.finish();
  return o;
}

UNetImpl::UNetImpl(const UNetOptions& o) : options_(o) {
  if (o.model_channels % 32 || o.model_channels % o.num_heads) throw ConfigError("unet: model_channels must be a multiple of 32 and of num_heads");
  const int mc = o.model_channels, emb_dim = 4 * mc;
  time_embed = register_module("time_embed", nn::Sequential(nn::Linear(mc, emb_dim), nn::SiLU(), nn::Linear(emb_dim, emb_dim)));
  const auto attends = [&](int ds) {
    return std::find(o.attention_resolutions.begin(), o.attention_resolutions.end(), ds) != o.attention_resolutions.end();
  };

  input_blocks = register_module("input_blocks", nn::ModuleList());
  std::vector<int> skips;
  {
    EmbedSequential first;
    PackedConv2d c = conv(o.in_channels, mc, 3);
    first->add(c.ptr(), [c](Ctx x, Ctx, Ctx, Ctx) mutable { return c->forward(x); });
    input_blocks->push_back(first);
    skips.push_back(mc);
  }
  int ch = mc, ds = 1;
  const int levels = static_cast<int>(o.channel_mult.size());
  for (int level = 0; level < levels; ++level) {
    for (int r = 0; r < o.num_res_blocks; ++r) {
      EmbedSequential block;
      const int out = o.channel_mult[static_cast<std::size_t>(level)] * mc;
      add_resblock(block, o, ch, out, emb_dim);
      ch = out;
      if (attends(ds)) add_transformer(block, o, ch);
      input_blocks->push_back(block);
      skips.push_back(ch);
    }
    if (level + 1 < levels) {
      EmbedSequential block;
      Downsample d(ch);
      block->add(d.ptr(), [d](Ctx x, Ctx, Ctx, Ctx) mutable { return d->forward(x); });
      input_blocks->push_back(block);
      skips.push_back(ch);
      ds *= 2;
    }
  }

  middle_block = register_module("middle_block", EmbedSequential());
  add_resblock(middle_block, o, ch, ch, emb_dim);
  add_transformer(middle_block, o, ch);
  add_resblock(middle_block, o, ch, ch, emb_dim);

  output_blocks = register_module("output_blocks", nn::ModuleList());
  for (int level = levels - 1; level >= 0; --level) {
    for (int r = 0; r <= o.num_res_blocks; ++r) {
      EmbedSequential block;
      const int skip = skips.back();
      skips.pop_back();
      const int out = o.channel_mult[static_cast<std::size_t>(level)] * mc;
      add_resblock(block, o, ch + skip, out, emb_dim);
      ch = out;
      if (attends(ds)) add_transformer(block, o, ch);
      if (level > 0 && r == o.num_res_blocks) {
        Upsample u(ch);
        block->add(u.ptr(), [u](Ctx x, Ctx, Ctx, Ctx) mutable { return u->forward(x); });
        ds /= 2;
      }
      output_blocks->push_back(block);
    }
  }
  out_norm_ = group_norm(o.norm_groups, mc);
  out_conv_ = conv(mc, o.out_channels, 3);
  zero_parameters(out_conv_);
  out = register_module("out", nn::Sequential(out_norm_, nn::SiLU(), out_conv_));
  if (o.texel_mlp_width > 0) texel_mlp = register_module("texel_mlp", TexelMlp(o.in_channels + mc, o.texel_mlp_width, o.texel_mlp_depth, o.out_channels));
  if (o.texel_mlp_width > 0 && o.texel_mlp_text) {
    texel_text = register_module("texel_text", nn::Linear(o.context_dim, o.texel_mlp_width));
    zero_parameters(texel_text);
  }
}

torch::Tensor UNetImpl::forward(const torch::Tensor& x, const torch::Tensor& noise_labels, const torch::Tensor& context,
                               const torch::Tensor& context_mask) {
  const int64_t factor = int64_t{1} << (options_.channel_mult.size() - 1);
  if (x.dim() != 4 || x.size(1) != options_.in_channels || x.size(2) % factor || x.size(3) % factor)
    throw ShapeError("unet: input " + c10::str(x.sizes()) + " must be [B, " + std::to_string(options_.in_channels) +
                     ", H, W] with H and W divisible by " + std::to_string(factor));
  if (context.dim() != 3 || context.size(0) != x.size(0) || context.size(2) != options_.context_dim)
    throw ShapeError("unet: context " + c10::str(context.sizes()) + " must be [B, L, " + std::to_string(options_.context_dim) + "]");
  // Inputs arrive in float32; the residual stream and the skips stay float32, and each layer computes in
  // its weights' dtype (bf16 inference); the output is float32.
  const auto dtype = time_embed->parameters().front().scalar_type();
  const torch::Tensor emb = time_embed->forward(sigma_embedding(noise_labels, options_.model_channels).to(dtype));
  const torch::Tensor ctx = context.to(dtype).contiguous();
  std::vector<torch::Tensor> skips;
  torch::Tensor h = x.to(torch::kFloat);
  for (auto& block : *input_blocks) {
    h = block->as<EmbedSequential>()->forward(h, emb, ctx, context_mask);
    skips.push_back(h);
  }
  h = middle_block->forward(h, emb, ctx, context_mask);
  for (auto& block : *output_blocks) {
    h = block->as<EmbedSequential>()->forward(torch::cat({h, skips.back()}, 1), emb, ctx, context_mask);
    skips.pop_back();
  }
  const torch::Tensor features = torch::silu(out_norm_->forward(h));  // out.0, out.1
  const torch::Tensor f = out_conv_->forward(features).to(torch::kFloat);
  if (!texel_mlp) return f;
  const torch::Tensor prompt = texel_text ? texel_text->forward(token_mean(context, context_mask).to(dtype)) : torch::Tensor();
  // The MLP reads ¼·ln σ whichever form the U-Net's embedding is told.
  const torch::Tensor q = options_.quarter_log_sigma ? noise_labels
                                                     : edm::c_noise(noise_labels.to(torch::kFloat), edm::NoiseEmbedding::QuarterLogSigma);
  return f + texel_mlp->forward(torch::cat({x.to(dtype), features.to(dtype)}, 1), q, prompt);
}

void UNetImpl::set_precision(Precision p) {
  cast_keeping_norms_fp32(*this, p == Precision::BF16 ? torch::kBFloat16 : torch::kFloat);
  // Only bf16 gains from packing everywhere; in fp32 it is faster at 8×8 but slower at 32×32.
  set_conv_packing(*this, p == Precision::BF16);
}

std::map<std::string, CheckpointTensor> reference_unet_state_dict(const Checkpoint& checkpoint, const std::string& source, bool use_ema) {
  const char* part = use_ema ? "model_ema" : "model";
  auto tensors = checkpoint.sub(part);
  if (tensors.empty())
    throw IoError(source + ": no '" + part + "' state dict; is this HAAR's haar_diffusion.pth?" + (use_ema ? " (--no-ema reads `model`)" : ""));
  return tensors;
}

void load_reference_unet(UNetImpl& unet, const std::filesystem::path& checkpoint, bool use_ema) {
  const auto tensors = reference_unet_state_dict(read_torch_checkpoint(checkpoint), checkpoint.string(), use_ema);
  load_state_dict(unet, tensors, checkpoint.string() + (use_ema ? " [model_ema]" : " [model]"));
}

}  // namespace haar
