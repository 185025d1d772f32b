#pragma once
// Z-buffered, anti-aliased rasterisation of the head mesh with smooth Lambert + ambient skin shading.
#include <Eigen/Core>
#include <cstddef>
#include <functional>
#include <vector>

#include "haar/render/camera.h"
#include "haar/render/framebuffer.h"

namespace haar {

struct TriMesh;

struct SkinShading {
  Eigen::Vector3f albedo;    // linear
  Eigen::Vector3f to_light;  // unit, world space
  float ambient = 0.3f;
};

// Pixels on the mesh outline, which the mesh covers only in part. They are blended in after the hair
// so that hair behind the head shows through the uncovered part instead of the background.
struct MeshOutline {
  struct Pixel {
    std::size_t index;  // y * width + x
    float r, g, b;      // linear colour of the covered part
    float cover;        // fraction of the pixel covered, in (0, 1)
    float depth;        // nearest covered depth
  };
  std::vector<Pixel> pixels;
};

// Draws every triangle (both sides, so open meshes show their inside) with four depth samples per
// pixel. Fully covered pixels go into the frame buffer, colour and depth; outline pixels are returned.
// `light_visibility` maps a surface point to the fraction of direct light reaching it, which lets the
// hair shadow the scalp.
MeshOutline raster_mesh(FrameBuffer& fb, const TriMesh& mesh, const Camera& camera, const SkinShading& shading,
                        const std::function<float(const Eigen::Vector3f&)>& light_visibility);

// Blends the outline over the frame buffer except where something lies in front of the mesh (or
// within `depth_bias` of it, such as hair lying on the scalp).
void composite_outline(FrameBuffer& fb, const MeshOutline& outline, float depth_bias);

}  // namespace haar
