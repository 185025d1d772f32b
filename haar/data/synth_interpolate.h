#pragma once
// Interpolation of guides into dense strands: each strand follows a blend of the root-relative shapes
// of its nearest guides of the same group (inverse-square-distance weights), so strands between guides
// take in-between shapes and a parting is never blended across.
#include <Eigen/Core>

#include <array>
#include <vector>

namespace haar {

struct GuideSet {
  int points = 0;                       // every guide has this many points
  std::vector<float> xyz;               // guide after guide, root first
  std::vector<Eigen::Vector3f> roots;
  std::vector<int> groups;
  std::size_t size() const { return roots.size(); }
  const float* guide(std::size_t i) const { return xyz.data() + i * static_cast<std::size_t>(points) * 3; }
};

constexpr int kMaxNeighbours = 4;

struct GuideBlend {
  std::array<int, kMaxNeighbours> index{};
  std::array<float, kMaxNeighbours> weight{};  // sum to 1
  int count = 0;
};

// The k (≤ kMaxNeighbours) nearest guides of `group` (any group when negative) to `root`; count = 0
// when the group has none.
GuideBlend nearest_guides(const GuideSet& guides, const Eigen::Vector3f& root, int group, int k);

// out (guides.points × 3) = root + Σ w_i (guide_i − guide_i's root).
void interpolate_strand(const GuideSet& guides, const GuideBlend& blend, const Eigen::Vector3f& root, float* out);

}  // namespace haar
