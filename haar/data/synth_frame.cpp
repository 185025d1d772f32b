#include "haar/data/synth_frame.h"

#include <Eigen/Geometry>

#include <algorithm>

namespace haar {
namespace {

Eigen::Vector3f point(const float* xyz, int k) { return {xyz[3 * k], xyz[3 * k + 1], xyz[3 * k + 2]}; }

Eigen::Vector3f perpendicular(const Eigen::Vector3f& t, const Eigen::Vector3f& ref) {
  Eigen::Vector3f n = ref - ref.dot(t) * t;
  if (n.squaredNorm() < 1e-8f) n = Eigen::Vector3f::UnitX() - t.x() * t;
  if (n.squaredNorm() < 1e-8f) n = Eigen::Vector3f::UnitZ() - t.z() * t;
  return n.normalized();
}

}  // namespace

void strand_frames(const float* xyz, int n, std::vector<StrandFrame>& frames) {
  frames.resize(static_cast<std::size_t>(std::max(n, 0)));
  Eigen::Vector3f prev_n(0, 0, 1);
  Eigen::Vector3f prev_t(0, -1, 0);
  for (int k = 0; k < n; ++k) {
    Eigen::Vector3f t = point(xyz, std::min(k + 1, n - 1)) - point(xyz, std::max(k - 1, 0));
    t = t.squaredNorm() > 1e-14f ? Eigen::Vector3f(t.normalized()) : prev_t;
    // Transport: remove from the previous normal its component along the new tangent.
    const Eigen::Vector3f nk = perpendicular(t, k == 0 ? Eigen::Vector3f(0, 0, 1) : prev_n);
    auto& f = frames[static_cast<std::size_t>(k)];
    f.t = t;
    f.n = nk;
    f.b = t.cross(nk);
    prev_n = nk;
    prev_t = t;
  }
}

}  // namespace haar
