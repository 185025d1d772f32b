#include "haar/render/framebuffer.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>

namespace haar {
namespace {

constexpr int kLutSize = 4096;

float linear_to_srgb(float c) {
  return c <= 0.0031308f ? 12.92f * c : 1.055f * std::pow(c, 1.f / 2.4f) - 0.055f;
}

// Encoding through a table keeps the final conversion cheap (one lookup per channel); 4096 steps is
// finer than 8-bit output resolves even in the dark end of the curve.
const std::array<std::uint8_t, kLutSize + 1>& srgb_lut() {
  static const std::array<std::uint8_t, kLutSize + 1> lut = [] {
    std::array<std::uint8_t, kLutSize + 1> t{};
    for (int i = 0; i <= kLutSize; ++i)
      t[i] = static_cast<std::uint8_t>(std::lround(255.f * linear_to_srgb(static_cast<float>(i) / kLutSize)));
    return t;
  }();
  return lut;
}

}  // namespace

float srgb_to_linear(float c) { return c <= 0.04045f ? c / 12.92f : std::pow((c + 0.055f) / 1.055f, 2.4f); }

Eigen::Vector3f srgb_to_linear(const Eigen::Vector3f& c) {
  return {srgb_to_linear(c.x()), srgb_to_linear(c.y()), srgb_to_linear(c.z())};
}

FrameBuffer::FrameBuffer(int w, int h, const Eigen::Vector3f& top, const Eigen::Vector3f& bottom)
    : width(w), height(h), rgb(static_cast<std::size_t>(w) * h * 3),
      depth(static_cast<std::size_t>(w) * h, std::numeric_limits<float>::infinity()) {
  for (int y = 0; y < h; ++y) {
    const float t = h > 1 ? static_cast<float>(y) / (h - 1) : 0.f;
    const Eigen::Vector3f c = (1.f - t) * top + t * bottom;
    float* row = &rgb[static_cast<std::size_t>(y) * w * 3];
    for (int x = 0; x < w; ++x) {
      row[3 * x] = c.x();
      row[3 * x + 1] = c.y();
      row[3 * x + 2] = c.z();
    }
  }
}

Image FrameBuffer::to_srgb8() const {
  const auto& lut = srgb_lut();
  Image out;
  out.width = width;
  out.height = height;
  out.channels = 3;
  out.pixels.resize(rgb.size());
  for (std::size_t i = 0; i < rgb.size(); ++i)
    out.pixels[i] = lut[static_cast<int>(std::clamp(rgb[i], 0.f, 1.f) * kLutSize + 0.5f)];
  return out;
}

}  // namespace haar
