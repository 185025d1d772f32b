#pragma once
// Headless preview of a hairstyle: strands drawn as shaded, anti-aliased lines over the head mesh.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>

#include "haar/render/camera.h"
#include "haar/render/image.h"

namespace haar {

class Strands;
struct TriMesh;

struct RenderOptions {
  View view = View::Front;
  int width = 1024, height = 1024;
  Eigen::Vector3f hair_color{0.35f, 0.22f, 0.12f};  // sRGB in [0, 1]
  Eigen::Vector3f skin_color{0.80f, 0.63f, 0.53f};  // sRGB in [0, 1]
  float line_width = 1.2f;                          // pixels
  float hair_opacity = 0.85f;
  bool draw_head = true;
  // Fixed framing shared by several renders; by default the bounds of hair and head are fitted.
  std::optional<Eigen::AlignedBox3f> frame_box;
  float margin = 0.04f;  // free border, fraction of the smaller image side
  std::uint64_t seed = 0;  // per-strand colour and highlight variation
  // 0 = every strand. Past it an evenly spread subset is drawn: at 100k strands a 512² view is covered
  // several times over, and shading cost grows with the strands, not the pixels.
  std::size_t max_strands = 0;
};

// Options of the square previews tools write (sample and edit files, training and evaluation sheets):
// `size`² pixels, at most size²/10 strands, the density of 100k strands at 1024², which the default
// line width and opacity already render as solid hair.
RenderOptions preview_render_options(int size);

// Renders `hair` over `head` (may be null) into an RGB image of options.width x options.height.
// Deterministic: the same input gives the same pixels. Throws ConfigError for invalid options.
Image render_hair(const Strands& hair, const TriMesh* head, const RenderOptions& options);

}  // namespace haar
