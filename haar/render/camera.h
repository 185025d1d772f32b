#pragma once
// Preview views and the orthographic camera that frames a scene for them.
#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

namespace haar {

class Strands;
struct TriMesh;

// Named views of a head facing +z (y up). Left/Right look at the subject's own left/right side;
// ThreeQuarter looks from the subject's front-left at 45 degrees; Top looks down with the face at the bottom.
enum class View { Front, Back, Left, Right, ThreeQuarter, Top };

// Accepts front, back, left, right, three_quarter (or three-quarter, 3/4), top; case-insensitive.
// Throws ConfigError listing the valid names.
View view_from_string(const std::string& name);
std::string view_name(View view);
const std::vector<View>& all_views();

// Orthographic camera. Image coordinates are continuous pixels: x right, y down, pixel (i, j) covers
// [i, i+1) x [j, j+1). Depth is the distance along the viewing direction in metres (smaller is nearer).
struct Camera {
  Eigen::Vector3f right, up, forward;  // orthonormal; forward points from the camera into the scene
  float pixels_per_metre = 1.f;
  Eigen::Vector2f centre{0.f, 0.f};  // (right, up) coordinates that map to the image centre
  int width = 1, height = 1;

  Eigen::Vector3f project(const Eigen::Vector3f& p) const {
    return {(p.dot(right) - centre.x()) * pixels_per_metre + 0.5f * width,
            0.5f * height - (p.dot(up) - centre.y()) * pixels_per_metre, p.dot(forward)};
  }
};

// A camera for `view` whose image holds all of `box` with `margin` (a fraction of the smaller image
// side) left free on each side. Using one box for several renders gives them a common scale.
Camera frame_camera(View view, const Eigen::AlignedBox3f& box, int width, int height, float margin = 0.04f);

// Bounding box of the hair points and the head vertices (head may be null); empty when both are empty.
Eigen::AlignedBox3f scene_bounds(const Strands& hair, const TriMesh* head);

}  // namespace haar
