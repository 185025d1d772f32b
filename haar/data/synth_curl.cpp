#include "haar/data/synth_curl.h"

#include <Eigen/Core>

#include <algorithm>
#include <cmath>
#include <vector>

#include "haar/core/rng.h"
#include "haar/data/synth_frame.h"

namespace haar {
namespace {

constexpr float kTwoPi = 6.2831853f;

// Triangle wave in [-1, 1] with a per-cycle random amplitude, so the zig-zag is irregular like coils.
float zigzag(float s, const CurlParams& p) {
  const float x = s / p.zigzag_period;
  const float cycle = std::floor(x);
  const float frac = x - cycle;
  const float amp = 0.5f + 0.5f * unit_float(mix64(p.noise_seed + static_cast<std::uint64_t>(cycle + 1e6f)));
  return amp * (frac < 0.5f ? 4.f * frac - 1.f : 3.f - 4.f * frac);
}

}  // namespace

void curl_offset(float s, const CurlParams& p, float& a, float& b) {
  const float ramp = p.ramp > 0.f ? std::min(1.f, s / p.ramp) : 1.f;
  const float theta = kTwoPi * s / p.pitch + p.phase;
  a = ramp * p.radius * std::cos(theta);
  b = ramp * p.radius * p.roundness * std::sin(theta);
  if (p.zigzag > 0.f) {
    const float z = ramp * p.zigzag * zigzag(s, p);
    a += z * std::cos(theta + 1.3f);
    b += z * std::sin(theta + 1.3f);
  }
}

void curl_strand(float* xyz, int n, const CurlParams& p) {
  if (n < 2 || (p.radius <= 0.f && p.zigzag <= 0.f)) return;
  thread_local std::vector<StrandFrame> frames;
  strand_frames(xyz, n, frames);
  float s = 0.f;
  Eigen::Vector3f prev(xyz[0], xyz[1], xyz[2]);
  for (int k = 1; k < n; ++k) {
    const Eigen::Vector3f q(xyz[3 * k], xyz[3 * k + 1], xyz[3 * k + 2]);
    s += (q - prev).norm();  // arc of the uncurled axis
    prev = q;
    float a, b;
    curl_offset(s, p, a, b);
    const auto& f = frames[static_cast<std::size_t>(k)];
    const Eigen::Vector3f out = q + a * f.n + b * f.b;
    std::copy(out.data(), out.data() + 3, xyz + 3 * k);
  }
}

}  // namespace haar
