// Attribute classifier and texture guidance: the classes a caption allows, the log-probability of an allowed set, the
// classifier's mask and gradient, its file, and the guided denoiser.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>

#include "haar/core/error.h"
#include "haar/data/attributes.h"
#include "haar/diffusion/attribute_guidance.h"
#include "haar/diffusion/latent_normalizer.h"
#include "haar/diffusion/texture_guidance.h"
#include "haar/eval/attributes.h"
#include "test_util.h"
#include "torch_test_util.h"

namespace {

haar::AttributeClassifier tiny_classifier(int channels = 8) {
  torch::manual_seed(3);
  haar::AttributeClassifierOptions o;
  o.in_channels = channels;
  o.width = 8;
  haar::AttributeClassifier c(o);
  c->eval();
  return c;
}

torch::Tensor ring_mask() {
  torch::Tensor m = torch::zeros({8, 8}, torch::kBool);
  m.slice(0, 1, 7).slice(1, 2, 6).fill_(true);
  return m;
}

}  // namespace

TEST_CASE("allowed_classes marks what a caption states and leaves other heads open", "[guidance]") {
  const auto& heads = haar::attribute_heads();
  REQUIRE(heads.size() == 3);
  CHECK(heads[0].name == "length");
  CHECK(heads[1].offset == static_cast<std::int64_t>(haar::all_length_classes().size()));
  CHECK(haar::attribute_logits() == 8 + 4 + 5);

  const haar::CaptionAttributes said = haar::parse_caption("short curly hair");
  REQUIRE(said.length != 0);
  REQUIRE(said.texture == haar::value_bit(haar::Texture::Curly));
  const torch::Tensor row = haar::allowed_classes(said);
  for (std::int64_t c = 0; c < heads[0].classes; ++c) CHECK(row[c].item<bool>() == static_cast<bool>(said.length >> c & 1u));
  for (std::int64_t c = 0; c < 4; ++c) CHECK(row[heads[1].offset + c].item<bool>() == (c == static_cast<std::int64_t>(haar::Texture::Curly)));
  CHECK(row.narrow(0, heads[2].offset, heads[2].classes).all().item<bool>());  // bangs unstated

  const torch::Tensor rows = haar::allowed_classes(std::vector<std::string>{"a hairstyle", "long straight hair with bangs"});
  CHECK(rows.sizes() == torch::IntArrayRef{2, haar::attribute_logits()});
  CHECK(rows[0].all().item<bool>());
  CHECK_FALSE(rows[1].narrow(0, heads[2].offset, heads[2].classes)[0].item<bool>());  // "with bangs" rules out none
}

TEST_CASE("allowed_log_prob is the log-probability of the allowed set, 0 for open heads", "[guidance]") {
  const std::int64_t K = haar::attribute_logits(), t = haar::attribute_heads()[1].offset;
  torch::Tensor logits = torch::zeros({2, K});
  logits[0][t] = std::log(2.0);  // texture probabilities 2/5, 1/5, 1/5, 1/5
  logits[1] = torch::randn({K});
  torch::Tensor allowed = torch::ones({2, K}, torch::kBool);
  CHECK(haar::allowed_log_prob(logits, allowed)[1].item<double>() == 0.0);
  allowed[0].narrow(0, t, 4).fill_(false);
  allowed[0][t] = true;
  CHECK(haar::allowed_log_prob(logits, allowed)[0].item<double>() == Approx(std::log(0.4)).epsilon(1e-6));
  allowed[0][t + 1] = true;
  CHECK(haar::allowed_log_prob(logits, allowed)[0].item<double>() == Approx(std::log(0.6)).epsilon(1e-6));
  CHECK_THROWS_AS(haar::allowed_log_prob(logits, allowed.slice(1, 0, 5)), haar::ShapeError);

  const torch::Tensor labels = torch::tensor({0, 0, 0}, torch::kLong).view({1, 3});
  // Uniform logits: each head's cross-entropy is ln(classes).
  CHECK(haar::attribute_cross_entropy(torch::zeros({1, K}), labels).item<double>() ==
        Approx((std::log(8.0) + std::log(4.0) + std::log(5.0)) / 3).epsilon(1e-6));
  CHECK_THROWS_AS(haar::attribute_cross_entropy(torch::zeros({1, K}), labels.slice(1, 0, 2)), haar::ShapeError);
}

TEST_CASE("the attribute classifier ignores off-scalp texels and its gradient matches finite differences", "[guidance]") {
  haar::AttributeClassifier c = tiny_classifier();
  const torch::Tensor mask = ring_mask();
  torch::manual_seed(11);
  const torch::Tensor x = torch::randn({2, 8, 8, 8}), sigma = torch::tensor({0.3f, 5.0f});
  const torch::Tensor logits = c->forward(x, sigma, mask);
  CHECK(logits.sizes() == torch::IntArrayRef{2, haar::attribute_logits()});
  const torch::Tensor off = mask.logical_not().view({1, 1, 8, 8}).to(torch::kFloat);
  CHECK(torch::allclose(c->forward(x + torch::randn_like(x) * off, sigma, mask), logits, 1e-5, 1e-6));
  CHECK_THROWS_AS(c->forward(x.slice(1, 0, 4), sigma, mask), haar::ShapeError);

  torch::Tensor allowed = torch::ones({2, haar::attribute_logits()}, torch::kBool);
  allowed.narrow(1, haar::attribute_heads()[1].offset, 3).fill_(false);  // texture must be kinky
  torch::Tensor grad;
  {
    torch::InferenceMode inference;  // as inside the sampler
    grad = haar::attribute_log_prob_gradient(*c, x, 2.0, mask, allowed);
  }
  REQUIRE(grad.sizes() == x.sizes());
  CHECK(grad.mul(off).abs().max().item<double>() == 0.0);
  const torch::Tensor dir = torch::randn_like(x) * (1 - off);
  const auto lp = [&](const torch::Tensor& at) {
    torch::NoGradGuard no_grad;
    return haar::allowed_log_prob(c->forward(at, torch::full({2}, 2.0f), mask), allowed).sum().item<double>();
  };
  const double h = 1e-2, numeric = (lp(x + dir * h) - lp(x - dir * h)) / (2 * h), analytic = (grad * dir).sum().item<double>();
  CHECK(numeric == Approx(analytic).epsilon(2e-2).margin(1e-4));
  // Nothing stated: the gradient is exactly zero, so guidance leaves the denoiser unchanged.
  CHECK(haar::attribute_log_prob_gradient(*c, x, 2.0, mask, torch::ones_like(allowed)).abs().max().item<double>() == 0.0);
}

TEST_CASE("attribute_guided adds s·σ²·∇ log p and is the identity when off or when nothing is stated", "[guidance]") {
  haar::AttributeGuidance g;
  g.classifier = tiny_classifier();
  g.mask = ring_mask();
  const haar::DenoiseFn plain = [](const torch::Tensor& x, double sigma) { return x / (1 + sigma * sigma); };
  torch::manual_seed(5);
  const torch::Tensor x = torch::randn({2, 8, 8, 8});
  torch::Tensor allowed = torch::ones({2, haar::attribute_logits()}, torch::kBool);
  CHECK(torch::equal(haar::attribute_guided(plain, g, allowed)(x, 1.5), plain(x, 1.5)));  // scale 0: off
  g.scale = 2.0;
  CHECK(torch::equal(haar::attribute_guided(plain, g, allowed)(x, 1.5), plain(x, 1.5)));
  allowed[1].narrow(0, 0, 7).fill_(false);  // row 1: mid-back length
  const torch::Tensor d = haar::attribute_guided(plain, g, allowed)(x, 1.5);
  const torch::Tensor grad = haar::attribute_log_prob_gradient(*g.classifier, x, 1.5, g.mask, allowed);
  CHECK(torch::allclose(d, plain(x, 1.5) + grad * (2.0 * 1.5 * 1.5), 1e-5, 1e-6));
  CHECK(torch::equal(d[0], plain(x, 1.5)[0]));
  CHECK(d[1].sub(plain(x, 1.5)[1]).abs().max().item<double>() > 0);
  CHECK_THROWS_AS(haar::attribute_guided(plain, g, allowed.slice(0, 0, 1))(x, 1.5), haar::ShapeError);
}

TEST_CASE("classifier files round-trip and are refused for another latent space", "[guidance]") {
  const std::filesystem::path dir = haar::testing::test_dir("guidance_file");
  haar::AttributeClassifier c = tiny_classifier();
  const haar::LatentNormalizer ours = haar::LatentNormalizer::scale(8, 0.5), other = haar::LatentNormalizer::scale(8, 0.25);
  CHECK(ours.fingerprint().size() == 16);
  CHECK(ours.fingerprint() == haar::LatentNormalizer::scale(8, 0.5).fingerprint());
  CHECK(ours.fingerprint() != other.fingerprint());
  haar::save_attribute_classifier(dir / "c.safetensors", *c, ours.fingerprint());
  haar::AttributeClassifier back = haar::load_guidance_classifier(dir / "c.safetensors", ours, torch::kCPU);
  const torch::Tensor x = torch::randn({1, 8, 8, 8}), s = torch::tensor({1.0f});
  CHECK(torch::equal(back->forward(x, s, ring_mask()), c->forward(x, s, ring_mask())));
  CHECK_THROWS_AS(haar::load_guidance_classifier(dir / "c.safetensors", other, torch::kCPU), haar::ConfigError);
  CHECK_THROWS_AS(haar::load_guidance_classifier(dir / "missing.safetensors", ours, torch::kCPU), haar::IoError);
  haar::LatentNormalizer::scale(8, 0.5).save(dir / "not_a_classifier.safetensors");
  CHECK_THROWS_AS(haar::load_guidance_classifier(dir / "not_a_classifier.safetensors", ours, torch::kCPU), haar::IoError);
  // The tools' flags: scale 0 is off without touching files; a model directory without a classifier is a clear error.
  CHECK_FALSE(haar::attribute_guidance(dir / "nowhere", "", 0.0, ours, torch::kCPU).active());
  CHECK_THROWS_AS(haar::attribute_guidance(dir, "", 1.0, ours, torch::kCPU), haar::ConfigError);
  CHECK(haar::attribute_guidance(dir, (dir / "c.safetensors").string(), 1.0, ours, torch::kCPU).active());
}

TEST_CASE("strand_curvature is the texture measurement's turning per metre, differentiably", "[guidance]") {
  torch::manual_seed(2);
  const torch::Tensor pts = torch::randn({3, 20, 3}).mul(0.01).cumsum(1);
  const torch::Tensor k = haar::strand_curvature(pts, 4);
  for (int i = 0; i < 3; ++i) {
    const torch::Tensor p = pts[i].slice(0, 4).contiguous();
    haar::RowMatrix3f m(p.size(0), 3);
    std::memcpy(m.data(), p.data_ptr<float>(), sizeof(float) * static_cast<std::size_t>(p.numel()));
    CHECK(k[i].item<double>() == Approx(haar::mean_curvature(m)).epsilon(1e-4));
  }
  // A straight strand turns 0; a quarter circle of radius 5 cm in 50 points turns ≈ 1/r.
  const torch::Tensor t = torch::linspace(0, 1, 50).unsqueeze(1);
  CHECK(haar::strand_curvature(torch::cat({t, t * 2, t * 0}, 1).unsqueeze(0), 0).item<double>() == Approx(0).margin(1e-3));
  const torch::Tensor a = torch::linspace(0, M_PI / 2, 50);
  const torch::Tensor arc = torch::stack({a.cos(), a.sin(), torch::zeros_like(a)}, 1).mul(0.05).unsqueeze(0);
  CHECK(haar::strand_curvature(arc, 0).item<double>() == Approx(20.0).epsilon(0.03));
  CHECK_THROWS_AS(haar::strand_curvature(arc.slice(1, 0, 5), 10), haar::ShapeError);
}

TEST_CASE("texture guidance targets the stated texture's curvature and keeps strand lengths", "[guidance]") {
  const torch::Tensor allowed = haar::allowed_classes(std::vector<std::string>{"long curly hair", "a hairstyle", "short straight hair"});
  const torch::Tensor targets = haar::texture_targets(allowed);
  CHECK(targets[0].item<double>() == Approx(79.0).epsilon(1e-5));
  CHECK(targets[1].item<double>() == 0.0);
  CHECK(targets[2].item<double>() == Approx(8.0).epsilon(1e-5));
  CHECK_THROWS_AS(haar::texture_targets(allowed.slice(1, 0, 4)), haar::ShapeError);

  torch::manual_seed(9);
  haar::TextureGuidance g;
  g.vae = haar::StrandVAE(haar::testing::tiny_strand_vae_options(8));
  g.vae->eval();
  {
    torch::NoGradGuard no_grad;  // the decoder's last layer starts at zero (straight, zero-length strands)
    for (auto& p : g.vae->parameters()) p.add_(torch::randn_like(p) * 0.1);
  }
  g.latents = haar::LatentNormalizer::scale(8, 1.0);
  g.mask = ring_mask();
  const haar::DenoiseFn plain = [](const torch::Tensor& x, double) { return x; };
  const torch::Tensor x = torch::randn({2, 8, 8, 8}) * g.mask.to(torch::kFloat);
  const torch::Tensor tgt = torch::tensor({60.0f, 0.0f});
  CHECK(torch::equal(haar::texture_guided(plain, g, tgt)(x, 1.0), x));  // scale 0: off
  g.scale = 30.0;
  const auto measure = [&](const torch::Tensor& z) {
    torch::NoGradGuard no_grad;
    const torch::Tensor lat = z[0].flatten(1).index_select(1, g.mask.flatten().nonzero().squeeze(1)).t();
    const torch::Tensor pts = g.vae->decode(lat);
    return std::make_pair(haar::strand_curvature(pts).clamp_min(1.0).log(), pts.diff(1, 1).norm(2, -1).sum(1).log());
  };
  const auto error = [](const torch::Tensor& log_k) { return (log_k - std::log(60.0)).pow(2).mean().item<double>(); };
  torch::Tensor d;
  {
    torch::InferenceMode inference;
    d = haar::texture_guided(plain, g, tgt)(x, 1.0);
  }
  CHECK(torch::equal(d[1], x[1]));                                      // no texture stated: untouched
  CHECK(torch::equal(haar::texture_guided(plain, g, tgt)(x, 6.0), x));  // above sigma_max
  const auto [k0, len0] = measure(x);
  const auto [k1, len1] = measure(d);
  CHECK(error(k1) < error(k0));
  // Curvature moves; lengths move only at second order.
  const double dk = (k1 - k0).abs().mean().item<double>(), dlen = (len1 - len0).abs().mean().item<double>();
  INFO("mean |Δ ln κ| " << dk << ", mean |Δ ln length| " << dlen);
  REQUIRE(dk > 1e-4);
  CHECK(dlen < 0.1 * dk);
  CHECK_THROWS_AS(haar::texture_guided(plain, g, tgt.slice(0, 0, 1))(x, 1.0), haar::ShapeError);
}
