#pragma once
// Triangle meshes (head, scalp) with optional per-vertex UVs.
#include <Eigen/Core>
#include <string>
#include <vector>

namespace haar {

struct TriMesh {
  Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor> V;  // vertex positions (metres)
  Eigen::Matrix<int, Eigen::Dynamic, 3, Eigen::RowMajor> F;    // triangles, counter-clockwise seen from outside
  Eigen::Matrix<float, Eigen::Dynamic, 2, Eigen::RowMajor> UV; // per-vertex UV, empty or V.rows() rows

  Eigen::Index num_vertices() const { return V.rows(); }
  Eigen::Index num_faces() const { return F.rows(); }
  bool has_uv() const { return UV.rows() == V.rows() && V.rows() > 0; }
};

}  // namespace haar
