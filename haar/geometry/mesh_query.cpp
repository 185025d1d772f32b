#include "haar/geometry/mesh_query.h"

#include <spdlog/spdlog.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <numeric>
#include <string>
#include <unordered_map>

#include "haar/core/cache_file.h"
#include "haar/core/error.h"
#include "haar/geometry/strands.h"

namespace haar {
namespace {

using Vec3 = Eigen::Vector3d;
constexpr double kInf = std::numeric_limits<double>::infinity();

// The part of a triangle a closest point lies on; it selects the pseudonormal that decides the sign.
enum class Feature : unsigned char { kFace, kVertex0, kVertex1, kVertex2, kEdge01, kEdge12, kEdge20 };

struct TriHit {
  Vec3 point;
  Feature feature;
};

TriHit closest_on_segment(const Vec3& p, const Vec3& a, const Vec3& b, Feature at_a, Feature at_b, Feature inner) {
  const Vec3 ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? (p - a).dot(ab) / len2 : 0.0;
  if (t <= 0) return {a, at_a};
  if (t >= 1) return {b, at_b};
  return {a + t * ab, inner};
}

// Voronoi-region walk (Ericson, Real-Time Collision Detection, 5.1.5): the signs of a few dot products
// say which vertex, edge or the interior is closest, without projecting onto every edge.
TriHit closest_on_triangle(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return {a, Feature::kVertex0};
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return {b, Feature::kVertex1};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return {a + (d1 / (d1 - d3)) * ab, Feature::kEdge01};
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return {c, Feature::kVertex2};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return {a + (d2 / (d2 - d6)) * ac, Feature::kEdge20};
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && d4 - d3 >= 0 && d5 - d6 >= 0)
    return {b + ((d4 - d3) / ((d4 - d3) + (d5 - d6))) * (c - b), Feature::kEdge12};
  const double denom = va + vb + vc;
  if (!(denom > 0)) {
    // Degenerate (collinear) triangle: the answer lies on one of its edges.
    TriHit best = closest_on_segment(p, a, b, Feature::kVertex0, Feature::kVertex1, Feature::kEdge01);
    for (const TriHit& h : {closest_on_segment(p, b, c, Feature::kVertex1, Feature::kVertex2, Feature::kEdge12),
                            closest_on_segment(p, c, a, Feature::kVertex2, Feature::kVertex0, Feature::kEdge20)})
      if ((h.point - p).squaredNorm() < (best.point - p).squaredNorm()) best = h;
    return best;
  }
  return {a + (vb / denom) * ab + (vc / denom) * ac, Feature::kFace};
}

Vec3 normalized_or_zero(const Vec3& v) {
  const double n = v.norm();
  return n > 0 ? Vec3(v / n) : Vec3::Zero();
}

std::uint64_t edge_key(int a, int b) {
  return (static_cast<std::uint64_t>(static_cast<std::uint32_t>(a)) << 32) | static_cast<std::uint32_t>(b);
}

}  // namespace

bool is_closed_manifold(const TriMesh& mesh) {
  if (mesh.num_faces() == 0) return false;
  std::vector<std::uint64_t> directed;
  directed.reserve(static_cast<std::size_t>(3 * mesh.num_faces()));
  for (Eigen::Index f = 0; f < mesh.num_faces(); ++f) {
    const int a = mesh.F(f, 0), b = mesh.F(f, 1), c = mesh.F(f, 2);
    for (int v : {a, b, c})
      if (v < 0 || v >= mesh.num_vertices()) return false;
    if (a == b || b == c || c == a) return false;
    directed.push_back(edge_key(a, b));
    directed.push_back(edge_key(b, c));
    directed.push_back(edge_key(c, a));
  }
  std::sort(directed.begin(), directed.end());
  // A repeated directed edge means two faces agree in direction (inconsistent orientation) or more than
  // two faces meet; a missing reverse edge means a hole.
  if (std::adjacent_find(directed.begin(), directed.end()) != directed.end()) return false;
  for (std::uint64_t e : directed) {
    const std::uint64_t reverse = (e << 32) | (e >> 32);
    if (!std::binary_search(directed.begin(), directed.end(), reverse)) return false;
  }
  return true;
}

struct MeshBvh::Impl {
  struct Tri {
    Vec3 a, b, c;
    Vec3 normal;  // unit, or zero for a degenerate triangle
    int face;
  };
  // Nodes in depth-first order: an inner node's left child follows it, `right` names the other one.
  struct Node {
    Vec3 lo, hi;
    int right_or_first;
    int count;  // > 0: leaf holding tris [right_or_first, right_or_first + count)
  };
  struct Hit {
    Vec3 point;
    double dist2;
    int tri;  // index into tris, -1 when nothing was closer than the bound
    Feature feature;
  };

  std::vector<Tri> tris;
  std::vector<Node> nodes;
  std::vector<Eigen::Vector3i> faces;
  std::vector<Vec3> face_normal, edge_normal, vertex_normal;  // edge_normal: 3 per face (01, 12, 20)

  explicit Impl(const TriMesh& mesh);
  int build(int begin, int end, std::vector<Vec3>& centroids);
  Hit closest(const Vec3& p, double bound2) const;
  bool inside(const Vec3& p, const Hit& h) const;
};

MeshBvh::Impl::Impl(const TriMesh& mesh) {
  const Eigen::Index nv = mesh.num_vertices(), nf = mesh.num_faces();
  if (nf == 0) throw ShapeError("MeshBvh: mesh has no faces");
  faces.resize(static_cast<std::size_t>(nf));
  tris.resize(static_cast<std::size_t>(nf));
  face_normal.resize(static_cast<std::size_t>(nf));
  vertex_normal.assign(static_cast<std::size_t>(nv), Vec3::Zero());
  std::vector<Vec3> centroids(static_cast<std::size_t>(nf));
  std::unordered_map<std::uint64_t, Vec3> edge_sum;
  edge_sum.reserve(static_cast<std::size_t>(3 * nf));

  auto vertex = [&](int i) { return Vec3(mesh.V.row(i).cast<double>().transpose()); };
  for (Eigen::Index f = 0; f < nf; ++f) {
    const Eigen::Vector3i idx = mesh.F.row(f).transpose();
    for (int k = 0; k < 3; ++k)
      if (idx[k] < 0 || idx[k] >= nv)
        throw ShapeError("MeshBvh: face " + std::to_string(f) + " has vertex index " + std::to_string(idx[k]) +
                         " outside [0, " + std::to_string(nv) + ")");
    const std::size_t fs = static_cast<std::size_t>(f);
    faces[fs] = idx;
    const Vec3 p[3] = {vertex(idx[0]), vertex(idx[1]), vertex(idx[2])};
    const Vec3 n = normalized_or_zero((p[1] - p[0]).cross(p[2] - p[0]));
    tris[fs] = {p[0], p[1], p[2], n, static_cast<int>(f)};
    centroids[fs] = (p[0] + p[1] + p[2]) / 3.0;
    face_normal[fs] = n;
    for (int k = 0; k < 3; ++k) {
      const Vec3 e1 = normalized_or_zero(p[(k + 1) % 3] - p[k]), e2 = normalized_or_zero(p[(k + 2) % 3] - p[k]);
      const double angle = std::acos(std::clamp(e1.dot(e2), -1.0, 1.0));
      vertex_normal[static_cast<std::size_t>(idx[k])] += angle * n;
      const int u = idx[k], w = idx[(k + 1) % 3];
      edge_sum.try_emplace(edge_key(std::min(u, w), std::max(u, w)), Vec3::Zero()).first->second += n;
    }
  }
  edge_normal.resize(static_cast<std::size_t>(3 * nf));
  for (std::size_t f = 0; f < faces.size(); ++f)
    for (int k = 0; k < 3; ++k) {
      const int u = faces[f][k], w = faces[f][(k + 1) % 3];
      edge_normal[3 * f + static_cast<std::size_t>(k)] = edge_sum[edge_key(std::min(u, w), std::max(u, w))];
    }
  // Pseudonormals only enter through the sign of a dot product, so they need no normalisation.
  nodes.reserve(static_cast<std::size_t>(2 * nf));
  build(0, static_cast<int>(nf), centroids);
}

int MeshBvh::Impl::build(int begin, int end, std::vector<Vec3>& centroids) {
  Vec3 lo = Vec3::Constant(kInf), hi = Vec3::Constant(-kInf);
  Vec3 clo = lo, chi = hi;
  for (int i = begin; i < end; ++i) {
    const Tri& t = tris[static_cast<std::size_t>(i)];
    lo = lo.cwiseMin(t.a).cwiseMin(t.b).cwiseMin(t.c);
    hi = hi.cwiseMax(t.a).cwiseMax(t.b).cwiseMax(t.c);
    clo = clo.cwiseMin(centroids[static_cast<std::size_t>(i)]);
    chi = chi.cwiseMax(centroids[static_cast<std::size_t>(i)]);
  }
  const int index = static_cast<int>(nodes.size());
  nodes.push_back({lo, hi, 0, 0});
  int axis = 0;
  (chi - clo).maxCoeff(&axis);
  constexpr int kLeafSize = 4;
  if (end - begin <= kLeafSize || !(chi[axis] > clo[axis])) {
    nodes[static_cast<std::size_t>(index)].right_or_first = begin;
    nodes[static_cast<std::size_t>(index)].count = end - begin;
    return index;
  }
  // Median split keeps the tree balanced (depth ~log2 n), which bounds the traversal stack.
  const int mid = (begin + end) / 2;
  std::vector<int> order(static_cast<std::size_t>(end - begin));
  std::iota(order.begin(), order.end(), begin);
  std::nth_element(order.begin(), order.begin() + (mid - begin), order.end(), [&](int x, int y) {
    return centroids[static_cast<std::size_t>(x)][axis] < centroids[static_cast<std::size_t>(y)][axis];
  });
  std::vector<Tri> sorted_tris;
  std::vector<Vec3> sorted_centroids;
  sorted_tris.reserve(order.size());
  sorted_centroids.reserve(order.size());
  for (int i : order) {
    sorted_tris.push_back(tris[static_cast<std::size_t>(i)]);
    sorted_centroids.push_back(centroids[static_cast<std::size_t>(i)]);
  }
  std::copy(sorted_tris.begin(), sorted_tris.end(), tris.begin() + begin);
  std::copy(sorted_centroids.begin(), sorted_centroids.end(), centroids.begin() + begin);
  build(begin, mid, centroids);
  const int right = build(mid, end, centroids);
  nodes[static_cast<std::size_t>(index)].right_or_first = right;
  return index;
}

namespace {

double box_dist2(const Vec3& p, const Vec3& lo, const Vec3& hi) {
  const Vec3 d = (lo - p).cwiseMax(p - hi).cwiseMax(0.0);
  return d.squaredNorm();
}

}  // namespace

MeshBvh::Impl::Hit MeshBvh::Impl::closest(const Vec3& p, double bound2) const {
  Hit best{Vec3::Zero(), bound2, -1, Feature::kFace};
  std::array<std::pair<int, double>, 96> stack;
  int top = 0;
  stack[top++] = {0, box_dist2(p, nodes[0].lo, nodes[0].hi)};
  while (top > 0) {
    const auto [n, d2] = stack[--top];
    if (d2 >= best.dist2) continue;
    const Node& node = nodes[static_cast<std::size_t>(n)];
    if (node.count > 0) {
      for (int i = node.right_or_first; i < node.right_or_first + node.count; ++i) {
        const Tri& t = tris[static_cast<std::size_t>(i)];
        const double plane = t.normal.dot(p - t.a);  // the plane is never farther than the triangle
        if (plane * plane >= best.dist2) continue;
        const TriHit h = closest_on_triangle(p, t.a, t.b, t.c);
        const double dist2 = (h.point - p).squaredNorm();
        if (dist2 < best.dist2) best = {h.point, dist2, i, h.feature};
      }
      continue;
    }
    const int l = n + 1, r = node.right_or_first;
    const Node& nl = nodes[static_cast<std::size_t>(l)];
    const Node& nr = nodes[static_cast<std::size_t>(r)];
    const double dl = box_dist2(p, nl.lo, nl.hi), dr = box_dist2(p, nr.lo, nr.hi);
    // Push the farther child first so the nearer one is searched first and tightens the bound.
    if (dl <= dr) {
      if (dr < best.dist2) stack[top++] = {r, dr};
      if (dl < best.dist2) stack[top++] = {l, dl};
    } else {
      if (dl < best.dist2) stack[top++] = {l, dl};
      if (dr < best.dist2) stack[top++] = {r, dr};
    }
  }
  return best;
}

bool MeshBvh::Impl::inside(const Vec3& p, const Hit& h) const {
  if (h.tri < 0 || h.dist2 <= 0) return false;
  const Tri& t = tris[static_cast<std::size_t>(h.tri)];
  const std::size_t f = static_cast<std::size_t>(t.face);
  Vec3 n = face_normal[f];
  switch (h.feature) {
    case Feature::kFace: break;
    case Feature::kVertex0: n = vertex_normal[static_cast<std::size_t>(faces[f][0])]; break;
    case Feature::kVertex1: n = vertex_normal[static_cast<std::size_t>(faces[f][1])]; break;
    case Feature::kVertex2: n = vertex_normal[static_cast<std::size_t>(faces[f][2])]; break;
    case Feature::kEdge01: n = edge_normal[3 * f]; break;
    case Feature::kEdge12: n = edge_normal[3 * f + 1]; break;
    case Feature::kEdge20: n = edge_normal[3 * f + 2]; break;
  }
  return (p - h.point).dot(n) < 0;
}

MeshBvh::MeshBvh(const TriMesh& mesh) : impl_(std::make_shared<const Impl>(mesh)) {}

ClosestPoint MeshBvh::closest_point(const Eigen::Vector3f& p) const {
  const Impl::Hit h = impl_->closest(p.cast<double>(), kInf);
  ClosestPoint out;
  out.point = h.point.cast<float>();
  out.face = impl_->tris[static_cast<std::size_t>(h.tri)].face;
  out.distance = static_cast<float>(std::sqrt(h.dist2));
  return out;
}

float MeshBvh::unsigned_distance(const Eigen::Vector3f& p) const {
  return static_cast<float>(std::sqrt(impl_->closest(p.cast<double>(), kInf).dist2));
}

bool MeshBvh::inside(const Eigen::Vector3f& p) const {
  const Vec3 q = p.cast<double>();
  return impl_->inside(q, impl_->closest(q, kInf));
}

float MeshBvh::signed_distance(const Eigen::Vector3f& p) const {
  const Vec3 q = p.cast<double>();
  const Impl::Hit h = impl_->closest(q, kInf);
  const double d = std::sqrt(h.dist2);
  return static_cast<float>(impl_->inside(q, h) ? -d : d);
}

void HeadSdf::lay_out_grid(const TriMesh& mesh, float voxel, float margin) {
  voxel_ = voxel;
  inv_voxel_ = 1.f / voxel;
  const Eigen::Vector3f lo = mesh.V.colwise().minCoeff().transpose();
  const Eigen::Vector3f hi = mesh.V.colwise().maxCoeff().transpose();
  for (int a = 0; a < 3; ++a) {
    const int cells = static_cast<int>(std::ceil((hi[a] - lo[a] + 2 * margin) / voxel - 1e-4f));
    dims_[a] = kCoarse * std::max(1, (cells + kCoarse - 1) / kCoarse) + 1;  // coarse nodes land on fine ones
    // Centring the grid on the box keeps a mirror-symmetric mesh's field symmetric.
    origin_[a] = 0.5f * (lo[a] + hi[a]) - 0.5f * voxel * static_cast<float>(dims_[a] - 1);
    upper_[a] = origin_[a] + voxel * static_cast<float>(dims_[a] - 1);
  }
}

HeadSdf::HeadSdf(const TriMesh& mesh, float voxel, float margin) {
  if (!(voxel > 0) || !(margin >= 0))
    throw ShapeError("HeadSdf: voxel must be > 0 and margin >= 0 (got " + std::to_string(voxel) + ", " + std::to_string(margin) + ")");
  const MeshBvh bvh(mesh);
  const MeshBvh::Impl& tree = *bvh.impl_;
  lay_out_grid(mesh, voxel, margin);
  const auto node = [&](int x, int y, int z) {
    return Vec3(origin_[0] + double(voxel) * x, origin_[1] + double(voxel) * y, origin_[2] + double(voxel) * z);
  };

  // Pass 1: exact values on the coarse grid. The distance is 1-Lipschitz, so the finished neighbour one
  // coarse step away bounds each node's distance and lets the tree discard most triangles.
  const Eigen::Vector3i cd = (dims_.array() - 1) / kCoarse + 1;
  const double hc = double(kCoarse) * voxel;
  const std::size_t cnx = static_cast<std::size_t>(cd[0]), cnxy = cnx * static_cast<std::size_t>(cd[1]);
  std::vector<double> coarse(cnxy * static_cast<std::size_t>(cd[2]));
  std::vector<int> coarse_tri(coarse.size());
  std::size_t i = 0;
  for (int z = 0; z < cd[2]; ++z)
    for (int y = 0; y < cd[1]; ++y)
      for (int x = 0; x < cd[0]; ++x, ++i) {
        const Vec3 p = node(kCoarse * x, kCoarse * y, kCoarse * z);
        double bound = kInf;
        if (x > 0) bound = std::abs(coarse[i - 1]);
        else if (y > 0) bound = std::abs(coarse[i - cnx]);
        else if (z > 0) bound = std::abs(coarse[i - cnxy]);
        bound = (bound + hc) * (1 + 1e-9);
        MeshBvh::Impl::Hit h = tree.closest(p, bound * bound);
        if (h.tri < 0) h = tree.closest(p, kInf);
        const double d = std::sqrt(h.dist2);
        coarse[i] = tree.inside(p, h) ? -d : d;
        coarse_tri[i] = h.tri;
      }

  // Pass 2: fine nodes. Trilinear interpolation of a 1-Lipschitz function errs by at most the weighted
  // distance to the cell corners, so beyond that error plus the band the interpolated sign is certain
  // and the distance is taken to the closest of the triangles nearest to the cell's corners (an upper
  // bound, exact wherever the closest point moves smoothly). Nodes nearer the surface get the exact
  // tree query, seeded with that bound so that it searches a small ball.
  const double band = kExactBand * voxel;
  const std::size_t nx = static_cast<std::size_t>(dims_[0]), nxy = nx * static_cast<std::size_t>(dims_[1]);
  values_.resize(nxy * static_cast<std::size_t>(dims_[2]));
  i = 0;
  for (int z = 0; z < dims_[2]; ++z)
    for (int y = 0; y < dims_[1]; ++y)
      for (int x = 0; x < dims_[0]; ++x, ++i) {
        const int cx = std::min(x / kCoarse, cd[0] - 2), cy = std::min(y / kCoarse, cd[1] - 2),
                  cz = std::min(z / kCoarse, cd[2] - 2);
        const int rx = x - kCoarse * cx, ry = y - kCoarse * cy, rz = z - kCoarse * cz;
        const std::size_t c0 = static_cast<std::size_t>(cx) + cnx * static_cast<std::size_t>(cy) +
                               cnxy * static_cast<std::size_t>(cz);
        if (rx % kCoarse == 0 && ry % kCoarse == 0 && rz % kCoarse == 0) {
          const std::size_t c = c0 + static_cast<std::size_t>(rx / kCoarse) + cnx * static_cast<std::size_t>(ry / kCoarse) +
                                cnxy * static_cast<std::size_t>(rz / kCoarse);
          values_[i] = static_cast<float>(coarse[c]);
          continue;
        }
        const double tx = double(rx) / kCoarse, ty = double(ry) / kCoarse, tz = double(rz) / kCoarse;
        const Vec3 p = node(x, y, z);
        double interp = 0, ub2 = kInf;
        std::array<int, 8> seen{};
        int num_seen = 0;
        for (int k = 0; k < 8; ++k) {
          const int dx = k & 1, dy = (k >> 1) & 1, dz = k >> 2;
          const std::size_t c = c0 + static_cast<std::size_t>(dx) + cnx * static_cast<std::size_t>(dy) +
                                cnxy * static_cast<std::size_t>(dz);
          interp += (dx ? tx : 1 - tx) * (dy ? ty : 1 - ty) * (dz ? tz : 1 - tz) * coarse[c];
          const int t = coarse_tri[c];
          if (std::find(seen.begin(), seen.begin() + num_seen, t) != seen.begin() + num_seen) continue;
          seen[static_cast<std::size_t>(num_seen++)] = t;
          const MeshBvh::Impl::Tri& tri = tree.tris[static_cast<std::size_t>(t)];
          ub2 = std::min(ub2, (closest_on_triangle(p, tri.a, tri.b, tri.c).point - p).squaredNorm());
        }
        // Jensen: sum_i w_i |p - c_i| <= sqrt(sum_i w_i |p - c_i|^2) = hc sqrt(sum_axes t (1 - t)).
        const double interp_error = hc * std::sqrt(tx * (1 - tx) + ty * (1 - ty) + tz * (1 - tz));
        if (std::abs(interp) > interp_error + band) {
          values_[i] = static_cast<float>(std::copysign(std::sqrt(ub2), interp));
          continue;
        }
        MeshBvh::Impl::Hit h = tree.closest(p, ub2 * (1 + 1e-9) + 1e-30);
        if (h.tri < 0) h = tree.closest(p, kInf);
        const double d = std::sqrt(h.dist2);
        values_[i] = static_cast<float>(tree.inside(p, h) ? -d : d);
      }
}

namespace {

// Keys: the mesh's content hash and the grid's voxel and margin bits. Payload: f32 values[dims]. The version
// (1) must change whenever the construction above changes what it computes.
CacheKey head_sdf_key(const TriMesh& mesh, float voxel, float margin) {
  std::uint64_t h = fnv1a(mesh.V.data(), sizeof(float) * static_cast<std::size_t>(mesh.V.size()));
  h = fnv1a(mesh.F.data(), sizeof(int) * static_cast<std::size_t>(mesh.F.size()), h);
  std::uint32_t vb, mb;
  std::memcpy(&vb, &voxel, sizeof vb);
  std::memcpy(&mb, &margin, sizeof mb);
  return {{'H', 'A', 'A', 'R', 'H', 'S', 'D', 'F'}, 1, {h, vb, mb}};
}

std::filesystem::path head_sdf_file(const std::filesystem::path& cache_dir, const CacheKey& key) {
  char name[64];
  std::snprintf(name, sizeof(name), "head_sdf_%016llx.bin",
                static_cast<unsigned long long>(fnv1a(key.keys.data(), key.keys.size() * sizeof(std::uint64_t))));
  return cache_dir / name;
}

}  // namespace

std::filesystem::path head_sdf_cache_path(const std::filesystem::path& cache_dir, const TriMesh& mesh, float voxel, float margin) {
  return head_sdf_file(cache_dir, head_sdf_key(mesh, voxel, margin));
}

HeadSdf load_or_build_head_sdf(const TriMesh& mesh, const std::filesystem::path& cache_dir, float voxel, float margin) {
  const CacheKey key = head_sdf_key(mesh, voxel, margin);
  const std::filesystem::path path = head_sdf_file(cache_dir, key);
  if (mesh.num_faces() > 0 && voxel > 0 && margin >= 0) {
    HeadSdf cached;
    cached.lay_out_grid(mesh, voxel, margin);
    const std::size_t nodes = static_cast<std::size_t>(cached.dims_.prod());
    std::string why;
    if (auto bytes = read_cache_file(path, key, nodes * sizeof(float), why)) {
      cached.values_.resize(nodes);
      std::memcpy(cached.values_.data(), bytes->data(), bytes->size());
      return cached;
    }
    if (!why.empty()) spdlog::warn("head SDF cache {}: {}; rebuilding it", path.string(), why);
  }
  HeadSdf built(mesh, voxel, margin);  // validates the mesh and the grid settings
  std::vector<char> payload(built.values_.size() * sizeof(float));
  std::memcpy(payload.data(), built.values_.data(), payload.size());
  write_cache_file(path, key, payload);
  return built;
}

inline float HeadSdf::lookup(float x, float y, float z) const {
  // Outside the grid: the value at the nearest boundary point plus the distance to it (still an upper
  // bound of the true distance, and positive because the grid's boundary lies outside the mesh).
  const float cx = std::clamp(x, origin_[0], upper_[0]);
  const float cy = std::clamp(y, origin_[1], upper_[1]);
  const float cz = std::clamp(z, origin_[2], upper_[2]);
  const float ex = x - cx, ey = y - cy, ez = z - cz;
  const float outside = ex * ex + ey * ey + ez * ez;
  const float fx = (cx - origin_[0]) * inv_voxel_, fy = (cy - origin_[1]) * inv_voxel_, fz = (cz - origin_[2]) * inv_voxel_;
  const int ix = std::min(static_cast<int>(fx), dims_[0] - 2);
  const int iy = std::min(static_cast<int>(fy), dims_[1] - 2);
  const int iz = std::min(static_cast<int>(fz), dims_[2] - 2);
  const float tx = fx - static_cast<float>(ix), ty = fy - static_cast<float>(iy), tz = fz - static_cast<float>(iz);
  const std::size_t nx = static_cast<std::size_t>(dims_[0]), nxy = nx * static_cast<std::size_t>(dims_[1]);
  const float* c = values_.data() + static_cast<std::size_t>(ix) + nx * static_cast<std::size_t>(iy) +
                   nxy * static_cast<std::size_t>(iz);
  const float c00 = c[0] + tx * (c[1] - c[0]);
  const float c10 = c[nx] + tx * (c[nx + 1] - c[nx]);
  const float c01 = c[nxy] + tx * (c[nxy + 1] - c[nxy]);
  const float c11 = c[nxy + nx] + tx * (c[nxy + nx + 1] - c[nxy + nx]);
  const float c0 = c00 + ty * (c10 - c00), c1 = c01 + ty * (c11 - c01);
  const float v = c0 + tz * (c1 - c0);
  return outside > 0 ? v + std::sqrt(outside) : v;
}

float HeadSdf::operator()(const Eigen::Vector3f& p) const { return lookup(p[0], p[1], p[2]); }

Eigen::Vector3f HeadSdf::gradient(const Eigen::Vector3f& p) const {
  const Eigen::Vector3f c = p.cwiseMax(origin_).cwiseMin(upper_);
  const Eigen::Vector3f f = (c - origin_) * inv_voxel_;
  Eigen::Vector3i i;
  Eigen::Vector3f t;
  for (int a = 0; a < 3; ++a) {
    i[a] = std::min(static_cast<int>(f[a]), dims_[a] - 2);
    t[a] = f[a] - static_cast<float>(i[a]);
  }
  const std::size_t nx = static_cast<std::size_t>(dims_[0]), nxy = nx * static_cast<std::size_t>(dims_[1]);
  const float* b = values_.data() + static_cast<std::size_t>(i[0]) + nx * static_cast<std::size_t>(i[1]) +
                   nxy * static_cast<std::size_t>(i[2]);
  auto at = [&](int dx, int dy, int dz) {
    return b[static_cast<std::size_t>(dx) + nx * static_cast<std::size_t>(dy) + nxy * static_cast<std::size_t>(dz)];
  };
  auto lerp = [](float a0, float a1, float s) { return a0 + s * (a1 - a0); };
  Eigen::Vector3f g;
  g[0] = lerp(lerp(at(1, 0, 0) - at(0, 0, 0), at(1, 1, 0) - at(0, 1, 0), t[1]),
              lerp(at(1, 0, 1) - at(0, 0, 1), at(1, 1, 1) - at(0, 1, 1), t[1]), t[2]);
  g[1] = lerp(lerp(at(0, 1, 0) - at(0, 0, 0), at(1, 1, 0) - at(1, 0, 0), t[0]),
              lerp(at(0, 1, 1) - at(0, 0, 1), at(1, 1, 1) - at(1, 0, 1), t[0]), t[2]);
  g[2] = lerp(lerp(at(0, 0, 1) - at(0, 0, 0), at(1, 0, 1) - at(1, 0, 0), t[0]),
              lerp(at(0, 1, 1) - at(0, 1, 0), at(1, 1, 1) - at(1, 1, 0), t[0]), t[1]);
  g *= inv_voxel_;
  // Beyond the grid the value grows like the distance to it, so clamped axes take that direction.
  const Eigen::Vector3f e = p - c;
  const float en = e.norm();
  if (en > 0)
    for (int a = 0; a < 3; ++a)
      if (e[a] != 0) g[a] = e[a] / en;
  return g;
}

void HeadSdf::query(const float* xyz, std::size_t n, float* out) const {
  for (std::size_t k = 0; k < n; ++k) out[k] = lookup(xyz[3 * k], xyz[3 * k + 1], xyz[3 * k + 2]);
}

double penetration_fraction(const Strands& strands, const HeadSdf& sdf) {
  const std::size_t n = strands.num_points();
  if (n == 0) return 0.0;
  const float* p = strands.raw_points().data();
  std::size_t inside = 0;
  for (std::size_t k = 0; k < n; ++k)
    if (sdf(Eigen::Vector3f(p[3 * k], p[3 * k + 1], p[3 * k + 2])) < 0) ++inside;
  return static_cast<double>(inside) / static_cast<double>(n);
}

}  // namespace haar
