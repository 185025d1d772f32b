#pragma once
// Root placement: area-uniform points on the scalp with their normal and interpolated UV. The face CDF
// is built once per head so that drawing a root costs a binary search.
#include <Eigen/Core>

#include <vector>

#include "haar/core/rng.h"
#include "haar/geometry/mesh.h"

namespace haar {

struct ScalpRoot {
  Eigen::Vector3f p, n;  // position and outward face normal
  Eigen::Vector2f uv;    // scalp UV (u toward the nape, v across)
};

class RootSampler {
 public:
  explicit RootSampler(const TriMesh& scalp);  // throws ShapeError for a scalp of zero area
  // Three uniform draws per root (face, then the two barycentric draws), in that order.
  ScalpRoot sample(Rng& rng) const;
  std::vector<ScalpRoot> sample(int count, Rng& rng) const;

 private:
  const TriMesh* scalp_;
  std::vector<double> cdf_;
};

}  // namespace haar
