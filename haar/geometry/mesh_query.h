#pragma once
// Distance and inside/outside queries on triangle meshes. MeshBvh answers single queries exactly;
// HeadSdf samples the signed distance on a voxel grid once so that bulk queries (hair collision, the
// penetration metric over millions of strand points) cost one trilinear lookup each.
#include <Eigen/Core>
#include <cstddef>
#include <filesystem>
#include <memory>
#include <vector>

#include "haar/core/cache_file.h"
#include "haar/geometry/mesh.h"

namespace haar {

class Strands;

// True when every edge is used by exactly two faces that traverse it in opposite directions and no
// face repeats a vertex: the mesh is watertight and consistently oriented.
bool is_closed_manifold(const TriMesh& mesh);

struct ClosestPoint {
  Eigen::Vector3f point = Eigen::Vector3f::Zero();
  int face = -1;  // index into the mesh's faces
  float distance = 0.f;
};

// Bounding-volume hierarchy over a mesh's triangles. The sign of inside()/signed_distance() comes from
// the angle-weighted pseudonormal of the closest feature (face, edge or vertex), which is exact for
// closed, consistently oriented meshes; on open meshes it follows the orientation of the nearest faces.
// Copies are cheap and share the tree; the source mesh may be destroyed.
class MeshBvh {
 public:
  explicit MeshBvh(const TriMesh& mesh);  // throws ShapeError for an empty mesh or bad face indices

  ClosestPoint closest_point(const Eigen::Vector3f& p) const;
  float unsigned_distance(const Eigen::Vector3f& p) const;
  bool inside(const Eigen::Vector3f& p) const;
  float signed_distance(const Eigen::Vector3f& p) const;  // negative inside

 private:
  struct Impl;
  std::shared_ptr<const Impl> impl_;
  friend class HeadSdf;
};

// Signed distance sampled at the nodes of a regular grid that covers the mesh's bounding box plus
// `margin`, read back by trilinear interpolation. Node values are exact within 3 voxels of the
// surface; farther out the sign is still exact and the distance is the one to the closest of a few
// candidate triangles (never too small, and equal to the true one almost everywhere). Near a smooth
// surface the interpolation error is of order voxel² × curvature and never above 0.87 voxel. Outside the
// grid the value is the boundary value plus the distance to the grid, positive as it should be.
class HeadSdf {
 public:
  // Throws ShapeError for voxel <= 0, margin < 0 or a mesh without faces.
  explicit HeadSdf(const TriMesh& mesh, float voxel = 0.004f, float margin = 0.02f);

  float operator()(const Eigen::Vector3f& p) const;
  // Gradient of the interpolant (points away from the surface, about unit length near it); outside the
  // grid, of the extension described above.
  Eigen::Vector3f gradient(const Eigen::Vector3f& p) const;
  // out[i] = sdf of point (xyz[3i], xyz[3i+1], xyz[3i+2]).
  void query(const float* xyz, std::size_t n, float* out) const;

  float voxel() const { return voxel_; }
  const Eigen::Vector3f& origin() const { return origin_; }  // position of node (0,0,0)
  const Eigen::Vector3i& dims() const { return dims_; }      // nodes per axis
  const std::vector<float>& values() const { return values_; }  // x fastest, then y, then z

 private:
  static constexpr int kCoarse = 4;        // the build first solves a grid this many voxels coarser
  static constexpr double kExactBand = 3;  // voxels from the surface within which node values are exact

  HeadSdf() = default;  // for load_or_build_head_sdf, which fills it
  float lookup(float x, float y, float z) const;
  void lay_out_grid(const TriMesh& mesh, float voxel, float margin);  // voxel_, dims_, origin_, upper_
  friend HeadSdf load_or_build_head_sdf(const TriMesh&, const std::filesystem::path&, float, float);

  float voxel_ = 0.f, inv_voxel_ = 0.f;
  Eigen::Vector3f origin_ = Eigen::Vector3f::Zero();
  Eigen::Vector3f upper_ = Eigen::Vector3f::Zero();  // position of the last node
  Eigen::Vector3i dims_ = Eigen::Vector3i::Zero();
  std::vector<float> values_;
};

// HeadSdf(mesh, voxel, margin) read from a cache file in cache_dir (haar/core/cache_file.h), keyed by the
// mesh's vertices and faces and the grid settings, or built and cached: building the default head's
// field takes ~0.65 s on one core, reading it a few milliseconds. A corrupt or stale file is rebuilt
// with a warning; an unwritable cache directory only warns.
HeadSdf load_or_build_head_sdf(const TriMesh& mesh, const std::filesystem::path& cache_dir = default_cache_dir(), float voxel = 0.004f,
                               float margin = 0.02f);
std::filesystem::path head_sdf_cache_path(const std::filesystem::path& cache_dir, const TriMesh& mesh, float voxel = 0.004f, float margin = 0.02f);

// Fraction of all strand points with a negative signed distance (inside the head); 0 for no points.
double penetration_fraction(const Strands& strands, const HeadSdf& sdf);

}  // namespace haar
