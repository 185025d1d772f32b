#include "haar/data/synth_frizz.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "haar/data/synth_frame.h"

namespace haar {

void frizz_strand(float* xyz, int n, const FrizzParams& p, Rng& rng) {
  if (n < 2 || p.amplitude <= 0.f) return;
  constexpr float kTwoPi = 6.2831853f;
  std::uniform_real_distribution<float> U(0.f, 1.f);
  float freq[4], phase[4];
  for (int i = 0; i < 4; ++i) {
    freq[i] = kTwoPi / (p.wavelength * (i < 2 ? 1.f : 0.4f) * (0.6f + 0.8f * U(rng)));
    phase[i] = kTwoPi * U(rng);
  }
  thread_local std::vector<StrandFrame> frames;
  strand_frames(xyz, n, frames);
  float s = 0.f;
  Eigen::Vector3f prev(xyz[0], xyz[1], xyz[2]);
  const float inv = 1.f / static_cast<float>(n - 1);
  for (int k = 1; k < n; ++k) {
    const Eigen::Vector3f q(xyz[3 * k], xyz[3 * k + 1], xyz[3 * k + 2]);
    s += (q - prev).norm();
    prev = q;
    const float t = static_cast<float>(k) * inv, env = p.amplitude * t * std::sqrt(t);
    const float a = std::sin(freq[0] * s + phase[0]) + 0.5f * std::sin(freq[2] * s + phase[2]);
    const float b = std::sin(freq[1] * s + phase[1]) + 0.5f * std::sin(freq[3] * s + phase[3]);
    const auto& f = frames[static_cast<std::size_t>(k)];
    const Eigen::Vector3f out = q + (env / 1.5f) * (a * f.n + b * f.b);
    std::copy(out.data(), out.data() + 3, xyz + 3 * k);
  }
}

void flyaway_strand(float* xyz, int n, const Eigen::Vector3f& direction, float amplitude) {
  if (n < 2) return;
  const float inv = 1.f / static_cast<float>(n - 1);
  for (int k = 1; k < n; ++k) {
    const float t = static_cast<float>(k) * inv;
    for (int c = 0; c < 3; ++c) xyz[3 * k + c] += amplitude * t * t * direction[c];
  }
}

}  // namespace haar
