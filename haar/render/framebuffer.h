#pragma once
// Linear-light float colour and depth buffers that the head and hair passes draw into; converted to
// 8-bit sRGB once at the end so blending and shading happen in linear light.
#include <Eigen/Core>
#include <vector>

#include "haar/render/image.h"

namespace haar {

float srgb_to_linear(float c);
Eigen::Vector3f srgb_to_linear(const Eigen::Vector3f& c);

struct FrameBuffer {
  int width, height;
  std::vector<float> rgb;    // 3 floats per pixel, linear
  std::vector<float> depth;  // +inf where nothing was drawn

  // Vertical gradient from `top` to `bottom` (linear colours).
  FrameBuffer(int width, int height, const Eigen::Vector3f& top, const Eigen::Vector3f& bottom);

  Image to_srgb8() const;
};

}  // namespace haar
