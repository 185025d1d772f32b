#include "haar/geometry/scalp.h"

#include <spdlog/spdlog.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <optional>
#include <string>

#include "haar/core/cache_file.h"
#include "haar/core/error.h"

namespace fs = std::filesystem;

namespace haar {
namespace {

using Vec2 = Eigen::Vector2d;
using Vec3 = Eigen::Vector3d;

// A triangle whose sine of the corner angle at vertex 0 is below this is flat at float precision:
// its Jacobian (UV) or normal (3-D) would be noise.
constexpr double kDegenerateSine = 1e-7;
// Barycentric slack for edge inclusion, so a texel exactly on a shared edge is never lost to rounding
// on both sides. In UV units it is ~1e-7 of a triangle's height, far below a texel at T ≤ 1024.
constexpr double kEdgeEps = 1e-7;
// UVs must use HAAR's [-1,1]² convention; a [0,1] map would silently fill a quarter of the grid.
constexpr float kUvRangeSlack = 1e-3f;

struct Corners {
  Vec3 P0, P1, P2;  // 3-D vertices
  Vec2 q0, q1, q2;  // UVs
};

Corners corners(const TriMesh& m, Eigen::Index f) {
  Corners c;
  const auto P = [&](int k) { return m.V.row(m.F(f, k)).transpose().cast<double>().eval(); };
  const auto q = [&](int k) { return m.UV.row(m.F(f, k)).transpose().cast<double>().eval(); };
  c.P0 = P(0), c.P1 = P(1), c.P2 = P(2);
  c.q0 = q(0), c.q1 = q(1), c.q2 = q(2);
  return c;
}

double cross2(const Vec2& a, const Vec2& b) { return a.x() * b.y() - a.y() * b.x(); }

std::string face_name(const TriMesh& m, Eigen::Index f) {
  return "scalp face " + std::to_string(f) + " (vertices " + std::to_string(m.F(f, 0)) + ", " +
         std::to_string(m.F(f, 1)) + ", " + std::to_string(m.F(f, 2)) + ")";
}

void check_scalp(const TriMesh& m) {
  if (m.num_faces() == 0) throw ShapeError("scalp mesh has no faces");
  if (!m.has_uv())
    throw ShapeError("scalp mesh needs one UV per vertex (got " + std::to_string(m.UV.rows()) + " UVs for " +
                     std::to_string(m.V.rows()) + " vertices)");
  for (Eigen::Index f = 0; f < m.num_faces(); ++f)
    for (int k = 0; k < 3; ++k)
      if (m.F(f, k) < 0 || m.F(f, k) >= m.num_vertices())
        throw ShapeError(face_name(m, f) + " indexes a vertex outside 0.." + std::to_string(m.num_vertices() - 1));
  for (Eigen::Index i = 0; i < m.UV.rows(); ++i)
    if (!(m.UV.row(i).cwiseAbs().maxCoeff() <= 1.0f + kUvRangeSlack))
      throw ShapeError("scalp UV of vertex " + std::to_string(i) + " is (" + std::to_string(m.UV(i, 0)) + ", " +
                       std::to_string(m.UV(i, 1)) + "); UVs must lie in [-1,1]² (rescale a [0,1] map by 2·uv−1)");
}

// ∂P/∂u of the affine map UV → face plane: [P1−P0, P2−P0] = J·[q1−q0, q2−q0] with J = [∂P/∂u, ∂P/∂v],
// so ∂P/∂u = J·e_u = ((q2−q0)_v (P1−P0) − (q1−q0)_v (P2−P0)) / det[q1−q0, q2−q0].
Vec3 dP_du(const Corners& c) {
  const Vec2 d1 = c.q1 - c.q0, d2 = c.q2 - c.q0;
  return (d2.y() * (c.P1 - c.P0) - d1.y() * (c.P2 - c.P0)) / cross2(d1, d2);
}

// R_f = [t; b; n]: t = ∂P/∂u/|∂P/∂u|, n = (P1−P0)×(P2−P0) normalised, b = n×t normalised.
Eigen::Matrix3f frame_of(const Corners& c) {
  const Vec3 t = dP_du(c).normalized();
  const Vec3 n = (c.P1 - c.P0).cross(c.P2 - c.P0).normalized();
  const Vec3 b = n.cross(t).normalized();
  Eigen::Matrix3d R;
  R.row(0) = t.transpose();
  R.row(1) = b.transpose();
  R.row(2) = n.transpose();
  return R.cast<float>();
}

void check_face(const TriMesh& m, Eigen::Index f, const Corners& c) {
  const Vec2 d1 = c.q1 - c.q0, d2 = c.q2 - c.q0;
  if (!(std::abs(cross2(d1, d2)) > kDegenerateSine * d1.norm() * d2.norm()))
    throw ShapeError(face_name(m, f) + " has zero UV area, so its tangent ∂P/∂u is undefined; fix the scalp UV map");
  const Vec3 e1 = c.P1 - c.P0, e2 = c.P2 - c.P0;
  if (!(e1.cross(e2).norm() > kDegenerateSine * e1.norm() * e2.norm()))
    throw ShapeError(face_name(m, f) + " has zero 3-D area, so its normal is undefined; remove it from the scalp");
}

// Fills every texel of face f's UV bounding box that lies in its UV triangle and is still unclaimed
// (faces run in index order, so the lowest index wins ties). λ via the inverse of [q1−q0, q2−q0].
void rasterize_face(const Corners& c, std::int32_t f, ScalpMap& map) {
  const int T = map.T;
  const Vec2 d1 = c.q1 - c.q0, d2 = c.q2 - c.q0;
  const double inv_det = 1.0 / cross2(d1, d2);
  const double half = 0.5 * (T - 1);  // texel index per UV unit
  const auto lo = [&](double a, double b, double d) {
    return std::max(0, static_cast<int>(std::floor((std::min({a, b, d}) + 1.0) * half)));
  };
  const auto hi = [&](double a, double b, double d) {
    return std::min(T - 1, static_cast<int>(std::ceil((std::max({a, b, d}) + 1.0) * half)));
  };
  const int c0 = lo(c.q0.x(), c.q1.x(), c.q2.x()), c1 = hi(c.q0.x(), c.q1.x(), c.q2.x());
  const int r0 = lo(c.q0.y(), c.q1.y(), c.q2.y()), r1 = hi(c.q0.y(), c.q1.y(), c.q2.y());
  for (int row = r0; row <= r1; ++row) {
    const double dv = texel_coord(row, T) - c.q0.y();
    for (int col = c0; col <= c1; ++col) {
      const int idx = map.index(row, col);
      if (map.face[static_cast<std::size_t>(idx)] >= 0) continue;
      const double du = texel_coord(col, T) - c.q0.x();
      const double l1 = (du * d2.y() - dv * d2.x()) * inv_det;
      const double l2 = (dv * d1.x() - du * d1.y()) * inv_det;
      const double l0 = 1.0 - l1 - l2;
      if (std::min({l0, l1, l2}) < -kEdgeEps) continue;
      // Clamp the slack away so the root lies on the face itself.
      Vec3 lam(std::max(l0, 0.0), std::max(l1, 0.0), std::max(l2, 0.0));
      lam /= lam.sum();
      map.face[static_cast<std::size_t>(idx)] = f;
      map.roots.row(idx) = (lam[0] * c.P0 + lam[1] * c.P1 + lam[2] * c.P2).transpose().cast<float>();
    }
  }
}

// ---- cache file (haar/core/cache_file.h) -------------------------------------------------------------
// Keys: T, number of faces, head fingerprint, scalp hash. Payload: i32 face[T*T], f32 roots[T*T][3],
// f32 frames[F][3][3] (row-major).
constexpr std::uint32_t kCacheVersion = 2;

CacheKey cache_key(int T, std::size_t faces, std::uint64_t fingerprint, std::uint64_t shash) {
  return {{'H', 'A', 'A', 'R', 'S', 'C', 'L', 'P'}, kCacheVersion, {static_cast<std::uint64_t>(T), faces, fingerprint, shash}};
}

// Content hash of the scalp, so a cache written for another scalp under the same fingerprint is stale.
std::uint64_t scalp_hash(const TriMesh& m) {
  std::uint64_t h = fnv1a(m.V.data(), sizeof(float) * static_cast<std::size_t>(m.V.size()));
  h = fnv1a(m.F.data(), sizeof(int) * static_cast<std::size_t>(m.F.size()), h);
  return fnv1a(m.UV.data(), sizeof(float) * static_cast<std::size_t>(m.UV.size()), h);
}

std::size_t payload_bytes(int T, std::size_t faces) {
  const auto texels = static_cast<std::size_t>(T) * static_cast<std::size_t>(T);
  return texels * (sizeof(std::int32_t) + 3 * sizeof(float)) + faces * 9 * sizeof(float);
}

std::vector<char> encode(const ScalpMap& map) {
  std::vector<char> buf(payload_bytes(map.T, map.frames.size()));
  char* at = buf.data();
  std::memcpy(at, map.face.data(), map.face.size() * sizeof(std::int32_t));
  at += map.face.size() * sizeof(std::int32_t);
  std::memcpy(at, map.roots.data(), static_cast<std::size_t>(map.roots.size()) * sizeof(float));
  at += static_cast<std::size_t>(map.roots.size()) * sizeof(float);
  for (const auto& R : map.frames) {
    const Eigen::Matrix<float, 3, 3, Eigen::RowMajor> row_major = R;
    std::memcpy(at, row_major.data(), 9 * sizeof(float));
    at += 9 * sizeof(float);
  }
  return buf;
}

// A payload that read_cache_file accepted; nullopt (with why) if its face ids are out of range.
std::optional<ScalpMap> decode(const std::vector<char>& buf, int T, std::size_t faces, std::string& why) {
  ScalpMap map;
  map.T = T;
  const auto texels = static_cast<std::size_t>(T) * static_cast<std::size_t>(T);
  const char* at = buf.data();
  map.face.resize(texels);
  std::memcpy(map.face.data(), at, texels * sizeof(std::int32_t));
  at += texels * sizeof(std::int32_t);
  map.roots.resize(static_cast<Eigen::Index>(texels), 3);
  std::memcpy(map.roots.data(), at, texels * 3 * sizeof(float));
  at += texels * 3 * sizeof(float);
  map.frames.resize(faces);
  for (auto& R : map.frames) {
    Eigen::Matrix<float, 3, 3, Eigen::RowMajor> row_major;
    std::memcpy(row_major.data(), at, 9 * sizeof(float));
    at += 9 * sizeof(float);
    R = row_major;
  }
  for (std::int32_t f : map.face)
    if (f < -1 || f >= static_cast<std::int32_t>(faces)) {
      why = "face id out of range";
      return std::nullopt;
    }
  return map;
}

void check_resolution(int T) {
  if (T < kMinScalpResolution || T > kMaxScalpResolution)
    throw ShapeError("scalp map resolution " + std::to_string(T) + " outside " + std::to_string(kMinScalpResolution) +
                     ".." + std::to_string(kMaxScalpResolution));
}

template <bool kToLocal>
void change_frame(Strands& strands, const std::vector<Eigen::Matrix3f>& frames, const std::vector<std::int32_t>& faces,
                  const RowMatrix3f& roots) {
  const std::size_t n = strands.num_strands();
  if (faces.size() != n || static_cast<std::size_t>(roots.rows()) != n)
    throw ShapeError("frame change: " + std::to_string(n) + " strands but " + std::to_string(faces.size()) +
                     " face ids and " + std::to_string(roots.rows()) + " roots");
  for (std::size_t s = 0; s < n; ++s) {
    const std::int32_t f = faces[s];
    if (f < 0 || static_cast<std::size_t>(f) >= frames.size())
      throw ShapeError("frame change: strand " + std::to_string(s) + " has face id " + std::to_string(f) +
                       " outside 0.." + std::to_string(static_cast<long>(frames.size()) - 1));
    const Eigen::Matrix3f& R = frames[static_cast<std::size_t>(f)];
    const Eigen::RowVector3f r = roots.row(static_cast<Eigen::Index>(s));
    auto P = strands.strand(s);
    for (Eigen::Index p = 0; p < P.rows(); ++p) {
      // Row-vector form: (R (p − r))ᵀ = (p − r)ᵀ Rᵀ, and (Rᵀ x)ᵀ + rᵀ = xᵀ R + rᵀ.
      const Eigen::RowVector3f x = P.row(p);
      if constexpr (kToLocal)
        P.row(p) = (x - r) * R.transpose();
      else
        P.row(p) = x * R + r;
    }
  }
}

}  // namespace

int ScalpMap::num_valid() const {
  return static_cast<int>(std::count_if(face.begin(), face.end(), [](std::int32_t f) { return f >= 0; }));
}

std::vector<std::int32_t> ScalpMap::valid_texels() const {
  std::vector<std::int32_t> out;
  out.reserve(static_cast<std::size_t>(num_valid()));
  for (std::size_t i = 0; i < face.size(); ++i)
    if (face[i] >= 0) out.push_back(static_cast<std::int32_t>(i));
  return out;
}

std::vector<Eigen::Matrix3f> face_frames(const TriMesh& scalp) {
  check_scalp(scalp);
  std::vector<Eigen::Matrix3f> frames(static_cast<std::size_t>(scalp.num_faces()));
  for (Eigen::Index f = 0; f < scalp.num_faces(); ++f) {
    const Corners c = corners(scalp, f);
    check_face(scalp, f, c);
    frames[static_cast<std::size_t>(f)] = frame_of(c);
  }
  return frames;
}

ScalpMap rasterize_scalp(const TriMesh& scalp, int T) {
  check_resolution(T);
  ScalpMap map;
  map.T = T;
  map.frames = face_frames(scalp);  // also validates the mesh and every face
  map.face.assign(static_cast<std::size_t>(T) * static_cast<std::size_t>(T), -1);
  map.roots = RowMatrix3f::Zero(static_cast<Eigen::Index>(T) * T, 3);
  for (Eigen::Index f = 0; f < scalp.num_faces(); ++f)
    rasterize_face(corners(scalp, f), static_cast<std::int32_t>(f), map);
  return map;
}

fs::path scalp_map_cache_path(const fs::path& cache_dir, std::uint64_t head_fingerprint, int T) {
  char name[64];
  std::snprintf(name, sizeof(name), "scalp_map_%016llx_T%d.bin", static_cast<unsigned long long>(head_fingerprint), T);
  return cache_dir / name;
}

ScalpMap load_or_build_scalp_map(const TriMesh& scalp, int T, std::uint64_t head_fingerprint,
                                 const fs::path& cache_dir) {
  check_resolution(T);
  const fs::path path = scalp_map_cache_path(cache_dir, head_fingerprint, T);
  const auto faces = static_cast<std::size_t>(scalp.num_faces());
  const CacheKey key = cache_key(T, faces, head_fingerprint, scalp_hash(scalp));
  std::string why;
  if (auto bytes = read_cache_file(path, key, payload_bytes(T, faces), why))
    if (auto map = decode(*bytes, T, faces, why)) return std::move(*map);
  if (!why.empty()) spdlog::warn("scalp map cache {}: {}; rebuilding it", path.string(), why);
  ScalpMap map = rasterize_scalp(scalp, T);
  write_cache_file(path, key, encode(map));
  return map;
}

void world_to_local(Strands& strands, const std::vector<Eigen::Matrix3f>& frames,
                    const std::vector<std::int32_t>& faces, const RowMatrix3f& roots) {
  change_frame<true>(strands, frames, faces, roots);
}

void local_to_world(Strands& strands, const std::vector<Eigen::Matrix3f>& frames,
                    const std::vector<std::int32_t>& faces, const RowMatrix3f& roots) {
  change_frame<false>(strands, frames, faces, roots);
}

}  // namespace haar
