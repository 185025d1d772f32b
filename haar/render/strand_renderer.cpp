#include "haar/render/strand_renderer.h"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <string>
#include <vector>

#include "haar/core/error.h"
#include "haar/core/rng.h"
#include "haar/geometry/mesh.h"
#include "haar/geometry/strands.h"
#include "haar/render/framebuffer.h"
#include "haar/render/layer_map.h"
#include "haar/render/line_raster.h"
#include "haar/render/mesh_raster.h"

namespace haar {
namespace {

// Shading constants. Depths are in metres: a few centimetres of hair is enough to shade its inside.
constexpr float kLightFalloff = 1.f / 0.025f;  // per metre behind the outermost layer seen from the light
constexpr float kViewFalloff = 1.f / 0.02f;    // per metre behind the outermost layer seen from the camera
constexpr float kTransmitted = 0.3f;  // direct light still reaching deep hair: fibres scatter more than they block
constexpr float kOccludedFloor = 0.4f;  // brightness left to the innermost hair seen from the camera
constexpr float kAmbient = 0.3f;
constexpr float kWrap = 0.35f;  // how far diffuse light wraps round the hair volume
constexpr float kPrimaryGain = 0.18f, kSecondaryGain = 0.25f;
constexpr float kPrimaryShift = 0.09f, kSecondaryShift = -0.14f;  // radians along the strand
constexpr int kPrimarySquarings = 7, kSecondarySquarings = 5;     // lobe exponents 128 and 32
constexpr float kTipStart = 0.75f, kTipOpacity = 0.2f;  // strands fade over their last quarter
constexpr float kDepthBias = 0.002f;  // lets roots lying on the scalp pass the head's depth
constexpr int kLightMapCells = 192;
constexpr int kViewMapCells = 256;

constexpr float kSlabDepth = 0.004f;  // painter's-order slab thickness (m): about one hair layer
constexpr float kTilePixels = 8.f;    // screen tile of the Morton order within a slab

// Interleaves the low 16 bits of x and y (Z-order), so nearby tiles get nearby keys.
inline std::uint32_t morton2(std::uint32_t x, std::uint32_t y) {
  const auto spread = [](std::uint32_t v) {
    v &= 0xffffu;
    v = (v | (v << 8)) & 0x00ff00ffu;
    v = (v | (v << 4)) & 0x0f0f0f0fu;
    v = (v | (v << 2)) & 0x33333333u;
    v = (v | (v << 1)) & 0x55555555u;
    return v;
  };
  return spread(x) | (spread(y) << 1);
}

// Smooth stand-in for exp(-x), x >= 0, at a fraction of the cost; only the shape of the falloff matters.
inline float falloff(float x) { return 1.f / (1.f + x + 0.5f * x * x); }

inline float pow_2k(float x, int squarings) {
  for (int i = 0; i < squarings; ++i) x *= x;
  return x;
}

// Camera-relative directions, so every view is lit alike: a key light from the upper left in front.
struct Lighting {
  Eigen::Vector3f to_light, to_eye, half;
  Eigen::Vector3f light_u, light_v;  // basis of the plane facing the light
};

Lighting make_lighting(const Camera& cam) {
  Lighting l;
  l.to_light = (-0.4f * cam.right + 0.85f * cam.up - 0.45f * cam.forward).normalized();
  l.to_eye = -cam.forward;
  l.half = (l.to_light + l.to_eye).normalized();
  l.light_u = l.to_light.cross(cam.up).normalized();
  l.light_v = l.light_u.cross(l.to_light);
  return l;
}

// Per-strand variation: real hair differs in melanin and in cuticle tilt from fibre to fibre, which
// breaks the single flat highlight band a uniform shader gives.
struct StrandLook {
  Eigen::Vector3f base, tint;
  float cos1, sin1, cos2, sin2, gain;
};

StrandLook strand_look(std::uint64_t seed, std::size_t index, const Eigen::Vector3f& base) {
  std::uint64_t h = derive_seed(seed, "render/strand", index);
  const auto unit = [&h] {
    h = mix64(h);
    return unit_float(h);
  };
  StrandLook s;
  const float value = 0.75f + 0.5f * unit();
  const float warm = 0.1f * (unit() - 0.5f);
  s.base = base.cwiseProduct(Eigen::Vector3f(value * (1.f + warm), value, value * (1.f - warm)));
  // The secondary lobe has passed through the fibre twice and carries its pigment, slightly lightened.
  const Eigen::Vector3f tint = s.base.array().pow(0.75f).matrix();
  s.tint = tint / std::max(tint.maxCoeff(), 1e-6f);
  const float jitter = 0.05f * (unit() - 0.5f);
  s.cos1 = std::cos(kPrimaryShift + jitter);
  s.sin1 = std::sin(kPrimaryShift + jitter);
  s.cos2 = std::cos(kSecondaryShift + jitter);
  s.sin2 = std::sin(kSecondaryShift + jitter);
  s.gain = 0.6f + 0.8f * unit();
  return s;
}

void check_options(const RenderOptions& o) {
  constexpr int kMaxSide = 16384;
  if (o.width <= 0 || o.height <= 0 || o.width > kMaxSide || o.height > kMaxSide)
    throw ConfigError("render: image size " + std::to_string(o.width) + "x" + std::to_string(o.height) +
                      " out of range (1.." + std::to_string(kMaxSide) + ")");
  if (!(o.line_width > 0.f && o.line_width <= 16.f))
    throw ConfigError("render: line_width " + std::to_string(o.line_width) + " must be in (0, 16] pixels");
  if (!(o.hair_opacity > 0.f && o.hair_opacity <= 1.f))
    throw ConfigError("render: hair_opacity " + std::to_string(o.hair_opacity) + " must be in (0, 1]");
  if (!(o.margin >= 0.f && o.margin < 0.5f))
    throw ConfigError("render: margin " + std::to_string(o.margin) + " must be in [0, 0.5)");
  for (const Eigen::Vector3f* c : {&o.hair_color, &o.skin_color})
    if (!(c->minCoeff() >= 0.f && c->maxCoeff() <= 1.f))
      throw ConfigError("render: colours are sRGB components in [0, 1]");
}

// A head-sized box around the canonical head centre, framing a render that has nothing to fit.
Eigen::AlignedBox3f default_box() {
  const Eigen::Vector3f c(0.f, 1.72f, 0.f), h = Eigen::Vector3f::Constant(0.15f);
  return {c - h, c + h};
}

class HairRenderer {
 public:
  HairRenderer(const Strands& hair, const Camera& cam, const Lighting& light, const RenderOptions& o)
      : hair_(hair), cam_(cam), light_(light), opt_(o), base_(srgb_to_linear(o.hair_color)),
        view_map_(make_view_map(cam)), light_map_(make_light_map(hair, light)) {
    build_maps();
  }

  // Fraction of the key light reaching `p` through the hair.
  float light_visibility(const Eigen::Vector3f& p) const {
    const float below = light_map_.depth_below(p.dot(light_.light_u), p.dot(light_.light_v), -p.dot(light_.to_light));
    return kTransmitted + (1.f - kTransmitted) * falloff(kLightFalloff * below);
  }

  void draw(FrameBuffer& fb) const {
    std::vector<LineVertex> verts;
    for (std::size_t s : far_to_near()) {
      const std::size_t n = hair_.strand_size(s);
      if (n < 2) continue;
      shade_strand(s, verts);
      for (std::size_t k = 0; k + 1 < n; ++k)
        draw_segment(fb, verts[k], verts[k + 1], 0.5f * opt_.line_width, kDepthBias);
    }
  }

 private:
  static LayerMap make_view_map(const Camera& cam) {
    const float cell = std::max(1.f, static_cast<float>(std::max(cam.width, cam.height)) / kViewMapCells);
    return LayerMap(static_cast<int>(std::ceil(cam.width / cell)), static_cast<int>(std::ceil(cam.height / cell)),
                    0.f, 0.f, cell);
  }

  static LayerMap make_light_map(const Strands& hair, const Lighting& l) {
    Eigen::AlignedBox2f plane;
    const StrandView pts = hair.all_points();
    for (Eigen::Index i = 0; i < pts.rows(); ++i) {
      const Eigen::Vector3f p = pts.row(i).transpose();
      plane.extend(Eigen::Vector2f(p.dot(l.light_u), p.dot(l.light_v)));
    }
    if (plane.isEmpty()) return LayerMap(1, 1, 0.f, 0.f, 1.f);
    const float cell = std::max(plane.sizes().maxCoeff(), 1e-3f) / (kLightMapCells - 2);
    // One spare cell each side keeps the smoothing filter away from the edge of the hair.
    const Eigen::Vector2f origin = plane.min() - Eigen::Vector2f::Constant(cell);
    return LayerMap(kLightMapCells, kLightMapCells, origin.x(), origin.y(), cell);
  }

  void build_maps() {
    const StrandView pts = hair_.all_points();
    Eigen::AlignedBox3f box;
    for (Eigen::Index i = 0; i < pts.rows(); ++i) {
      const Eigen::Vector3f p = pts.row(i).transpose();
      box.extend(p);
      const Eigen::Vector3f q = cam_.project(p);
      view_map_.add(q.x(), q.y(), q.z());
      light_map_.add(p.dot(light_.light_u), p.dot(light_.light_v), -p.dot(light_.to_light));
    }
    view_map_.finish();
    light_map_.finish();
    if (!box.isEmpty()) {
      volume_centre_ = box.center();
      volume_scale_ = (0.5f * box.sizes()).cwiseMax(0.01f).cwiseAbs2().cwiseInverse();
    }
  }

  // Strands carry no surface normal, so Kajiya-Kay alone lights a hairstyle as evenly as a flat card.
  // The gradient of the ellipsoid bounding the hair stands in for the normal of the hair volume and
  // shades it as a rounded mass.
  float volume_diffuse(const Eigen::Vector3f& p) const {
    const Eigen::Vector3f n = (p - volume_centre_).cwiseProduct(volume_scale_).normalized();
    return std::max(0.f, (n.dot(light_.to_light) + kWrap) / (1.f + kWrap));
  }

  // Painter's order by strand midpoint on top of the depth test: crossing strands mostly arrive back to
  // front, so their anti-aliased edges blend over what lies behind rather than being rejected by it.
  // The order only has to be right between layers, so depth is quantised into thin slabs and strands
  // within a slab are drawn in Morton order of their screen position: neighbouring strands then touch
  // the same cache lines of the frame buffer, which more than halves the time of the hair pass.
  std::vector<std::size_t> far_to_near() const {
    const std::size_t count = hair_.num_strands();
    std::vector<float> depth(count);
    std::vector<Eigen::Vector2f> screen(count);
    float lo = std::numeric_limits<float>::infinity(), hi = -lo;
    for (std::size_t s = 0; s < count; ++s) {
      const std::size_t n = hair_.strand_size(s);
      const Eigen::Vector3f q =
          n ? cam_.project(hair_.strand(s).row(static_cast<Eigen::Index>(n / 2)).transpose()) : Eigen::Vector3f::Zero();
      depth[s] = q.z();
      screen[s] = q.head<2>();
      lo = std::min(lo, q.z());
      hi = std::max(hi, q.z());
    }
    const float slab = 1.f / std::max(kSlabDepth, (hi - lo) / 65535.f);
    std::vector<std::uint64_t> key(count);
    for (std::size_t s = 0; s < count; ++s) {
      const auto far = static_cast<std::uint64_t>(std::max(0.f, (hi - depth[s]) * slab));
      const auto tile = [](float v) { return static_cast<std::uint32_t>(std::clamp(v / kTilePixels, 0.f, 65535.f)); };
      key[s] = (far << 32) | morton2(tile(screen[s].x()), tile(screen[s].y()));
    }
    std::vector<std::size_t> order(count);
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::sort(order.begin(), order.end(),
              [&](std::size_t a, std::size_t b) { return key[a] != key[b] ? key[a] < key[b] : a < b; });
    return order;
  }

  // Kajiya-Kay per point: diffuse from sin(T, L); two highlight lobes cos^p(theta_h - shift) where
  // sin(theta_h) = T.H, the white primary shifted towards the root and the coloured secondary towards
  // the tip, as the tilted cuticle scales of real fibres do.
  void shade_strand(std::size_t s, std::vector<LineVertex>& out) const {
    const StrandView pts = hair_.strand(s);
    const Eigen::Index n = pts.rows();
    const StrandLook look = strand_look(opt_.seed, s, base_);
    out.resize(static_cast<std::size_t>(n));
    const float last = static_cast<float>(n - 1), tip_start = kTipStart * last;
    for (Eigen::Index k = 0; k < n; ++k) {
      const Eigen::Vector3f p = pts.row(k).transpose();
      Eigen::Vector3f t = (pts.row(std::min(k + 1, n - 1)) - pts.row(std::max<Eigen::Index>(k - 1, 0))).transpose();
      const float len = t.norm();
      t = len > 0.f ? Eigen::Vector3f(t / len) : Eigen::Vector3f(cam_.up);
      const float tl = t.dot(light_.to_light);
      const float diffuse = std::sqrt(std::max(0.f, 1.f - tl * tl)) * volume_diffuse(p);
      const float th = t.dot(light_.half);
      const float ch = std::sqrt(std::max(0.f, 1.f - th * th));
      const float spec1 = pow_2k(std::max(0.f, ch * look.cos1 + th * look.sin1), kPrimarySquarings);
      const float spec2 = pow_2k(std::max(0.f, ch * look.cos2 + th * look.sin2), kSecondarySquarings);
      const Eigen::Vector3f q = cam_.project(p);
      const float lit = light_visibility(p);
      const float open = falloff(kViewFalloff * view_map_.depth_below(q.x(), q.y(), q.z()));
      const Eigen::Vector3f highlight =
          Eigen::Vector3f::Constant(kPrimaryGain * spec1) + kSecondaryGain * spec2 * look.tint;
      const Eigen::Vector3f c = (look.base * (kAmbient * open + lit * diffuse) + lit * look.gain * highlight) *
                                (kOccludedFloor + (1.f - kOccludedFloor) * open);
      const float kf = static_cast<float>(k);
      const float fade = kf <= tip_start ? 0.f : (kf - tip_start) / (last - tip_start);
      out[static_cast<std::size_t>(k)] = {q.x(), q.y(), q.z(), c.x(), c.y(), c.z(),
                                          opt_.hair_opacity * (1.f - (1.f - kTipOpacity) * fade)};
    }
  }

  const Strands& hair_;
  const Camera& cam_;
  const Lighting& light_;
  const RenderOptions& opt_;
  Eigen::Vector3f base_;
  LayerMap view_map_, light_map_;
  Eigen::Vector3f volume_centre_{0.f, 0.f, 0.f}, volume_scale_{1.f, 1.f, 1.f};
};

}  // namespace

RenderOptions preview_render_options(int size) {
  RenderOptions o;
  o.width = o.height = size;
  o.max_strands = static_cast<std::size_t>(size) * static_cast<std::size_t>(size) / 10;
  return o;
}

Image render_hair(const Strands& all_hair, const TriMesh* head, const RenderOptions& options) {
  check_options(options);
  Strands subset;
  const bool thin = options.max_strands > 0 && all_hair.num_strands() > options.max_strands;
  if (thin) subset = evenly_spaced_subset(all_hair, options.max_strands);
  const Strands& hair = thin ? subset : all_hair;
  Eigen::AlignedBox3f box =
      options.frame_box ? *options.frame_box : scene_bounds(hair, options.draw_head ? head : nullptr);
  if (box.isEmpty()) box = default_box();
  const Camera cam = frame_camera(options.view, box, options.width, options.height, options.margin);
  const Lighting light = make_lighting(cam);
  FrameBuffer fb(options.width, options.height, srgb_to_linear(Eigen::Vector3f::Constant(0.93f)),
                 srgb_to_linear(Eigen::Vector3f::Constant(0.80f)));
  const HairRenderer hair_renderer(hair, cam, light, options);
  MeshOutline outline;
  if (options.draw_head && head) {
    const SkinShading skin{srgb_to_linear(options.skin_color), light.to_light, 0.35f};
    outline = raster_mesh(fb, *head, cam, skin,
                          [&](const Eigen::Vector3f& p) { return hair_renderer.light_visibility(p); });
  }
  hair_renderer.draw(fb);
  composite_outline(fb, outline, kDepthBias);
  return fb.to_srgb8();
}

}  // namespace haar
