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
    const bool fringe = root.uv.x() < -0.6f;
    float length = o.length * (1.f + o.length_jitter * N(r));
    if (fringe) length = std::min(length, o.bangs_length * (1.f + 0.2f * N(r)));
    length = std::max(length, 0.01f);
    const float step = length / static_cast<float>(o.points - 1);

    // Comb direction: away from the parting across the head, and backwards/downwards.
    const float side = root.uv.y() >= o.parting_v ? 1.f : -1.f;
    Eigen::Vector3f across = Eigen::Vector3f(root.p.x(), 0, 0).normalized();
    if (!std::isfinite(across.x())) across = Eigen::Vector3f(side, 0, 0);
    if (std::abs(root.uv.y() - o.parting_v) < 0.5f) across = Eigen::Vector3f(side, 0, 0);
    Eigen::Vector3f comb = (across * 0.8f + Eigen::Vector3f(0, -1, 0) + Eigen::Vector3f(0, 0, fringe ? 0.6f : -0.3f));
    Eigen::Vector3f dir = (0.6f * root.n + 0.4f * (comb - comb.dot(root.n) * root.n).normalized()).normalized();
    const float phase = 6.2831853f * std::uniform_real_distribution<float>(0, 1)(r);
    const Eigen::Vector3f wobble(0.05f * N(r), 0.f, 0.05f * N(r));

    float* dst = out.data() + static_cast<std::size_t>(s) * static_cast<std::size_t>(o.points) * 3;
    Eigen::Vector3f p = root.p, base = root.p;
    for (int k = 0; k < o.points; ++k) {
      if (k > 0) {
        // Gravity pulls the direction down more strongly the further from the root (stiff near the scalp).
        const float t = static_cast<float>(k) / static_cast<float>(o.points - 1);
        dir = (dir + (0.15f + 0.5f * t) * (Eigen::Vector3f(0, -1, 0) + wobble)).normalized();
        base += dir * step;
        // Collision: push the point out to the clearance along the SDF gradient and slide the direction.
        const float d = sdf(base);
        if (d < o.clearance) {
          const Eigen::Vector3f g = sdf.gradient(base).normalized();
          if (g.allFinite()) {
            base += (o.clearance - d) * g;
            dir = (dir - std::min(0.f, dir.dot(g)) * g).normalized();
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
