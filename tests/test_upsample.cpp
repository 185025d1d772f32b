// Upsampling a guide latent map to a dense hairstyle (haar-python-reference §6): the blend weight's §11
// numbers, the neighbour similarity, mask-restricted nearest/bilinear sampling (no junk from off-scalp
// cells), the seeded noise, and the whole pipeline with a small untrained VAE.
#include <catch2/catch.hpp>

#include <cmath>

#include "haar/core/error.h"
#include "haar/diffusion/upsample.h"
#include "haar/geometry/hair_map.h"
#include "haar/geometry/head_config.h"
#include "haar/geometry/scalp.h"
#include "haar/models/latent_map.h"

namespace {

namespace F = torch::nn::functional;

// A target raster whose texels are all on the scalp (only `face` matters to upsample_latent_map).
haar::ScalpMap full_map(int R) {
  haar::ScalpMap m;
  m.T = R;
  m.face.assign(static_cast<std::size_t>(R) * R, 0);
  m.roots = haar::RowMatrix3f::Zero(static_cast<Eigen::Index>(R) * R, 3);
  m.frames = {Eigen::Matrix3f::Identity()};
  return m;
}

torch::Tensor mask_of(const haar::ScalpMap& s) {
  torch::Tensor m = torch::zeros({s.T * s.T}, torch::kBool);
  for (std::size_t i = 0; i < s.face.size(); ++i)
    if (s.face[i] >= 0) m[static_cast<std::int64_t>(i)] = true;
  return m.view({s.T, s.T});
}

torch::Tensor mask_from(const std::vector<std::uint8_t>& v, int P) {
  return torch::tensor(std::vector<std::int64_t>(v.begin(), v.end())).to(torch::kBool).view({P, P});
}

haar::UpsampleOptions opts(haar::UpsampleMode mode, bool noise = false, std::uint64_t seed = 0) {
  haar::UpsampleOptions o;
  o.mode = mode;
  o.noise = noise;
  o.seed = seed;
  return o;
}

struct HeadFixture {
  haar::Head head = haar::load_configured_head({});
};

}  // namespace

TEST_CASE("blend weight matches the reference numbers and is clamped", "[upsample]") {
  CHECK(haar::blend_weight(0.0) == Approx(1.0));
  CHECK(haar::blend_weight(0.5) == Approx(0.94906).margin(1e-5));
  CHECK(haar::blend_weight(0.8) == Approx(0.46588).margin(1e-5));
  CHECK(haar::blend_weight(0.9) == Approx(0.0375).margin(1e-4));
  CHECK(haar::blend_weight(0.95) == Approx(0.02).margin(1e-9));
  CHECK(haar::blend_weight(1.0) == Approx(0.0).margin(1e-12));
  // The reference gives f(−1) = 2.63 and f(1.5) = −0.2; both leave [0, 1].
  CHECK(haar::blend_weight(-1.0) == 1.0);
  CHECK(haar::blend_weight(1.5) == 0.0);
  const torch::Tensor s = torch::tensor({-1.0, 0.0, 0.5, 0.8, 0.9, 0.95, 1.0, 1.5}, torch::kFloat64);
  const torch::Tensor w = haar::blend_weight(s);
  for (std::int64_t i = 0; i < s.size(0); ++i)
    CHECK(w[i].item<double>() == Approx(haar::blend_weight(s[i].item<double>())).margin(1e-12));
}

TEST_CASE("upsampling modes parse and print", "[upsample]") {
  for (const auto m : {haar::UpsampleMode::Nearest, haar::UpsampleMode::Bilinear, haar::UpsampleMode::Mixed})
    CHECK(haar::upsample_mode_from_string(haar::to_string(m)) == m);
  CHECK(haar::upsample_mode_from_string("Mixed") == haar::UpsampleMode::Mixed);
  CHECK_THROWS_AS(haar::upsample_mode_from_string("bicubic"), haar::ConfigError);
  CHECK_THROWS_WITH(haar::upsample_mode_from_string("bicubic"), Catch::Contains("nearest, bilinear or mixed"));
}

TEST_CASE("strand similarity compares valid neighbours only", "[upsample]") {
  const std::int64_t S = 5;
  // Curved strands: the segment direction turns along the strand.
  torch::Tensor curve = torch::zeros({S, 3});
  for (std::int64_t k = 0; k < S; ++k) {
    curve[k][0] = std::cos(0.3 * k);
    curve[k][2] = std::sin(0.3 * k);
  }
  const torch::Tensor all = torch::ones({4, 4}, torch::kBool);

  SECTION("identical strands give 1, opposite ones −1") {
    const torch::Tensor same = curve.expand({4, 4, S, 3}).clone() * 0.01;
    CHECK((haar::strand_similarity(same, all) - 1).abs().max().item<float>() < 1e-6f);
    // Checkerboard of +curve / −curve: every neighbour pair is anti-parallel.
    torch::Tensor alt = same.clone();
    for (int a = 0; a < 4; ++a)
      for (int c = 0; c < 4; ++c)
        if ((a + c) % 2) alt[a][c] *= -1;
    CHECK((haar::strand_similarity(alt, all) + 1).abs().max().item<float>() < 1e-6f);
  }

  SECTION("invalid neighbours are left out, not counted as 0") {
    torch::Tensor seg = curve.expand({4, 4, S, 3}).clone();
    torch::Tensor valid = all.clone();
    valid[1][2] = false;
    seg[1][2] = 1e6;  // junk at the invalid cell must not matter
    valid[3][3] = false;
    const torch::Tensor s = haar::strand_similarity(seg, valid);
    // The reference would give 0.5 at (1,1) (+u neighbour invalid) and (0,2) (+v neighbour invalid).
    CHECK(s[1][1].item<float>() == Approx(1.0f));
    CHECK(s[0][2].item<float>() == Approx(1.0f));
    CHECK(s[1][2].item<float>() == 0.0f);
    CHECK(s[3][3].item<float>() == 0.0f);
    CHECK(s[3][2].item<float>() == Approx(1.0f));  // last row, its −v and +u neighbours are valid

    // Where the + neighbour is missing the − neighbour is used: make (1,0) anti-parallel; (1,1) then
    // compares with it along u (−1) and with (2,1) along v (+1).
    seg[1][0] *= -1;
    const torch::Tensor s2 = haar::strand_similarity(seg, valid);
    CHECK(s2[1][1].item<float>() == Approx(0.0f).margin(1e-6));
    CHECK(s2[1][0].item<float>() == Approx(-1.0f));
    // A valid cell without valid neighbours gets 0.
    torch::Tensor lonely = torch::zeros({4, 4}, torch::kBool);
    lonely[1][1] = true;
    lonely[3][3] = true;
    CHECK(haar::strand_similarity(seg, lonely).abs().max().item<float>() == 0.0f);
  }

  SECTION("shapes are checked") {
    CHECK_THROWS_AS(haar::strand_similarity(torch::zeros({4, 4, S, 2}), all), haar::ShapeError);
    CHECK_THROWS_AS(haar::strand_similarity(torch::zeros({4, 4, S, 3}), torch::ones({4, 3}, torch::kBool)),
                    haar::ShapeError);
  }
}

TEST_CASE("guide segments scatter decoded strands onto their cells", "[upsample]") {
  torch::Tensor mask = torch::zeros({3, 3}, torch::kBool);
  mask[0][1] = true;
  mask[2][2] = true;
  std::vector<float> xyz = {0, 0, 0, 1, 0, 0, 1, 2, 0,    // cell (0,1)
                            5, 5, 5, 5, 5, 6, 5, 5, 9};   // cell (2,2)
  const haar::Strands st = haar::Strands::from_uniform(xyz, 3);
  const torch::Tensor seg = haar::guide_segments(st, mask);
  REQUIRE(seg.sizes() == torch::IntArrayRef({3, 3, 2, 3}));
  CHECK(torch::allclose(seg[0][1], torch::tensor({{1.f, 0.f, 0.f}, {0.f, 2.f, 0.f}})));
  CHECK(torch::allclose(seg[2][2], torch::tensor({{0.f, 0.f, 1.f}, {0.f, 0.f, 3.f}})));
  CHECK(seg[1][1].abs().sum().item<float>() == 0.f);
  mask[1][1] = true;
  CHECK_THROWS_AS(haar::guide_segments(st, mask), haar::ShapeError);
}

TEST_CASE("nearest and bilinear use only valid guide cells", "[upsample]") {
  const HeadFixture f;
  const int P = 32;
  const haar::ScalpMap fine = haar::rasterize_scalp(f.head.scalp, 64);
  const torch::Tensor gmask = mask_from(haar::conservative_patch_mask(fine, P), P);
  REQUIRE(gmask.sum().item<int>() > 100);
  REQUIRE((~gmask).sum().item<int>() > 100);
  const std::int64_t C = 4;
  const torch::Tensor value = torch::arange(1, C + 1, torch::kFloat).view({C, 1, 1});
  haar::LatentMap guide;
  guide.mask = gmask;
  guide.latents = torch::where(gmask.unsqueeze(0), value.expand({C, P, P}), torch::full({C, P, P}, 1e30f));
  guide.latents[0][0][0] = NAN;  // off-scalp corner
  REQUIRE_FALSE(gmask[0][0].item<bool>());
  const torch::Tensor sim = torch::rand({P, P}) * 2 - 1;

  for (const int R : {48, 80, 128}) {
    const haar::ScalpMap target = haar::rasterize_scalp(f.head.scalp, R);
    const torch::Tensor tmask = mask_of(target);
    for (const auto mode : {haar::UpsampleMode::Nearest, haar::UpsampleMode::Bilinear, haar::UpsampleMode::Mixed}) {
      INFO("R = " << R << ", mode " << haar::to_string(mode));
      const haar::LatentMap up = haar::upsample_latent_map(guide, sim, target, opts(mode));
      REQUIRE(up.latents.sizes() == torch::IntArrayRef({C, R, R}));
      CHECK(torch::equal(up.mask, tmask));
      const torch::Tensor on = up.latents.masked_select(tmask.unsqueeze(0).expand({C, R, R})).view({C, -1});
      CHECK(torch::isfinite(on).all().item<bool>());
      CHECK((on - value.view({C, 1})).abs().max().item<float>() < 1e-5f);
      CHECK(up.latents.masked_select(~tmask.unsqueeze(0).expand({C, R, R})).abs().max().item<float>() == 0.f);
    }
  }
}

TEST_CASE("texels with no valid guide cell nearby take the nearest valid one", "[upsample]") {
  // P = 4 with only (0,0) = 1 and (3,3) = 2 valid; R = 8, every target texel valid.
  haar::LatentMap guide;
  guide.latents = torch::full({1, 4, 4}, -7.f);
  guide.mask = torch::zeros({4, 4}, torch::kBool);
  guide.latents[0][0][0] = 1.f;
  guide.latents[0][3][3] = 2.f;
  guide.mask[0][0] = true;
  guide.mask[3][3] = true;
  const haar::ScalpMap target = full_map(8);
  for (const auto mode : {haar::UpsampleMode::Nearest, haar::UpsampleMode::Bilinear}) {
    INFO(haar::to_string(mode));
    const torch::Tensor z = haar::upsample_latent_map(guide, {}, target, opts(mode)).latents[0];
    CHECK(((z - 1).abs() < 1e-6f).logical_or((z - 2).abs() < 1e-6f).all().item<bool>());
    // Texel 3 sits at guide coordinate 1.25 (nearer (0,0)), texel 4 at 1.75 (nearer (3,3)).
    CHECK(z[3][3].item<float>() == Approx(1.f));
    CHECK(z[4][4].item<float>() == Approx(2.f));
    CHECK(z[0][0].item<float>() == Approx(1.f));
    CHECK(z[7][7].item<float>() == Approx(2.f));
    CHECK(z[2][2].item<float>() == Approx(1.f));  // bilinear: (0,0) is its only valid corner
    CHECK(z[5][5].item<float>() == Approx(2.f));
  }
}

TEST_CASE("with every cell valid, sampling matches PyTorch's interpolate", "[upsample]") {
  const int P = 8;
  torch::manual_seed(5);
  haar::LatentMap guide;
  guide.latents = torch::randn({3, P, P});
  guide.mask = torch::ones({P, P}, torch::kBool);
  for (const int R : {20, 32, 48}) {
    INFO("R = " << R);
    const haar::ScalpMap target = full_map(R);
    const torch::Tensor x = guide.latents.unsqueeze(0);
    const torch::Tensor bil = F::interpolate(x, F::InterpolateFuncOptions()
                                                    .size(std::vector<std::int64_t>{R, R})
                                                    .mode(torch::kBilinear)
                                                    .align_corners(false))[0];
    const torch::Tensor near = F::interpolate(x, F::InterpolateFuncOptions()
                                                     .size(std::vector<std::int64_t>{R, R})
                                                     .mode(torch::kNearest))[0];
    const auto ub = haar::upsample_latent_map(guide, {}, target, opts(haar::UpsampleMode::Bilinear)).latents;
    const auto un = haar::upsample_latent_map(guide, {}, target, opts(haar::UpsampleMode::Nearest)).latents;
    CHECK((ub - bil).abs().max().item<float>() < 1e-5f);
    CHECK(torch::equal(un, near));
  }
}

TEST_CASE("bilinear upsampling of a linear ramp is linear", "[upsample]") {
  const HeadFixture f;
  const int P = 32, R = 96;
  const haar::ScalpMap guide_scalp = haar::rasterize_scalp(f.head.scalp, P);
  const torch::Tensor gmask = mask_of(guide_scalp);
  const torch::Tensor a = torch::arange(P, torch::kFloat).view({P, 1}).expand({P, P});
  const torch::Tensor c = torch::arange(P, torch::kFloat).view({1, P}).expand({P, P});
  haar::LatentMap guide;
  guide.mask = gmask;
  guide.latents = torch::where(gmask, 2 * a + 3 * c + 1, torch::full({P, P}, -1e6f)).unsqueeze(0);
  const haar::ScalpMap target = haar::rasterize_scalp(f.head.scalp, R);
  const torch::Tensor z = haar::upsample_latent_map(guide, {}, target, opts(haar::UpsampleMode::Bilinear)).latents[0];
  const auto gm = gmask.accessor<bool, 2>();
  int checked = 0;
  for (int i = 0; i < R; ++i)
    for (int j = 0; j < R; ++j) {
      if (!target.valid(i, j)) continue;
      const double y = (i + 0.5) * P / R - 0.5, x = (j + 0.5) * P / R - 0.5;
      if (y < 0 || x < 0 || y > P - 1 || x > P - 1) continue;
      const int y0 = static_cast<int>(y), x0 = static_cast<int>(x);
      const int y1 = std::min(y0 + 1, P - 1), x1 = std::min(x0 + 1, P - 1);
      if (!(gm[y0][x0] && gm[y0][x1] && gm[y1][x0] && gm[y1][x1])) continue;
      ++checked;
      CHECK(z[i][j].item<float>() == Approx(2 * y + 3 * x + 1).margin(1e-3));
    }
  CHECK(checked > 1000);
}

TEST_CASE("mixed-mode noise is seeded, shared by the channels and about 15 % of a std", "[upsample]") {
  const int P = 16, R = 128;
  torch::manual_seed(9);
  haar::LatentMap guide;
  guide.latents = torch::randn({6, P, P});
  guide.mask = torch::ones({P, P}, torch::kBool);
  guide.mask[0][0] = false;
  const torch::Tensor sim = torch::rand({P, P});
  haar::ScalpMap target = full_map(R);
  for (int i = 0; i < R; ++i) target.face[static_cast<std::size_t>(i)] = -1;  // row 0 off-scalp
  const torch::Tensor tmask = mask_of(target);

  const torch::Tensor base = haar::upsample_latent_map(guide, sim, target, opts(haar::UpsampleMode::Mixed)).latents;
  const torch::Tensor noisy = haar::upsample_latent_map(guide, sim, target, opts(haar::UpsampleMode::Mixed, true, 7)).latents;
  const torch::Tensor again = haar::upsample_latent_map(guide, sim, target, opts(haar::UpsampleMode::Mixed, true, 7)).latents;
  const torch::Tensor other = haar::upsample_latent_map(guide, sim, target, opts(haar::UpsampleMode::Mixed, true, 8)).latents;
  CHECK(torch::equal(noisy, again));
  CHECK_FALSE(torch::allclose(noisy, other));
  CHECK(noisy.masked_select(~tmask.unsqueeze(0).expand_as(noisy)).abs().max().item<float>() == 0.f);

  const torch::Tensor b = base.masked_select(tmask.unsqueeze(0).expand_as(base)).view({6, -1});
  const torch::Tensor n = noisy.masked_select(tmask.unsqueeze(0).expand_as(noisy)).view({6, -1});
  const torch::Tensor sigma = b.std(1, true, true);
  const torch::Tensor eta = (n - b) / sigma;  // sign·η per texel, the same in every channel
  CHECK((eta - eta[0]).abs().max().item<float>() < 1e-3f);
  const torch::Tensor e = eta[0];
  CHECK(e.abs().mean().item<double>() == Approx(0.15).margin(0.005));
  CHECK(e.abs().std().item<double>() == Approx(0.05).margin(0.005));
  CHECK((e > 0).to(torch::kFloat).mean().item<double>() == Approx(0.5).margin(0.03));
  // Nearest and bilinear modes add no noise (as in the reference).
  CHECK(torch::equal(haar::upsample_latent_map(guide, sim, target, opts(haar::UpsampleMode::Bilinear, true, 7)).latents,
                     haar::upsample_latent_map(guide, sim, target, opts(haar::UpsampleMode::Bilinear)).latents));
}

TEST_CASE("mixed mode follows the similarity", "[upsample]") {
  const int P = 8, R = 32;
  torch::manual_seed(11);
  haar::LatentMap guide;
  guide.latents = torch::randn({2, P, P});
  guide.mask = torch::ones({P, P}, torch::kBool);
  const haar::ScalpMap target = full_map(R);
  const auto near = haar::upsample_latent_map(guide, {}, target, opts(haar::UpsampleMode::Nearest)).latents;
  const auto bil = haar::upsample_latent_map(guide, {}, target, opts(haar::UpsampleMode::Bilinear)).latents;
  // s = 1 → f = 0 → bilinear; s = −1 → f clamped to 1 → nearest (unclamped it would overshoot).
  const auto m1 = haar::upsample_latent_map(guide, torch::ones({P, P}), target, opts(haar::UpsampleMode::Mixed)).latents;
  const auto m0 = haar::upsample_latent_map(guide, -torch::ones({P, P}), target, opts(haar::UpsampleMode::Mixed)).latents;
  CHECK((m1 - bil).abs().max().item<float>() < 1e-5f);
  CHECK((m0 - near).abs().max().item<float>() < 1e-5f);
}

TEST_CASE("upsample_latent_map checks shapes", "[upsample]") {
  const haar::ScalpMap target = full_map(16);
  haar::LatentMap guide;
  guide.latents = torch::zeros({4, 8, 8});
  guide.mask = torch::ones({8, 8}, torch::kBool);
  CHECK_NOTHROW(haar::upsample_latent_map(guide, {}, target, opts(haar::UpsampleMode::Bilinear)));
  CHECK_THROWS_AS(haar::upsample_latent_map(guide, {}, target, opts(haar::UpsampleMode::Mixed)), haar::ShapeError);
  CHECK_THROWS_WITH(haar::upsample_latent_map(guide, torch::zeros({8, 7}), target, opts(haar::UpsampleMode::Mixed)),
                    Catch::Contains("similarity must be [8, 8]"));
  haar::LatentMap bad = guide;
  bad.latents = torch::zeros({4, 8, 7});
  CHECK_THROWS_WITH(haar::upsample_latent_map(bad, {}, target, opts(haar::UpsampleMode::Nearest)),
                    Catch::Contains("[C, P, P]"));
  bad = guide;
  bad.mask = torch::ones({8, 9}, torch::kBool);
  CHECK_THROWS_AS(haar::upsample_latent_map(bad, {}, target, opts(haar::UpsampleMode::Nearest)), haar::ShapeError);
  bad = guide;
  bad.mask = torch::zeros({8, 8}, torch::kBool);
  CHECK_THROWS_WITH(haar::upsample_latent_map(bad, {}, target, opts(haar::UpsampleMode::Nearest)),
                    Catch::Contains("no valid cell"));
}

TEST_CASE("upsample_hairstyle decodes one strand per target texel", "[upsample]") {
  const HeadFixture f;
  const int P = 32, R = 48;
  const haar::ScalpMap guide_scalp = haar::rasterize_scalp(f.head.scalp, P);
  const haar::ScalpMap target = haar::rasterize_scalp(f.head.scalp, R);
  torch::manual_seed(2);
  haar::StrandVAEOptions vo;
  vo.encoder_width = 32;
  vo.decoder_width = 64;
  vo.decoder_layers = 2;
  haar::StrandVAE vae(vo);
  vae->eval();
  haar::LatentMap guide;
  guide.mask = mask_of(guide_scalp);
  guide.latents = torch::randn({64, P, P}) * guide.mask.unsqueeze(0);
  haar::UpsampleOptions o;  // mixed with noise
  o.seed = 3;

  const haar::Strands all = haar::upsample_hairstyle(*vae, guide, guide_scalp, target, o, torch::kCPU, 0, 500);
  const std::vector<std::int32_t> texels = target.valid_texels();
  REQUIRE(all.num_strands() == texels.size());
  CHECK(all.uniform_size() == 100);
  for (std::size_t i = 0; i < texels.size(); i += 53)
    CHECK((all.strand(i).row(0) - target.roots.row(texels[i])).norm() < 1e-6f);
  // The same as upsampling and decoding by hand.
  torch::Tensor sim;
  {
    const haar::Strands g = haar::decode_latent_map(*vae, guide_scalp, guide);
    sim = haar::strand_similarity(haar::guide_segments(g, guide.mask), guide.mask);
  }
  const haar::Strands manual = haar::decode_latent_map(*vae, target, haar::upsample_latent_map(guide, sim, target, o));
  CHECK((all.all_points() - manual.all_points()).cwiseAbs().maxCoeff() < 1e-5f);

  const haar::Strands some = haar::upsample_hairstyle(*vae, guide, guide_scalp, target, o, torch::kCPU, 300);
  REQUIRE(some.num_strands() == 300);
  // Each is the strand of some target texel, in row-major order, identical to the full decode there.
  std::size_t k = 0;
  for (std::size_t i = 0; i < some.num_strands(); ++i) {
    while (k < all.num_strands() && (all.strand(k).row(0) - some.strand(i).row(0)).norm() > 1e-7f) ++k;
    REQUIRE(k < all.num_strands());
    CHECK((all.strand(k) - some.strand(i)).cwiseAbs().maxCoeff() < 1e-5f);
  }
  const haar::Strands same = haar::upsample_hairstyle(*vae, guide, guide_scalp, target, o, torch::kCPU, 300);
  CHECK(same.raw_points() == some.raw_points());
  o.seed = 4;
  const haar::Strands diff = haar::upsample_hairstyle(*vae, guide, guide_scalp, target, o, torch::kCPU, 300);
  CHECK(diff.raw_points() != some.raw_points());
  // More than there are texels: all of them.
  o.mode = haar::UpsampleMode::Nearest;
  CHECK(haar::upsample_hairstyle(*vae, guide, guide_scalp, target, o, torch::kCPU, 1 << 20).num_strands() ==
        texels.size());
  CHECK_THROWS_AS(haar::upsample_hairstyle(*vae, guide, target, target, o), haar::ShapeError);
}

TEST_CASE("resolution_for_strands finds the smallest raster with enough texels", "[upsample]") {
  const HeadFixture f;
  auto count = [&](int R) { return haar::rasterize_scalp(f.head.scalp, R).num_valid(); };
  for (const std::int64_t n : {1000, 10000, 40000}) {
    INFO("n = " << n);
    const int R = haar::resolution_for_strands(f.head.scalp, n);
    CHECK(count(R) >= n);
    CHECK(count(R - 1) < n);
  }
  CHECK_THROWS_AS(haar::resolution_for_strands(f.head.scalp, 0), haar::ConfigError);
  CHECK_THROWS_AS(haar::resolution_for_strands(f.head.scalp, 2000000), haar::ConfigError);
}
