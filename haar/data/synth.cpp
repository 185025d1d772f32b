#include "haar/data/synth.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

#include "haar/core/error.h"
#include "haar/core/rng.h"
#include "haar/data/synth_clump.h"
#include "haar/data/synth_comb.h"
#include "haar/data/synth_config.h"
#include "haar/data/synth_curl.h"
#include "haar/data/synth_frizz.h"
#include "haar/data/synth_grow.h"
#include "haar/data/synth_interpolate.h"
#include "haar/data/synth_length.h"
#include "haar/data/synth_roots.h"
#include "haar/data/synth_shrinkwrap.h"
#include "haar/data/synth_trim.h"
#include "haar/geometry/head.h"
#include "haar/geometry/landmarks.h"
#include "haar/geometry/mesh_query.h"

namespace haar {
namespace {

constexpr float kSdfVoxel = 0.004f;
constexpr float kHug = 0.008f;

template <class E, std::size_t N>
E draw(const Weights<N>& w, const std::vector<E>& values, Rng& rng) {
  std::discrete_distribution<std::size_t> d(w.begin(), w.end());
  return values[d(rng)];
}

float uniform(Rng& rng, float lo = 0.f, float hi = 1.f) { return std::uniform_real_distribution<float>(lo, hi)(rng); }

// Arc per curl turn for a radius: linear across the texture's radius range.
float curl_pitch(const SynthConfig::CurlRange& r, float radius) {
  const float f = r.radius_max > r.radius_min ? std::clamp((radius - r.radius_min) / (r.radius_max - r.radius_min), 0.f, 1.f) : 0.f;
  return r.pitch_min + f * (r.pitch_max - r.pitch_min);
}

// Where the fringe is cut: above the brow, by style (see synth_trim.h for the cutting line).
Cut bangs_cut(Bangs b, float sweep, const HeadLandmarks& l, Rng& rng) {
  Cut c;
  c.min_length = 0.01f;
  switch (b) {
    case Bangs::Blunt: c.plane_y = l.brow_y + 0.006f + uniform(rng, 0.f, 0.002f); break;
    case Bangs::Choppy: c.plane_y = l.brow_y + 0.006f + uniform(rng, 0.f, 0.004f); break;
    case Bangs::SideSwept:
      c.plane_y = l.brow_y + 0.012f + uniform(rng, 0.f, 0.004f);
      c.slope_x = -0.25f * sweep;  // longer toward the side they sweep to, still above the eye there
      break;
    case Bangs::Curtain:
      c.plane_y = l.brow_y + 0.02f + uniform(rng, 0.f, 0.004f);
      c.slope_abs_x = -0.5f;  // shortest at the centre parting, longer toward the temples
      break;
    case Bangs::None: break;
  }
  return c;
}

// Choppy bangs are cut in pieces a centimetre or so wide whose lengths differ by up to 2.5 cm, so the
// unevenness reads piece by piece (per-strand jitter would average out to a blunt line). Neighbouring
// pieces alternate between short and long, so no draw can come out nearly even.
float choppy_piece(float x, std::uint64_t hairstyle_seed) {
  const auto piece = static_cast<std::uint64_t>(static_cast<std::int64_t>(std::floor(x / 0.012f)) + 1000);
  const float u = unit_float(mix64(hairstyle_seed ^ (piece * 0x9E3779B97F4A7C15ull)));
  return 0.025f * ((piece % 2 ? 0.6f : 0.f) + 0.4f * u);
}

}  // namespace

struct Synthesizer::Impl {
  SynthConfig cfg;
  TriMesh scalp;
  RootSampler roots;
  HeadSdf sdf;
  HeadLandmarks lm;
  Eigen::AlignedBox3f near_head;  // points outside cannot be within the shrinkwrap clearance
  FaceGuard face;

  Impl(const Head& head, const SynthConfig& c)
      : cfg(c), scalp(head.scalp), roots(scalp), sdf(head.mesh, kSdfVoxel, 0.05f), lm(head_landmarks(head)) {
    for (Eigen::Index i = 0; i < head.mesh.V.rows(); ++i) near_head.extend(Eigen::Vector3f(head.mesh.V.row(i).transpose()));
    const float pad = cfg.shrinkwrap_clearance + kSdfVoxel;
    near_head.min().array() -= pad;
    near_head.max().array() += pad;
    face.half_width = 0.7f * lm.head_half_width;
    face.y_min = lm.chin_y - 0.04f;
    face.y_max = lm.brow_y;
    face.z_min = lm.face_front_z - 0.05f;
  }

  // Position of the scalp vertex whose UV is nearest `uv`.
  Eigen::Vector3f scalp_point(const Eigen::Vector2f& uv) const {
    Eigen::Index best = 0;
    (scalp.UV.rowwise() - uv.transpose()).rowwise().squaredNorm().minCoeff(&best);
    return scalp.V.row(best).transpose();
  }

  CombField comb_field(const HairAttributes& a, Rng& rng) const {
    CombField f;
    f.parting = a.parting;
    f.bangs = a.bangs;
    f.afro = a.afro;
    f.parting_v = parting_v(a.parting) + uniform(rng, -0.05f, 0.05f);
    f.whorl = Eigen::Vector2f(0.3f + uniform(rng, 0.f, 0.15f), uniform(rng, -0.15f, 0.15f));
    f.whorl_p = scalp_point(f.whorl);
    f.swirl = uniform(rng, 0.f, 1.f) < 0.5f ? -0.4f : 0.4f;
    // Side-swept bangs go away from a side parting, else to a random side.
    f.sweep = a.parting == Parting::Left ? -1.f : a.parting == Parting::Right ? 1.f : (uniform(rng) < 0.5f ? -1.f : 1.f);
    return f;
  }

  // The cut of a strand that is not in the fringe: a height cut with upward jitter, a length cut for
  // buzz and pixie, an ellipsoid for an afro.
  Cut length_cut(const HairAttributes& a, Rng& rng) const {
    Cut c;
    const float y = length_cut_y(a.length, lm);
    const float u = uniform(rng);
    if (a.length == LengthClass::Buzz) {
      c.max_length = kBuzzLength * (0.8f + 0.4f * u);
      return c;
    }
    if (a.afro) {
      c.centre = afro_centre(lm);
      c.scale = Eigen::Vector3f(1.f, 1.f, kAfroDepthScale);
      c.radius = afro_radius(a.length, lm) * (1.f - 0.08f * u);
      c.min_length = 0.02f;
      return c;
    }
    const float gap = a.length == LengthClass::Pixie ? 0.02f
                                                      : length_cut_y(static_cast<LengthClass>(static_cast<int>(a.length) - 1), lm) - y;
    c.plane_y = y + cfg.length_jitter * gap * u * u;
    c.min_length = 0.006f;
    if (a.length == LengthClass::Pixie) c.max_length = kPixieMaxLength * (0.8f + 0.2f * uniform(rng));
    return c;
  }

  float guide_length(const HairAttributes& a) const {
    if (a.length == LengthClass::Buzz) return 1.5f * kBuzzLength;
    if (a.length == LengthClass::Pixie) return kPixieMaxLength + 0.01f;
    const float drop = lm.skull_top_y - length_cut_y(a.length, lm);
    return std::clamp(drop + (a.afro ? 0.05f : 0.3f), 0.15f, 1.4f);
  }

  GuideSet grow_guides(const HairAttributes& a, const CombField& field, std::uint64_t seed) const {
    Rng rng(derive_seed(seed, "synth/guides"));
    const float length = guide_length(a);
    GuideSet g;
    g.points = std::clamp(static_cast<int>(std::ceil(length / cfg.guide_step)) + 1, 8, 256);
    const auto& vol = cfg.volume[static_cast<std::size_t>(a.volume)];
    GrowParams gp;
    gp.points = g.points;
    gp.step = length / static_cast<float>(g.points - 1);
    gp.friction = cfg.friction;
    gp.root_stiffness = cfg.root_stiffness;
    gp.hug = kHug;
    const std::vector<ScalpRoot> roots = this->roots.sample(cfg.guides, rng);
    g.xyz.resize(roots.size() * static_cast<std::size_t>(g.points) * 3);
    std::normal_distribution<float> N(0.f, 1.f);
    for (std::size_t i = 0; i < roots.size(); ++i) {
      const ScalpRoot& r = roots[i];
      const CombSample cs = comb(field, r);
      g.roots.push_back(r.p);
      g.groups.push_back(cs.group);
      gp.clearance = vol.clearance + vol.thickness * uniform(rng);
      gp.gravity = cfg.gravity * (a.afro ? 0.08f : a.volume == Volume::Voluminous ? 0.8f : 1.f);
      gp.pull = Eigen::Vector3f(0.05f * N(rng), -1.f, 0.05f * N(rng));
      gp.face = cs.fringe || a.afro ? nullptr : &face;
      gp.comb = cs.dir;
      gp.comb_rate = a.afro ? 0.f : cfg.comb_rate;
      gp.comb_min_y = lm.brow_y;
      const float lift = a.afro ? 2.f : cs.fringe ? 0.2f : vol.root_lift;
      const Eigen::Vector3f jitter(0.12f * N(rng), 0.12f * N(rng), 0.12f * N(rng));
      const Eigen::Vector3f dir = (cs.dir + jitter + lift * r.n).normalized();
      grow_strand(sdf, r.p, dir, gp, g.xyz.data() + i * static_cast<std::size_t>(g.points) * 3);
    }
    return g;
  }

  Strands grow(const HairAttributes& a, std::uint64_t seed, std::uint64_t index) const {
    const std::uint64_t hs = derive_seed(seed, "synth/hairstyle", index);
    Rng rng(derive_seed(hs, "synth/style"));
    const int count = std::uniform_int_distribution<int>(cfg.min_strands, cfg.max_strands)(rng);
    const CombField field = comb_field(a, rng);
    const GuideSet guides = grow_guides(a, field, hs);
    const Cut fringe_cut = bangs_cut(a.bangs, field.sweep, lm, rng);

    // Interpolate and trim every strand.
    const int P = cfg.points;
    Rng rr(derive_seed(hs, "synth/roots"));
    std::vector<Eigen::Vector3f> roots(static_cast<std::size_t>(count));
    std::vector<int> groups(roots.size());
    std::vector<char> fringe(roots.size());
    std::vector<float> xyz(roots.size() * static_cast<std::size_t>(P) * 3);
    std::vector<float> dense(static_cast<std::size_t>(guides.points) * 3);
    std::vector<float> lengths(roots.size());
    for (std::size_t s = 0; s < roots.size(); ++s) {
      const ScalpRoot r = this->roots.sample(rr);
      const CombSample cs = comb(field, r);
      roots[s] = r.p;
      groups[s] = cs.group;
      fringe[s] = cs.fringe;
      GuideBlend b = nearest_guides(guides, r.p, cs.group, cfg.interpolation_neighbours);
      if (b.count == 0) b = nearest_guides(guides, r.p, -1, cfg.interpolation_neighbours);
      interpolate_strand(guides, b, r.p, dense.data());
      Cut cut = length_cut(a, rr);
      if (cs.fringe) {
        // The bangs' cutting line, keeping the length class's maximum length (a pixie's fringe is short).
        cut.plane_y = fringe_cut.plane_y + (a.bangs == Bangs::Choppy ? choppy_piece(r.p.x(), hs) : 0.003f * uniform(rr));
        cut.slope_x = fringe_cut.slope_x;
        cut.slope_abs_x = fringe_cut.slope_abs_x;
        cut.min_length = fringe_cut.min_length;
      }
      lengths[s] = cut_length(dense.data(), guides.points, cut);
      resample_prefix(dense.data(), guides.points, lengths[s], P, xyz.data() + s * static_cast<std::size_t>(P) * 3);
    }

    // Clump.
    Rng rc(derive_seed(hs, "synth/clump"));
    std::vector<int> centres;
    for (std::size_t s = 0; s < roots.size(); ++s)
      if (uniform(rc) * cfg.clump_size < 1.f) centres.push_back(static_cast<int>(s));
    if (centres.empty()) centres.push_back(0);
    const std::vector<int> clump = assign_clumps(roots, groups, centres);
    const bool curly = a.texture == Texture::Curly || a.texture == Texture::Kinky;
    ClumpParams cp;
    cp.tip_spread = cfg.tip_spread;
    for (std::size_t s = 0; s < roots.size(); ++s) {
      if (clump[s] < 0 || a.length == LengthClass::Buzz) continue;
      cp.factor = (curly ? cfg.curly_clump_factor : cfg.clump_factor) * (0.6f + 0.4f * uniform(rc));
      if (fringe[s] && a.bangs == Bangs::Choppy) cp.factor = std::max(cp.factor, 0.6f);
      const std::size_t c = static_cast<std::size_t>(centres[static_cast<std::size_t>(clump[s])]);
      clump_strand(xyz.data() + s * static_cast<std::size_t>(P) * 3, xyz.data() + c * static_cast<std::size_t>(P) * 3, P, cp);
    }

    // Curl (in phase within a clump), frizz and flyaways.
    Rng rf(derive_seed(hs, "synth/curl"));
    const std::size_t t = static_cast<std::size_t>(a.texture);
    const bool from_root = cfg.curl_phase == SynthConfig::CurlPhase::Root;
    for (std::size_t s = 0; s < roots.size(); ++s) {
      float* p = xyz.data() + s * static_cast<std::size_t>(P) * 3;
      const float seg = lengths[s] / static_cast<float>(P - 1);
      if (t > 0 && a.curl_radius > 0.f && a.length != LengthClass::Buzz) {
        const auto& range = cfg.curl[t - 1];
        CurlParams c;
        const std::uint64_t id = static_cast<std::uint64_t>(clump[s] < 0 ? s : static_cast<std::size_t>(clump[s]));
        const float clump_u = unit_float(mix64(hs + id));  // one draw per clump
        c.radius = a.curl_radius * uniform(rf, 0.85f, 1.15f);
        const float pitch_jitter = from_root ? 0.9f + 0.2f * clump_u : uniform(rf, 0.9f, 1.1f);
        c.pitch = std::max(curl_pitch(range, c.radius) * pitch_jitter, 6.f * seg);  // ≥ 6 points a turn
        c.roundness = a.texture == Texture::Wavy ? 0.25f : 1.f;
        c.phase = (from_root ? 0.f : 6.2831853f * clump_u) + uniform(rf, -0.3f, 0.3f);
        c.ramp = a.afro ? 0.006f : 0.02f;
        if (a.texture == Texture::Kinky) {
          c.zigzag = cfg.kinky_frizz;
          c.zigzag_period = 0.35f * c.pitch;
          c.noise_seed = mix64(hs ^ s);
        }
        curl_strand(p, P, c);
      }
      if (a.length == LengthClass::Buzz) continue;
      FrizzParams fz;
      fz.amplitude = cfg.frizz * (1.f + 0.5f * static_cast<float>(t)) * uniform(rf, 0.5f, 1.5f);
      frizz_strand(p, P, fz, rf);
      if (uniform(rf) < cfg.flyaway_fraction) {
        const Eigen::Vector3f d = Eigen::Vector3f(uniform(rf, -1, 1), uniform(rf, -1, 1), uniform(rf, -1, 1)).normalized();
        flyaway_strand(p, P, d, cfg.flyaway_amplitude * uniform(rf) * std::min(1.f, lengths[s] / 0.2f));
      }
    }

    shrinkwrap(xyz.data(), xyz.size() / 3, sdf, cfg.shrinkwrap_clearance, near_head);
    return Strands::from_uniform(std::move(xyz), static_cast<std::size_t>(P));
  }
};

namespace {

// Combinations the synthesiser cannot grow as labelled, settled the same way for drawn and given attributes.
void apply_attribute_rules(HairAttributes& a) {
  if (a.afro) {
    // An afro is a rounded mass of coils or curls (ear to neck size), with no fringe or parting.
    if (a.texture != Texture::Curly) a.texture = Texture::Kinky;
    a.volume = Volume::Voluminous;
    a.bangs = Bangs::None;
    a.parting = Parting::None;
    a.length = std::clamp(a.length, LengthClass::Ear, LengthClass::Neck);
  }
  if (a.length == LengthClass::Buzz) {
    // A buzz cut is ~1 cm of hair: too short to show curl, a fringe or a parting.
    a.texture = Texture::Straight;
    a.bangs = Bangs::None;
    a.parting = Parting::None;
    a.volume = Volume::Flat;
  }
  if (a.texture == Texture::Kinky && a.volume == Volume::Flat) a.volume = Volume::Normal;  // coils do not lie flat
  // Kinky coils (1.2-2 cm a turn) need six of a strand's points per turn: past the shoulders 100 points
  // would stretch them into loose spirals. Coils shrink up rather than hang anyway.
  if (a.texture == Texture::Kinky && a.length > LengthClass::Shoulder) a.length = LengthClass::Shoulder;
}

}  // namespace

Synthesizer::Synthesizer(const Head& head, const SynthConfig& config) {
  if (!head.scalp.has_uv()) throw ShapeError("synth: the head's scalp has no UVs (" + head.source + ")");
  impl_ = std::make_unique<Impl>(head, config);
}

Synthesizer::~Synthesizer() = default;

HairAttributes Synthesizer::draw_attributes(std::uint64_t seed, std::uint64_t index) const {
  const SynthConfig& c = impl_->cfg;
  Rng rng = make_rng(seed, "synth/attributes", index);
  HairAttributes a;
  a.afro = uniform(rng) < c.afro_probability;
  if (a.afro) {
    // Its size (ear to neck) and coils or curls; apply_attribute_rules settles the rest.
    a.length = draw(Weights<3>{1, 2, 1}, std::vector<LengthClass>{LengthClass::Ear, LengthClass::Chin, LengthClass::Neck}, rng);
    a.texture = uniform(rng) < 0.65f ? Texture::Kinky : Texture::Curly;
  } else {
    a.length = draw(c.length_weights, all_length_classes(), rng);
    a.texture = draw(c.texture_weights, all_textures(), rng);
    a.bangs = draw(c.bangs_weights, all_bangs(), rng);
    a.parting = draw(c.parting_weights, all_partings(), rng);
    a.volume = draw(c.volume_weights, all_volumes(), rng);
  }
  apply_attribute_rules(a);
  if (a.texture != Texture::Straight) {
    const auto& r = c.curl[static_cast<std::size_t>(a.texture) - 1];
    a.curl_radius = uniform(rng, r.radius_min, r.radius_max);
  }
  return a;
}

HairAttributes Synthesizer::complete_attributes(HairAttributes a, std::uint64_t seed, std::uint64_t index) const {
  apply_attribute_rules(a);
  if (a.texture == Texture::Straight) {
    a.curl_radius = 0.f;
    return a;
  }
  const auto& r = impl_->cfg.curl[static_cast<std::size_t>(a.texture) - 1];
  if (!(a.curl_radius >= r.radius_min && a.curl_radius <= r.radius_max)) {
    // Its own stream: the draws of draw_attributes stay as they were.
    Rng rng = make_rng(seed, "synth/attributes/curl", index);
    a.curl_radius = uniform(rng, r.radius_min, r.radius_max);
  }
  return a;
}

Strands Synthesizer::grow(const HairAttributes& attributes, std::uint64_t seed, std::uint64_t index) const {
  return impl_->grow(attributes, seed, index);
}

}  // namespace haar
