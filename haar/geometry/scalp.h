#pragma once
// Scalp parametrisation: the UV square [-1,1]² sampled on a T×T texel grid, each texel mapped to its
// scalp face and 3-D root, plus the per-face local frame (TBN) that strands are expressed in.
// Conventions follow HAAR (haar-python-reference §1.2–1.3): texel (row i, col j) has
// u = −1 + 2j/(T−1), v = −1 + 2i/(T−1); the frame R_f = [t; b; n] (rows) maps world to local.
#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <vector>

#include "haar/core/cache_file.h"
#include "haar/geometry/mesh.h"
#include "haar/geometry/strands.h"

namespace haar {

inline constexpr int kMinScalpResolution = 2;
inline constexpr int kMaxScalpResolution = 1024;

// UV coordinate of texel index k on a T-point end-point-inclusive grid (HAAR's linspace).
inline double texel_coord(int k, int T) { return -1.0 + 2.0 * k / (T - 1); }

struct ScalpMap {
  int T = 0;
  std::vector<std::int32_t> face;       // T*T, row-major [row = v][col = u]; −1 = off-scalp
  RowMatrix3f roots;                    // T*T rows: 3-D root of each texel (zero when off-scalp)
  std::vector<Eigen::Matrix3f> frames;  // per scalp face: rows t, b, n

  int index(int row, int col) const { return row * T + col; }
  bool valid(int texel) const { return face[static_cast<std::size_t>(texel)] >= 0; }
  bool valid(int row, int col) const { return valid(index(row, col)); }
  int num_valid() const;
  // Row-major indices of on-scalp texels (the order of HAAR's torch.where over the mask).
  std::vector<std::int32_t> valid_texels() const;
  // Frame of the face under an on-scalp texel.
  const Eigen::Matrix3f& frame_at(int texel) const {
    return frames[static_cast<std::size_t>(face[static_cast<std::size_t>(texel)])];
  }
};

// Per-face frames R_f = [t; b; n]. Throws ShapeError naming the face when its UV or 3-D triangle has
// zero area (the frame is undefined there), or when the mesh has no UVs or bad indices.
std::vector<Eigen::Matrix3f> face_frames(const TriMesh& scalp);

// Rasterises the scalp's UV triangles onto a T×T grid (2 ≤ T ≤ 1024). A texel on an edge shared by
// several faces, or covered by overlapping faces, belongs to the lowest face index.
ScalpMap rasterize_scalp(const TriMesh& scalp, int T);

// Cache file of the map for (head_fingerprint, T) inside cache_dir.
std::filesystem::path scalp_map_cache_path(const std::filesystem::path& cache_dir, std::uint64_t head_fingerprint,
                                           int T);

// Loads the cached map for (head_fingerprint, T), or rasterises and caches it. A missing, corrupt or
// stale cache file is rebuilt (with a warning when it existed); failing to write it only warns.
ScalpMap load_or_build_scalp_map(const TriMesh& scalp, int T, std::uint64_t head_fingerprint,
                                 const std::filesystem::path& cache_dir = default_cache_dir());

// In-place change of frame for every strand s, with R = frames[faces[s]] and r = roots.row(s):
// world_to_local: x = R (p − r);  local_to_world: p = Rᵀ x + r.
void world_to_local(Strands& strands, const std::vector<Eigen::Matrix3f>& frames,
                    const std::vector<std::int32_t>& faces, const RowMatrix3f& roots);
void local_to_world(Strands& strands, const std::vector<Eigen::Matrix3f>& frames,
                    const std::vector<std::int32_t>& faces, const RowMatrix3f& roots);

}  // namespace haar
