#include "haar/render/camera.h"

#include <algorithm>
#include <cctype>
#include <cmath>

#include "haar/core/error.h"
#include "haar/geometry/mesh.h"
#include "haar/geometry/strands.h"

namespace haar {
namespace {

struct Basis {
  Eigen::Vector3f right, up, forward;
};

Basis view_basis(View view) {
  const float h = std::sqrt(0.5f);
  switch (view) {
    case View::Front: return {{1, 0, 0}, {0, 1, 0}, {0, 0, -1}};
    case View::Back: return {{-1, 0, 0}, {0, 1, 0}, {0, 0, 1}};
    case View::Left: return {{0, 0, -1}, {0, 1, 0}, {-1, 0, 0}};
    case View::Right: return {{0, 0, 1}, {0, 1, 0}, {1, 0, 0}};
    case View::ThreeQuarter: return {{h, 0, -h}, {0, 1, 0}, {-h, 0, -h}};
    case View::Top: return {{1, 0, 0}, {0, 0, -1}, {0, -1, 0}};
  }
  return {{1, 0, 0}, {0, 1, 0}, {0, 0, -1}};
}

}  // namespace

const std::vector<View>& all_views() {
  static const std::vector<View> views{View::Front, View::Back, View::Left, View::Right, View::ThreeQuarter, View::Top};
  return views;
}

std::string view_name(View view) {
  switch (view) {
    case View::Front: return "front";
    case View::Back: return "back";
    case View::Left: return "left";
    case View::Right: return "right";
    case View::ThreeQuarter: return "three_quarter";
    case View::Top: return "top";
  }
  return "front";
}

View view_from_string(const std::string& name) {
  std::string s(name);
  std::transform(s.begin(), s.end(), s.begin(), [](unsigned char c) { return static_cast<char>(std::tolower(c)); });
  if (s == "three-quarter" || s == "3/4") return View::ThreeQuarter;
  for (View v : all_views())
    if (view_name(v) == s) return v;
  throw ConfigError("unknown view '" + name + "' (valid: front, back, left, right, three_quarter, top)");
}

Camera frame_camera(View view, const Eigen::AlignedBox3f& box, int width, int height, float margin) {
  const Basis b = view_basis(view);
  Camera cam;
  cam.right = b.right;
  cam.up = b.up;
  cam.forward = b.forward;
  cam.width = width;
  cam.height = height;
  if (box.isEmpty()) return cam;
  Eigen::AlignedBox2f extent;
  for (int i = 0; i < 8; ++i) {
    const Eigen::Vector3f c = box.corner(static_cast<Eigen::AlignedBox3f::CornerType>(i));
    extent.extend(Eigen::Vector2f(c.dot(b.right), c.dot(b.up)));
  }
  const Eigen::Vector2f size = extent.sizes().cwiseMax(1e-6f);
  const float free = 2.f * margin * static_cast<float>(std::min(width, height));
  cam.pixels_per_metre = std::max(1e-6f, std::min((width - free) / size.x(), (height - free) / size.y()));
  cam.centre = extent.center();
  return cam;
}

Eigen::AlignedBox3f scene_bounds(const Strands& hair, const TriMesh* head) {
  Eigen::AlignedBox3f box;
  const StrandView pts = hair.all_points();
  for (Eigen::Index i = 0; i < pts.rows(); ++i) box.extend(pts.row(i).transpose());
  if (head)
    for (Eigen::Index i = 0; i < head->V.rows(); ++i) box.extend(head->V.row(i).transpose());
  return box;
}

}  // namespace haar
