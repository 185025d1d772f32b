// Scalp raster, per-face frames, the hair map and its jittered subsampling, on meshes whose answers
// are known by hand.
#include <sys/stat.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <catch2/catch.hpp>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iostream>
#include <optional>

#include "haar/core/error.h"
#include "haar/core/rng.h"
#include "haar/geometry/hair_map.h"
#include "haar/geometry/scalp.h"

namespace fs = std::filesystem;
using haar::RowMatrix3f;
using haar::ScalpMap;
using haar::Strands;
using haar::TriMesh;

namespace {

constexpr double kPi = 3.14159265358979323846;

TriMesh make_mesh(const std::vector<Eigen::Vector3f>& V, const std::vector<Eigen::Vector2f>& UV,
                  const std::vector<Eigen::Vector3i>& F) {
  TriMesh m;
  m.V.resize(static_cast<Eigen::Index>(V.size()), 3);
  m.UV.resize(static_cast<Eigen::Index>(UV.size()), 2);
  m.F.resize(static_cast<Eigen::Index>(F.size()), 3);
  for (std::size_t i = 0; i < V.size(); ++i) m.V.row(static_cast<Eigen::Index>(i)) = V[i].transpose();
  for (std::size_t i = 0; i < UV.size(); ++i) m.UV.row(static_cast<Eigen::Index>(i)) = UV[i].transpose();
  for (std::size_t i = 0; i < F.size(); ++i) m.F.row(static_cast<Eigen::Index>(i)) = F[i].transpose();
  return m;
}

// The UV square as two triangles; 3-D vertex k = Q·(3u, 2v, 0) + c, so P(u,v) is known everywhere.
const std::vector<Eigen::Vector2f> kSquareUV = {{-1, -1}, {1, -1}, {1, 1}, {-1, 1}};

TriMesh square(const Eigen::Matrix3f& Q = Eigen::Matrix3f::Identity(), const Eigen::Vector3f& c = {0, 0, 2},
               std::vector<Eigen::Vector3i> F = {{0, 1, 2}, {0, 2, 3}}) {
  std::vector<Eigen::Vector3f> V;
  for (const auto& q : kSquareUV) V.push_back(Q * Eigen::Vector3f(3 * q.x(), 2 * q.y(), 0) + c);
  return make_mesh(V, kSquareUV, F);
}

// Unit upper hemisphere (z ≥ 0) with azimuthal UVs: (θ, φ) ↦ (θ/(π/2))·(cos φ, sin φ), wound CCW seen
// from outside.
TriMesh hemisphere(int segments, int rings) {
  std::vector<Eigen::Vector3f> V{{0, 0, 1}};
  std::vector<Eigen::Vector2f> UV{{0, 0}};
  for (int r = 1; r <= rings; ++r)
    for (int s = 0; s < segments; ++s) {
      const double th = 0.5 * kPi * r / rings, ph = 2 * kPi * s / segments;
      V.emplace_back(std::sin(th) * std::cos(ph), std::sin(th) * std::sin(ph), std::cos(th));
      UV.emplace_back((double(r) / rings) * std::cos(ph), (double(r) / rings) * std::sin(ph));
    }
  const auto at = [&](int r, int s) { return 1 + (r - 1) * segments + (s % segments); };
  std::vector<Eigen::Vector3i> F;
  for (int s = 0; s < segments; ++s) F.emplace_back(0, at(1, s), at(1, s + 1));
  for (int r = 1; r < rings; ++r)
    for (int s = 0; s < segments; ++s) {
      F.emplace_back(at(r, s), at(r + 1, s), at(r + 1, s + 1));
      F.emplace_back(at(r, s), at(r + 1, s + 1), at(r, s + 1));
    }
  return make_mesh(V, UV, F);
}

// Triangle covering the half u + v ≤ 0 of the UV square, in the plane z = 0 with P = (u, v, 0).
TriMesh half_square() {
  return make_mesh({{-1, -1, 0}, {1, -1, 0}, {-1, 1, 0}}, {{-1, -1}, {1, -1}, {-1, 1}}, {{0, 1, 2}});
}

void require_close(const Eigen::Vector3f& a, const Eigen::Vector3f& b, float tol = 1e-5f) {
  INFO("got " << a.transpose() << ", expected " << b.transpose());
  REQUIRE((a - b).norm() <= tol);
}

template <class Fn>
std::string shape_error_of(Fn&& fn) {
  try {
    fn();
  } catch (const haar::ShapeError& e) {
    return e.what();
  }
  return "";
}

// Strands with the given roots, each a straight segment of n points along `dir`.
Strands strands_at(const std::vector<Eigen::Vector3f>& roots, int n = 5) {
  Strands s;
  for (std::size_t i = 0; i < roots.size(); ++i) {
    RowMatrix3f pts(n, 3);
    const Eigen::Vector3f dir(0.01f * float(1 + i % 5), 0.02f, 0.05f);
    for (int p = 0; p < n; ++p) pts.row(p) = (roots[i] + float(p) * dir).transpose();
    s.add_strand(pts);
  }
  return s;
}

bool same_map(const ScalpMap& a, const ScalpMap& b) {
  if (a.T != b.T || a.face != b.face || a.roots != b.roots || a.frames.size() != b.frames.size()) return false;
  for (std::size_t f = 0; f < a.frames.size(); ++f)
    if (a.frames[f] != b.frames[f]) return false;
  return true;
}

struct TempDir {
  fs::path path;
  TempDir() {
    path = fs::temp_directory_path() /
           ("haar_test_scalp_" + std::to_string(::getpid()) + "_" + std::to_string(std::rand()));
    fs::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    fs::remove_all(path, ec);
  }
};

ino_t inode_of(const fs::path& p) {
  struct stat st {};
  REQUIRE(::stat(p.c_str(), &st) == 0);
  return st.st_ino;
}

}  // namespace

TEST_CASE("texel coordinates follow HAAR's end-point-inclusive linspace", "[scalp]") {
  REQUIRE(haar::texel_coord(0, 64) == -1.0);
  REQUIRE(haar::texel_coord(63, 64) == 1.0);
  REQUIRE(haar::texel_coord(1, 3) == 0.0);
}

TEST_CASE("flat square scalp: every texel valid, roots affine in UV, frame t=x b=y n=z", "[scalp]") {
  const TriMesh m = square();
  const int T = 33;
  const ScalpMap map = haar::rasterize_scalp(m, T);
  REQUIRE(map.num_valid() == T * T);
  REQUIRE(map.valid_texels().size() == std::size_t(T * T));
  for (int i = 0; i < T; ++i)
    for (int j = 0; j < T; ++j) {
      const double u = haar::texel_coord(j, T), v = haar::texel_coord(i, T);
      require_close(map.roots.row(map.index(i, j)).transpose(), Eigen::Vector3f(float(3 * u), float(2 * v), 2));
      // Face 0 is the triangle v ≤ u (row ≤ col); the diagonal is shared and goes to the lower index.
      REQUIRE(map.face[std::size_t(map.index(i, j))] == (i <= j ? 0 : 1));
    }
  REQUIRE(map.frames.size() == 2);
  for (const auto& R : map.frames) REQUIRE(R.isApprox(Eigen::Matrix3f::Identity(), 1e-6f));
}

TEST_CASE("shared-edge ties go to the lowest face index whatever the face order", "[scalp]") {
  const TriMesh m = square(Eigen::Matrix3f::Identity(), {0, 0, 2}, {{0, 2, 3}, {0, 1, 2}});
  const int T = 17;
  const ScalpMap map = haar::rasterize_scalp(m, T);
  REQUIRE(map.num_valid() == T * T);
  for (int i = 0; i < T; ++i)
    for (int j = 0; j < T; ++j) REQUIRE(map.face[std::size_t(map.index(i, j))] == (i >= j ? 0 : 1));
}

TEST_CASE("tilted plane: frame rows are the rotated axes", "[scalp]") {
  SECTION("90 degrees about x: t = (1,0,0), b = (0,0,1), n = (0,-1,0) by hand") {
    Eigen::Matrix3f Q;
    Q << 1, 0, 0, 0, 0, -1, 0, 1, 0;  // (x, y, z) ↦ (x, −z, y)
    const auto frames = haar::face_frames(square(Q, {0.5f, 1.7f, 0}));
    for (const auto& R : frames) {
      require_close(R.row(0).transpose(), {1, 0, 0});
      require_close(R.row(1).transpose(), {0, 0, 1});
      require_close(R.row(2).transpose(), {0, -1, 0});
    }
  }
  SECTION("generic rotation: R_f = Qᵀ and roots follow Q") {
    const Eigen::Matrix3f Q = Eigen::AngleAxisf(0.7f, Eigen::Vector3f(1, 2, 3).normalized()).toRotationMatrix();
    const Eigen::Vector3f c(0.1f, 1.8f, -0.05f);
    const TriMesh m = square(Q, c);
    const ScalpMap map = haar::rasterize_scalp(m, 9);
    for (const auto& R : map.frames) REQUIRE(R.isApprox(Q.transpose(), 1e-5f));
    const double u = haar::texel_coord(2, 9), v = haar::texel_coord(6, 9);
    require_close(map.roots.row(map.index(6, 2)).transpose(), Q * Eigen::Vector3f(float(3 * u), float(2 * v), 0) + c);
  }
}

TEST_CASE("single triangle under an affine UV→3-D map: t = normalised ∂P/∂u", "[scalp]") {
  // P(q) = A q + c, so ∂P/∂u = A.col(0) and the face normal is sign(det Q)·normalize(A0 × A1).
  Eigen::Matrix<float, 3, 2> A;
  A << 0.3f, -0.1f, 0.05f, 0.2f, -0.12f, 0.04f;
  const Eigen::Vector3f c(0.02f, 1.75f, 0.01f);
  const std::vector<Eigen::Vector2f> ccw = {{-0.5f, -0.4f}, {0.6f, -0.2f}, {0.1f, 0.7f}};
  for (bool flip : {false, true}) {
    std::vector<Eigen::Vector2f> uv = ccw;
    if (flip) std::swap(uv[1], uv[2]);
    std::vector<Eigen::Vector3f> V;
    for (const auto& q : uv) V.push_back(A * q + c);
    const Eigen::Matrix3f R = haar::face_frames(make_mesh(V, uv, {{0, 1, 2}}))[0];
    const Eigen::Vector3f t = A.col(0).normalized();
    const Eigen::Vector3f n = (flip ? -1.0f : 1.0f) * A.col(0).cross(A.col(1)).normalized();
    require_close(R.row(0).transpose(), t);
    require_close(R.row(2).transpose(), n);
    require_close(R.row(1).transpose(), n.cross(t).normalized());
  }
}

TEST_CASE("hemisphere with azimuthal UVs: frames orthonormal and right-handed, normals outward", "[scalp]") {
  const TriMesh m = hemisphere(32, 8);
  const ScalpMap map = haar::rasterize_scalp(m, 64);
  REQUIRE(map.frames.size() == std::size_t(m.num_faces()));
  for (Eigen::Index f = 0; f < m.num_faces(); ++f) {
    const Eigen::Matrix3f& R = map.frames[std::size_t(f)];
    REQUIRE((R * R.transpose()).isApprox(Eigen::Matrix3f::Identity(), 1e-5f));
    REQUIRE(R.determinant() == Approx(1.0f).margin(1e-5));
    require_close(R.row(0).cross(R.row(1)).transpose(), R.row(2).transpose());
    const Eigen::Vector3f centroid = (m.V.row(m.F(f, 0)) + m.V.row(m.F(f, 1)) + m.V.row(m.F(f, 2))).transpose() / 3;
    REQUIRE(R.row(2).dot(centroid) > 0);
  }
  // The inscribed polygon covers the UV disc up to cos(π/32) ≈ 0.995; roots lie on the faces, inside the sphere.
  for (int i = 0; i < 64; ++i)
    for (int j = 0; j < 64; ++j) {
      const double r = std::hypot(haar::texel_coord(i, 64), haar::texel_coord(j, 64));
      const int t = map.index(i, j);
      if (r < 0.99) REQUIRE(map.valid(t));
      if (r > 1.0) REQUIRE_FALSE(map.valid(t));
      if (map.valid(t)) {
        const float len = map.roots.row(t).norm();
        REQUIRE(len <= 1.0f + 1e-5f);
        REQUIRE(len >= 0.98f);
      }
    }
}

TEST_CASE("half-square triangle: mask count is the analytic area, off-triangle texels are -1", "[scalp]") {
  const int T = 64;
  const ScalpMap map = haar::rasterize_scalp(half_square(), T);
  // u + v ≤ 0 ⇔ row + col ≤ T − 1; texels exactly on the hypotenuse are kept.
  REQUIRE(map.num_valid() == T * (T + 1) / 2);
  REQUIRE(double(map.num_valid()) / (T * T) == Approx(0.5).margin(1.0 / T));
  for (int i = 0; i < T; ++i)
    for (int j = 0; j < T; ++j) {
      const int t = map.index(i, j);
      if (i + j <= T - 1) {
        REQUIRE(map.face[std::size_t(t)] == 0);
        require_close(map.roots.row(t).transpose(),
                      Eigen::Vector3f(float(haar::texel_coord(j, T)), float(haar::texel_coord(i, T)), 0));
      } else {
        REQUIRE(map.face[std::size_t(t)] == -1);
        REQUIRE(map.roots.row(t).isZero());
      }
    }
}

TEST_CASE("degenerate faces and bad input throw ShapeError naming the face", "[scalp]") {
  SECTION("zero UV area") {
    const TriMesh m = make_mesh({{0, 0, 0}, {1, 0, 0}, {0, 1, 0}, {1, 1, 0}}, {{0, 0}, {0.5f, 0}, {0, 0.5f}, {1, 0}},
                                {{0, 1, 2}, {0, 1, 3}});
    const std::string msg = shape_error_of([&] { haar::face_frames(m); });
    REQUIRE_THAT(msg, Catch::Contains("face 1") && Catch::Contains("UV area"));
  }
  SECTION("zero 3-D area") {
    const TriMesh m = make_mesh({{0, 0, 0}, {1, 0, 0}, {2, 0, 0}}, {{0, 0}, {0.5f, 0}, {0, 0.5f}}, {{0, 1, 2}});
    REQUIRE_THAT(shape_error_of([&] { haar::rasterize_scalp(m, 8); }),
                 Catch::Contains("face 0") && Catch::Contains("3-D area"));
  }
  SECTION("UVs outside [-1,1]², missing UVs, bad resolution") {
    TriMesh m = half_square();
    m.UV(1, 0) = 2.0f;
    REQUIRE_THROWS_AS(haar::rasterize_scalp(m, 8), haar::ShapeError);
    m.UV.resize(0, 2);
    REQUIRE_THROWS_AS(haar::face_frames(m), haar::ShapeError);
    REQUIRE_THROWS_AS(haar::rasterize_scalp(half_square(), 1), haar::ShapeError);
    REQUIRE_THROWS_AS(haar::rasterize_scalp(half_square(), 1025), haar::ShapeError);
  }
}

TEST_CASE("raster time at T=512 on a ~5k-face hemisphere", "[scalp]") {
  const TriMesh m = hemisphere(64, 40);
  const auto t0 = std::chrono::steady_clock::now();
  const ScalpMap map = haar::rasterize_scalp(m, 512);
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  std::cout << "rasterize_scalp: T=512, " << m.num_faces() << " faces, " << map.num_valid() << " valid texels, " << ms
            << " ms\n";
  REQUIRE(map.num_valid() > 0);
}

TEST_CASE("frame change round-trips and checks its arguments", "[scalp]") {
  const TriMesh m = hemisphere(16, 4);
  const auto frames = haar::face_frames(m);
  Strands s = strands_at({{0.1f, 0.2f, 0.9f}, {-0.3f, 0.1f, 0.8f}, {0.0f, -0.5f, 0.7f}}, 7);
  const Strands original = s;
  const std::vector<std::int32_t> faces = {3, 40, 17};
  RowMatrix3f roots(3, 3);
  for (int i = 0; i < 3; ++i) roots.row(i) = s.strand(std::size_t(i)).row(0);
  haar::world_to_local(s, frames, faces, roots);
  for (std::size_t i = 0; i < 3; ++i) REQUIRE(s.strand(i).row(0).isZero());
  require_close(s.strand(1).row(3).transpose(),
                frames[40] * (original.strand(1).row(3) - original.strand(1).row(0)).transpose());
  haar::local_to_world(s, frames, faces, roots);
  REQUIRE(s.all_points().isApprox(original.all_points(), 1e-6f));
  REQUIRE_THROWS_AS(haar::world_to_local(s, frames, {0, 1}, roots), haar::ShapeError);
  REQUIRE_THROWS_AS(haar::local_to_world(s, frames, {0, 1, int(frames.size())}, roots), haar::ShapeError);
}

TEST_CASE("hair map: each texel takes the nearest root, ties to the lowest strand index", "[scalp][hair_map]") {
  const ScalpMap map = haar::rasterize_scalp(half_square(), 24);
  // Strand 3 duplicates strand 1's root, so it can never win.
  const std::vector<Eigen::Vector3f> roots = {
      {-0.8f, -0.7f, 0.05f}, {0.3f, -0.9f, -0.02f}, {-0.6f, 0.4f, 0.1f}, {0.3f, -0.9f, -0.02f}, {0, 0, 0.3f}};
  const Strands strands = strands_at(roots);
  const haar::HairMap hair = haar::build_hair_map(map, strands);
  REQUIRE(hair.T == 24);
  REQUIRE(hair.num_valid() == map.num_valid());
  for (int t = 0; t < 24 * 24; ++t) {
    if (!map.valid(t)) {
      REQUIRE(hair.texel_strand[std::size_t(t)] == -1);
      continue;
    }
    // Brute force with the same float distance and lowest-index rule.
    int best = -1;
    float best_d = 0;
    for (int k = 0; k < int(roots.size()); ++k) {
      float d = 0;
      for (int a = 0; a < 3; ++a) {
        const float diff = map.roots(t, a) - roots[std::size_t(k)][a];
        d += diff * diff;
      }
      if (best < 0 || d < best_d) {
        best = k;
        best_d = d;
      }
    }
    REQUIRE(hair.texel_strand[std::size_t(t)] == best);
    REQUIRE(best != 3);
  }
}

TEST_CASE("hair map strands: root snapped exactly, local frame root-relative and invertible", "[scalp][hair_map]") {
  const TriMesh m = hemisphere(24, 6);
  const ScalpMap map = haar::rasterize_scalp(m, 32);
  std::vector<Eigen::Vector3f> roots;
  haar::Rng rng = haar::make_rng(7, "test/roots");
  std::uniform_real_distribution<float> U(-0.7f, 0.7f);
  for (int i = 0; i < 200; ++i) {
    const float x = U(rng), y = U(rng);
    roots.emplace_back(x, y, std::sqrt(std::max(0.0f, 1 - x * x - y * y)));
  }
  const Strands strands = strands_at(roots, 10);
  const haar::HairMap hair = haar::build_hair_map(map, strands);
  const std::vector<std::int32_t> texels = map.valid_texels();
  const Strands world = haar::hair_strands_world(hair, map, strands, texels);
  const Strands local = haar::hair_strands_local(hair, map, strands, texels);
  REQUIRE(world.num_strands() == texels.size());
  REQUIRE(local.uniform_size() == 10);

  std::vector<std::int32_t> faces;
  RowMatrix3f texel_roots(Eigen::Index(texels.size()), 3);
  for (std::size_t i = 0; i < texels.size(); ++i) {
    const int t = texels[i];
    faces.push_back(map.face[std::size_t(t)]);
    texel_roots.row(Eigen::Index(i)) = map.roots.row(t);
    REQUIRE(world.strand(i).row(0) == map.roots.row(t));  // exact
    REQUIRE(local.strand(i).row(0).isZero(0.0f));         // exact
    const auto S = strands.strand(std::size_t(hair.texel_strand[std::size_t(t)]));
    REQUIRE((world.strand(i).row(9) - world.strand(i).row(0)).isApprox(S.row(9) - S.row(0), 1e-5f));
  }
  Strands back = local;
  haar::local_to_world(back, map.frames, faces, texel_roots);
  REQUIRE((back.all_points() - world.all_points()).cwiseAbs().maxCoeff() <= 1e-6f);
  Strands fwd = world;
  haar::world_to_local(fwd, map.frames, faces, texel_roots);
  REQUIRE((fwd.all_points() - local.all_points()).cwiseAbs().maxCoeff() <= 1e-6f);
}

TEST_CASE("hair map rejects ragged or empty strands and foreign texels", "[scalp][hair_map]") {
  const ScalpMap map = haar::rasterize_scalp(half_square(), 8);
  Strands ragged = strands_at({{0, 0, 0}}, 4);
  ragged.add_strand(strands_at({{0.5f, 0, 0}}, 3).strand(0));
  REQUIRE_THAT(shape_error_of([&] { haar::build_hair_map(map, ragged); }), Catch::Contains("resample_arclength"));
  REQUIRE_THROWS_AS(haar::build_hair_map(map, Strands()), haar::ShapeError);
  const Strands strands = strands_at({{0, 0, 0}, {-0.5f, -0.5f, 0}});
  const haar::HairMap hair = haar::build_hair_map(map, strands);
  REQUIRE_THROWS_AS(haar::hair_strands_world(hair, map, strands, {map.index(7, 7)}), haar::ShapeError);
  REQUIRE_THROWS_AS(haar::hair_strands_local(hair, map, strands, {-1}), haar::ShapeError);
}

TEST_CASE("stratified jitter: seeded, one texel per cell, every offset drawn", "[scalp][hair_map]") {
  const ScalpMap map = haar::rasterize_scalp(half_square(), 16);
  const int P = 4, k = 4;
  haar::Rng r1 = haar::make_rng(42, "jitter"), r2 = haar::make_rng(42, "jitter"), r3 = haar::make_rng(43, "jitter");
  const haar::TexelSubsample a = haar::jitter_subsample(map, P, r1);
  REQUIRE(a.texel == haar::jitter_subsample(map, P, r2).texel);
  REQUIRE(a.texel != haar::jitter_subsample(map, P, r3).texel);
  REQUIRE(a.texel.size() == std::size_t(P * P));

  std::vector<int> offset_count(std::size_t(k * k), 0);
  const int draws = 500;
  for (int d = 0; d < draws; ++d) {
    const haar::TexelSubsample s = haar::jitter_subsample(map, P, r1);
    for (int ca = 0; ca < P; ++ca)
      for (int cc = 0; cc < P; ++cc) {
        const int t = s.texel[std::size_t(ca * P + cc)];
        const int row = t / 16, col = t % 16;
        REQUIRE(row / k == ca);
        REQUIRE(col / k == cc);
        REQUIRE(s.mask[std::size_t(ca * P + cc)] == (map.valid(t) ? 1 : 0));
        ++offset_count[std::size_t((row % k) * k + col % k)];
      }
    for (int t : s.valid_texels()) REQUIRE(map.valid(t));
  }
  const double expected = double(draws) * P * P / (k * k);  // 500 per offset
  for (int c : offset_count) REQUIRE(std::abs(c - expected) < 0.25 * expected);
}

TEST_CASE("patch size must divide the resolution", "[scalp][hair_map]") {
  const ScalpMap map = haar::rasterize_scalp(half_square(), 16);
  haar::Rng rng = haar::make_rng(1, "jitter");
  REQUIRE_THROWS_AS(haar::jitter_subsample(map, 5, rng), haar::ShapeError);
  REQUIRE_THROWS_AS(haar::jitter_subsample(map, 0, rng), haar::ShapeError);
  REQUIRE_THROWS_AS(haar::conservative_patch_mask(map, 3), haar::ShapeError);
}

TEST_CASE("conservative patch mask keeps the cells wholly on the scalp", "[scalp][hair_map]") {
  const ScalpMap map = haar::rasterize_scalp(half_square(), 16);
  const auto mask = haar::conservative_patch_mask(map, 4);
  // Cell (a, c) spans rows 4a…4a+3, cols 4c…4c+3; wholly inside row+col ≤ 15 iff a + c ≤ 2.
  for (int a = 0; a < 4; ++a)
    for (int c = 0; c < 4; ++c) REQUIRE(mask[std::size_t(a * 4 + c)] == (a + c <= 2 ? 1 : 0));
  haar::Rng rng = haar::make_rng(3, "jitter");
  for (int d = 0; d < 50; ++d) {
    const haar::TexelSubsample s = haar::jitter_subsample(map, 4, rng);
    for (std::size_t i = 0; i < mask.size(); ++i)
      if (mask[i]) REQUIRE(s.mask[i] == 1);
  }
}

TEST_CASE("scalp map cache: build, reuse, rebuild when corrupt or stale", "[scalp][cache]") {
  const TempDir dir;
  const TriMesh m = hemisphere(16, 5);
  const std::uint64_t fp = 0x1234abcdULL;
  const ScalpMap fresh = haar::rasterize_scalp(m, 32);
  const fs::path file = haar::scalp_map_cache_path(dir.path, fp, 32);

  REQUIRE(same_map(haar::load_or_build_scalp_map(m, 32, fp, dir.path), fresh));
  REQUIRE(fs::exists(file));
  const auto size = fs::file_size(file);
  const ino_t written = inode_of(file);
  REQUIRE(same_map(haar::load_or_build_scalp_map(m, 32, fp, dir.path), fresh));
  REQUIRE(inode_of(file) == written);  // loaded, not rewritten (atomic writes rename a new inode in)

  SECTION("flipped payload byte") {
    {
      std::fstream f(file, std::ios::in | std::ios::out | std::ios::binary);
      f.seekp(std::streamoff(size / 2));
      f.put('\x5a');
      f.seekp(std::streamoff(size / 2 + 1));
      f.put('\xa5');
    }
    REQUIRE(same_map(haar::load_or_build_scalp_map(m, 32, fp, dir.path), fresh));
    REQUIRE(fs::file_size(file) == size);
    const ino_t rebuilt = inode_of(file);
    REQUIRE(rebuilt != written);
    REQUIRE(same_map(haar::load_or_build_scalp_map(m, 32, fp, dir.path), fresh));
    REQUIRE(inode_of(file) == rebuilt);
  }
  SECTION("truncated file and garbage") {
    fs::resize_file(file, size / 3);
    REQUIRE(same_map(haar::load_or_build_scalp_map(m, 32, fp, dir.path), fresh));
    REQUIRE(fs::file_size(file) == size);
    std::ofstream(file, std::ios::binary) << "not a scalp map";
    REQUIRE(same_map(haar::load_or_build_scalp_map(m, 32, fp, dir.path), fresh));
  }
  SECTION("another scalp under the same fingerprint is stale") {
    TriMesh moved = m;
    moved.V.col(1).array() += 0.01f;
    REQUIRE(same_map(haar::load_or_build_scalp_map(moved, 32, fp, dir.path), haar::rasterize_scalp(moved, 32)));
  }
  SECTION("other resolutions and fingerprints get their own files") {
    const fs::path file16 = haar::scalp_map_cache_path(dir.path, fp, 16);
    REQUIRE(file16 != file);
    REQUIRE(haar::scalp_map_cache_path(dir.path, fp + 1, 32) != file);
    REQUIRE(same_map(haar::load_or_build_scalp_map(m, 16, fp, dir.path), haar::rasterize_scalp(m, 16)));
    REQUIRE(fs::exists(file16));
    REQUIRE(fs::exists(file));
  }
  SECTION("an unwritable cache directory only costs the cache") {
    const fs::path blocker = dir.path / "blocker";
    std::ofstream(blocker) << "x";  // a file where the directory should be
    REQUIRE(same_map(haar::load_or_build_scalp_map(m, 32, fp, blocker / "sub"), fresh));
  }
}

TEST_CASE("default cache dir honours HAAR_CACHE_DIR, then XDG_CACHE_HOME", "[scalp][cache]") {
  const auto saved = [](const char* n) {
    const char* v = std::getenv(n);
    return v ? std::optional<std::string>(v) : std::nullopt;
  };
  const auto restore = [](const char* n, const std::optional<std::string>& v) {
    if (v)
      ::setenv(n, v->c_str(), 1);
    else
      ::unsetenv(n);
  };
  const auto haar_dir = saved("HAAR_CACHE_DIR"), xdg = saved("XDG_CACHE_HOME");
  ::setenv("HAAR_CACHE_DIR", "/tmp/haar-a", 1);
  ::setenv("XDG_CACHE_HOME", "/tmp/xdg", 1);
  const fs::path a = haar::default_cache_dir();
  ::setenv("HAAR_CACHE_DIR", "", 1);
  const fs::path b = haar::default_cache_dir();
  restore("HAAR_CACHE_DIR", haar_dir);
  restore("XDG_CACHE_HOME", xdg);
  REQUIRE(a == fs::path("/tmp/haar-a"));
  REQUIRE(b == fs::path("/tmp/xdg/haar"));
}
