#include "haar/render/uv_sphere.h"

#include <cmath>
#include <string>

#include "haar/core/error.h"

namespace haar {

TriMesh uv_sphere(const Eigen::Vector3f& centre, float radius, int rings, int segments) {
  if (rings < 2 || segments < 3)
    throw ShapeError("uv_sphere: need rings >= 2 and segments >= 3, got " + std::to_string(rings) + " and " +
                     std::to_string(segments));
  constexpr float kPi = 3.14159265358979f;
  TriMesh m;
  // Poles are single vertices; rings - 1 latitude circles lie between them.
  m.V.resize(2 + (rings - 1) * segments, 3);
  m.V.row(0) = (centre + Eigen::Vector3f(0, radius, 0)).transpose();
  for (int r = 1; r < rings; ++r) {
    const float theta = kPi * static_cast<float>(r) / rings;
    for (int s = 0; s < segments; ++s) {
      const float phi = 2.f * kPi * static_cast<float>(s) / segments;
      m.V.row(1 + (r - 1) * segments + s) =
          (centre + radius * Eigen::Vector3f(std::sin(theta) * std::sin(phi), std::cos(theta),
                                             std::sin(theta) * std::cos(phi)))
              .transpose();
    }
  }
  const int south = 1 + (rings - 1) * segments;
  m.V.row(south) = (centre - Eigen::Vector3f(0, radius, 0)).transpose();
  m.F.resize(2 * segments * (rings - 1), 3);
  int f = 0;
  const auto at = [&](int r, int s) { return 1 + (r - 1) * segments + (s % segments); };
  for (int s = 0; s < segments; ++s) {
    m.F.row(f++) << 0, at(1, s), at(1, s + 1);
    m.F.row(f++) << south, at(rings - 1, s + 1), at(rings - 1, s);
  }
  for (int r = 1; r + 1 < rings; ++r)
    for (int s = 0; s < segments; ++s) {
      m.F.row(f++) << at(r, s), at(r + 1, s), at(r + 1, s + 1);
      m.F.row(f++) << at(r, s), at(r + 1, s + 1), at(r, s + 1);
    }
  return m;
}

}  // namespace haar
