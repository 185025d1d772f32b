#pragma once
// Anti-aliased, depth-tested line segments: the inner loop of the hair pass.
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <utility>

#include "haar/render/framebuffer.h"

namespace haar {
namespace line_detail {

// ceil(v) clamped to [0, hi] without the libm call; clamping first keeps the cast defined and makes
// truncation equal floor.
inline int ceil_clamped(float v, int hi) {
  if (!(v > 0.f)) return 0;
  if (v >= static_cast<float>(hi)) return hi;
  const int t = static_cast<int>(v);
  return std::min(hi, t + (static_cast<float>(t) < v));
}

}  // namespace line_detail

// A segment end in image space (pixels, depth in metres) with a linear colour and opacity.
struct LineVertex {
  float x, y, z;
  float r, g, b, a;
};

// Draws p-q with a cross-section `half_width` px either side of its centre line. The segment is walked
// one pixel at a time along its major axis; in each column (or row) a pixel's coverage is the overlap of
// the pixel with the cross-section, which is exact for a straight line and needs no per-pixel distance.
// Columns whose centre lies in [p, q) belong to the segment, so consecutive segments of a strand do not
// paint their shared end twice. A fragment passes if it is no more than `depth_bias` behind the buffer
// and records its depth once it covers more than half the pixel, so faint edges do not hide what lies
// behind them.
inline void draw_segment(FrameBuffer& fb, LineVertex p, LineVertex q, float half_width, float depth_bias) {
  if (!std::isfinite(p.x + p.y + p.z + q.x + q.y + q.z)) return;
  const bool x_major = std::abs(q.x - p.x) >= std::abs(q.y - p.y);
  float a0 = x_major ? p.x : p.y, a1 = x_major ? q.x : q.y;
  if (a1 < a0) {
    std::swap(p, q);
    std::swap(a0, a1);
  }
  const float length = a1 - a0;
  if (!(length >= 1e-6f)) return;
  const int major_size = x_major ? fb.width : fb.height, minor_size = x_major ? fb.height : fb.width;
  const int start = line_detail::ceil_clamped(a0 - 0.5f, major_size);
  const int end = line_detail::ceil_clamped(a1 - 0.5f, major_size);
  if (start >= end) return;

  const float inv = 1.f / length;
  const float b0 = x_major ? p.y : p.x, b1 = x_major ? q.y : q.x;
  const float slope = (b1 - b0) * inv;
  const float span = half_width * std::sqrt(1.f + slope * slope);
  const float t0 = (static_cast<float>(start) + 0.5f - a0) * inv;
  float centre = b0 + slope * (static_cast<float>(start) + 0.5f - a0);
  float z = p.z + t0 * (q.z - p.z), r = p.r + t0 * (q.r - p.r), g = p.g + t0 * (q.g - p.g),
        b = p.b + t0 * (q.b - p.b), a = p.a + t0 * (q.a - p.a);
  const float dz = (q.z - p.z) * inv, dr = (q.r - p.r) * inv, dg = (q.g - p.g) * inv, db = (q.b - p.b) * inv,
              da = (q.a - p.a) * inv;
  const std::size_t major_stride = x_major ? 1 : static_cast<std::size_t>(fb.width);
  const std::size_t minor_stride = x_major ? static_cast<std::size_t>(fb.width) : 1;
  const float minor_limit = static_cast<float>(minor_size);
  float* const depth = fb.depth.data();
  float* const rgb = fb.rgb.data();

  for (int i = start; i < end; ++i) {
    const float lo = centre - span, hi = centre + span;
    // Truncation is floor() here because both bounds are clamped to be non-negative first.
    const int j0 = static_cast<int>(std::clamp(lo, 0.f, minor_limit));
    const int j1 = std::min(minor_size - 1, static_cast<int>(std::clamp(hi, 0.f, minor_limit)));
    for (int j = j0; j <= j1; ++j) {
      const float cover = std::min(hi, static_cast<float>(j + 1)) - std::max(lo, static_cast<float>(j));
      if (cover <= 0.f) continue;
      const std::size_t idx = static_cast<std::size_t>(i) * major_stride + static_cast<std::size_t>(j) * minor_stride;
      if (z > depth[idx] + depth_bias) continue;
      const float alpha = cover * a;
      float* px = rgb + 3 * idx;
      px[0] += alpha * (r - px[0]);
      px[1] += alpha * (g - px[1]);
      px[2] += alpha * (b - px[2]);
      if (alpha > 0.5f && z < depth[idx]) depth[idx] = z;
    }
    centre += slope;
    z += dz;
    r += dr;
    g += dg;
    b += db;
    a += da;
  }
}

}  // namespace haar
