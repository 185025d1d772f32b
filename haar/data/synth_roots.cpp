#include "haar/data/synth_roots.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>

#include "haar/core/error.h"

namespace haar {

RootSampler::RootSampler(const TriMesh& scalp) : scalp_(&scalp) {
  const Eigen::Index F = scalp.num_faces();
  cdf_.resize(static_cast<std::size_t>(F));
  double acc = 0;
  for (Eigen::Index f = 0; f < F; ++f) {
    const Eigen::Vector3f a = scalp.V.row(scalp.F(f, 0)), b = scalp.V.row(scalp.F(f, 1)), c = scalp.V.row(scalp.F(f, 2));
    acc += 0.5 * static_cast<double>((b - a).cross(c - a).norm());
    cdf_[static_cast<std::size_t>(f)] = acc;
  }
  if (!(acc > 0)) throw ShapeError("root sampling: the scalp has zero area");
}

// Barycentric weights w0 = 1−√a, w1 = √a(1−b), w2 = √a·b are area-uniform over the triangle.
ScalpRoot RootSampler::sample(Rng& rng) const {
  const TriMesh& scalp = *scalp_;
  std::uniform_real_distribution<double> U(0.0, 1.0);
  const auto it = std::lower_bound(cdf_.begin(), cdf_.end(), U(rng) * cdf_.back());
  const Eigen::Index f = std::min<Eigen::Index>(it - cdf_.begin(), static_cast<Eigen::Index>(cdf_.size()) - 1);
  const float sa = static_cast<float>(std::sqrt(U(rng))), sb = static_cast<float>(U(rng));
  const float w0 = 1 - sa, w1 = sa * (1 - sb), w2 = sa * sb;
  const int i0 = scalp.F(f, 0), i1 = scalp.F(f, 1), i2 = scalp.F(f, 2);
  const Eigen::Vector3f a = scalp.V.row(i0), b = scalp.V.row(i1), c = scalp.V.row(i2);
  ScalpRoot r;
  r.p = w0 * a + w1 * b + w2 * c;
  r.n = (b - a).cross(c - a).normalized();
  r.uv = w0 * scalp.UV.row(i0).transpose() + w1 * scalp.UV.row(i1).transpose() + w2 * scalp.UV.row(i2).transpose();
  return r;
}

std::vector<ScalpRoot> RootSampler::sample(int count, Rng& rng) const {
  std::vector<ScalpRoot> roots(static_cast<std::size_t>(std::max(count, 0)));
  for (auto& r : roots) r = sample(rng);
  return roots;
}

}  // namespace haar
