#include "haar/diffusion/upsample.h"

#include <ATen/CPUGeneratorImpl.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <vector>

#include "haar/core/error.h"
#include "haar/core/rng.h"
#include "haar/geometry/mesh.h"
#include "haar/geometry/scalp.h"
#include "haar/geometry/strands_torch.h"

namespace haar {
namespace {

std::string shape_str(const torch::Tensor& t) { return t.defined() ? c10::str(t.sizes()) : std::string("undefined"); }

// Checks guide.latents [C, P, P] and guide.mask [P, P]; returns P.
std::int64_t check_guide(const LatentMap& guide, const char* fn) {
  const torch::Tensor& z = guide.latents;
  if (!z.defined() || z.dim() != 3 || z.size(1) != z.size(2) || z.size(1) < 1 || z.size(0) < 1)
    throw ShapeError(std::string(fn) + ": guide latents must be [C, P, P], got " + shape_str(z));
  const std::int64_t P = z.size(1);
  const torch::Tensor& m = guide.mask;
  if (!m.defined() || m.dim() != 2 || m.size(0) != P || m.size(1) != P)
    throw ShapeError(std::string(fn) + ": guide mask must be [" + std::to_string(P) + ", " + std::to_string(P) +
                     "] to match latents " + shape_str(z) + ", got " + shape_str(m));
  return P;
}

// Where each of N target texels reads the guide: out[n] = Σ_k weight[n, k] · src[index[n, k]].
struct Sampling {
  torch::Tensor index;   // [N, K] int64, CPU
  torch::Tensor weight;  // [N, K] float64, CPU; rows sum to 1
};

// Guide coordinate of a target texel (align_corners = false), clamped to [0, P − 1] as PyTorch does.
torch::Tensor guide_coord(const torch::Tensor& dst, std::int64_t P, std::int64_t R) {
  const double scale = static_cast<double>(P) / static_cast<double>(R);
  return ((dst.to(torch::kFloat64) + 0.5) * scale - 0.5).clamp(0.0, static_cast<double>(P - 1));
}

// Nearest valid guide cell (flat index) to each point p = (y[n], x[n]) in guide coordinates, by brute
// force over the valid cells in chunks: argmin_q |p − q|² = argmin_q (|q|² − 2 p·q), one matrix product
// per chunk (float64, so near-ties resolve as the exact distances do; exact ties go to the lowest
// row-major cell, argmin returning the first minimum).
torch::Tensor nearest_valid_cell(const torch::Tensor& y, const torch::Tensor& x, const torch::Tensor& valid_cells,
                                 std::int64_t P) {
  const torch::Tensor q = torch::stack({torch::div(valid_cells, P, "floor"), torch::remainder(valid_cells, P)}, 1)
                              .to(torch::kFloat64);                    // [M, 2]
  const torch::Tensor qq = (q * q).sum(1).unsqueeze(0);                // [1, M]
  const torch::Tensor p = torch::stack({y, x}, 1).to(torch::kFloat64);  // [F, 2]
  std::vector<torch::Tensor> parts;
  constexpr std::int64_t kChunk = 4096;
  for (std::int64_t s = 0; s < p.size(0); s += kChunk) {
    const torch::Tensor score = torch::addmm(qq, p.slice(0, s, std::min(p.size(0), s + kChunk)), q.t(), 1.0, -2.0);
    parts.push_back(valid_cells.index_select(0, score.argmin(1)));
  }
  return parts.empty() ? torch::empty({0}, torch::kLong) : torch::cat(parts);
}

// Legacy nearest (cell floor(dst·P/R), in exact integer arithmetic), moved to the nearest valid cell
// where that one is off the scalp.
Sampling nearest_sampling(const torch::Tensor& rows, const torch::Tensor& cols, const torch::Tensor& valid_flat,
                          const torch::Tensor& valid_cells, std::int64_t P, std::int64_t R) {
  const torch::Tensor a = torch::div(rows * P, R, "floor").clamp_max(P - 1);
  const torch::Tensor c = torch::div(cols * P, R, "floor").clamp_max(P - 1);
  torch::Tensor index = a * P + c;
  const torch::Tensor bad = (~valid_flat.index_select(0, index)).nonzero().squeeze(1);
  if (bad.numel() > 0) {
    const torch::Tensor nn = nearest_valid_cell(guide_coord(rows.index_select(0, bad), P, R),
                                                guide_coord(cols.index_select(0, bad), P, R), valid_cells, P);
    index.index_copy_(0, bad, nn);
  }
  return {index.unsqueeze(1), torch::ones({index.size(0), 1}, torch::kFloat64)};
}

// Bilinear weights (align_corners = false) restricted to valid cells and renormalised; texels whose four
// neighbours are all off the scalp take the nearest valid cell.
Sampling bilinear_sampling(const torch::Tensor& rows, const torch::Tensor& cols, const torch::Tensor& valid_flat,
                           const torch::Tensor& valid_cells, std::int64_t P, std::int64_t R) {
  const torch::Tensor y = guide_coord(rows, P, R), x = guide_coord(cols, P, R);
  const torch::Tensor y0 = y.floor().to(torch::kLong), x0 = x.floor().to(torch::kLong);
  const torch::Tensor y1 = (y0 + 1).clamp_max(P - 1), x1 = (x0 + 1).clamp_max(P - 1);
  const torch::Tensor ly = y - y0.to(torch::kFloat64), lx = x - x0.to(torch::kFloat64);
  const torch::Tensor hy = 1.0 - ly, hx = 1.0 - lx;
  torch::Tensor index = torch::stack({y0 * P + x0, y0 * P + x1, y1 * P + x0, y1 * P + x1}, 1);
  torch::Tensor weight = torch::stack({hy * hx, hy * lx, ly * hx, ly * lx}, 1);
  weight = weight * valid_flat.index({index}).to(torch::kFloat64);
  const torch::Tensor den = weight.sum(1, /*keepdim=*/true);
  // A total valid weight this small means the texel sits (numerically) only on off-scalp cells.
  const torch::Tensor ok = den > 1e-9;
  weight = torch::where(ok, weight / den.clamp_min(1e-9), torch::zeros_like(weight));
  const torch::Tensor bad = (~ok.squeeze(1)).nonzero().squeeze(1);
  if (bad.numel() > 0) {
    const torch::Tensor nn = nearest_valid_cell(y.index_select(0, bad), x.index_select(0, bad), valid_cells, P);
    const torch::Tensor fix_index = nn.unsqueeze(1).repeat({1, 4});
    torch::Tensor fix_weight = torch::zeros({bad.size(0), 4}, torch::kFloat64);
    fix_weight.select(1, 0).fill_(1.0);
    index.index_copy_(0, bad, fix_index);
    weight.index_copy_(0, bad, fix_weight);
  }
  return {index, weight};
}

// src [P*P, K] (already zero at invalid cells; one row per cell, so each gather copies whole rows)
// sampled at the texels: [N, K].
torch::Tensor apply_sampling(const Sampling& s, const torch::Tensor& src) {
  const torch::Tensor index = s.index.to(src.device());
  if (index.size(1) == 1) return src.index_select(0, index.select(1, 0));  // nearest: weights are 1
  const torch::Tensor weight = s.weight.to(src.device(), src.scalar_type());
  torch::Tensor out = src.index_select(0, index.select(1, 0)) * weight.select(1, 0).unsqueeze(1);
  for (std::int64_t k = 1; k < index.size(1); ++k)
    out.addcmul_(src.index_select(0, index.select(1, k)), weight.select(1, k).unsqueeze(1));
  return out;
}

torch::Tensor long_tensor(const std::vector<std::int32_t>& v) {
  return torch::from_blob(const_cast<std::int32_t*>(v.data()), {static_cast<std::int64_t>(v.size())}, torch::kInt)
      .to(torch::kLong);  // copies
}

// Uniform integer in [0, bound) from a 64-bit engine, unbiased (rejection of the short last interval),
// so the draw does not depend on the standard library's distribution implementation.
std::uint64_t uniform_below(Rng& rng, std::uint64_t bound) {
  const std::uint64_t threshold = (0 - bound) % bound;  // 2⁶⁴ mod bound
  for (;;) {
    const std::uint64_t u = rng();
    if (u >= threshold) return u % bound;
  }
}

}  // namespace

UpsampleMode upsample_mode_from_string(const std::string& name) {
  std::string s = name;
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char ch) { return static_cast<char>(std::tolower(ch)); });
  if (s == "nearest") return UpsampleMode::Nearest;
  if (s == "bilinear") return UpsampleMode::Bilinear;
  if (s == "mixed") return UpsampleMode::Mixed;
  throw ConfigError("unknown upsampling mode '" + name + "' (choose nearest, bilinear or mixed)");
}

std::string to_string(UpsampleMode mode) {
  switch (mode) {
    case UpsampleMode::Nearest: return "nearest";
    case UpsampleMode::Bilinear: return "bilinear";
    case UpsampleMode::Mixed: return "mixed";
  }
  return "unknown";
}

double blend_weight(double s) {
  const double f = s <= 0.9 ? 1.0 - 1.63 * std::pow(s, 5) : 0.4 - 0.4 * s;
  return std::clamp(f, 0.0, 1.0);
}

torch::Tensor blend_weight(const torch::Tensor& s) {
  return torch::where(s <= 0.9, 1.0 - 1.63 * s.pow(5), 0.4 - 0.4 * s).clamp(0.0, 1.0);
}

torch::Tensor strand_similarity(const torch::Tensor& segments, const torch::Tensor& valid) {
  if (!segments.defined() || segments.dim() != 4 || segments.size(3) != 3 || segments.size(2) < 1)
    throw ShapeError("strand_similarity: segments must be [H, W, S, 3] with S >= 1, got " + shape_str(segments));
  const std::int64_t H = segments.size(0), W = segments.size(1);
  if (!valid.defined() || valid.dim() != 2 || valid.size(0) != H || valid.size(1) != W)
    throw ShapeError("strand_similarity: valid must be [" + std::to_string(H) + ", " + std::to_string(W) +
                     "] to match segments " + shape_str(segments) + ", got " + shape_str(valid));
  torch::NoGradGuard no_grad;
  const torch::Tensor v = valid.to(segments.device(), torch::kBool);
  const torch::Tensor seg = torch::where(v.unsqueeze(-1).unsqueeze(-1), segments.to(torch::kFloat), torch::zeros({}, segments.options().dtype(torch::kFloat)));
  // Mean over segments of the cosine between two cells' strands; a zero vector gives 0.
  auto pair_similarity = [](const torch::Tensor& a, const torch::Tensor& b) {
    return ((a * b).sum(-1) / (a.norm(2, -1) * b.norm(2, -1) + 1e-20)).mean(-1);
  };
  // One axis (dim 0 = rows/v, 1 = cols/u): the + neighbour's pair, else the − neighbour's pair.
  auto axis = [&](int dim) -> std::pair<torch::Tensor, torch::Tensor> {
    const std::int64_t n = seg.size(dim);
    if (n < 2) return {torch::zeros({H, W}, seg.options()), torch::zeros({H, W}, v.options())};
    const torch::Tensor s = pair_similarity(seg.narrow(dim, 0, n - 1), seg.narrow(dim, 1, n - 1));
    const torch::Tensor ok = v.narrow(dim, 0, n - 1) & v.narrow(dim, 1, n - 1);
    const torch::Tensor zs = torch::zeros_like(s.narrow(dim, 0, 1)), zo = torch::zeros_like(ok.narrow(dim, 0, 1));
    const torch::Tensor plus_s = torch::cat({s, zs}, dim), plus_ok = torch::cat({ok, zo}, dim);
    const torch::Tensor minus_s = torch::cat({zs, s}, dim), minus_ok = torch::cat({zo, ok}, dim);
    const torch::Tensor has = plus_ok | minus_ok;
    const torch::Tensor val = torch::where(plus_ok, plus_s, torch::where(minus_ok, minus_s, torch::zeros_like(plus_s)));
    return {val, has};
  };
  const auto [sx, hx] = axis(1);
  const auto [sy, hy] = axis(0);
  const torch::Tensor count = (hx.to(torch::kFloat) + hy.to(torch::kFloat)).clamp_min(1.0);
  return (sx + sy) / count;  // both are 0 where their axis found no valid neighbour
}

torch::Tensor guide_segments(const Strands& decoded, const torch::Tensor& mask) {
  if (!mask.defined() || mask.dim() != 2)
    throw ShapeError("guide_segments: mask must be [P, P], got " + shape_str(mask));
  const torch::Tensor flat = mask.reshape({-1}).to(torch::kCPU, torch::kBool);
  const torch::Tensor idx = flat.nonzero().squeeze(1);
  if (static_cast<std::int64_t>(decoded.num_strands()) != idx.numel())
    throw ShapeError("guide_segments: " + std::to_string(decoded.num_strands()) + " strands for " +
                     std::to_string(idx.numel()) + " masked cells");
  if (decoded.empty()) throw ShapeError("guide_segments: no strands (the mask has no cell)");
  const torch::Tensor pts = strands_as_tensor(decoded);  // borrowed; the difference below copies
  if (pts.size(1) < 2) throw ShapeError("guide_segments: strands need at least 2 points");
  const torch::Tensor seg = pts.slice(1, 1) - pts.slice(1, 0, -1);
  const std::int64_t S = seg.size(1);
  torch::Tensor out = torch::zeros({flat.size(0), S, 3}, torch::kFloat);
  out.index_copy_(0, idx, seg);
  return out.view({mask.size(0), mask.size(1), S, 3});
}

LatentMap upsample_latent_map(const LatentMap& guide, const torch::Tensor& similarity, const ScalpMap& target,
                              const UpsampleOptions& options) {
  const std::int64_t P = check_guide(guide, "upsample_latent_map");
  const bool mixed = options.mode == UpsampleMode::Mixed;
  if (similarity.defined() && (similarity.dim() != 2 || similarity.size(0) != P || similarity.size(1) != P))
    throw ShapeError("upsample_latent_map: similarity must be [" + std::to_string(P) + ", " + std::to_string(P) +
                     "], got " + shape_str(similarity));
  if (mixed && !similarity.defined())
    throw ShapeError("upsample_latent_map: mixed mode needs the guide similarity [" + std::to_string(P) + ", " +
                     std::to_string(P) + "]");
  if (mixed && options.noise &&
      !(std::isfinite(options.noise_mean) && std::isfinite(options.noise_std) && options.noise_std >= 0))
    throw ConfigError("upsample: noise_mean must be finite and noise_std finite and >= 0");
  const std::int64_t R = target.T;
  if (R < 1 || target.face.size() != static_cast<std::size_t>(R * R))
    throw ShapeError("upsample_latent_map: target scalp map is malformed (T = " + std::to_string(R) + ")");

  torch::NoGradGuard no_grad;
  const torch::Device dev = guide.latents.device();
  const std::int64_t C = guide.latents.size(0);
  const torch::Tensor valid_flat = guide.mask.reshape({P * P}).to(torch::kCPU, torch::kBool);
  const torch::Tensor valid_cells = valid_flat.nonzero().squeeze(1);
  if (valid_cells.numel() == 0) throw ShapeError("upsample_latent_map: the guide mask has no valid cell");

  LatentMap out;
  out.mask = scalp_mask(target).to(dev);
  const std::vector<std::int32_t> texels = target.valid_texels();
  const auto N = static_cast<std::int64_t>(texels.size());
  if (N == 0) {
    out.latents = torch::zeros({C, R, R}, guide.latents.options().dtype(torch::kFloat));
    return out;
  }
  const torch::Tensor flat_texels = long_tensor(texels);
  const torch::Tensor rows = torch::div(flat_texels, R, "floor"), cols = torch::remainder(flat_texels, R);

  // Work on [cells, channels] rows. Off-scalp cells are zeroed (NaN/inf junk included), so a zero
  // weight there really contributes 0.
  const torch::TensorOptions fopts = guide.latents.options().dtype(torch::kFloat);
  const torch::Tensor mask_dev = valid_flat.to(dev).unsqueeze(1);
  const torch::Tensor src = torch::where(mask_dev, guide.latents.to(torch::kFloat).reshape({C, P * P}).t(),
                                         torch::zeros({}, fopts)).contiguous();
  torch::Tensor z;  // [N, C]
  if (options.mode == UpsampleMode::Nearest) {
    z = apply_sampling(nearest_sampling(rows, cols, valid_flat, valid_cells, P, R), src);
  } else {
    const Sampling bil = bilinear_sampling(rows, cols, valid_flat, valid_cells, P, R);
    z = apply_sampling(bil, src);
    if (mixed) {
      const torch::Tensor near = apply_sampling(nearest_sampling(rows, cols, valid_flat, valid_cells, P, R), src);
      const torch::Tensor sim = torch::where(mask_dev, similarity.to(dev, torch::kFloat).reshape({P * P, 1}),
                                             torch::zeros({}, fopts));
      const torch::Tensor w = blend_weight(apply_sampling(bil, sim));  // [N, 1]
      z = w * near + (1.0 - w) * z;
      if (options.noise) {
        // σ_c over the valid target texels; one η·sign per texel shared by all channels. Drawn on the
        // CPU (η first, then the signs) so that a seed means the same noise on every device.
        const torch::Tensor sigma = N >= 2 ? z.std(0, /*unbiased=*/true, /*keepdim=*/true) : torch::zeros({1, C}, fopts);
        at::Generator gen = at::detail::createCPUGenerator(derive_seed(options.seed, "upsample/noise"));
        const torch::TensorOptions cpu_float = torch::TensorOptions().dtype(torch::kFloat);
        const torch::Tensor eta = torch::randn({N}, gen, cpu_float) * static_cast<float>(options.noise_std) +
                                  static_cast<float>(options.noise_mean);
        const torch::Tensor sign = torch::randint(0, 2, {N}, gen, cpu_float) * 2.0f - 1.0f;
        z = z + (eta * sign).to(dev).unsqueeze(1) * sigma;
      }
    }
  }
  torch::Tensor dense = torch::zeros({R * R, C}, fopts);
  dense.index_copy_(0, flat_texels.to(dev), z);
  out.latents = dense.t().contiguous().view({C, R, R});
  return out;
}

Strands upsample_hairstyle(StrandVAEImpl& vae, const LatentMap& guide, const ScalpMap& guide_scalp,
                           const ScalpMap& target, const UpsampleOptions& options, torch::Device device,
                           std::int64_t max_strands, std::int64_t batch, const Strands* decoded_guides) {
  const std::int64_t P = check_guide(guide, "upsample_hairstyle");
  if (guide_scalp.T != P)
    throw ShapeError("upsample_hairstyle: guide scalp map has resolution " + std::to_string(guide_scalp.T) +
                     ", the guide latents are " + std::to_string(P) + "x" + std::to_string(P));
  if (max_strands < 0) throw ConfigError("upsample_hairstyle: max_strands must be >= 0 (0 = all texels)");
  if (batch < 1) throw ConfigError("upsample_hairstyle: batch must be >= 1");
  torch::Tensor similarity;
  if (options.mode == UpsampleMode::Mixed) {
    torch::NoGradGuard no_grad;
    const torch::Tensor decodable = guide.mask.to(torch::kCPU, torch::kBool) & scalp_mask(guide_scalp);
    if (decodable.any().item<bool>()) {
      const auto count = decodable.sum().item<std::int64_t>();
      if (decoded_guides && static_cast<std::int64_t>(decoded_guides->num_strands()) != count)
        throw ShapeError("upsample_hairstyle: " + std::to_string(decoded_guides->num_strands()) + " decoded guides for " +
                         std::to_string(count) + " decodable guide cells");
      const Strands strands =
          decoded_guides ? *decoded_guides : decode_latent_map(vae, guide_scalp, LatentMap{guide.latents.cpu(), decodable}, device, batch);
      similarity = strand_similarity(guide_segments(strands, decodable), decodable);
    } else {
      similarity = torch::zeros({P, P});
    }
  }
  LatentMap dense = upsample_latent_map(guide, similarity, target, options);
  const std::int64_t N = target.num_valid();
  if (max_strands > 0 && max_strands < N) {
    // Partial Fisher–Yates over the row-major valid texels, then back to row-major order.
    std::vector<std::int32_t> texels = target.valid_texels();
    Rng rng = make_rng(options.seed, "upsample/subset");
    for (std::int64_t i = 0; i < max_strands; ++i) {
      const auto j = i + static_cast<std::int64_t>(uniform_below(rng, static_cast<std::uint64_t>(N - i)));
      std::swap(texels[static_cast<std::size_t>(i)], texels[static_cast<std::size_t>(j)]);
    }
    texels.resize(static_cast<std::size_t>(max_strands));
    std::sort(texels.begin(), texels.end());
    const torch::Tensor idx = long_tensor(texels);
    torch::Tensor subset = torch::zeros({static_cast<std::int64_t>(target.T) * target.T}, torch::kBool);
    subset.index_fill_(0, idx, true);
    dense.mask = subset.view({target.T, target.T});
  } else {
    dense.mask = dense.mask.cpu();
  }
  dense.latents = dense.latents.cpu();  // decode_latent_map moves each batch to `device`
  return decode_latent_map(vae, target, dense, device, batch);
}

int resolution_for_strands(const TriMesh& scalp, std::int64_t n) {
  if (n < 1) throw ConfigError("resolution_for_strands: the strand count must be >= 1, got " + std::to_string(n));
  auto count = [&](int R) { return static_cast<std::int64_t>(rasterize_scalp(scalp, R).num_valid()); };
  constexpr int kProbe = 128;
  const double coverage = static_cast<double>(count(kProbe)) / (kProbe * kProbe);
  if (coverage <= 0) throw ConfigError("resolution_for_strands: the scalp covers no texel of its UV raster");
  int R = static_cast<int>(std::ceil(std::sqrt(static_cast<double>(n) / coverage)));
  R = std::clamp(R, kMinScalpResolution, kMaxScalpResolution);
  if (count(R) >= n) {
    while (R > kMinScalpResolution && count(R - 1) >= n) --R;
    return R;
  }
  while (R < kMaxScalpResolution) {
    ++R;
    if (count(R) >= n) return R;
  }
  throw ConfigError("resolution_for_strands: " + std::to_string(n) + " strands need more than the maximum resolution " +
                    std::to_string(kMaxScalpResolution) + " gives (" + std::to_string(count(kMaxScalpResolution)) +
                    " texels)");
}

}  // namespace haar
