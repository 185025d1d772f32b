#include "haar/data/synth_clump.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <unordered_map>

namespace haar {

float clump_weight(float t, const ClumpParams& p) {
  t = std::clamp(t, 0.f, 1.f);
  const float rise = 1.f - (1.f - t) * (1.f - t);  // no pull at the root, full pull well before the tip
  const float t2 = t * t;
  return p.factor * rise * (1.f - p.tip_spread * t2 * t2);
}

void clump_strand(float* s, const float* c, int n, const ClumpParams& p) {
  const float inv = n > 1 ? 1.f / static_cast<float>(n - 1) : 0.f;
  for (int k = 1; k < n; ++k) {
    const float w = clump_weight(static_cast<float>(k) * inv, p);
    for (int d = 0; d < 3; ++d) s[3 * k + d] += w * (c[3 * k + d] - s[3 * k + d]);
  }
}

std::vector<int> assign_clumps(const std::vector<Eigen::Vector3f>& roots, const std::vector<int>& groups,
                               const std::vector<int>& centres) {
  std::vector<int> out(roots.size(), -1);
  if (centres.empty()) return out;
  // Bucket centres on a grid whose cells hold a few centres each; search the block of cells around a
  // root, doubling its radius until something of the right group is found.
  Eigen::Vector3f lo = roots[static_cast<std::size_t>(centres[0])], hi = lo;
  for (int c : centres) lo = lo.cwiseMin(roots[static_cast<std::size_t>(c)]), hi = hi.cwiseMax(roots[static_cast<std::size_t>(c)]);
  const float extent = std::max((hi - lo).maxCoeff(), 1e-3f);
  const float cell = extent / std::max(1.f, std::cbrt(static_cast<float>(centres.size()) / 2.f));
  const auto key = [&](int x, int y, int z) { return (static_cast<long long>(x) * 4096 + y) * 4096 + z; };
  const auto coord = [&](const Eigen::Vector3f& p) {
    return Eigen::Vector3i(static_cast<int>(std::floor((p.x() - lo.x()) / cell)), static_cast<int>(std::floor((p.y() - lo.y()) / cell)),
                           static_cast<int>(std::floor((p.z() - lo.z()) / cell)));
  };
  std::unordered_map<long long, std::vector<int>> grid;
  for (std::size_t j = 0; j < centres.size(); ++j) {
    const Eigen::Vector3i c = coord(roots[static_cast<std::size_t>(centres[j])]);
    grid[key(c.x(), c.y(), c.z())].push_back(static_cast<int>(j));
  }
  const int max_ring = static_cast<int>(std::ceil(extent / cell)) + 1;
  for (std::size_t i = 0; i < roots.size(); ++i) {
    const Eigen::Vector3i c = coord(roots[i]);
    float best = std::numeric_limits<float>::infinity();
    for (int ring = 1;; ring = std::min(2 * ring, max_ring)) {
      for (int x = c.x() - ring; x <= c.x() + ring; ++x)
        for (int y = c.y() - ring; y <= c.y() + ring; ++y)
          for (int z = c.z() - ring; z <= c.z() + ring; ++z) {
            const auto it = grid.find(key(x, y, z));
            if (it == grid.end()) continue;
            for (int j : it->second) {
              const int ci = centres[static_cast<std::size_t>(j)];
              if (groups[static_cast<std::size_t>(ci)] != groups[i]) continue;
              const float d = (roots[static_cast<std::size_t>(ci)] - roots[i]).squaredNorm();
              if (d < best || (d == best && j < out[i])) best = d, out[i] = j;
            }
          }
      if (out[i] >= 0 || ring >= max_ring) break;
    }
  }
  return out;
}

}  // namespace haar
