#include <catch2/catch.hpp>

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <random>
#include <string>
#include <tuple>
#include <unistd.h>

#include "haar/core/error.h"
#include "haar/geometry/head.h"
#include "haar/geometry/head_builder.h"
#include "haar/geometry/mesh_query.h"
#include "haar/geometry/strands.h"

#ifndef HAAR_SOURCE_DATA_DIR  // set by the build; the fallback serves runs from the source root
#define HAAR_SOURCE_DATA_DIR "data"
#endif

namespace fs = std::filesystem;
using haar::Head;
using haar::TriMesh;

namespace {

double signed_volume(const TriMesh& m) {
  double v = 0;
  for (Eigen::Index f = 0; f < m.num_faces(); ++f) {
    const Eigen::Vector3d a = m.V.row(m.F(f, 0)).cast<double>(), b = m.V.row(m.F(f, 1)).cast<double>(),
                          c = m.V.row(m.F(f, 2)).cast<double>();
    v += a.dot(b.cross(c)) / 6.0;
  }
  return v;
}

double uv_area(const TriMesh& m, Eigen::Index f) {
  const Eigen::Vector2d a = m.UV.row(m.F(f, 0)).cast<double>(), b = m.UV.row(m.F(f, 1)).cast<double>(),
                        c = m.UV.row(m.F(f, 2)).cast<double>();
  return 0.5 * ((b - a).x() * (c - a).y() - (b - a).y() * (c - a).x());
}

// Fraction of the points of a T x T linspace(-1, 1) grid that lie in some UV triangle.
double uv_coverage(const TriMesh& m, int t) {
  std::vector<char> hit(static_cast<std::size_t>(t * t), 0);
  const auto coord = [t](int i) { return -1.0 + 2.0 * i / (t - 1); };
  for (Eigen::Index f = 0; f < m.num_faces(); ++f) {
    std::array<Eigen::Vector2d, 3> p;
    for (int k = 0; k < 3; ++k) p[static_cast<std::size_t>(k)] = m.UV.row(m.F(f, k)).cast<double>();
    const Eigen::Vector2d lo = p[0].cwiseMin(p[1]).cwiseMin(p[2]), hi = p[0].cwiseMax(p[1]).cwiseMax(p[2]);
    const int i0 = std::max(0, static_cast<int>(std::floor((lo.x() + 1) / 2 * (t - 1))));
    const int i1 = std::min(t - 1, static_cast<int>(std::ceil((hi.x() + 1) / 2 * (t - 1))));
    const int j0 = std::max(0, static_cast<int>(std::floor((lo.y() + 1) / 2 * (t - 1))));
    const int j1 = std::min(t - 1, static_cast<int>(std::ceil((hi.y() + 1) / 2 * (t - 1))));
    for (int j = j0; j <= j1; ++j)
      for (int i = i0; i <= i1; ++i) {
        const Eigen::Vector2d q(coord(i), coord(j));
        bool in = true;
        for (int k = 0; k < 3 && in; ++k) {
          const Eigen::Vector2d e = p[static_cast<std::size_t>((k + 1) % 3)] - p[static_cast<std::size_t>(k)];
          const Eigen::Vector2d w = q - p[static_cast<std::size_t>(k)];
          in = e.x() * w.y() - e.y() * w.x() >= -1e-12;
        }
        if (in) hit[static_cast<std::size_t>(j * t + i)] = 1;
      }
  }
  return static_cast<double>(std::count(hit.begin(), hit.end(), 1)) / (t * t);
}

using Key = std::tuple<float, float, float>;

std::map<Key, int> position_index(const Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>& V) {
  std::map<Key, int> out;
  for (Eigen::Index i = 0; i < V.rows(); ++i) out.emplace(Key{V(i, 0), V(i, 1), V(i, 2)}, static_cast<int>(i));
  return out;
}

TriMesh unit_cube() {
  TriMesh m;
  m.V.resize(8, 3);
  for (int i = 0; i < 8; ++i) m.V.row(i) << float(i & 1), float((i >> 1) & 1), float(i >> 2);
  m.F.resize(12, 3);
  m.F << 0, 2, 1, 1, 2, 3,  // z = 0
      4, 5, 6, 5, 7, 6,     // z = 1
      0, 1, 4, 1, 5, 4,     // y = 0
      2, 6, 3, 3, 6, 7,     // y = 1
      0, 4, 2, 2, 4, 6,     // x = 0
      1, 3, 5, 3, 7, 5;     // x = 1
  return m;
}

TriMesh sphere(double radius, int lat, int lon) {
  TriMesh m;
  m.V.resize(2 + (lat - 1) * lon, 3);
  m.V.row(0) << 0.f, float(radius), 0.f;
  for (int i = 1; i < lat; ++i)
    for (int j = 0; j < lon; ++j) {
      const double t = M_PI * i / lat, p = 2 * M_PI * j / lon;
      m.V.row(1 + (i - 1) * lon + j) << float(radius * std::sin(t) * std::sin(p)), float(radius * std::cos(t)),
          float(radius * std::sin(t) * std::cos(p));
    }
  const int bottom = 1 + (lat - 1) * lon;
  m.V.row(bottom) << 0.f, float(-radius), 0.f;
  std::vector<Eigen::Vector3i> f;
  const auto id = [lon](int i, int j) { return 1 + (i - 1) * lon + (j % lon); };
  for (int j = 0; j < lon; ++j) f.emplace_back(0, id(1, j), id(1, j + 1));
  for (int i = 1; i + 1 < lat; ++i)
    for (int j = 0; j < lon; ++j) {
      f.emplace_back(id(i, j), id(i + 1, j), id(i + 1, j + 1));
      f.emplace_back(id(i, j), id(i + 1, j + 1), id(i, j + 1));
    }
  for (int j = 0; j < lon; ++j) f.emplace_back(id(lat - 1, j), bottom, id(lat - 1, j + 1));
  m.F.resize(static_cast<Eigen::Index>(f.size()), 3);
  for (std::size_t k = 0; k < f.size(); ++k) m.F.row(static_cast<Eigen::Index>(k)) = f[k].transpose();
  return m;
}

// Exhaustive reference for the tree: distance from p to the closest triangle, by projecting onto the
// plane and falling back to the edges.
double brute_distance(const TriMesh& m, const Eigen::Vector3d& p) {
  const auto seg = [&](const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
    const double t = std::clamp((p - a).dot(b - a) / (b - a).squaredNorm(), 0.0, 1.0);
    return (a + t * (b - a) - p).norm();
  };
  double best = 1e30;
  for (Eigen::Index f = 0; f < m.num_faces(); ++f) {
    const Eigen::Vector3d a = m.V.row(m.F(f, 0)).cast<double>(), b = m.V.row(m.F(f, 1)).cast<double>(),
                          c = m.V.row(m.F(f, 2)).cast<double>();
    const Eigen::Vector3d n = (b - a).cross(c - a).normalized();
    const Eigen::Vector3d q = p - n.dot(p - a) * n;
    const bool in = (b - a).cross(q - a).dot(n) >= 0 && (c - b).cross(q - b).dot(n) >= 0 && (a - c).cross(q - c).dot(n) >= 0;
    best = std::min(best, in ? std::abs(n.dot(p - a)) : std::min({seg(a, b), seg(b, c), seg(c, a)}));
  }
  return best;
}

fs::path temp_file(const std::string& name) {
  return fs::temp_directory_path() / ("haar_test_head_" + std::to_string(::getpid()) + "_" + name);
}

void write_text(const fs::path& p, const std::string& text) {
  std::ofstream(p, std::ios::binary) << text;
}

// A tetrahedron whose first face is the scalp; `scalp_face` and extra lines vary per case.
std::string tetra_obj(const std::string& scalp_face, const std::string& extra = "") {
  return "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nvt -1 -1\nvt 1 -1\nvt -1 1\n" + extra + "g scalp\n" + scalp_face +
         "\ng head\nf 1 3 2\nf 1 2 4\nf 1 4 3\n";
}

std::string load_error(const std::string& text) {
  const fs::path p = temp_file("bad.obj");
  write_text(p, text);
  try {
    haar::load_head_obj(p);
  } catch (const haar::IoError& e) {
    fs::remove(p);
    return e.what();
  }
  fs::remove(p);
  return "";
}

}  // namespace

TEST_CASE("default head is a closed, outward, mirror-symmetric bust", "[head]") {
  const Head head = haar::build_default_head();
  const TriMesh& m = head.mesh;
  CHECK(m.num_faces() >= 10000);
  CHECK(m.num_faces() <= 25000);
  CHECK(haar::is_closed_manifold(m));
  CHECK(signed_volume(m) > 0.01);  // outward orientation, and a bust-sized volume (m³)

  const std::map<Key, int> where = position_index(m.V);
  REQUIRE(where.size() == static_cast<std::size_t>(m.num_vertices()));
  int unmatched = 0;
  for (Eigen::Index i = 0; i < m.num_vertices(); ++i)
    if (!where.count(Key{-m.V(i, 0), m.V(i, 1), m.V(i, 2)})) ++unmatched;
  CHECK(unmatched == 0);

  // Frame: y up, face toward +z, cut at the bottom, shoulders about 0.2 m to each side at y = 1.42.
  const Eigen::RowVector3f lo = m.V.colwise().minCoeff(), hi = m.V.colwise().maxCoeff();
  CHECK(lo.y() == Approx(1.30).margin(1e-4));
  CHECK(hi.y() == Approx(1.888).margin(0.005));
  CHECK(hi.x() == Approx(0.21).margin(0.02));
  const haar::MeshBvh bvh(m);
  CHECK(bvh.inside({0.f, 1.75f, 0.f}));                          // middle of the head
  CHECK(bvh.inside({0.f, 1.55f, -0.01f}));                       // neck
  CHECK(bvh.inside({0.19f, 1.40f, 0.f}));                        // shoulder
  CHECK_FALSE(bvh.inside({0.12f, 1.55f, 0.f}));                  // beside the neck
  CHECK(bvh.signed_distance({0.f, 1.68f, 0.2f}) > 0.05f);        // in front of the face
  CHECK(bvh.closest_point({0.f, 1.67f, 0.3f}).point.z() > 0.12f);  // the nose sticks out

  CHECK_THROWS_AS(haar::build_default_head(haar::HeadBuildOptions{97}), haar::ShapeError);
}

TEST_CASE("default scalp sits where the Neural Haircut scalp is", "[head]") {
  const Head head = haar::build_default_head();
  const TriMesh& s = head.scalp;
  REQUIRE(s.has_uv());
  REQUIRE(head.scalp_to_head.size() == static_cast<std::size_t>(s.num_vertices()));
  for (Eigen::Index i = 0; i < s.num_vertices(); ++i)
    REQUIRE(s.V.row(i) == head.mesh.V.row(head.scalp_to_head[static_cast<std::size_t>(i)]));

  const Eigen::RowVector3f lo = s.V.colwise().minCoeff(), hi = s.V.colwise().maxCoeff();
  CHECK(hi.y() == Approx(1.88).margin(0.01));
  CHECK(lo.x() == Approx(-0.0991).margin(0.02));
  CHECK(hi.x() == Approx(0.1007).margin(0.02));
  CHECK(lo.y() == Approx(1.6820).margin(0.02));
  CHECK(hi.y() == Approx(1.8876).margin(0.02));
  CHECK(lo.z() == Approx(-0.1193).margin(0.02));
  CHECK(hi.z() == Approx(0.1083).margin(0.02));

  // Sample roots of final_scalp.obj lie on (or within a few mm of) the default scalp.
  const haar::MeshBvh scalp_bvh(s);
  for (const Eigen::Vector3f& root : {Eigen::Vector3f(-0.004f, 1.8775f, -0.0516f), Eigen::Vector3f(0.0992f, 1.7834f, -0.0391f),
                                      Eigen::Vector3f(-0.0728f, 1.8103f, 0.0640f)})
    CHECK(scalp_bvh.unsigned_distance(root) < 0.006f);
}

TEST_CASE("default scalp UVs follow the HAAR convention", "[head]") {
  const Head head = haar::build_default_head();
  const TriMesh& s = head.scalp;
  CHECK(s.UV.minCoeff() >= -1.f);
  CHECK(s.UV.maxCoeff() <= 1.f);
  int folded = 0;
  for (Eigen::Index f = 0; f < s.num_faces(); ++f)
    if (!(uv_area(s, f) > 0)) ++folded;
  CHECK(folded == 0);

  // Mirroring x negates v and keeps u.
  const std::map<Key, int> where = position_index(s.V);
  int asymmetric = 0;
  for (Eigen::Index i = 0; i < s.num_vertices(); ++i) {
    const auto it = where.find(Key{-s.V(i, 0), s.V(i, 1), s.V(i, 2)});
    if (it == where.end() || s.UV(it->second, 0) != s.UV(i, 0) || s.UV(it->second, 1) != -s.UV(i, 1)) ++asymmetric;
  }
  CHECK(asymmetric == 0);

  // u grows toward the back, v runs across (against x, which keeps the UV triangles counter-clockwise).
  Eigen::Index front = 0, nape = 0;
  s.V.col(2).maxCoeff(&front);
  s.V.col(1).minCoeff(&nape);
  CHECK(s.UV(front, 0) < -0.9f);
  CHECK(s.UV(nape, 0) > 0.9f);
  const auto corr = [&](int uv_col, int xyz_col) {
    const Eigen::ArrayXd a = s.UV.col(uv_col).cast<double>().array(), b = s.V.col(xyz_col).cast<double>().array();
    const Eigen::ArrayXd da = a - a.mean(), db = b - b.mean();
    return (da * db).sum() / std::sqrt((da * da).sum() * (db * db).sum());
  };
  CHECK(corr(0, 2) < -0.9);
  CHECK(corr(1, 0) < -0.9);

  CHECK(uv_coverage(s, 64) >= 0.85);
  CHECK(uv_coverage(s, 32) >= 0.80);
}

TEST_CASE("head OBJ save/load round trip", "[head]") {
  const Head head = haar::build_default_head();
  const fs::path p = temp_file("roundtrip.obj");
  haar::save_head_obj(p, head);
  CHECK(fs::file_size(p) < 2u * 1024 * 1024);
  const Head back = haar::load_head_obj(p);
  fs::remove(p);

  REQUIRE(back.mesh.num_vertices() == head.mesh.num_vertices());
  REQUIRE(back.mesh.num_faces() == head.mesh.num_faces());
  REQUIRE(back.scalp.num_vertices() == head.scalp.num_vertices());
  REQUIRE(back.scalp.num_faces() == head.scalp.num_faces());
  CHECK((back.mesh.V - head.mesh.V).cwiseAbs().maxCoeff() <= 1e-6f);
  CHECK((back.scalp.UV - head.scalp.UV).cwiseAbs().maxCoeff() <= 1e-6f);
  CHECK(back.mesh.F == head.mesh.F);
  CHECK(back.scalp.F == head.scalp.F);
  CHECK(back.scalp_to_head == head.scalp_to_head);
  CHECK(back.source == p.string());
  // Numbers are written exactly, so caches keyed by the fingerprint survive a save/load.
  CHECK(haar::head_fingerprint(back) == haar::head_fingerprint(head));
  Head moved = head;
  moved.mesh.V(5, 1) += 1e-4f;
  CHECK(haar::head_fingerprint(moved) != haar::head_fingerprint(head));

  Head broken = head;
  broken.scalp.F(0, 0) = broken.scalp.F(0, 1);
  CHECK_THROWS_AS(haar::save_head_obj(temp_file("broken.obj"), broken), haar::ShapeError);
  CHECK_FALSE(fs::exists(temp_file("broken.obj")));
}

TEST_CASE("data/head/default_head.obj is the current default head", "[head]") {
  // Regenerate with save_head_obj(path, build_default_head()) when the builder changes.
  const Head file = haar::load_head_obj(fs::path(HAAR_SOURCE_DATA_DIR) / "head" / "default_head.obj");
  const Head built = haar::build_default_head();
  REQUIRE(file.mesh.num_vertices() == built.mesh.num_vertices());
  REQUIRE(file.scalp.num_vertices() == built.scalp.num_vertices());
  CHECK(file.mesh.F == built.mesh.F);
  CHECK(file.scalp.F == built.scalp.F);
  CHECK((file.mesh.V - built.mesh.V).cwiseAbs().maxCoeff() <= 1e-6f);
  CHECK((file.scalp.UV - built.scalp.UV).cwiseAbs().maxCoeff() <= 1e-6f);
}

TEST_CASE("load_head_obj reads polygons, relative indices and seams", "[head]") {
  const fs::path p = temp_file("quad.obj");
  // A closed box whose top is a UV'd quad (split into a fan), written with relative indices in part.
  write_text(p,
             "# box\nv 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n"
             "vt -1 -1\nvt 1 -1\nvt 1 1\nvt -1 1.00005\n"
             "o box\ng scalp\nf -4/-4 -3/-3 -2/-2 -1/-1\ng head other\n"
             "f 1 4 3 2\nf 1 2 6 5\nf 2/1 3 7 6\nf 3 4 8 7\nf 4 1 5 8\n");
  const Head h = haar::load_head_obj(p);
  fs::remove(p);
  CHECK(h.mesh.num_faces() == 12);
  CHECK(h.scalp.num_faces() == 2);
  CHECK(h.scalp.num_vertices() == 4);
  CHECK(haar::is_closed_manifold(h.mesh));
  CHECK(h.scalp.UV.maxCoeff() == 1.f);  // the small excursion is clamped
  CHECK(h.scalp_to_head == std::vector<int>{4, 5, 6, 7});
  CHECK(signed_volume(h.mesh) == Approx(1.0));
}

TEST_CASE("load_head_obj rejects malformed heads with a clear message", "[head]") {
  using Catch::Matchers::Contains;
  CHECK_THAT(load_error("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n"), Contains("no group named 'scalp'"));
  CHECK_THAT(load_error(tetra_obj("f 2/1 3/2 5/3")), Contains("out of range"));
  CHECK_THAT(load_error(tetra_obj("f 2/1 3/2 0/3")), Contains("malformed vertex index"));
  CHECK_THAT(load_error(tetra_obj("f 2/1 3/2 4/3", "v nan 0 0\n")), Contains("non-finite"));
  CHECK_THAT(load_error(tetra_obj("f 2 3 4")), Contains("without texture coordinates"));
  CHECK_THAT(load_error(tetra_obj("f 2/1 3/2 4/4", "vt 0.5 1.2\n")), Contains("outside [-1, 1]"));
  CHECK_THAT(load_error(tetra_obj("f 2/1 3/2 4/9")), Contains("texture index 9 out of range"));
  CHECK_THAT(load_error(tetra_obj("f 2/1 3/2")), Contains("at least 3"));
  CHECK_THAT(load_error(tetra_obj("f 2/1 3/2 4/3", "v 1 2\n")), Contains(":8:"));  // names the line
  CHECK(load_error(tetra_obj("f 2/1 3/2 4/3")).empty());
  CHECK_THROWS_AS(haar::load_head_obj(temp_file("missing.obj")), haar::IoError);
}

TEST_CASE("is_closed_manifold detects holes and flipped faces", "[head]") {
  TriMesh cube = unit_cube();
  CHECK(haar::is_closed_manifold(cube));
  CHECK(signed_volume(cube) == Approx(1.0));
  TriMesh flipped = cube;
  std::swap(flipped.F(3, 1), flipped.F(3, 2));
  CHECK_FALSE(haar::is_closed_manifold(flipped));
  TriMesh open = cube;
  open.F.conservativeResize(11, 3);
  CHECK_FALSE(haar::is_closed_manifold(open));
}

TEST_CASE("MeshBvh gives exact distances and sides on a cube", "[head]") {
  const haar::MeshBvh bvh(unit_cube());
  struct Case {
    Eigen::Vector3f p;
    float sd;
  };
  for (const Case& c : {Case{{0.5f, 0.5f, 0.5f}, -0.5f}, Case{{0.5f, 0.5f, 0.9f}, -0.1f}, Case{{0.2f, 0.9f, 0.5f}, -0.1f},
                        Case{{2.f, 0.5f, 0.5f}, 1.f}, Case{{0.5f, -0.25f, 0.5f}, 0.25f},
                        Case{{1.5f, 1.5f, 0.5f}, std::sqrt(0.5f)}, Case{{2.f, 2.f, 2.f}, std::sqrt(3.f)},
                        Case{{-1.f, 0.5f, -1.f}, std::sqrt(2.f)}}) {
    CHECK(bvh.signed_distance(c.p) == Approx(c.sd).margin(1e-5));
    CHECK(bvh.unsigned_distance(c.p) == Approx(std::abs(c.sd)).margin(1e-5));
    CHECK(bvh.inside(c.p) == (c.sd < 0));
  }
  const haar::ClosestPoint cp = bvh.closest_point({2.f, 2.f, 2.f});
  CHECK((cp.point - Eigen::Vector3f(1, 1, 1)).norm() < 1e-6f);
  CHECK(cp.distance == Approx(std::sqrt(3.f)));
  CHECK(bvh.closest_point({0.5f, 0.5f, -3.f}).face <= 1);  // a z = 0 face
}

TEST_CASE("MeshBvh agrees with brute force on a sphere", "[head]") {
  const TriMesh m = sphere(1.0, 24, 48);
  REQUIRE(haar::is_closed_manifold(m));
  const haar::MeshBvh bvh(m);
  std::mt19937 rng(7);
  std::uniform_real_distribution<float> box(-1.6f, 1.6f);
  const double sagitta = 1.0 - std::cos(M_PI / 24);  // how far the facets sink below the sphere
  for (int i = 0; i < 300; ++i) {
    const Eigen::Vector3f p(box(rng), box(rng), box(rng));
    const double r = p.cast<double>().norm();
    CHECK(bvh.unsigned_distance(p) == Approx(brute_distance(m, p.cast<double>())).margin(1e-5));
    if (std::abs(r - 1.0) > sagitta) CHECK(bvh.inside(p) == (r < 1.0));
    CHECK(std::abs(std::abs(bvh.signed_distance(p)) - std::abs(r - 1.0)) <= sagitta + 1e-6);
  }
}

TEST_CASE("head SDF cache: built once, read back identical, rebuilt when damaged or for another mesh", "[head][cache]") {
  const fs::path dir = temp_file("sdf_cache");
  fs::remove_all(dir);
  const TriMesh m = sphere(1.0, 12, 24);
  const haar::HeadSdf fresh(m, 0.1f, 0.2f);
  const std::filesystem::path file = haar::head_sdf_cache_path(dir, m, 0.1f, 0.2f);
  const auto same = [&](const haar::HeadSdf& s) {
    return s.values() == fresh.values() && s.dims() == fresh.dims() && s.origin() == fresh.origin() && s.voxel() == fresh.voxel();
  };
  REQUIRE(same(haar::load_or_build_head_sdf(m, dir, 0.1f, 0.2f)));
  REQUIRE(std::filesystem::exists(file));
  const auto size = std::filesystem::file_size(file);
  const haar::HeadSdf loaded = haar::load_or_build_head_sdf(m, dir, 0.1f, 0.2f);
  CHECK(same(loaded));
  CHECK(loaded(Eigen::Vector3f(0.3f, 0.2f, 0.1f)) == fresh(Eigen::Vector3f(0.3f, 0.2f, 0.1f)));

  // Damage is detected (checksum, size), the field rebuilt and the file rewritten.
  {
    std::fstream f(file, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(std::streamoff(size - 8));
    f.put('\x5a');
  }
  CHECK(same(haar::load_or_build_head_sdf(m, dir, 0.1f, 0.2f)));
  std::filesystem::resize_file(file, size / 2);
  CHECK(same(haar::load_or_build_head_sdf(m, dir, 0.1f, 0.2f)));
  CHECK(std::filesystem::file_size(file) == size);

  // Another mesh or grid gets its own file and its own field.
  TriMesh moved = m;
  moved.V.col(0).array() += 0.05f;
  CHECK(haar::head_sdf_cache_path(dir, moved, 0.1f, 0.2f) != file);
  CHECK(haar::head_sdf_cache_path(dir, m, 0.05f, 0.2f) != file);
  CHECK(haar::load_or_build_head_sdf(moved, dir, 0.1f, 0.2f).values() == haar::HeadSdf(moved, 0.1f, 0.2f).values());

  // Bad settings are refused as by the constructor; an unwritable cache only costs the cache.
  CHECK_THROWS_AS(haar::load_or_build_head_sdf(m, dir, 0.f, 0.2f), haar::ShapeError);
  write_text(dir / "blocker", "x");
  CHECK(same(haar::load_or_build_head_sdf(m, dir / "blocker" / "sub", 0.1f, 0.2f)));
  fs::remove_all(dir);
}

TEST_CASE("HeadSdf matches the exact signed distance", "[head]") {
  const float voxel = 0.05f;
  std::mt19937 rng(3);
  for (const TriMesh& m : {sphere(1.0, 24, 48), unit_cube()}) {
    const haar::MeshBvh bvh(m);
    const haar::HeadSdf sdf(m, voxel, 0.2f);
    const Eigen::RowVector3f lo = m.V.colwise().minCoeff(), hi = m.V.colwise().maxCoeff();
    std::uniform_real_distribution<float> t(-0.15f, 1.15f);
    std::vector<float> xyz, out;
    for (int i = 0; i < 400; ++i) {
      const Eigen::Vector3f p = lo.transpose() + Eigen::Vector3f(t(rng), t(rng), t(rng)).cwiseProduct((hi - lo).transpose());
      const float exact = bvh.signed_distance(p);
      // Near the surface (away from the kinks of the medial axis) interpolation is within half a voxel.
      if (std::abs(exact) < 4 * voxel) CHECK(std::abs(sdf(p) - exact) <= 0.5f * voxel);
      CHECK(std::abs(sdf(p) - exact) <= 0.87f * voxel);
      if (std::abs(exact) > voxel) CHECK((sdf(p) < 0) == (exact < 0));
      xyz.insert(xyz.end(), p.data(), p.data() + 3);
    }
    out.resize(xyz.size() / 3);
    sdf.query(xyz.data(), out.size(), out.data());
    for (std::size_t i = 0; i < out.size(); ++i) CHECK(out[i] == sdf(Eigen::Map<const Eigen::Vector3f>(&xyz[3 * i])));
    // Far outside the grid the value is an upper bound that grows with the distance.
    const Eigen::Vector3f far(5.f, 0.5f, 0.5f);
    CHECK(sdf(far) >= bvh.signed_distance(far) - 0.5f * voxel);
    CHECK(sdf(far) <= bvh.signed_distance(far) + 0.5f);
  }
  // Near a smooth surface the gradient is the unit outward normal.
  const haar::HeadSdf ball(sphere(1.0, 48, 96), 0.04f);
  for (const Eigen::Vector3f& p : {Eigen::Vector3f(0.f, 1.01f, 0.f), Eigen::Vector3f(0.6f * 0.98f, -0.55f * 0.98f, 0.58f * 0.98f)}) {
    const Eigen::Vector3f g = ball.gradient(p);
    CHECK(g.norm() == Approx(1.0).margin(0.05));
    CHECK(g.normalized().dot(p.normalized()) > 0.995f);
  }
  CHECK(ball.gradient({3.f, 0.f, 0.f}).x() > 0.99f);
}

TEST_CASE("penetration_fraction counts strand points inside", "[head]") {
  const haar::HeadSdf sdf(unit_cube(), 0.05f, 0.2f);
  haar::Strands strands;
  const float inner[] = {0.5f, 0.5f, 0.5f, 0.5f, 0.5f, 0.7f, 0.5f, 1.5f, 0.5f, 0.5f, 2.0f, 0.5f};
  const float outer[] = {-1.f, 0.5f, 0.5f, 0.3f, 0.3f, 0.3f, 0.2f, 0.2f, 0.2f, 1.5f, 1.5f, 1.5f};
  strands.add_strand(inner, 4);
  strands.add_strand(outer, 4);
  CHECK(haar::penetration_fraction(strands, sdf) == Approx(0.5));
  CHECK(haar::penetration_fraction(haar::Strands(), sdf) == 0.0);

  // On the default head: strands leaving the scalp along the outward normal stay out, strands
  // pushed into the head are inside except where they start.
  const Head head = haar::build_default_head();
  const haar::HeadSdf head_sdf(head.mesh, 0.008f);
  haar::Strands out_strands, in_strands;
  for (Eigen::Index v = 0; v < head.scalp.num_vertices(); v += 37) {
    const Eigen::Vector3f root = head.scalp.V.row(v).transpose();
    const Eigen::Vector3f n = head_sdf.gradient(root).normalized();
    haar::RowMatrix3f out(10, 3), in(10, 3);
    for (int k = 0; k < 10; ++k) {
      out.row(k) = (root + (0.005f + 0.01f * k) * n).transpose();
      in.row(k) = (root - (0.005f + 0.005f * k) * n).transpose();
    }
    out_strands.add_strand(out);
    in_strands.add_strand(in);
  }
  CHECK(haar::penetration_fraction(out_strands, head_sdf) == 0.0);
  CHECK(haar::penetration_fraction(in_strands, head_sdf) >= 0.95);
}
