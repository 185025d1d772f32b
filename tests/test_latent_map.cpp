// Latent hair maps: decoding places each strand on its texel in the right frame (the world-space error of
// decode(encode(.)) equals the VAE's own local-frame error), and the dataset latent store round-trips.
#include <catch2/catch.hpp>

#include "haar/core/config.h"
#include "haar/core/error.h"
#include "haar/data/dataset.h"
#include "haar/data/latent_store.h"
#include "haar/data/synth.h"
#include "haar/data/synth_config.h"
#include "haar/geometry/hair_map.h"
#include "haar/geometry/head_config.h"
#include "haar/geometry/scalp.h"
#include "haar/models/latent_map.h"
#include "test_util.h"

namespace {

struct Fixture {
  haar::Head head = haar::load_configured_head({});
  haar::ScalpMap scalp = haar::rasterize_scalp(head.scalp, 32);
  haar::Strands hair;
  Fixture() {
    haar::SynthConfig sc = haar::read_synth_config(haar::ConfigReader::from_string("", "defaults"));
    sc.min_strands = sc.max_strands = 1500;
    const haar::Synthesizer synth(head, sc);
    hair = synth.grow(synth.draw_attributes(2, 0), 2, 0);
  }
};

}  // namespace

TEST_CASE("latent maps decode onto their texels in world space", "[latent]") {
  const Fixture f;
  torch::manual_seed(3);
  haar::StrandVAE vae(haar::StrandVAEOptions{});
  vae->eval();
  const haar::LatentMap map = haar::encode_hair_map(*vae, f.scalp, f.hair, torch::kCPU, 100);
  CHECK(map.latents.sizes() == torch::IntArrayRef({64, 32, 32}));
  CHECK(map.mask.sum().item<int>() == f.scalp.num_valid());
  CHECK(map.latents.masked_select(~map.mask.unsqueeze(0).expand({64, 32, 32})).abs().max().item<float>() == 0.f);

  const haar::Strands decoded = haar::decode_latent_map(*vae, f.scalp, map, torch::kCPU, 77);
  const std::vector<std::int32_t> texels = f.scalp.valid_texels();
  const haar::HairMap hm = haar::build_hair_map(f.scalp, f.hair);
  const haar::Strands world = haar::hair_strands_world(hm, f.scalp, f.hair, texels);
  haar::Strands local = haar::hair_strands_local(hm, f.scalp, f.hair, texels);
  REQUIRE(decoded.num_strands() == texels.size());
  // Roots sit exactly on the texels.
  for (std::size_t i = 0; i < texels.size(); i += 97)
    CHECK((decoded.strand(i).row(0) - f.scalp.roots.row(texels[i])).norm() < 1e-6f);
  // Rotations keep distances, so world error = local error of the VAE.
  torch::NoGradGuard no_grad;
  const torch::Tensor x = torch::from_blob(local.all_points().data(), {static_cast<std::int64_t>(texels.size()), 100, 3});
  const double local_err = (vae->decode(vae->encode(x).first) - x).norm(2, 2).mean().item<double>();
  const auto dw = decoded.all_points(), ww = world.all_points();
  const double world_err = (dw - ww).rowwise().norm().mean();
  CHECK(world_err == Approx(local_err).epsilon(1e-3));

  haar::LatentMap wrong = map;
  wrong.latents = torch::zeros({32, 32, 32});
  CHECK_THROWS_AS(haar::decode_latent_map(*vae, f.scalp, wrong), haar::ShapeError);
}

TEST_CASE("haar_data encode's latent store round-trips the maps", "[latent]") {
  const Fixture f;
  const auto dir = haar::testing::test_dir("latent_store");
  {
    haar::DatasetWriter w(dir / "d.h5");
    haar::DatasetRecord r;
    r.source = "one";
    w.add(r, f.hair);
    r.source = "two";
    w.add(r, haar::resample_arclength(f.hair, 100));
    w.commit();
  }
  const haar::Dataset d(dir / "d.h5");
  torch::manual_seed(4);
  haar::StrandVAE vae(haar::StrandVAEOptions{});
  vae->eval();
  const haar::EncodeReport rep = haar::encode_dataset(d, f.scalp, *vae, "vae.safetensors", {}, torch::kCPU);
  CHECK(rep.hairstyles == 2);
  CHECK(rep.strands == 2 * f.scalp.num_valid());
  const haar::LatentStore store(haar::latent_store_path(dir / "d.h5"));
  CHECK(store.size() == 2);
  CHECK(store.T() == 32);
  CHECK(store.channels() == 64);
  const haar::LatentMap direct = haar::encode_hair_map(*vae, f.scalp, d.strands(0));
  const haar::LatentMap stored = store.map(0);
  CHECK(torch::equal(stored.mask, direct.mask));
  CHECK((stored.latents - direct.latents).abs().max().item<float>() <= 2e-3f * (1 + direct.latents.abs().max().item<float>()));
  CHECK_THROWS_AS(store.map(2), haar::ShapeError);
  CHECK_THROWS_AS(haar::LatentStore(dir / "d.h5"), haar::IoError);

  // --out: a second store in a new folder, the default one untouched.
  haar::EncodeOptions eo;
  eo.out = dir / "other" / "d.pca.latents.h5";
  const auto before = std::filesystem::last_write_time(haar::latent_store_path(dir / "d.h5"));
  haar::encode_dataset(d, f.scalp, *vae, "vae.safetensors", eo, torch::kCPU);
  CHECK(torch::equal(haar::LatentStore(eo.out).map(1).latents, store.map(1).latents));
  CHECK(std::filesystem::last_write_time(haar::latent_store_path(dir / "d.h5")) == before);
  eo.out = dir / "." / "d.h5";  // the dataset itself is refused, and survives
  CHECK_THROWS_WITH(haar::encode_dataset(d, f.scalp, *vae, "vae.safetensors", eo, torch::kCPU), Catch::Contains("the dataset itself"));
  CHECK(haar::Dataset(dir / "d.h5").size() == 2);
}
