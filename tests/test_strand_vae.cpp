// Strand VAE modules: reference parameter counts and names, the published checkpoint layout, shapes.
#include <catch2/catch.hpp>
#include <filesystem>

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
    const auto out = vae->forward(x, true);
    CHECK(out.recon.sizes() == torch::IntArrayRef({5, 100, 3}));
    CHECK(out.mu.sizes() == torch::IntArrayRef({5, 64}));
    CHECK(out.recon.select(1, 0).abs().max().item<float>() == 0.f);
    CHECK_THROWS_AS(vae->encode(torch::zeros({5, 99, 3})), haar::ShapeError);
    CHECK_THROWS_AS(vae->decode(torch::zeros({5, 32})), haar::ShapeError);
  }
}
