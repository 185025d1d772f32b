#pragma once
// A UV sphere: the stand-in head for previews and tests when no head mesh is at hand.
#include <Eigen/Core>

#include "haar/geometry/mesh.h"

namespace haar {

// `rings` >= 2 latitude bands and `segments` >= 3 longitude slices; faces wind counter-clockwise seen
// from outside. Throws ShapeError for fewer.
TriMesh uv_sphere(const Eigen::Vector3f& centre, float radius, int rings = 32, int segments = 64);

}  // namespace haar
