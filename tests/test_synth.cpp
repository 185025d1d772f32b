// The procedural synthesiser: each grooming operator on small inputs with known answers, then whole
// hairstyles (determinism, penetration, length classes, attribute draws) at small strand counts.
#include <catch2/catch.hpp>

#include <Eigen/Geometry>

#include <cmath>
#include <complex>
#include <set>
#include <vector>

#include "haar/core/config.h"
#include "haar/core/error.h"
#include "haar/data/synth.h"
#include "haar/data/synth_clump.h"
#include "haar/data/synth_comb.h"
#include "haar/data/synth_config.h"
#include "haar/data/synth_curl.h"
#include "haar/data/synth_frame.h"
#include "haar/data/synth_frizz.h"
#include "haar/data/synth_grow.h"
#include "haar/data/synth_interpolate.h"
#include "haar/data/synth_length.h"
#include "haar/data/synth_roots.h"
#include "haar/data/synth_shrinkwrap.h"
#include "haar/data/synth_trim.h"
#include "haar/geometry/head.h"
#include "haar/geometry/head_config.h"
#include "haar/geometry/landmarks.h"
#include "haar/geometry/mesh_query.h"
#include "haar/render/uv_sphere.h"
#include "test_util.h"

using namespace haar;

namespace {

const Head& head() {
  static const Head h = load_configured_head({});
  return h;
}

SynthConfig small_config(int strands) {
  SynthConfig c = read_synth_config(ConfigReader::empty());
  c.min_strands = c.max_strands = strands;
  c.guides = 300;
  return c;
}

const Synthesizer& synth() {
  static const Synthesizer s(head(), small_config(1500));
  return s;
}

const HeadSdf& fine_sdf() {
  static const HeadSdf s(head().mesh, 0.003f, 0.05f);
  return s;
}

// A straight vertical polyline of n points from (0, y0, 0) down by `step` per point.
std::vector<float> vertical(int n, float y0, float step) {
  std::vector<float> v(static_cast<std::size_t>(3 * n), 0.f);
  for (int k = 0; k < n; ++k) v[static_cast<std::size_t>(3 * k + 1)] = y0 - step * static_cast<float>(k);
  return v;
}

float lowest_y(const Strands& s) { return s.all_points().col(1).minCoeff(); }

}  // namespace

TEST_CASE("trim cuts at the cutting line, the maximum length, or not before the minimum", "[synth]") {
  const std::vector<float> line = vertical(101, 1.f, 0.01f);  // 1 m long, y from 1 to 0
  Cut c;
  c.plane_y = 0.25f;
  CHECK(cut_length(line.data(), 101, c) == Approx(0.75f).margin(1e-5));
  c.max_length = 0.4f;
  CHECK(cut_length(line.data(), 101, c) == Approx(0.4f));
  Cut below;
  below.plane_y = 2.f;  // the root already lies below the line: keep the minimum
  below.min_length = 0.05f;
  CHECK(cut_length(line.data(), 101, below) == Approx(0.05f).margin(0.01f));
  Cut ball;
  ball.centre = Eigen::Vector3f(0, 1, 0);
  ball.radius = 0.3f;
  CHECK(cut_length(line.data(), 101, ball) == Approx(0.3f).margin(1e-4));
  CHECK(cut_length(line.data(), 101, Cut{}) == Approx(1.f).margin(1e-4));

  std::vector<float> out(3 * 10);
  resample_prefix(line.data(), 101, 0.45f, 10, out.data());
  CHECK(out[1] == Approx(1.f));
  CHECK(out[3 * 9 + 1] == Approx(0.55f).margin(1e-5));
  CHECK(out[3 * 5 + 1] - out[3 * 4 + 1] == Approx(-0.05f).margin(1e-5));
}

TEST_CASE("curl adds the radius about the strand's axis and leaves the root", "[synth]") {
  std::vector<float> s = vertical(200, 1.f, 0.002f);
  CurlParams p;
  p.radius = 0.01f;
  p.pitch = 0.05f;
  p.ramp = 0.02f;
  curl_strand(s.data(), 200, p);
  CHECK(s[0] == 0.f);
  CHECK(s[1] == 1.f);
  for (int k = 20; k < 200; k += 7) {
    const float r = std::hypot(s[static_cast<std::size_t>(3 * k)], s[static_cast<std::size_t>(3 * k + 2)]);
    CHECK(r == Approx(0.01f).margin(1e-4));
  }
  CHECK(std::hypot(s[3 * 5], s[3 * 5 + 2]) == Approx(0.005f).margin(1e-4));  // half-way up the ramp
  std::vector<float> flat = vertical(200, 1.f, 0.002f);
  p.roundness = 0.f;
  curl_strand(flat.data(), 200, p);
  float amin = 1, amax = -1;  // a planar wave: one axis carries all of it
  for (int k = 20; k < 200; ++k) {
    const float a = flat[static_cast<std::size_t>(3 * k)], b = flat[static_cast<std::size_t>(3 * k + 2)];
    CHECK(std::min(std::abs(a), std::abs(b)) < 1e-5f);
    amin = std::min(amin, a + b), amax = std::max(amax, a + b);
  }
  CHECK(amax - amin == Approx(0.02f).margin(5e-4));
}

TEST_CASE("curl_phase root starts every strand's curl in the same direction of its frame, clump does not", "[synth]") {
  // The curl's own displacement, measured against the same hairstyle grown without curl (no frizz or
  // flyaways, so nothing else differs), in the uncurled strand's transported frame, a quarter turn in.
  auto spread = [](SynthConfig::CurlPhase phase) {
    SynthConfig c = small_config(600);
    c.frizz = c.flyaway_fraction = 0.f;
    c.shrinkwrap_clearance = 0.f;
    c.curl_phase = phase;
    const Synthesizer syn(head(), c);
    HairAttributes a;
    a.length = LengthClass::Shoulder;
    a.texture = Texture::Curly;
    a.curl_radius = 0.01f;
    const Strands curled = syn.grow(a, 3, 1);
    a.curl_radius = 0.f;
    const Strands plain = syn.grow(a, 3, 1);
    REQUIRE(curled.num_strands() == plain.num_strands());
    std::vector<StrandFrame> frames;
    std::complex<double> sum = 0;
    for (std::size_t i = 0; i < plain.num_strands(); ++i) {
      const auto p = plain.strand(i), q = curled.strand(i);
      strand_frames(p.data(), static_cast<int>(p.rows()), frames);
      const int k = 4;
      const Eigen::Vector3f d = q.row(k).transpose() - p.row(k).transpose();
      sum += std::polar(1.0, std::atan2(static_cast<double>(d.dot(frames[k].b)), static_cast<double>(d.dot(frames[k].n))));
    }
    return std::abs(sum) / static_cast<double>(plain.num_strands());  // mean resultant length: 1 = all aligned
  };
  const double root = spread(SynthConfig::CurlPhase::Root), clump = spread(SynthConfig::CurlPhase::Clump);
  INFO("root " << root << ", clump " << clump);
  CHECK(root > 0.8);
  CHECK(clump < 0.3);
  // Datasets written before the key regrow as they were.
  CHECK(read_synth_config(ConfigReader::empty()).curl_phase == SynthConfig::CurlPhase::Clump);
  CHECK(read_synth_config(ConfigReader::from_string("curl_phase: root\n")).curl_phase == SynthConfig::CurlPhase::Root);
  CHECK_THROWS_AS(read_synth_config(ConfigReader::from_string("curl_phase: random\n")), ConfigError);
}

TEST_CASE("clump pulls toward the centre by its weight, not at the root, less at a spread tip", "[synth]") {
  ClumpParams p;
  p.factor = 1.f;
  p.tip_spread = 0.f;
  CHECK(clump_weight(0.f, p) == 0.f);
  CHECK(clump_weight(1.f, p) == Approx(1.f));
  p.tip_spread = 0.3f;
  CHECK(clump_weight(1.f, p) == Approx(0.7f));
  CHECK(clump_weight(0.5f, p) > clump_weight(0.2f, p));
  std::vector<float> s = vertical(11, 1.f, 0.05f), c = vertical(11, 1.f, 0.05f);
  for (int k = 0; k < 11; ++k) c[static_cast<std::size_t>(3 * k)] = 0.1f;
  p.factor = 0.5f;
  clump_strand(s.data(), c.data(), 11, p);
  CHECK(s[0] == 0.f);
  for (int k = 1; k < 11; ++k)
    CHECK(s[static_cast<std::size_t>(3 * k)] == Approx(0.1f * clump_weight(static_cast<float>(k) / 10.f, p)));

  const std::vector<Eigen::Vector3f> roots{{0, 0, 0}, {0.01f, 0, 0}, {1, 0, 0}, {0.99f, 0, 0}, {0.5f, 0, 0}};
  const std::vector<int> groups{0, 0, 0, 0, 1};
  const std::vector<int> clumps = assign_clumps(roots, groups, {0, 2});
  CHECK(clumps == std::vector<int>{0, 0, 1, 1, -1});  // the lone group-1 root has no centre
}

TEST_CASE("interpolation blends root-relative guide shapes of the same group", "[synth]") {
  GuideSet g;
  g.points = 2;
  g.xyz = {0, 0, 0, 0, -1, 0, /**/ 1, 0, 0, 1, 0, 1, /**/ 0.5f, 0, 0, 9, 9, 9};
  g.roots = {{0, 0, 0}, {1, 0, 0}, {0.5f, 0, 0}};
  g.groups = {0, 0, 1};
  const GuideBlend b = nearest_guides(g, Eigen::Vector3f(0.5f, 0, 0), 0, 2);
  REQUIRE(b.count == 2);
  CHECK(b.weight[0] == Approx(0.5f));
  float out[6];
  interpolate_strand(g, b, Eigen::Vector3f(0.5f, 0, 0), out);
  CHECK(out[3] == Approx(0.5f));
  CHECK(out[4] == Approx(-0.5f));
  CHECK(out[5] == Approx(0.5f));
  CHECK(nearest_guides(g, Eigen::Vector3f(0, 0, 0), 5, 3).count == 0);
}

TEST_CASE("frizz and flyaways keep the root, growth stays outside a sphere, shrinkwrap pushes out", "[synth]") {
  std::vector<float> s = vertical(50, 1.f, 0.01f);
  Rng rng = make_rng(1, "test");
  FrizzParams fz;
  fz.amplitude = 0.003f;
  frizz_strand(s.data(), 50, fz, rng);
  CHECK(s[0] == 0.f);
  CHECK(s[1] == 1.f);
  CHECK(std::hypot(s[3 * 49], s[3 * 49 + 2]) < 0.004f);
  flyaway_strand(s.data(), 50, Eigen::Vector3f(1, 0, 0), 0.05f);
  CHECK(s[3 * 49] > 0.04f);

  const TriMesh ball = uv_sphere(Eigen::Vector3f(0, 0, 0), 0.1f, 32, 64);
  const HeadSdf sdf(ball, 0.004f, 0.05f);
  GrowParams gp;
  gp.points = 60;
  gp.step = 0.005f;
  gp.clearance = 0.005f;
  std::vector<float> g(3 * 60);
  grow_strand(sdf, Eigen::Vector3f(0, 0.1f, 0), Eigen::Vector3f(1, 0, 0), gp, g.data());
  for (int k = 1; k < 60; ++k) CHECK(sdf(Eigen::Map<Eigen::Vector3f>(g.data() + 3 * k)) > 0.f);
  CHECK(g[3 * 59 + 1] < 0.05f);  // it drapes down the ball

  std::vector<float> pts{0, 0.05f, 0, 0, 0.3f, 0};
  const Eigen::AlignedBox3f box(Eigen::Vector3f::Constant(-0.12f), Eigen::Vector3f::Constant(0.12f));
  CHECK(shrinkwrap(pts.data(), 2, sdf, 0.001f, box) == 1);
  CHECK(sdf(Eigen::Map<Eigen::Vector3f>(pts.data())) > 0.f);
  CHECK(pts[4] == 0.3f);
}

TEST_CASE("roots lie on the scalp, the comb field separates the parting's sides", "[synth]") {
  const RootSampler sampler(head().scalp);
  Rng rng = make_rng(3, "roots");
  const HeadSdf& sdf = fine_sdf();
  for (const ScalpRoot& r : sampler.sample(200, rng)) {
    CHECK(std::abs(sdf(r.p)) < 0.003f);
    CHECK(r.uv.cwiseAbs().maxCoeff() <= 1.f + 1e-4f);
  }
  CombField f;
  f.parting = Parting::Left;
  f.parting_v = parting_v(Parting::Left);
  ScalpRoot a{Eigen::Vector3f(0.03f, 1.85f, 0.05f), Eigen::Vector3f(0, 1, 0), Eigen::Vector2f(-0.5f, f.parting_v - 0.1f)};
  ScalpRoot b = a;
  b.uv.y() = f.parting_v + 0.1f;
  const CombSample ca = comb(f, a), cb = comb(f, b);
  CHECK(ca.group != cb.group);
  CHECK(ca.dir.x() > 0.f);  // away from the parting, each side to its own side
  CHECK(cb.dir.x() < 0.f);
  f.bangs = Bangs::Blunt;
  ScalpRoot front = a;
  front.uv = Eigen::Vector2f(-0.95f, 0.f);
  CHECK(comb(f, front).fringe);
  CHECK(comb(f, front).dir.z() > 0.f);
}

TEST_CASE("synth config: defaults, overrides and bad keys", "[synth]") {
  const SynthConfig d = read_synth_config(ConfigReader::empty());
  CHECK(d.points == 100);
  CHECK(d.min_strands == 10000);
  CHECK(d.max_strands == 30000);
  const SynthConfig o = read_synth_config(ConfigReader::from_string("points: 50\nweights: {length: {buzz: 0}}\n"));
  CHECK(o.points == 50);
  CHECK(o.length_weights[0] == 0.f);
  CHECK_THROWS_AS(read_synth_config(ConfigReader::from_string("pionts: 50\n")), ConfigError);
  CHECK_THROWS_AS(read_synth_config(ConfigReader::from_string("min_strands: 5\nmax_strands: 4\n")), ConfigError);
  CHECK_THROWS_AS(read_synth_config(ConfigReader::from_string("curl: {wavy: {radius_min: 1}}\n")), ConfigError);
  // The shipped file reads cleanly.
  CHECK(read_synth_config(ConfigReader::from_file(std::string(HAAR_TEST_DIR) + "/../configs/data/synth.yaml").section("synth")).guides ==
        d.guides);
}

TEST_CASE("synthesis is deterministic per seed and index", "[synth]") {
  const HairAttributes a = synth().draw_attributes(11, 4);
  CHECK(a == synth().draw_attributes(11, 4));
  const Strands s1 = synth().grow(a, 11, 4), s2 = synth().grow(a, 11, 4);
  CHECK(s1.raw_points() == s2.raw_points());
  CHECK(s1.num_strands() == 1500);
  CHECK(s1.uniform_size() == 100);
  CHECK(synth().grow(a, 11, 5).raw_points() != s1.raw_points());
}

TEST_CASE("attribute draws cover every value and respect the implications", "[synth]") {
  std::set<int> lengths, textures, bangs, partings, volumes;
  int afros = 0;
  for (std::uint64_t i = 0; i < 2000; ++i) {
    const HairAttributes a = synth().draw_attributes(5, i);
    lengths.insert(static_cast<int>(a.length));
    textures.insert(static_cast<int>(a.texture));
    bangs.insert(static_cast<int>(a.bangs));
    partings.insert(static_cast<int>(a.parting));
    volumes.insert(static_cast<int>(a.volume));
    if (a.afro) {
      ++afros;
      CHECK((a.texture == Texture::Kinky || a.texture == Texture::Curly));
      CHECK(a.volume == Volume::Voluminous);
      CHECK(a.bangs == Bangs::None);
    }
    if (a.length == LengthClass::Buzz) CHECK((a.bangs == Bangs::None && a.parting == Parting::None));
    CHECK((a.texture == Texture::Straight) == (a.curl_radius == 0.f));
  }
  CHECK(lengths.size() == 8);
  CHECK(textures.size() == 4);
  CHECK(bangs.size() == 5);
  CHECK(partings.size() == 4);
  CHECK(volumes.size() == 3);
  CHECK(afros > 50);
}

TEST_CASE("hairstyles land in their length class, stay out of the head, and bangs stop above the eyes", "[synth]") {
  const HeadLandmarks lm = head_landmarks(head());
  std::uint64_t index = 0;
  for (LengthClass c : all_length_classes()) {
    HairAttributes a;
    a.length = c;
    a.texture = c == LengthClass::Buzz ? Texture::Straight : Texture::Wavy;
    a.curl_radius = c == LengthClass::Buzz ? 0.f : 0.008f;
    a.bangs = c == LengthClass::Buzz ? Bangs::None : all_bangs()[index % 5];
    a.parting = all_partings()[index % 4];
    a.volume = all_volumes()[index % 3];
    const Strands s = synth().grow(a, 21, index++);
    INFO("length " << to_string(c) << ", bangs " << to_string(a.bangs));
    CHECK(penetration_fraction(s, fine_sdf()) <= 0.005);
    float longest = 0;
    for (std::size_t i = 0; i < s.num_strands(); ++i) longest = std::max(longest, strand_length(s, i));
    if (c == LengthClass::Buzz) {
      CHECK(longest < kBuzzMaxLength);
      continue;
    }
    CHECK(longest >= kBuzzMaxLength);
    const HeightBand band = length_band(c, lm);
    CHECK(lowest_y(s) >= band.lo);
    CHECK(lowest_y(s) < band.hi);
    // Hair in front of the face (within the eyes' width, in front of the brow) ends above the eyes.
    std::size_t low_front = 0;
    for (std::size_t i = 0; i < s.num_points(); ++i) {
      const auto p = s.all_points().row(static_cast<Eigen::Index>(i));
      if (std::abs(p.x()) < 0.045f && p.z() > lm.face_front_z - 0.02f && p.y() < lm.eye_y + 0.005f && p.y() > lm.chin_y) ++low_front;
    }
    CHECK(low_front <= s.num_points() / 1000);
  }
  HairAttributes afro;
  afro.afro = true;
  afro.length = LengthClass::Chin;
  afro.texture = Texture::Kinky;
  afro.curl_radius = 0.004f;
  afro.volume = Volume::Voluminous;
  afro.parting = Parting::None;
  afro.bangs = Bangs::None;
  CHECK(penetration_fraction(synth().grow(afro, 21, 99), fine_sdf()) <= 0.005);
}
