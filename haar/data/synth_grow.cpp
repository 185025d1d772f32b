#include "haar/data/synth_grow.h"

#include <algorithm>
#include <cmath>

#include "haar/geometry/mesh_query.h"

namespace haar {
namespace {

void guard_face(const FaceGuard& g, Eigen::Vector3f& p, Eigen::Vector3f& dir) {
  if (p.z() < g.z_min || p.y() < g.y_min || p.y() > g.y_max || std::abs(p.x()) >= g.half_width) return;
  const float side = p.x() >= 0.f ? 1.f : -1.f;
  p.x() = side * g.half_width;
  if (dir.x() * side < 0.f) dir.x() = 0.f;
  dir.normalize();
}

}  // namespace

void grow_strand(const HeadSdf& sdf, const Eigen::Vector3f& root, Eigen::Vector3f dir, const GrowParams& o, float* out) {
  Eigen::Vector3f p = root;
  const float inv_last = o.points > 1 ? 1.f / static_cast<float>(o.points - 1) : 0.f;
  std::copy(p.data(), p.data() + 3, out);
  for (int k = 1; k < o.points; ++k) {
    // Where the strand lies on the head only the downhill part of the pull acts, and friction holds back
    // most of it, so hair combed over the crown stays there instead of sliding down the face.
    const float t = static_cast<float>(k) * inv_last;
    Eigen::Vector3f pull = o.pull;
    Eigen::Vector3f steer = Eigen::Vector3f::Zero();
    if (sdf(p) < o.clearance + o.hug) {
      const Eigen::Vector3f g0 = sdf.gradient(p).normalized();
      if (g0.allFinite()) {
        pull = o.friction * (pull - pull.dot(g0) * g0);
        const float hold = 1.f - static_cast<float>(k) * o.step / o.comb_length;
        if (o.comb_rate > 0.f && hold > 0.f && p.y() > o.comb_min_y)
          steer = o.comb_rate * hold * (o.comb - o.comb.dot(g0) * g0);
      }
    }
    dir = (dir + o.step * (bending_rate(t, o) * pull + steer)).normalized();
    p += dir * o.step;
    // Collision: push the point out to the clearance along the SDF gradient; near the head the strand
    // lies along it, losing most of its motion away from or into the surface.
    const float d = sdf(p);
    if (d < o.clearance + o.hug) {
      const Eigen::Vector3f g = sdf.gradient(p).normalized();
      if (g.allFinite()) {
        if (d < o.clearance) p += (o.clearance - d) * g;
        const float along = dir.dot(g);
        dir = (dir - (along < 0.f || d < o.clearance ? along : 0.5f * along) * g).normalized();
      }
    }
    if (o.face) guard_face(*o.face, p, dir);
    std::copy(p.data(), p.data() + 3, out + 3 * k);
  }
}

}  // namespace haar
