// Strand VAE modules: reference parameter counts and names, the published checkpoint layout, shapes.
#include <catch2/catch.hpp>
#include <filesystem>

#include "haar/core/config.h"
#include "haar/core/error.h"
#include "haar/io/checkpoint_torch.h"
#include "haar/models/strand_vae.h"
#include "test_util.h"
#include "torch_test_util.h"

namespace {

using haar::testing::count_parameters;

haar::StrandVAEOptions reference_options() {
  haar::StrandVAEOptions o;
  o.encoder = "resnet50";
  o.decoder = "siren";
  o.input_scale = 1.0;
  return o;
}

std::filesystem::path fixture(const std::string& name) {
  return std::filesystem::path(HAAR_TEST_DIR) / "fixtures" / "checkpoints" / name;
}

}  // namespace

TEST_CASE("reference encoder and decoder have the published parameter counts", "[vae]") {
  haar::StrandVAE vae(reference_options());
  auto children = vae->named_children();
  CHECK(count_parameters(*children["encoder"]) == 16216640);
  CHECK(count_parameters(*children["decoder"]) == 1053699);
}

TEST_CASE("strand_ckpt.pth's layout loads by name into resnet50 + siren", "[vae]") {
  haar::StrandVAE vae(reference_options());
  haar::load_strand_prior(vae, fixture("strand_prior_layout.pt"));
  const auto params = vae->named_parameters();
  // Every element of a fixture tensor holds the same value; the grid is the reference's linspace.
  CHECK(params["decoder.wrapper.net.last_layer.bias"].min().item<float>() ==
        params["decoder.wrapper.net.last_layer.bias"].max().item<float>());
  const auto grid = vae->named_buffers()["decoder.wrapper.grid"];
  CHECK(grid[0][0].item<float>() == -1.f);
  CHECK(grid[98][0].item<float>() == 1.f);
  CHECK(vae->named_buffers()["encoder.encoder.bn1.num_batches_tracked"].item<std::int64_t>() == 10);

  haar::StrandVAEOptions small;  // conv + mlp cannot take the prior
  haar::StrandVAE other(small);
  CHECK_THROWS_AS(haar::load_strand_prior(other, fixture("strand_prior_layout.pt")), haar::ConfigError);
  CHECK_THROWS_WITH(haar::load_strand_prior(vae, fixture("model.pt")), Catch::Contains("no 'encoder' state dict"));
}

TEST_CASE("load_state_dict names missing, unexpected and mis-shaped keys", "[vae]") {
  torch::nn::Linear lin(3, 2);
  const haar::Checkpoint c = haar::read_torch_checkpoint(fixture("model.pt"));
  auto layer = c.sub("model.layer");
  const torch::Tensor before = lin->weight.clone();
  REQUIRE_NOTHROW(haar::load_state_dict(*lin, layer, "model.pt"));
  CHECK(lin->weight[1][2].item<float>() == -5.5f);
  torch::nn::Linear wrong(2, 2);
  CHECK_THROWS_WITH(haar::load_state_dict(*wrong, layer, "model.pt"), Catch::Contains("'weight' has shape [2, 3]"));
  auto extra = layer;
  extra["gamma"] = layer.at("bias");
  CHECK_THROWS_WITH(haar::load_state_dict(*lin, extra, "model.pt"), Catch::Contains("unexpected 'gamma'"));
  layer.erase("bias");
  CHECK_THROWS_WITH(haar::load_state_dict(*lin, layer, "model.pt"), Catch::Contains("missing 'bias'"));
}

TEST_CASE("VAE shapes: roots stay at zero, bad shapes are refused", "[vae]") {
  for (const char* dec : {"mlp", "siren"}) {
    haar::StrandVAEOptions o;
    o.decoder = dec;
    haar::StrandVAE vae(o);
    const torch::Tensor x = torch::randn({5, 100, 3}) * 0.01;
    const auto out = vae->forward(x, torch::randn({5, 64}));
    CHECK(out.recon.sizes() == torch::IntArrayRef({5, 100, 3}));
    CHECK(out.mu.sizes() == torch::IntArrayRef({5, 64}));
    CHECK(out.recon.select(1, 0).abs().max().item<float>() == 0.f);
    CHECK_THROWS_AS(vae->encode(torch::zeros({5, 99, 3})), haar::ShapeError);
    CHECK_THROWS_AS(vae->decode(torch::zeros({5, 32})), haar::ShapeError);
  }
}

TEST_CASE("bf16 decoding: the mlp decoder's layers in bf16, float32 out, the others unchanged", "[vae][bf16]") {
  for (const char* dec : {"mlp", "siren"}) {
    INFO(dec);
    haar::StrandVAEOptions o;
    o.decoder = dec;
    torch::manual_seed(5);
    haar::StrandVAE vae(o);
    vae->eval();
    torch::NoGradGuard no_grad;
    for (auto& p : vae->parameters()) p.normal_(0, 0.05);  // the mlp's output layer starts at zero
    const torch::Tensor z = torch::randn({64, 64});
    const torch::Tensor ref = vae->decode(z);
    vae->set_decoder_precision(haar::Precision::BF16);
    const torch::Tensor low = vae->decode(z);
    CHECK(low.scalar_type() == torch::kFloat);
    CHECK(low.select(1, 0).abs().max().item<float>() == 0.f);
    const double rel = ((low - ref).norm() / ref.norm()).item<double>();
    if (std::string(dec) == "mlp") {
      CHECK(rel > 1e-5);  // it did run in bf16
      CHECK(rel < 2e-2);
    } else {
      CHECK(rel == 0.0);
    }
    // Back to fp32 (with the bf16-rounded weights, as the U-Net's set_precision).
    vae->set_decoder_precision(haar::Precision::FP32);
    for (const auto& p : vae->parameters()) CHECK(p.scalar_type() == torch::kFloat);
    CHECK(((vae->decode(z) - ref).norm() / ref.norm()).item<double>() < 2e-2);
  }
}

namespace {

// N strands of 10 points whose points 1…9 lie on a 2-d affine plane of R²⁷: exactly representable
// by two principal directions, with variances 4 and 0.25 (in the VAE's scaled units).
torch::Tensor planar_strands(std::int64_t n) {
  torch::manual_seed(3);
  const torch::Tensor q = std::get<0>(torch::linalg_qr(torch::randn({27, 2})));  // orthonormal columns
  const torch::Tensor coeff = torch::randn({n, 2}) * torch::tensor({2.0f, 0.5f});
  const torch::Tensor offset = torch::linspace(0.1, 2.7, 27);
  const torch::Tensor pts = (coeff.mm(q.t()) + offset).view({n, 9, 3}) / 10.0;  // metres, input_scale 10
  return torch::cat({torch::zeros({n, 1, 3}), pts}, 1);
}

haar::StrandVAEOptions pca_options(int latent) {
  haar::StrandVAEOptions o;
  o.encoder = o.decoder = "pca";
  o.points = 10;
  o.latent = latent;
  return o;
}

}  // namespace

TEST_CASE("pca codec: a planar strand set is fitted exactly, orthonormal, by decreasing variance", "[vae][pca]") {
  const torch::Tensor x = planar_strands(4000);
  haar::StrandVAE vae(pca_options(4));
  CHECK(vae->fit_pca(x) == Approx(1.0).epsilon(1e-6));  // the plane is all the variance there is
  torch::NoGradGuard no_grad;
  const auto out = vae->forward(x, torch::Tensor());
  CHECK((out.recon - x).abs().max().item<float>() < 1e-5f);
  CHECK(out.recon.select(1, 0).abs().max().item<float>() == 0.f);
  const torch::Tensor c = vae->named_buffers()["encoder.components"];
  CHECK(torch::allclose(c.mm(c.t()), torch::eye(4), 1e-5, 1e-5));
  CHECK(torch::equal(c, vae->named_buffers()["decoder.components"]));
  // Latent variances are the plane's (4, 0.25), then nothing; sampling adds no noise (log σ² = −20).
  const torch::Tensor var = out.mu.var(0);
  CHECK(var[0].item<float>() == Approx(4.0).epsilon(0.06));
  CHECK(var[1].item<float>() == Approx(0.25).epsilon(0.06));
  CHECK(var.slice(0, 2).max().item<float>() < 1e-8f);
  CHECK((vae->forward(x, torch::randn({x.size(0), 4})).z - out.mu).abs().max().item<float>() < 1e-3f);
  // Deterministic: a second fit gives the same basis, signs included.
  haar::StrandVAE again(pca_options(4));
  again->fit_pca(x);
  haar::StrandVAE one(pca_options(1));
  CHECK(one->fit_pca(x) == Approx(4.0 / 4.25).epsilon(0.02));
  CHECK(torch::equal(c, again->named_buffers()["encoder.components"]));
  // A latent step of δ along direction k moves the points by exactly δ·C_k (metres ÷ input_scale).
  const torch::Tensor z0 = out.mu.slice(0, 0, 1);
  const torch::Tensor step = torch::zeros({1, 4}).index_put_({0, 0}, 0.5f);
  const torch::Tensor moved = (vae->decode(z0 + step) - vae->decode(z0)).slice(1, 1).reshape({-1}) * 10.0;
  CHECK(torch::allclose(moved, 0.5f * c[0], 1e-5, 1e-5));
}

TEST_CASE("pca codec: encoder and decoder come as a pair, bad sizes are refused", "[vae][pca]") {
  auto mixed = haar::ConfigReader::from_string("model: {encoder: pca, decoder: mlp}\n", "v.yaml");
  CHECK_THROWS_WITH(haar::read_strand_vae_options(mixed.section("model")),
                    Catch::Contains("v.yaml") && Catch::Contains("decoder") && Catch::Contains("both to pca"));
  // Refused while reading the config, before any strand pool is built.
  auto too_big = haar::ConfigReader::from_string("model: {encoder: pca, decoder: pca, points: 10, latent: 28}\n", "v.yaml");
  CHECK_THROWS_WITH(haar::read_strand_vae_options(too_big.section("model")),
                    Catch::Contains("v.yaml:1") && Catch::Contains("model.latent") && Catch::Contains("27"));
  haar::StrandVAEOptions o = pca_options(4);
  o.latent = 28;
  CHECK_THROWS_WITH(haar::StrandVAE(o), Catch::Contains("model.latent") && Catch::Contains("27"));
  haar::StrandVAE conv{haar::StrandVAEOptions{}};
  CHECK_THROWS_AS(conv->fit_pca(torch::zeros({4, 100, 3})), haar::ConfigError);
  haar::StrandVAE pca(pca_options(4));
  CHECK_THROWS_AS(pca->fit_pca(torch::zeros({4, 9, 3})), haar::ShapeError);
  CHECK_THROWS_AS(pca->fit_pca(torch::zeros({1, 10, 3})), haar::ShapeError);
}

TEST_CASE("pca codec: saved and loaded, the model encodes and decodes the same", "[vae][pca]") {
  const torch::Tensor x = planar_strands(200);
  haar::StrandVAE vae(pca_options(3));
  vae->fit_pca(x);
  const auto file = haar::testing::test_dir("pca_codec") / "vae.safetensors";
  haar::save_strand_vae(file, vae);
  haar::StrandVAE loaded = haar::load_strand_vae(file);
  torch::NoGradGuard no_grad;
  CHECK(loaded->options().encoder == "pca");
  CHECK(torch::equal(loaded->encode(x).first, vae->encode(x).first));
  const torch::Tensor z = torch::randn({5, 3});
  CHECK(torch::equal(loaded->decode(z), vae->decode(z)));
}
