// The diffusion pipeline end to end at toy size: encode a tiny dataset → train_diffusion a few steps →
// load the model directory → sample (seeded, per-sample streams) → upsample → decode → files. Plus the
// training program's resume and its clear errors.
#include <ATen/Parallel.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <catch2/catch.hpp>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>

#include "haar/core/config.h"
#include "haar/core/error.h"
#include "haar/core/safetensors.h"
#include "haar/data/attributes.h"
#include "haar/data/latent_store.h"
#include "haar/diffusion/diffusion_model.h"
#include "haar/diffusion/edit.h"
#include "haar/core/edm.h"
#include "haar/diffusion/generate.h"
#include "haar/diffusion/hairstyle_files.h"
#include "haar/diffusion/upsample.h"
#include "haar/eval/attributes.h"
#include "haar/eval/best_of.h"
#include "haar/eval/evaluation.h"
#include "haar/geometry/landmarks.h"
#include "haar/geometry/mesh_query.h"
#include "haar/geometry/scalp.h"
#include "haar/models/module_state.h"
#include "haar/text/minilm.h"
#include "haar/train/diffusion_training.h"
#include "test_util.h"
#include "tiny_dataset.h"
#include "torch_test_util.h"

namespace fs = std::filesystem;

namespace {

struct TinyRun {
  fs::path dir, data, run;
  haar::Head head = haar::load_configured_head({});
  haar::DiffusionTrainingConfig config;

  explicit TinyRun(const std::string& name, int steps = 8) {
    dir = haar::testing::test_dir(name);
    data = haar::testing::tiny_dataset(dir, 6, 800, 2);
    run = dir / "run";
    // A random tiny VAE is enough to exercise every shape and file; its latents are the data.
    torch::manual_seed(7);
    haar::StrandVAE vae(haar::testing::tiny_strand_vae_options(16));
    vae->eval();
    haar::save_strand_vae(dir / "vae.safetensors", vae);
    const haar::Dataset d(data);
    const haar::ScalpMap scalp = haar::load_or_build_scalp_map(head.scalp, 16, haar::head_fingerprint(head), dir / "cache");
    haar::encode_dataset(d, scalp, *vae, dir / "vae.safetensors", {}, torch::kCPU);
    std::string yaml = R"(model:
  unet: {in_channels: 16, out_channels: 16, model_channels: 32, channel_mult: [1, 2], attention_resolutions: [2], num_heads: 2, context_dim: 32}
  text: {width: 32, layers: 1, heads: 2, max_length: 40}
  latents: {guide_resolution: 8}
preview: {prompts: [long hair, short hair], steps: 3, cfg_scale: 2.5}
)";
    yaml += "data: {dataset: " + data.string() + ", batch_size: 4}\n";
    yaml += "train: {steps: " + std::to_string(steps) +
            ", lr: 1.0e-3, log_every: 2, checkpoint_every: 4, validate_every: 4, preview_every: 8, lr_schedule: {warmup: 0.5}}\n";
    haar::ConfigReader root = haar::ConfigReader::from_string(yaml, "tiny_diffusion.yaml");
    config = haar::read_diffusion_training_config(root);
  }
};

// The first line of a run's metrics.jsonl that logs a training step.
nlohmann::json first_training_log(const fs::path& file) {
  std::ifstream log(file);
  for (std::string line; std::getline(log, line);) {
    const auto j = nlohmann::json::parse(line);
    if (j.contains("loss")) return j;
  }
  FAIL("no training step logged in " << file);
  return {};
}

}  // namespace

TEST_CASE("train_diffusion with whitened latents stores the map and samples through it", "[diffusion][train]") {
  TinyRun t("diffusion_whiten", 4);
  t.config.model.normalization = haar::LatentNormalization::Whiten;
  REQUIRE(haar::train_diffusion(t.config, t.run, false, torch::kCPU));
  REQUIRE(fs::exists(t.run / "model" / "latents.safetensors"));
  haar::DiffusionModel model(t.run / "model", torch::kCPU);
  const haar::LatentNormalizer& n = model.config().normalizer;
  CHECK(model.config().normalization == haar::LatentNormalization::Whiten);
  // The training maps come out with standard deviation σ_d on the scalp.
  const haar::LatentStore store(haar::latent_store_path(t.data));
  const haar::LatentMap m0 = store.map(0);
  const torch::Tensor z = n.normalise(m0.latents, m0.mask);
  const double sd = z.permute({1, 2, 0}).index({m0.mask}).std().item<double>();
  CHECK(sd == Approx(0.5).epsilon(0.35));
  // A sampled map decodes through the inverse: back in raw space, zero off the scalp.
  haar::GenerateOptions g;
  g.steps = 2;
  const torch::Tensor s = haar::sample_latents(*model.net(), model.encode({"long hair"}), {0}, g);
  const haar::ScalpMap guides = haar::guide_scalp(t.head, 8);
  const haar::LatentMap raw = haar::guide_latent_map(s[0], n, guides);
  CHECK((n.normalise(raw.latents, raw.mask) - s[0] * raw.mask.to(torch::kFloat)).abs().max().item<float>() < 1e-3);
  CHECK(raw.latents.permute({1, 2, 0}).index({~raw.mask}).abs().max().item<float>() == 0.f);
  // A whitened model without its map is refused.
  fs::remove(t.run / "model" / "latents.safetensors");
  CHECK_THROWS_AS(haar::DiffusionModel(t.run / "model", torch::kCPU), haar::IoError);
}

TEST_CASE("train_diffusion → haar_sample pipeline at toy size", "[diffusion][train]") {
  TinyRun t("diffusion_e2e");
  REQUIRE(haar::train_diffusion(t.config, t.run, false, torch::kCPU));
  CHECK(fs::exists(t.run / "preview.png"));
  std::ifstream log(t.run / "metrics.jsonl");
  int losses = 0, vals = 0;
  for (std::string line; std::getline(log, line);) {
    const auto j = nlohmann::json::parse(line);
    if (j.contains("loss")) {
      ++losses;
      CHECK(std::isfinite(j["loss"].get<double>()));
    }
    vals += j.contains("val/loss");
  }
  CHECK(losses == 4);
  CHECK(vals >= 1);

  haar::DiffusionModel model(t.run / "model", torch::kCPU);
  CHECK(model.config().latent_scale > 0);
  CHECK(model.config().guide_resolution == 8);
  CHECK(model.cfg_scale() == 2.5);  // the previews' guidance, stored with the model
  CHECK_THROWS_AS(model.encode({"  "}), haar::ConfigError);
  // Invalid UTF-8 is refused before any work (it used to fail in the JSON writer after sampling).
  CHECK_THROWS_WITH(model.encode({"long \xff hair"}), Catch::Contains("not valid UTF-8 (byte 5)"));
  const haar::TextCondition c = model.encode({"long wavy hair", "short hair"});
  CHECK(c.context.size(0) == 2);
  CHECK(c.dim() == 32);

  haar::GenerateOptions g;
  g.steps = 4;
  g.seed = 11;
  g.batch = 1;
  const torch::Tensor a = haar::sample_latents(*model.net(), c, {0, 1}, g);
  g.batch = 2;
  const torch::Tensor b = haar::sample_latents(*model.net(), c, {0, 1}, g);
  CHECK(a.sizes() == torch::IntArrayRef({2, 16, 8, 8}));
  CHECK(torch::allclose(a, b, 1e-4, 1e-5));  // a sample does not depend on its batch
  const torch::Tensor same = haar::sample_latents(*model.net(), c, {5, 5}, g);
  CHECK(!torch::allclose(same[0], same[1]));  // different prompts, shared noise
  g.seed = 12;
  CHECK(!torch::allclose(haar::sample_latents(*model.net(), c, {0, 1}, g), b));

  const haar::ScalpMap guides = haar::guide_scalp(t.head, 8);
  const haar::LatentMap map = haar::guide_latent_map(a[0], model.config().normalizer, guides);
  const haar::Strands guide_strands = haar::decode_latent_map(*model.vae(), guides, map);
  CHECK(guide_strands.num_strands() == static_cast<std::size_t>(guides.num_valid()));
  const haar::ScalpMap target = haar::load_or_build_scalp_map(t.head.scalp, 32, haar::head_fingerprint(t.head), t.dir / "cache");
  haar::UpsampleOptions uo;
  const haar::Strands dense = haar::upsample_hairstyle(*model.vae(), map, guides, target, uo, torch::kCPU, 500);
  CHECK(dense.num_strands() == 500);
  // A random VAE decodes strands through the head; the push-out leaves none inside.
  haar::Strands pushed = dense;
  const haar::HeadSdf sdf(t.head.mesh);
  haar::Strands inside;
  const float p[6] = {0.f, 1.7f, 0.f, 0.f, 1.75f, 0.f};  // the head's centre region
  inside.add_strand(p, 2);
  CHECK(haar::penetration_fraction(inside, sdf) == 1.0);
  CHECK(haar::push_out_of_head(inside, sdf) == 2);
  CHECK(haar::penetration_fraction(inside, sdf) == 0.0);
  // Split over threads or not, the push-out moves the same points to the same places.
  haar::Strands serial = dense;
  const int threads = at::get_num_threads();
  at::set_num_threads(1);
  const std::size_t moved_serial = haar::push_out_of_head(serial, sdf);
  at::set_num_threads(std::max(2, threads));
  CHECK(haar::push_out_of_head(pushed, sdf) == moved_serial);
  at::set_num_threads(threads);
  CHECK(moved_serial > 0);
  CHECK(pushed.raw_points() == serial.raw_points());
  CHECK(haar::penetration_fraction(pushed, sdf) == 0.0);
  const auto files = haar::write_hairstyle_files(t.dir / "out" / "s0", dense, guide_strands, map, t.head, {"data", "ply", "png"},
                                                 {{"prompt", "long wavy hair"}});
  for (const auto& f : files) CHECK(fs::exists(f));
  const haar::LatentMap back = haar::read_latent_file(t.dir / "out" / "s0_latent.safetensors");
  CHECK(torch::equal(back.latents, map.latents));
  CHECK(torch::equal(back.mask, map.mask));
  CHECK_THROWS_AS(haar::read_latent_file(t.dir / "out" / "s0.ply"), haar::IoError);
  CHECK_THROWS_AS(haar::DiffusionModel(t.dir / "nope", torch::kCPU), haar::IoError);

  // model.yaml's sampling section: absent (directories written before it) means the reference's 1.5;
  // a mistyped key is refused by name.
  const fs::path yaml = t.run / "model" / "model.yaml";
  const std::string text = haar::testing::read_text(yaml);
  const std::size_t at = text.find("sampling:");
  REQUIRE(at != std::string::npos);
  haar::testing::write_text(yaml, text.substr(0, at));
  CHECK(haar::DiffusionModel(t.run / "model", torch::kCPU).cfg_scale() == 1.5);
  haar::testing::write_text(yaml, text.substr(0, at) + "sampling:\n  cfg_scal: 4\n");
  CHECK_THROWS_WITH(haar::DiffusionModel(t.run / "model", torch::kCPU), Catch::Contains("cfg_scal"));
}

TEST_CASE("best_candidate keeps the first candidate that satisfies most of what the prompt states", "[diffusion][best_of]") {
  haar::HairAttributes shoulder_straight, long_straight, long_curly;
  shoulder_straight.length = haar::LengthClass::Shoulder;
  long_straight.length = long_curly.length = haar::LengthClass::MidBack;
  long_curly.texture = haar::Texture::Curly;
  const std::vector<haar::HairAttributes> m = {shoulder_straight, long_straight, long_curly, long_curly};
  CHECK(haar::best_candidate(haar::parse_caption("long curly hair"), m) == 2);
  CHECK(haar::best_candidate(haar::parse_caption("long hair"), m) == 1);
  CHECK(haar::best_candidate(haar::parse_caption("shoulder length straight hair"), m) == 0);
  CHECK(haar::best_candidate(haar::parse_caption("a hairstyle"), m) == 0);  // states nothing: candidate 0
  CHECK(haar::candidates_for("long curly hair", 4) == 4);
  CHECK(haar::candidates_for("a hairstyle", 4) == 1);  // nothing to select on: no extra draws
  // Candidate 0 is the row's own noise stream; the others are distinct per row and per candidate.
  CHECK(haar::candidate_noise_id(7, 0) == 7);
  CHECK(haar::candidate_noise_id(7, 1) != 7);
  CHECK(haar::candidate_noise_id(7, 1) != haar::candidate_noise_id(7, 2));
  CHECK(haar::candidate_noise_id(7, 1) != haar::candidate_noise_id(8, 1));
}

TEST_CASE("sample_best_of returns, per row, the sample of the candidate it chose", "[diffusion][best_of]") {
  TinyRun t("diffusion_best_of", 4);
  REQUIRE(haar::train_diffusion(t.config, t.run, false, torch::kCPU));
  haar::DiffusionModel model(t.run / "model", torch::kCPU);
  const std::vector<std::string> prompts = {"long wavy hair", "short hair with bangs"};
  const haar::TextCondition c = model.encode(prompts);
  const haar::ScalpMap guides = haar::guide_scalp(t.head, 8);
  haar::GenerateOptions g;
  g.steps = 3;
  g.seed = 5;
  const std::vector<std::uint64_t> ids = {3, 9};
  const haar::HeadLandmarks landmarks = haar::head_landmarks(t.head);
  std::vector<int> chosen;
  const torch::Tensor plain = haar::sample_latents(*model.net(), c, ids, g);
  CHECK(torch::equal(haar::sample_best_of(model, c, prompts, ids, g, 1, t.head, guides, {}, &chosen), plain));
  CHECK(chosen == std::vector<int>{0, 0});
  const torch::Tensor best = haar::sample_best_of(model, c, prompts, ids, g, 3, t.head, guides, {}, &chosen);
  REQUIRE(best.sizes() == plain.sizes());
  for (std::size_t r = 0; r < ids.size(); ++r) {
    REQUIRE(chosen[r] >= 0);
    REQUIRE(chosen[r] < 3);
    const auto row = static_cast<std::int64_t>(r);
    const haar::TextCondition one = haar::select_rows(c, torch::tensor({row}, torch::kLong));
    const torch::Tensor own = haar::sample_latents(*model.net(), one, {haar::candidate_noise_id(ids[r], chosen[r])}, g);
    CHECK(torch::allclose(best[row], own[0], 1e-4, 1e-5));
    // No other candidate satisfies more of the prompt than the kept one.
    const auto satisfied = [&](int cand) {
      const torch::Tensor z = haar::sample_latents(*model.net(), one, {haar::candidate_noise_id(ids[r], cand)}, g)[0];
      const haar::Strands s = haar::decode_latent_map(*model.vae(), guides, haar::guide_latent_map(z, model.config().normalizer, guides));
      return haar::caption_agreement(haar::parse_caption(prompts[r]), haar::measure_attributes(s, t.head, landmarks)).satisfied;
    };
    for (int cand = 0; cand < 3; ++cand) CHECK(satisfied(cand) <= satisfied(chosen[r]));
  }
  // A prompt that states nothing gets its plain sample, even among prompts that do.
  const haar::TextCondition c2 = model.encode({"long wavy hair", "a hairstyle"});
  const torch::Tensor mixed = haar::sample_best_of(model, c2, {"long wavy hair", "a hairstyle"}, ids, g, 3, t.head, guides, {}, &chosen);
  CHECK(chosen[1] == 0);
  CHECK(torch::allclose(mixed[1], haar::sample_latents(*model.net(), c2, ids, g)[1], 1e-4, 1e-5));
  CHECK_THROWS_AS(haar::sample_best_of(model, c, {"long hair"}, ids, g, 2, t.head, guides), haar::ShapeError);
  CHECK_THROWS_AS(haar::sample_best_of(model, c, prompts, ids, g, 0, t.head, guides), haar::ConfigError);
}

TEST_CASE("model.text.frozen keeps the text transformer at its seeded initialisation", "[diffusion][train]") {
  TinyRun t("diffusion_frozen_text", 8);
  const auto changed = [&](bool frozen) {
    haar::DiffusionTrainingConfig c = t.config;
    c.model.transformer.frozen = frozen;
    const fs::path a = t.dir / (frozen ? "frozen4" : "joint4"), b = t.dir / (frozen ? "frozen8" : "joint8");
    c.train.steps = 4;
    REQUIRE(haar::train_diffusion(c, a, false, torch::kCPU));
    c.train.steps = 8;
    REQUIRE(haar::train_diffusion(c, b, false, torch::kCPU));
    const auto wa = haar::read_safetensors(a / "model" / "diffusion.safetensors");
    const auto wb = haar::read_safetensors(b / "model" / "diffusion.safetensors");
    std::map<std::string, int> moved;  // per prefix: tensors that changed from step 4 to step 8
    for (const auto& [name, tensor] : wa) moved[name.substr(0, name.find('.'))] += !torch::equal(tensor, wb.at(name));
    return moved;
  };
  const auto frozen = changed(true), joint = changed(false);
  CHECK(frozen.at("text") == 0);
  CHECK(frozen.at("unet") > 0);
  CHECK(joint.at("text") > 0);
  // The flag is stored with the model and read back.
  haar::DiffusionModel model(t.dir / "frozen8" / "model", torch::kCPU);
  CHECK(model.config().transformer.frozen);
}

TEST_CASE("train_diffusion resumes exactly and refuses bad setups", "[diffusion][train]") {
  TinyRun t("diffusion_resume", 8);
  // Uninterrupted 8 steps vs 4 steps + resume to 8: identical weights.
  REQUIRE(haar::train_diffusion(t.config, t.dir / "full", false, torch::kCPU));
  haar::DiffusionTrainingConfig half = t.config;
  half.train.steps = 4;
  REQUIRE(haar::train_diffusion(half, t.dir / "split", false, torch::kCPU));
  REQUIRE(haar::train_diffusion(t.config, t.dir / "split", true, torch::kCPU));
  const auto full = haar::read_safetensors(t.dir / "full" / "model" / "diffusion.safetensors");
  const auto split = haar::read_safetensors(t.dir / "split" / "model" / "diffusion.safetensors");
  REQUIRE(full.size() == split.size());
  for (const auto& [name, tensor] : full) CHECK(torch::equal(tensor, split.at(name)));

  CHECK_THROWS_WITH(haar::train_diffusion(t.config, t.dir / "full", false, torch::kCPU), Catch::Contains("--resume"));
  haar::DiffusionTrainingConfig bad = t.config;
  bad.data.latents = (t.dir / "missing.latents.h5").string();
  CHECK_THROWS_WITH(haar::train_diffusion(bad, t.dir / "bad", false, torch::kCPU), Catch::Contains("haar_data encode"));
  CHECK(!fs::exists(t.dir / "bad"));
  bad = t.config;
  bad.model.unet.in_channels = bad.model.unet.out_channels = 64;
  CHECK_THROWS_WITH(haar::train_diffusion(bad, t.dir / "bad", false, torch::kCPU), Catch::Contains("channels"));

  haar::ConfigReader typo = haar::ConfigReader::from_string("data: {dataset: x.h5, batch_sise: 4}\nmodel: {}\n", "typo.yaml");
  CHECK_THROWS_WITH(haar::read_diffusion_training_config(typo), Catch::Contains("batch_size"));
  haar::ConfigReader width = haar::ConfigReader::from_string("data: {dataset: x.h5}\nmodel: {text: {width: 64}}\n", "w.yaml");
  CHECK_THROWS_WITH(haar::read_diffusion_training_config(width), Catch::Contains("context_dim"));
}

TEST_CASE("init_from warm-starts a run from a model directory and may add a texel MLP", "[diffusion][train]") {
  TinyRun t("diffusion_warm", 4);
  t.config.model.normalization = haar::LatentNormalization::Whiten;
  REQUIRE(haar::train_diffusion(t.config, t.run, false, torch::kCPU));
  const fs::path source = t.run / "model";

  haar::DiffusionTrainingConfig warm = t.config;
  warm.init_from = source.string();
  warm.model.unet.texel_mlp_width = 16;
  warm.train.steps = 2;
  warm.train.lr = 1e-12;  // the weights stay the source's, so what was copied can be compared
  REQUIRE(haar::train_diffusion(warm, t.dir / "warm", false, torch::kCPU));
  const auto before = haar::read_safetensors(source / "diffusion.safetensors");
  const auto after = haar::read_safetensors(t.dir / "warm" / "model" / "diffusion.safetensors");
  CHECK(after.size() == before.size() + 8);
  for (const auto& [name, tensor] : before) {
    INFO(name);
    REQUIRE(after.count(name));
    CHECK((after.at(name) - tensor).abs().max().item<float>() < 1e-6f);
  }
  // Latent space and vocabulary are the source's, not re-measured from the data.
  const auto map_a = haar::read_safetensors(source / "latents.safetensors"),
             map_b = haar::read_safetensors(t.dir / "warm" / "model" / "latents.safetensors");
  for (const auto& [name, tensor] : map_a) CHECK(torch::equal(tensor, map_b.at(name)));
  CHECK(haar::testing::read_text(source / "vocab.txt") == haar::testing::read_text(t.dir / "warm" / "model" / "vocab.txt"));
  haar::DiffusionModel model(t.dir / "warm" / "model", torch::kCPU);
  CHECK(model.config().unet.texel_mlp_width == 16);

  // Refused before anything is written: a source with modules the configured model lacks, or another VAE.
  haar::DiffusionTrainingConfig back = t.config;
  back.init_from = (t.dir / "warm" / "model").string();
  CHECK_THROWS_WITH(haar::train_diffusion(back, t.dir / "back", false, torch::kCPU),
                    Catch::Contains("texel_mlp") && Catch::Contains("only add modules"));
  CHECK(!fs::exists(t.dir / "back"));
  torch::manual_seed(8);
  haar::StrandVAE other(haar::testing::tiny_strand_vae_options(16));
  haar::save_strand_vae(source / "vae.safetensors", other);
  CHECK_THROWS_WITH(haar::train_diffusion(warm, t.dir / "other_vae", false, torch::kCPU), Catch::Contains("VAE") && Catch::Contains("init_from"));
  CHECK(!fs::exists(t.dir / "other_vae"));
  warm.init_from = (t.dir / "nowhere").string();
  CHECK_THROWS_WITH(haar::train_diffusion(warm, t.dir / "nowhere_run", false, torch::kCPU), Catch::Contains("model.yaml"));
  CHECK(!fs::exists(t.dir / "nowhere_run"));
}

TEST_CASE("model.text.encoder: minilm trains on the frozen encoder's cached caption states, warm-started from a transformer model",
          "[diffusion][train][minilm]") {
  TinyRun t("diffusion_minilm", 4);
  REQUIRE(haar::train_diffusion(t.config, t.run, false, torch::kCPU));
  const fs::path cache = t.dir / "cache_home";
  setenv("HAAR_CACHE_DIR", cache.c_str(), 1);
  haar::DiffusionTrainingConfig mini = t.config;
  mini.model.text = haar::TextSource::MiniLM;
  mini.init_from = (t.run / "model").string();
  mini.train.steps = 2;
  REQUIRE(haar::train_diffusion(mini, t.dir / "mini", false, torch::kCPU));
  unsetenv("HAAR_CACHE_DIR");
  const fs::path dir = t.dir / "mini" / "model";
  const auto weights = haar::read_safetensors(dir / "diffusion.safetensors");
  REQUIRE(weights.count("context_proj.weight"));
  CHECK(weights.at("context_proj.weight").sizes() == torch::IntArrayRef({32, 384}));
  for (const auto& [name, tensor] : weights) CHECK(name.rfind("text.", 0) != 0);  // the source's encoder stayed behind
  CHECK(std::distance(fs::directory_iterator(cache / "text-embeddings"), fs::directory_iterator{}) >= 1);
  const std::string yaml = haar::testing::read_text(dir / "model.yaml");
  CHECK(yaml.find("encoder: minilm") != std::string::npos);
  const haar::MiniLMTextEncoder installed;
  REQUIRE(yaml.find("encoder_sha256: " + installed.sha256()) != std::string::npos);
  {
    haar::DiffusionModel model(dir, torch::kCPU);
    const haar::TextCondition c = model.encode({"hair down to her waist", "a buzz cut"});
    CHECK(c.dim() == 32);
    CHECK(c.context.masked_select(~c.mask.unsqueeze(-1)).abs().sum().item<double>() == 0.0);
    CHECK_THROWS_AS(model.encode({"  "}), haar::ConfigError);
  }
  // A model trained on other weights than the installed ones is refused, naming the install command.
  std::string other = yaml;
  other.replace(other.find(installed.sha256()), 64, std::string(64, 'a'));
  haar::testing::write_text(dir / "model.yaml", other);
  CHECK_THROWS_WITH(haar::DiffusionModel(dir, torch::kCPU), Catch::Contains("sha256") && Catch::Contains("scripts/install_deps.sh"));
}

namespace {

// A trained tiny model (t.run / "model") and the config of a prior-only stage warm-started from it.
haar::DiffusionTrainingConfig prior_stage(const TinyRun& t) {
  REQUIRE(haar::train_diffusion(t.config, t.run, false, torch::kCPU));
  haar::DiffusionTrainingConfig c = t.config;
  c.init_from = (t.run / "model").string();
  c.model.prior.rank = 4;
  c.model.prior.width = 16;
  c.prior_only = true;
  c.train.steps = 8;
  return c;
}

}  // namespace

TEST_CASE("model.prior: objective prior_mean trains the prior mean alone, then the full objective trains both", "[diffusion][train]") {
  TinyRun t("diffusion_prior", 4);
  haar::DiffusionTrainingConfig stage1 = prior_stage(t);
  const fs::path source = t.run / "model";
  REQUIRE(haar::train_diffusion(stage1, t.dir / "stage1", false, torch::kCPU));
  const auto before = haar::read_safetensors(source / "diffusion.safetensors");
  const auto after = haar::read_safetensors(t.dir / "stage1" / "model" / "diffusion.safetensors");
  // The U-Net is never evaluated, so it stays the source's exactly; the prior and the text encoder train.
  for (const auto& [name, tensor] : before)
    if (name.rfind("unet.", 0) == 0) {
      INFO(name);
      CHECK(torch::equal(tensor, after.at(name)));
    }
  CHECK(after.at("prior.basis").sizes() == torch::IntArrayRef({4, 16, 8, 8}));
  CHECK(after.at("prior.basis").abs().max().item<float>() > 0.f);  // trained from zero
  CHECK(!torch::equal(before.at("text.token_embedding.weight"), after.at("text.token_embedding.weight")));
  const nlohmann::json metrics = first_training_log(t.dir / "stage1" / "metrics.jsonl");
  CHECK(metrics.contains("prior"));
  CHECK(!metrics.contains("denoising"));

  haar::DiffusionModel model(t.dir / "stage1" / "model", torch::kCPU);
  CHECK(model.config().prior.rank == 4);
  const haar::TextCondition c = model.encode({"long hair", "short hair"});
  const torch::Tensor mu = model.net()->prior->forward(c.context, c.mask);
  CHECK(!torch::allclose(mu[0], mu[1]));  // the prompt moves the mean
  haar::GenerateOptions g;
  g.steps = 3;
  CHECK(haar::sample_latents(*model.net(), c, {0, 1}, g).sizes() == torch::IntArrayRef({2, 16, 8, 8}));
  // The prior mean never enters D or the denoising loss: both are the U-Net's own.
  {
    torch::NoGradGuard no_grad;
    const torch::Tensor x = torch::randn({2, 16, 8, 8}), n = torch::randn({2, 16, 8, 8}), sigma = torch::tensor({0.3f, 20.f});
    haar::HaarDiffusionImpl& net = *model.net();
    CHECK(torch::equal(net.denoise(x, sigma, c), haar::denoise(*net.unet, x, sigma, c.context, c.mask, net.config().denoiser)));
    const haar::DiffusionLoss l = net.losses(x, n, sigma, c, {});
    CHECK(torch::equal(l.denoising, haar::denoiser_loss(*net.unet, x, n, sigma, c.context, c.mask, {}, net.config().denoiser)));
    CHECK(l.prior.defined());
  }
  // One Euler step returns D_guided(x_T, σ_max) itself; the prior's guidance adds (1 − c_skip)·s_prior·(μ_c − μ_u)
  // to it; unset or 0 it is plain CFG.
  g.steps = 1;
  g.sampler.sampler = haar::Sampler::Euler;
  g.cfg_scale = 3.0;
  const torch::Tensor plain = haar::sample_latents(*model.net(), c, {0, 1}, g);
  g.prior_cfg_scale = 0.0;
  CHECK(torch::equal(haar::sample_latents(*model.net(), c, {0, 1}, g), plain));
  torch::Tensor mu_u;
  {
    torch::NoGradGuard no_grad;
    const haar::TextCondition null = haar::null_condition(1, model.context_dim());
    mu_u = model.net()->prior->forward(null.context, null.mask);
  }
  const double skip = haar::edm::c_skip(g.sigma_max, model.config().denoiser.sigma_data);
  g.prior_cfg_scale = 2.0;
  CHECK(torch::allclose(haar::sample_latents(*model.net(), c, {0, 1}, g) - plain, (1 - skip) * 2.0 * (mu.detach() - mu_u), 1e-4, 1e-4));
  // prior_sigma_min: the term stops below it (the one step here is at σ_max).
  g.prior_sigma_min = g.sigma_max;
  CHECK(!torch::equal(haar::sample_latents(*model.net(), c, {0, 1}, g), plain));
  g.prior_sigma_min = 1.01 * g.sigma_max;
  CHECK(torch::equal(haar::sample_latents(*model.net(), c, {0, 1}, g), plain));
  g.prior_sigma_min = 0.0;

  // Stage 2 starts from stage 1's prior (not re-initialised) and logs both terms.
  haar::DiffusionTrainingConfig stage2 = stage1;
  stage2.init_from = (t.dir / "stage1" / "model").string();
  stage2.prior_only = false;
  stage2.train.steps = 2;
  stage2.train.lr = 1e-12;
  REQUIRE(haar::train_diffusion(stage2, t.dir / "stage2", false, torch::kCPU));
  const auto last = haar::read_safetensors(t.dir / "stage2" / "model" / "diffusion.safetensors");
  CHECK((last.at("prior.mean") - after.at("prior.mean")).abs().max().item<float>() < 1e-6f);
  const nlohmann::json metrics2 = first_training_log(t.dir / "stage2" / "metrics.jsonl");
  CHECK(metrics2.contains("prior"));
  CHECK(metrics2.contains("denoising"));

  haar::ConfigReader no_prior =
      haar::ConfigReader::from_string("data: {dataset: x.h5}\nmodel: {unet: {context_dim: 256}}\nobjective: prior_mean\n", "p.yaml");
  CHECK_THROWS_WITH(haar::read_diffusion_training_config(no_prior), Catch::Contains("p.yaml") && Catch::Contains("model.prior.rank"));
}

TEST_CASE("model.prior.text: own trains a prior encoder beside the U-Net's, which stays as it was", "[diffusion][train]") {
  TinyRun t("diffusion_prior_own", 4);
  haar::DiffusionTrainingConfig own = prior_stage(t);
  const fs::path source = t.run / "model";
  own.model.prior.own_text = true;
  own.train.steps = 1;
  own.train.lr = 1e-12;  // the prior encoder's start can be compared
  REQUIRE(haar::train_diffusion(own, t.dir / "seeded", false, torch::kCPU));
  const auto before = haar::read_safetensors(source / "diffusion.safetensors");
  const auto seeded = haar::read_safetensors(t.dir / "seeded" / "model" / "diffusion.safetensors");
  int prior_text = 0;
  for (const auto& [name, tensor] : seeded)
    if (name.rfind("prior_text.", 0) == 0) {
      INFO(name);
      ++prior_text;
      CHECK((tensor - before.at(name.substr(6))).abs().max().item<float>() < 1e-6f);  // starts as text.*
    }
  CHECK(prior_text > 0);

  own.train.steps = 8;
  own.train.lr = 1e-3;
  REQUIRE(haar::train_diffusion(own, t.dir / "own", false, torch::kCPU));
  const auto after = haar::read_safetensors(t.dir / "own" / "model" / "diffusion.safetensors");
  for (const auto& [name, tensor] : before) {
    INFO(name);
    CHECK(torch::equal(tensor, after.at(name)));  // the U-Net and the encoder it reads
  }
  CHECK(!torch::equal(after.at("prior_text.token_embedding.weight"), before.at("text.token_embedding.weight")));

  haar::DiffusionModel model(t.dir / "own" / "model", torch::kCPU);
  REQUIRE(model.config().prior.own_text);
  const haar::TextCondition c = model.encode({"long hair", "short hair"});
  REQUIRE(c.has_prior_encoding());
  CHECK(!torch::allclose(c.context, c.prior_context));
  torch::Tensor mu, mu_u;
  {
    torch::NoGradGuard no_grad;
    mu = model.net()->prior_mean(c);
    CHECK(torch::equal(mu, model.net()->prior->forward(c.prior_context, c.prior_mask)));
    const haar::TextCondition null = haar::null_condition(1, model.context_dim());
    mu_u = model.net()->prior_mean(null);
  }
  // The guidance term reads the prior's encoding, and only the prior's: one Euler step at σ_max moves by
  // (1 − c_skip)·s_prior·(μ_c − μ_u) with μ from prior_text.
  haar::GenerateOptions g;
  g.steps = 1;
  g.sampler.sampler = haar::Sampler::Euler;
  g.cfg_scale = 3.0;
  const torch::Tensor plain = haar::sample_latents(*model.net(), c, {0, 1}, g);
  g.prior_cfg_scale = 2.0;
  const double skip = haar::edm::c_skip(g.sigma_max, model.config().denoiser.sigma_data);
  CHECK(torch::allclose(haar::sample_latents(*model.net(), c, {0, 1}, g) - plain, (1 - skip) * 2.0 * (mu - mu_u), 1e-4, 1e-4));
  g.prior_sigma_min = 1.01 * g.sigma_max;  // below the cut: plain CFG again
  CHECK(torch::allclose(haar::sample_latents(*model.net(), c, {0, 1}, g), plain, 1e-5, 1e-5));
  g.prior_sigma_min = 0.0;

  // An edit inverts the prior's embedding alongside the U-Net's and walks both.
  haar::EditOptions e;
  e.inversion_steps = 3;
  e.finetune = false;
  e.alphas = {0.0, 1.0};
  e.sampling.steps = 2;
  e.sampling.prior_cfg_scale = 2.0;
  const haar::ScalpMap guides = haar::guide_scalp(t.head, 8);
  const haar::LatentMap input = haar::guide_latent_map(plain[0], model.config().normalizer, guides);
  const haar::EditResult r = haar::edit_latents(model, input, "short hair", e);
  REQUIRE(r.latents.size() == 2);
  CHECK(torch::isfinite(r.latents[1]).all().item<bool>());

  // A prior encoder copies the transformer; other text sources have none to copy.
  haar::DiffusionModelConfig pre = model.config();
  pre.text = haar::TextSource::Precomputed;
  CHECK_THROWS_WITH(haar::HaarDiffusion(pre, 0), Catch::Contains("model.prior.text"));
}

TEST_CASE("walk_evenness: the path, its largest step and that step's share", "[diffusion][edit]") {
  const haar::WalkEvenness even = haar::walk_evenness({0.1, 0.1, 0.1, 0.1});
  CHECK(even.path == Approx(0.4));
  CHECK(even.largest_step == Approx(0.1));
  CHECK(even.largest_share == Approx(0.25));
  const haar::WalkEvenness jump = haar::walk_evenness({0.0, 0.3, 0.1, 0.0});
  CHECK(jump.largest_step == Approx(0.3));
  CHECK(jump.largest_share == Approx(0.75));
  CHECK(haar::walk_evenness({0.0, 0.0}).largest_share == 0.0);
  CHECK(haar::walk_evenness({}).path == 0.0);
}

TEST_CASE("edit_latents: a tiny-model edit runs end to end and leaves the model untouched", "[diffusion][edit]") {
  TinyRun t("diffusion_edit");
  REQUIRE(haar::train_diffusion(t.config, t.run, false, torch::kCPU));
  const fs::path weights = t.run / "model" / "diffusion.safetensors";
  const std::string before = haar::testing::read_text(weights);
  haar::DiffusionModel model(t.run / "model", torch::kCPU);
  const auto in_memory = haar::named_state(*model.net());
  std::map<std::string, torch::Tensor> snapshot;
  for (const auto& [k, v] : in_memory) snapshot[k] = v.clone();

  const haar::ScalpMap guides = haar::guide_scalp(t.head, 8);
  haar::GenerateOptions g;
  g.steps = 3;
  g.seed = 2;
  const haar::TextCondition c = model.encode({"long hair"});
  const haar::LatentMap input = haar::guide_latent_map(haar::sample_latents(*model.net(), c, {0}, g)[0], model.config().normalizer, guides);

  haar::EditOptions o;
  o.inversion_steps = 6;
  o.finetune_steps = 3;
  o.alphas = {0.0, 0.5, 1.0};
  o.sampling.steps = 3;
  o.sampling.seed = 4;
  int calls1 = 0, calls2 = 0;
  const haar::EditResult r = haar::edit_latents(model, input, "short hair", o, [&](int stage, int, int) { ++(stage == 1 ? calls1 : calls2); });
  CHECK(calls1 == 6);
  CHECK(calls2 == 3);
  REQUIRE(r.latents.size() == 3);
  CHECK(r.latents[0].sizes() == torch::IntArrayRef({16, 8, 8}));
  CHECK(std::isfinite(r.inversion_loss_end));
  // Stage 1 moved the embedding, by no more than Adam's step bound allows (≈ lr per element and step).
  CHECK(r.embedding_shift > 0);
  CHECK(r.embedding_shift < 0.05);
  // Same seed, same edit.
  const haar::EditResult again = haar::edit_latents(model, input, "short hair", o);
  for (std::size_t i = 0; i < r.latents.size(); ++i) CHECK(torch::allclose(r.latents[i], again.latents[i]));
  // Neither the weights in memory nor the file changed.
  for (const auto& [k, v] : haar::named_state(*model.net())) CHECK(torch::equal(v, snapshot.at(k)));
  CHECK(haar::testing::read_text(weights) == before);

  // Sampling with an EMA of the fine-tuned weights: a decay near 1 keeps the model's own weights (the
  // walk of --no-finetune), a decay of 0 is the fine-tuned weights themselves.
  haar::EditOptions held = o;
  held.finetune_ema = 1 - 1e-7;
  haar::EditOptions plain = o;
  plain.finetune = false;
  haar::EditOptions last = o;
  last.finetune_ema = 1e-9;
  const haar::EditResult r_held = haar::edit_latents(model, input, "short hair", held);
  const haar::EditResult r_plain = haar::edit_latents(model, input, "short hair", plain);
  const haar::EditResult r_last = haar::edit_latents(model, input, "short hair", last);
  CHECK(r_held.finetune_loss_end == r.finetune_loss_end);  // the same fine-tuning ran
  CHECK(torch::allclose(r_held.latents[2], r_plain.latents[2], 1e-4, 1e-4));
  CHECK(!torch::allclose(r.latents[2], r_plain.latents[2], 1e-4, 1e-4));
  CHECK(torch::allclose(r_last.latents[2], r.latents[2], 1e-4, 1e-4));

  // Starting from the inverted input with a deterministic sampler: reproducible, α = 0 lands much closer
  // to the input than a walk from fresh noise with the same sampler; the ancestral sampler is refused.
  haar::EditOptions inv = o;
  inv.finetune = false;
  inv.sampling.steps = 40;
  inv.sampling.sampler.sampler = haar::Sampler::Euler;
  const haar::EditResult from_noise = haar::edit_latents(model, input, "short hair", inv);
  inv.start_from_inversion = true;
  const haar::EditResult ri = haar::edit_latents(model, input, "short hair", inv);
  REQUIRE(ri.latents.size() == 3);
  CHECK(torch::allclose(ri.latents[0], haar::edit_latents(model, input, "short hair", inv).latents[0]));
  const torch::Tensor m = input.mask.to(torch::kFloat);
  const torch::Tensor x_in = model.config().normalizer.normalise(input.latents, input.mask);
  const auto rms = [&](const torch::Tensor& z) { return ((z - x_in).pow(2) * m).sum().div(m.sum() * z.size(0)).sqrt().item<double>(); };
  INFO("inverted " << rms(ri.latents[0]) << ", from noise " << rms(from_noise.latents[0]));
  CHECK(rms(ri.latents[0]) < 0.35 * rms(from_noise.latents[0]));  // 0.25 measured with this barely trained model
  inv.sampling.sampler.sampler = haar::Sampler::EulerAncestral;
  CHECK_THROWS_WITH(haar::edit_latents(model, input, "short hair", inv), Catch::Contains("deterministic sampler"));
  inv.sampling.sampler.sampler = haar::Sampler::Heun;
  inv.sampling.steps = 1;
  CHECK_THROWS_WITH(haar::check_edit_options(inv), Catch::Contains("at least 2 sampling steps"));
  // The config may say inversion with the default euler_a: a --sampler flag can still fix it.
  CHECK(haar::read_edit_options(haar::ConfigReader::from_string("sampling:\n  start: inversion\n", "edit.yaml")).start_from_inversion);
  CHECK_THROWS_WITH(haar::sample_latents(*model.net(), c, {0}, g, {}, torch::zeros({1, 16, 4, 4})), Catch::Contains("initial state"));

  haar::LatentMap wrong = input;
  wrong.latents = torch::zeros({64, 8, 8});
  CHECK_THROWS_WITH(haar::edit_latents(model, wrong, "short hair", o), Catch::Contains("another model"));
  CHECK_THROWS_AS(haar::edit_latents(model, input, " ", o), haar::ConfigError);
  haar::ConfigReader bad = haar::ConfigReader::from_string("inversion_steps: 10\nalpha: [0, 1]\n", "edit.yaml");
  CHECK_THROWS_WITH(haar::read_edit_options(bad), Catch::Contains("alphas"));
}

TEST_CASE("haar_eval's report on a tiny model", "[diffusion][eval]") {
  TinyRun t("diffusion_eval");
  REQUIRE(haar::train_diffusion(t.config, t.run, false, torch::kCPU));
  haar::DiffusionModel model(t.run / "model", torch::kCPU);
  const haar::Dataset d(t.data);
  haar::EvalOptions o;
  o.prompts = 2;
  o.per_prompt = 2;
  o.user_prompts = {"short curly hair", "long hair"};
  o.user_prompt_sets = {"simple.txt", "free.txt"};
  o.dense_strands = 1000;
  o.sampling.steps = 3;
  const haar::EvalSummary s = haar::run_evaluation(model, d, o, t.dir / "report");
  for (const char* f : {"report.json", "report.md", "lengths.png", "curvature.png", "samples.png"}) CHECK(fs::exists(t.dir / "report" / f));
  const auto j = nlohmann::json::parse(haar::testing::read_text(t.dir / "report" / "report.json"));
  CHECK(j["distribution"]["latent"]["generated"].get<int>() == 2);
  CHECK(j["distribution"]["latent"]["reference"].get<int>() == 2);
  CHECK(j["faithfulness"]["samples"].size() == 8);  // (2 held-out + 2 user prompts) × 2
  // Each prompt set scored on its own: one names texture, the other does not.
  CHECK(j["faithfulness"]["user_prompt_sets"]["simple.txt"]["counts"]["texture"] == 2);
  CHECK(j["faithfulness"]["user_prompt_sets"]["free.txt"]["counts"]["texture"] == 0);
  CHECK(j["faithfulness"]["user_prompt_sets"]["free.txt"]["counts"]["length"] == 2);
  // The ceiling scores each held-out phrasing once, on the reference it describes.
  const auto& heldout = j["faithfulness"]["heldout_phrasings"]["counts"];
  for (const char* side : {"stored", "decoded"}) {
    const auto& c = j["faithfulness"]["heldout_ceiling"][side];
    CHECK(c["counts"]["length"].get<int>() * o.per_prompt == heldout["length"].get<int>());
    CHECK(c["counts"]["texture"].get<int>() * o.per_prompt == heldout["texture"].get<int>());
  }
  // Asked × measured texture: the user prompt's two "curly" samples are in the curly row.
  int curly_row = 0, all_cells = 0;
  for (const auto& [asked, row] : j["faithfulness"]["confusion"]["texture"].items())
    for (const auto& [measured, n] : row.items()) all_cells += n.get<int>(), curly_row += asked == "curly" ? n.get<int>() : 0;
  CHECK(curly_row >= 2);
  CHECK(all_cells <= 6);
  // Length too, counting only prompts that name one class: never more samples than were scored.
  REQUIRE(j["faithfulness"]["confusion"].contains("length"));
  int length_cells = 0;
  for (const auto& [asked, row] : j["faithfulness"]["confusion"]["length"].items())
    for (const auto& [measured, n] : row.items()) length_cells += n.get<int>();
  CHECK(length_cells <= 6);
  // The synthetic references measure the length class they were grown with.
  CHECK(j["faithfulness"]["heldout_ceiling"]["stored"]["length_exact"].get<double>() == 1.0);
  CHECK(s.nna_latent >= 0.0);
  CHECK(s.nna_latent <= 1.0);
  CHECK(s.penetration >= 0.0);
  CHECK(s.penetration < 0.5);
}

TEST_CASE("haar_eval replaces only its own part of a curated report.md", "[diffusion][eval]") {
  const std::string begin = haar::kReportBegin, end = haar::kReportEnd;
  // A new or generated-only file becomes the generated text between the markers.
  CHECK(haar::splice_generated_report("", "tables\n") == "# haar_eval report\n\n" + begin + "\ntables\n" + end + "\n");
  CHECK(haar::splice_generated_report("# old tables\n", "new\n") == "# haar_eval report\n\n" + begin + "\nnew\n" + end + "\n");
  // A curated file keeps everything outside the markers, byte for byte.
  const std::string curated = "# Report\n\nSummary.\n\n" + begin + "\nold tables\n" + end + "\n\n## Hand-written section\n";
  const std::string once = haar::splice_generated_report(curated, "new tables\n");
  CHECK(once == "# Report\n\nSummary.\n\n" + begin + "\nnew tables\n" + end + "\n\n## Hand-written section\n");
  CHECK(haar::splice_generated_report(once, "new tables\n") == once);  // idempotent
}

TEST_CASE("train.precision bf16 trains under autocast with float32 weights, close to fp32", "[diffusion][train]") {
  TinyRun fp32("diffusion_autocast_fp32", 2), bf16("diffusion_autocast_bf16", 2);
  bf16.config.train.precision = haar::Precision::BF16;
  REQUIRE(haar::train_diffusion(fp32.config, fp32.run, false, torch::kCPU));
  REQUIRE(haar::train_diffusion(bf16.config, bf16.run, false, torch::kCPU));
  const auto first_loss = [](const fs::path& run) {
    std::ifstream log(run / "metrics.jsonl");
    for (std::string line; std::getline(log, line);) {
      const auto j = nlohmann::json::parse(line);
      if (j.contains("loss")) return j["loss"].get<double>();
    }
    return -1.0;
  };
  const double a = first_loss(fp32.run), b = first_loss(bf16.run);
  REQUIRE(a > 0);
  // The same batches, noise and σ; only the products' rounding differs (bf16 keeps 8 bits).
  CHECK(std::abs(b - a) < 0.1 * a);
  const auto weights = haar::read_safetensors(bf16.run / "model" / "diffusion.safetensors");
  for (const auto& [name, t] : weights) CHECK(t.scalar_type() == torch::kFloat);
}

TEST_CASE("CUDA: training, sampling and decoding run on the GPU, and a seed gives the same hairstyle twice", "[cuda]") {
  if (!haar::testing::cuda_visible()) return;
  for (const haar::Precision p : {haar::Precision::FP32, haar::Precision::BF16}) {
    TinyRun t(p == haar::Precision::FP32 ? "cuda_train_fp32" : "cuda_train_bf16");
    t.config.train.precision = p;
    REQUIRE(haar::train_diffusion(t.config, t.run, false, torch::kCUDA));
    haar::DiffusionModel model(t.run / "model", torch::kCUDA);
    const haar::TextCondition c = model.encode({"long wavy hair", "short hair"});
    CHECK(c.context.is_cuda());
    haar::GenerateOptions g;
    g.steps = 4;
    g.seed = 11;
    const torch::Tensor a = haar::sample_latents(*model.net(), c, {0, 1}, g);
    const torch::Tensor b = haar::sample_latents(*model.net(), c, {0, 1}, g);
    CHECK(a.is_cuda());
    CHECK(torch::equal(a, b));
    // The noise is drawn on the CPU, so the CPU samples the same hairstyle up to the kernels' rounding
    // (in strict fp32: cuDNN's convolutions default to TF32, 10 mantissa bits).
    const bool tf32 = at::globalContext().allowTF32CuDNN();
    at::globalContext().setAllowTF32CuDNN(false);
    const torch::Tensor strict = haar::sample_latents(*model.net(), c, {0, 1}, g);
    at::globalContext().setAllowTF32CuDNN(tf32);
    haar::DiffusionModel cpu(t.run / "model", torch::kCPU);
    const torch::Tensor on_cpu = haar::sample_latents(*cpu.net(), cpu.encode({"long wavy hair", "short hair"}), {0, 1}, g);
    CHECK(((strict.cpu() - on_cpu).norm() / on_cpu.norm()).item<double>() < 1e-3);
    model.set_precision(haar::Precision::BF16);
    const torch::Tensor half = haar::sample_latents(*model.net(), c, {0, 1}, g);
    CHECK(((half - a).norm() / a.norm()).item<double>() < 0.05);
    const haar::ScalpMap guides = haar::guide_scalp(t.head, 8);
    const haar::LatentMap map = haar::guide_latent_map(a[0], model.config().normalizer, guides);
    CHECK(haar::decode_latent_map(*model.vae(), guides, map, model.device()).num_strands() ==
          static_cast<std::size_t>(guides.num_valid()));
  }
}
