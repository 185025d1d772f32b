#include "haar/data/sample_groom.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <random>

#include "haar/core/error.h"
#include "haar/core/rng.h"
#include "haar/geometry/head.h"
#include "haar/geometry/mesh_query.h"

namespace haar {
namespace {

constexpr float kHugDistance = 0.008f;  // within this of the clearance shell a strand lies along the head (m)
constexpr float kFriction = 0.35f;      // share of the downhill pull not held back by the scalp

struct Root {
  Eigen::Vector3f p, n;
  Eigen::Vector2f uv;
};

// Area-uniform points on the scalp with interpolated UVs (w0 = 1−√a, w1 = √a(1−b), w2 = √a·b).
std::vector<Root> sample_roots(const TriMesh& scalp, int count, Rng& rng) {
  const Eigen::Index F = scalp.num_faces();
  std::vector<double> cdf(static_cast<std::size_t>(F));
  double acc = 0;
  for (Eigen::Index f = 0; f < F; ++f) {
    const Eigen::Vector3f a = scalp.V.row(scalp.F(f, 0)), b = scalp.V.row(scalp.F(f, 1)), c = scalp.V.row(scalp.F(f, 2));
    acc += 0.5 * static_cast<double>((b - a).cross(c - a).norm());
    cdf[static_cast<std::size_t>(f)] = acc;
  }
  if (!(acc > 0)) throw ShapeError("sample_groom: the scalp has zero area");
  std::uniform_real_distribution<double> U(0.0, 1.0);
  std::vector<Root> roots(static_cast<std::size_t>(count));
  for (auto& r : roots) {
    const auto it = std::lower_bound(cdf.begin(), cdf.end(), U(rng) * acc);
    const Eigen::Index f = std::min<Eigen::Index>(it - cdf.begin(), F - 1);
    const float sa = static_cast<float>(std::sqrt(U(rng))), sb = static_cast<float>(U(rng));
    const float w0 = 1 - sa, w1 = sa * (1 - sb), w2 = sa * sb;
    const int i0 = scalp.F(f, 0), i1 = scalp.F(f, 1), i2 = scalp.F(f, 2);
    const Eigen::Vector3f a = scalp.V.row(i0), b = scalp.V.row(i1), c = scalp.V.row(i2);
    r.p = w0 * a + w1 * b + w2 * c;
    r.n = (b - a).cross(c - a).normalized();
    r.uv = w0 * scalp.UV.row(i0).transpose() + w1 * scalp.UV.row(i1).transpose() + w2 * scalp.UV.row(i2).transpose();
  }
  return roots;
}

}  // namespace

Strands sample_groom(const Head& head, const HeadSdf& sdf, const SampleGroomOptions& o) {
  if (o.strands <= 0 || o.points < 2) throw ShapeError("sample_groom: need strands > 0 and points >= 2");
  if (!head.scalp.has_uv()) throw ShapeError("sample_groom: the head's scalp has no UVs");
  Rng rng = make_rng(o.seed, "sample_groom/roots");
  const std::vector<Root> roots = sample_roots(head.scalp, o.strands, rng);

  const Eigen::Vector3f up(0, 1, 0);
  std::vector<float> out(static_cast<std::size_t>(o.strands) * static_cast<std::size_t>(o.points) * 3);
  std::normal_distribution<float> N(0.f, 1.f);
  for (int s = 0; s < o.strands; ++s) {
    Rng r = make_rng(o.seed, "sample_groom/strand", static_cast<std::uint64_t>(s));
    const Root& root = roots[static_cast<std::size_t>(s)];
    // u ≈ −1 is the front hairline: those roots form the fringe and stop above the eyes.
    const bool fringe = root.uv.x() < -0.8f;
    float length = o.length * (1.f + o.length_jitter * N(r));
    if (fringe) length = std::min(length, o.bangs_length * (1.f + 0.2f * N(r)));
    length = std::max(length, 0.01f);
    const float step = length / static_cast<float>(o.points - 1);

    // Comb direction: away from the parting across the head, and backwards/downwards.
    const float side = root.uv.y() >= o.parting_v ? 1.f : -1.f;
    Eigen::Vector3f across = Eigen::Vector3f(root.p.x(), 0, 0).normalized();
    if (!std::isfinite(across.x())) across = Eigen::Vector3f(side, 0, 0);
    if (std::abs(root.uv.y() - o.parting_v) < 0.5f) across = Eigen::Vector3f(side, 0, 0);
    // Fringe strands fall forward; the rest are combed back and to the side so they clear the face.
    // Near the hairline "back" points into the skull, so the front is swept sideways and up over it.
    const float front = std::clamp((-0.1f - root.uv.x()) / 0.5f, 0.f, 1.f);
    const Eigen::Vector3f comb = fringe ? Eigen::Vector3f(0.3f * across.x(), -0.6f, 1.f)
                                        : Eigen::Vector3f(across.x() * (1.f + front), 0.6f * front - 0.4f, -0.9f);
    const Eigen::Vector3f tangent = (comb - comb.dot(root.n) * root.n).normalized();
    Eigen::Vector3f dir = (0.25f * root.n + tangent).normalized();
    const float phase = 6.2831853f * std::uniform_real_distribution<float>(0, 1)(r);
    const Eigen::Vector3f wobble(0.05f * N(r), 0.f, 0.05f * N(r));

    float* dst = out.data() + static_cast<std::size_t>(s) * static_cast<std::size_t>(o.points) * 3;
    Eigen::Vector3f p = root.p, base = root.p;
    for (int k = 0; k < o.points; ++k) {
      if (k > 0) {
        // Gravity bends the strand over centimetres of arc, more strongly further from the (stiff) root;
        // the rate is per metre so the drape does not depend on the point count. Where the strand lies
        // on the head only the downhill part of gravity acts, and friction holds back most of it, so
        // hair combed over the crown stays there instead of sliding down the face.
        const float t = static_cast<float>(k) / static_cast<float>(o.points - 1);
        const float d0 = sdf(base);
        const Eigen::Vector3f g0 = d0 < o.clearance + kHugDistance ? Eigen::Vector3f(sdf.gradient(base).normalized())
                                                                   : Eigen::Vector3f::Zero();
        Eigen::Vector3f pull = Eigen::Vector3f(0, -1, 0) + wobble;
        if (g0.allFinite() && !g0.isZero()) pull = kFriction * (pull - pull.dot(g0) * g0);
        dir = (dir + step * (12.f + 40.f * t) * pull).normalized();
        base += dir * step;
        // Collision: push the point out to the clearance along the SDF gradient; near the scalp the
        // strand lies along it, losing most of its motion away from or into the surface.
        const float d = sdf(base);
        if (d < o.clearance + kHugDistance) {
          const Eigen::Vector3f g = sdf.gradient(base).normalized();
          if (g.allFinite()) {
            if (d < o.clearance) base += (o.clearance - d) * g;
            const float along = dir.dot(g);
            dir = (dir - (along < 0.f || d < o.clearance ? along : 0.5f * along) * g).normalized();
          }
        }
        // Waves perpendicular to the growth direction, ramped in over the first centimetres.
        const float arc = step * static_cast<float>(k);
        const Eigen::Vector3f perp = dir.cross(up).normalized();
        const float ramp = std::min(1.f, arc / 0.03f);
        p = base + (perp.allFinite() ? perp : Eigen::Vector3f(1, 0, 0)) * (o.wave_amplitude * ramp *
                                                                           std::sin(6.2831853f * arc / o.wave_period + phase));
      }
      dst[3 * k] = p.x();
      dst[3 * k + 1] = p.y();
      dst[3 * k + 2] = p.z();
    }
  }
  return Strands::from_uniform(std::move(out), static_cast<std::size_t>(o.points));
}

}  // namespace haar
