#include "haar/data/synth_interpolate.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace haar {

GuideBlend nearest_guides(const GuideSet& guides, const Eigen::Vector3f& root, int group, int k) {
  k = std::clamp(k, 1, kMaxNeighbours);
  std::array<float, kMaxNeighbours> best;
  best.fill(std::numeric_limits<float>::infinity());
  GuideBlend b;
  for (std::size_t i = 0; i < guides.size(); ++i) {
    if (group >= 0 && guides.groups[i] != group) continue;
    const float d = (guides.roots[i] - root).squaredNorm();
    if (d >= best[static_cast<std::size_t>(k - 1)]) continue;
    int j = k - 1;  // insertion into the sorted best list
    for (; j > 0 && best[static_cast<std::size_t>(j - 1)] > d; --j) {
      best[static_cast<std::size_t>(j)] = best[static_cast<std::size_t>(j - 1)];
      b.index[static_cast<std::size_t>(j)] = b.index[static_cast<std::size_t>(j - 1)];
    }
    best[static_cast<std::size_t>(j)] = d;
    b.index[static_cast<std::size_t>(j)] = static_cast<int>(i);
  }
  float total = 0;
  for (int j = 0; j < k && std::isfinite(best[static_cast<std::size_t>(j)]); ++j, ++b.count) {
    b.weight[static_cast<std::size_t>(j)] = 1.f / (best[static_cast<std::size_t>(j)] + 1e-6f);  // 1 mm softening
    total += b.weight[static_cast<std::size_t>(j)];
  }
  for (int j = 0; j < b.count; ++j) b.weight[static_cast<std::size_t>(j)] /= total;
  return b;
}

void interpolate_strand(const GuideSet& guides, const GuideBlend& blend, const Eigen::Vector3f& root, float* out) {
  const int P = guides.points;
  for (int k = 0; k < P; ++k) out[3 * k] = root.x(), out[3 * k + 1] = root.y(), out[3 * k + 2] = root.z();
  for (int j = 0; j < blend.count; ++j) {
    const float* g = guides.guide(static_cast<std::size_t>(blend.index[static_cast<std::size_t>(j)]));
    const float w = blend.weight[static_cast<std::size_t>(j)];
    for (int k = 0; k < P; ++k)
      for (int c = 0; c < 3; ++c) out[3 * k + c] += w * (g[3 * k + c] - g[c]);
  }
}

}  // namespace haar
