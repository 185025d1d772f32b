// haar_data import-checkpoint: the published HAAR U-Net and Neural Haircut's strand prior as a haar model
// directory. The fixtures (fixtures/checkpoints/make_published_layout.py) are the authors' UNetModel at a
// small config in train.py's checkpoint layout, with its outputs computed by the reference code.
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <filesystem>
#include <fstream>

#include "haar/core/error.h"
#include "haar/core/safetensors.h"
#include "haar/diffusion/diffusion_model.h"
#include "haar/diffusion/import_checkpoint.h"
#include "haar/io/checkpoint_torch.h"
#include "haar/io/torch_checkpoint.h"
#include "haar/models/strand_vae.h"
#include "test_util.h"

namespace fs = std::filesystem;

namespace {

fs::path fixture(const std::string& name) { return fs::path(HAAR_TEST_DIR) / "fixtures" / "checkpoints" / name; }

const haar::Checkpoint& published_unet() {
  static const haar::Checkpoint c = haar::read_torch_checkpoint(fixture("published_unet.pth"));
  return c;
}
const haar::Checkpoint& published_prior() {
  static const haar::Checkpoint c = haar::read_torch_checkpoint(fixture("published_strand_prior.pth"));
  return c;
}
torch::Tensor io(const std::string& key) {
  static const haar::Checkpoint c = haar::read_torch_checkpoint(fixture("published_unet_io.pt"));
  return haar::to_torch(c.tensors.at(key));
}

double relative_error(const torch::Tensor& a, const torch::Tensor& b) {
  return ((a - b).norm() / b.norm()).item<double>();
}

// Nothing of a failed import is left: neither the output nor a temporary beside it.
void check_nothing_left(const fs::path& parent) {
  CHECK(fs::is_empty(parent));
}

void import_fails(const haar::Checkpoint& unet, const haar::CheckpointImportOptions& o, const std::string& message, const std::string& name) {
  const fs::path dir = test_dir("import_checkpoint_" + name);
  CHECK_THROWS_WITH(haar::import_checkpoints(unet, "u.pth", published_prior(), "prior.pth", o, dir / "model"), Catch::Contains(message));
  check_nothing_left(dir);
}

}  // namespace

TEST_CASE("import-checkpoint: the U-Net's settings are read off the reference state dict", "[import]") {
  const auto& c = published_unet();
  const haar::UNetOptions o = haar::reference_unet_options(c.sub("model_ema"), c.scalars, "u.pth", std::nullopt);
  CHECK(o.model_channels == 32);
  CHECK(o.in_channels == 64);
  CHECK(o.out_channels == 64);
  CHECK(o.channel_mult == std::vector<int>{1, 1});
  CHECK(o.num_res_blocks == 1);
  CHECK(o.attention_resolutions == std::vector<int>{2});
  CHECK(o.context_dim == 24);
  CHECK(o.transformer_depth == 1);
  CHECK(o.num_heads == 8);
  CHECK_FALSE(o.quarter_log_sigma);
}

TEST_CASE("import-checkpoint: the imported model computes what the reference UNetModel computes", "[import]") {
  const fs::path dir = test_dir("import_checkpoint_io");
  haar::CheckpointImportOptions o;
  haar::import_checkpoints(published_unet(), "u.pth", published_prior(), "prior.pth", o, dir / "ema");
  o.use_ema = false;
  haar::import_checkpoints(published_unet(), "u.pth", published_prior(), "prior.pth", o, dir / "model");
  CHECK(fs::exists(dir / "ema" / "model.yaml"));
  CHECK(fs::exists(dir / "ema" / "vae.safetensors"));
  CHECK(haar::testing::read_text(dir / "ema" / "model.yaml").find("import-checkpoint") != std::string::npos);

  torch::NoGradGuard no_grad;
  const torch::Tensor x = io("x"), sigma = io("sigma"), context = io("context");
  const torch::Tensor mask = torch::ones({context.size(0), context.size(1)}, torch::kBool);
  haar::DiffusionModel ema(dir / "ema", torch::kCPU);
  haar::DiffusionModel model(dir / "model", torch::kCPU);
  ema.net()->eval();
  model.net()->eval();
  // F(x; σ, c): the U-Net is fed the raw σ as its noise label, as the authors' wrapper does.
  CHECK(relative_error(ema.net()->unet->forward(x, sigma, context, mask), io("unet_ema")) < 1e-5);
  CHECK(relative_error(model.net()->unet->forward(x, sigma, context, mask), io("unet_model")) < 1e-5);
  // D(x; σ, c) with σ_data 0.5: the denoiser's preconditioning is the reference's.
  CHECK(relative_error(ema.net()->denoise(x, sigma, haar::TextCondition{context, mask}), io("denoised_ema")) < 1e-5);
  // The two state dicts differ, so the EMA choice shows.
  CHECK(relative_error(ema.net()->unet->forward(x, sigma, context, mask), io("unet_model")) > 1e-3);
  // The strand codec is the prior's: resnet50 + siren, latent 64, 100 points, in metres.
  CHECK(ema.vae()->options().encoder == "resnet50");
  CHECK(ema.vae()->options().latent == 64);
  CHECK(ema.vae()->options().points == 100);
  CHECK(ema.vae()->options().input_scale == 1.0);
  // Without a text side the model samples condition files only, and says so.
  CHECK_THROWS_WITH(ema.encode({"long wavy hair"}), Catch::Contains("--condition"));
}

TEST_CASE("import-checkpoint: a model.yaml whose codec disagrees with vae.safetensors is refused", "[import]") {
  const fs::path dir = test_dir("import_checkpoint_codec");
  haar::import_checkpoints(published_unet(), "u.pth", published_prior(), "prior.pth", {}, dir / "m");
  std::string yaml = haar::testing::read_text(dir / "m" / "model.yaml");
  const auto at = yaml.find("input_scale: 1");
  REQUIRE(at != std::string::npos);
  yaml.replace(at, std::string("input_scale: 1").size(), "input_scale: 10");
  haar::testing::write_text(dir / "m" / "model.yaml", yaml);
  CHECK_THROWS_WITH(haar::DiffusionModel(dir / "m", torch::kCPU), Catch::Contains("input_scale"));
}

TEST_CASE("import-checkpoint: the strand prior refuses a codec that does not work in metres", "[import]") {
  haar::StrandVAEOptions o = haar::strand_prior_options(published_prior(), "prior.pth");
  o.input_scale = 10.0;
  haar::StrandVAE vae(o);
  CHECK_THROWS_WITH(haar::load_strand_prior(vae, published_prior(), "prior.pth"), Catch::Contains("input_scale"));
}

TEST_CASE("import-checkpoint: bad checkpoints fail with one clear error and leave nothing behind", "[import]") {
  const haar::CheckpointImportOptions defaults;
  const auto edited = [](const std::function<void(haar::Checkpoint&)>& edit) {
    haar::Checkpoint c = published_unet();
    edit(c);
    return c;
  };
  import_fails(edited([](haar::Checkpoint& c) {
                 for (auto it = c.tensors.begin(); it != c.tensors.end();)
                   it = it->first.rfind("model_ema.", 0) == 0 ? c.tensors.erase(it) : std::next(it);
               }),
               defaults, "no 'model_ema'", "no_ema");
  import_fails(edited([](haar::Checkpoint& c) { c.tensors.erase("model_ema.middle_block.1.proj_out.weight"); }), defaults,
               "middle_block.1.proj_out.weight", "missing_key");
  import_fails(edited([](haar::Checkpoint& c) { c.tensors["model_ema.extra.weight"] = c.tensors.at("model_ema.out.2.bias"); }), defaults,
               "extra.weight", "extra_key");
  import_fails(edited([](haar::Checkpoint& c) {
                 auto& t = c.tensors.at("model_ema.time_embed.0.bias");
                 t.shape[0] -= 1;
               }),
               defaults, "time_embed.0.bias", "shape");
  import_fails(edited([](haar::Checkpoint& c) { c.scalars["config.model.model_channels"] = "64"; }), defaults,
               "config.model.model_channels says 64", "disagrees");
  import_fails(edited([](haar::Checkpoint& c) { c.scalars.erase("config.model.num_heads"); }), defaults, "--num-heads", "no_heads");
  import_fails(edited([](haar::Checkpoint& c) { c.scalars["config.model.num_heads"] = "0"; }), defaults, "num_heads is 0", "zero_heads");
  haar::CheckpointImportOptions bad_heads;
  bad_heads.num_heads = 5;
  import_fails(published_unet(), bad_heads, "5 heads do not divide 32", "bad_heads");
  // A strand prior of another layout.
  {
    const fs::path dir = test_dir("import_checkpoint_prior");
    CHECK_THROWS_WITH(haar::import_checkpoints(published_unet(), "u.pth", published_unet(), "notprior.pth", defaults, dir / "m"),
                      Catch::Contains("notprior.pth"));
    check_nothing_left(dir);
  }
}

TEST_CASE("import-checkpoint: unreadable files and an occupied output are refused before anything is written", "[import]") {
  const fs::path dir = test_dir("import_checkpoint_files");
  const std::string bytes = haar::testing::read_text(fixture("published_unet.pth"));
  haar::testing::write_text(dir / "truncated.pth", bytes.substr(0, bytes.size() / 2));
  const fs::path out = dir / "out";
  fs::create_directories(out);
  CHECK_THROWS_WITH(haar::import_checkpoint_files(dir / "truncated.pth", fixture("published_strand_prior.pth"), {}, out / "m"),
                    Catch::Contains("truncated.pth"));
  CHECK_THROWS_WITH(haar::import_checkpoint_files(fixture("evil_global.pt"), fixture("published_strand_prior.pth"), {}, out / "m"),
                    Catch::Contains("evil_global.pt"));
  check_nothing_left(out);
  // An existing empty directory is filled.
  fs::create_directories(out / "empty");
  haar::import_checkpoint_files(fixture("published_unet.pth"), fixture("published_strand_prior.pth"), {}, out / "empty");
  CHECK(fs::exists(out / "empty" / "model.yaml"));
  // A directory already holding files is never overwritten.
  fs::create_directories(out / "m");
  haar::testing::write_text(out / "m" / "keep.txt", "mine");
  CHECK_THROWS_WITH(haar::import_checkpoint_files(fixture("published_unet.pth"), fixture("published_strand_prior.pth"), {}, out / "m"),
                    Catch::Contains("exists"));
  CHECK(haar::testing::read_text(out / "m" / "keep.txt") == "mine");
  // Text sides that do not go together.
  haar::CheckpointImportOptions both;
  both.embeddings = "e.safetensors";
  both.text_encoder = "t.pt";
  CHECK_THROWS_WITH(haar::import_checkpoints(published_unet(), "u.pth", published_prior(), "p.pth", both, out / "n"), Catch::Contains("not both"));
  CHECK_FALSE(fs::exists(out / "n"));
}

TEST_CASE("import-checkpoint: precomputed caption embeddings become the model's text side", "[import]") {
  const fs::path dir = test_dir("import_checkpoint_embeddings");
  torch::manual_seed(3);
  haar::write_safetensors(dir / "captions.safetensors", {{"embeddings", torch::randn({2, 1, 24})}},
                          {{"captions", "[\"long wavy hair\", \"short straight hair\"]"}});
  haar::CheckpointImportOptions o;
  o.embeddings = dir / "captions.safetensors";
  haar::import_checkpoints(published_unet(), "u.pth", published_prior(), "prior.pth", o, dir / "m");
  haar::DiffusionModel m(dir / "m", torch::kCPU);
  const haar::TextCondition c = m.encode({"short straight hair"});
  CHECK(c.context.size(2) == 24);
  CHECK_THROWS_WITH(m.encode({"a caption not in the table"}), Catch::Contains("a caption not in the table"));
  // Embeddings of another width than the U-Net's context are refused before anything is written.
  haar::write_safetensors(dir / "wide.safetensors", {{"embeddings", torch::randn({1, 1, 32})}}, {{"captions", "[\"x\"]"}});
  o.embeddings = dir / "wide.safetensors";
  CHECK_THROWS_WITH(haar::import_checkpoints(published_unet(), "u.pth", published_prior(), "prior.pth", o, dir / "n"),
                    Catch::Contains("32-d embeddings"));
  CHECK_FALSE(fs::exists(dir / "n"));
}
