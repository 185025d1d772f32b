#include "haar/data/synth_shrinkwrap.h"

#include "haar/geometry/mesh_query.h"

namespace haar {

std::size_t shrinkwrap(float* xyz, std::size_t n, const HeadSdf& sdf, float clearance, const Eigen::AlignedBox3f& region) {
  std::size_t moved = 0;
  for (std::size_t i = 0; i < n; ++i) {
    Eigen::Map<Eigen::Vector3f> p(xyz + 3 * i);
    if (!region.contains(p)) continue;
    // Two passes: one step along the gradient leaves points deep inside a concave spot short.
    for (int pass = 0; pass < 2; ++pass) {
      const float d = sdf(p);
      if (d >= clearance) break;
      const Eigen::Vector3f g = sdf.gradient(p);
      const float len = g.norm();
      if (!(len > 1e-6f)) break;
      p += ((clearance - d) / len) * g;
      moved += pass == 0;
    }
  }
  return moved;
}

}  // namespace haar
