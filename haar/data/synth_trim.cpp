#include "haar/data/synth_trim.h"

#include <algorithm>
#include <cmath>

namespace haar {
namespace {

// Signed "how far inside the kept region": positive while the point is kept.
float keep_margin(const Eigen::Vector3f& p, const Cut& c) {
  const float line = c.plane_y + c.slope_x * p.x() + c.slope_abs_x * std::abs(p.x());
  const float plane = p.y() - line;
  const float ellipsoid = std::isfinite(c.radius) ? c.radius - (p - c.centre).cwiseProduct(c.scale).norm()
                                                  : std::numeric_limits<float>::infinity();
  return std::min(plane, ellipsoid);
}

}  // namespace

float cut_length(const float* xyz, int n, const Cut& c) {
  float arc = 0.f;
  Eigen::Vector3f a(xyz[0], xyz[1], xyz[2]);
  float ma = keep_margin(a, c);
  for (int k = 1; k < n; ++k) {
    const Eigen::Vector3f b(xyz[3 * k], xyz[3 * k + 1], xyz[3 * k + 2]);
    const float seg = (b - a).norm(), mb = keep_margin(b, c);
    if (arc + seg >= c.max_length) return std::max(c.max_length, 0.f);
    // A crossing counts only past the minimum length, so roots below the cutting line keep some hair.
    if (mb < 0.f && arc + seg > c.min_length) {
      const float f = ma > 0.f ? ma / (ma - mb) : 0.f;
      return std::max(arc + f * seg, c.min_length);
    }
    arc += seg;
    a = b;
    ma = mb;
  }
  return arc;
}

void resample_prefix(const float* xyz, int n, float length, int m, float* out) {
  int k = 0;
  float arc = 0.f, seg = n > 1 ? Eigen::Vector3f(xyz[3] - xyz[0], xyz[4] - xyz[1], xyz[5] - xyz[2]).norm() : 0.f;
  for (int j = 0; j < m; ++j) {
    const float target = length * static_cast<float>(j) / static_cast<float>(m - 1);
    while (k < n - 2 && arc + seg < target) {
      arc += seg;
      ++k;
      const float* p = xyz + 3 * k;
      seg = Eigen::Vector3f(p[3] - p[0], p[4] - p[1], p[5] - p[2]).norm();
    }
    const float f = seg > 0.f ? std::clamp((target - arc) / seg, 0.f, 1.f) : 0.f;
    const float* p = xyz + 3 * std::min(k, n - 1);
    const float* q = xyz + 3 * std::min(k + 1, n - 1);
    for (int c = 0; c < 3; ++c) out[3 * j + c] = p[c] + f * (q[c] - p[c]);
  }
}

}  // namespace haar
