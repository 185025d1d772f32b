#include "haar/render/mesh_raster.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "haar/core/error.h"
#include "haar/geometry/mesh.h"

namespace haar {
namespace {

using RowMatrixX3f = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;

// Rotated-grid sample positions within a pixel: no two share a row or column, so near-horizontal and
// near-vertical edges both get four coverage levels.
constexpr int kSamples = 4;
constexpr float kSampleX[kSamples] = {0.125f, 0.375f, 0.625f, 0.875f};
constexpr float kSampleY[kSamples] = {0.375f, 0.875f, 0.125f, 0.625f};

// floor(v) clamped to [lo, hi]; clamping before the cast keeps far-off or non-finite vertices defined.
int floor_clamped(float v, int lo, int hi) {
  if (!(v > static_cast<float>(lo))) return lo;
  if (v >= static_cast<float>(hi)) return hi;
  return static_cast<int>(std::floor(v));
}

// Area-weighted vertex normals: large faces dominate, so thin slivers at seams do not bend the shading.
RowMatrixX3f vertex_normals(const TriMesh& mesh) {
  RowMatrixX3f n = RowMatrixX3f::Zero(mesh.V.rows(), 3);
  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const int i0 = mesh.F(f, 0), i1 = mesh.F(f, 1), i2 = mesh.F(f, 2);
    const Eigen::Vector3f e1 = (mesh.V.row(i1) - mesh.V.row(i0)).transpose();
    const Eigen::Vector3f e2 = (mesh.V.row(i2) - mesh.V.row(i0)).transpose();
    const Eigen::RowVector3f fn = e1.cross(e2).transpose();
    n.row(i0) += fn;
    n.row(i1) += fn;
    n.row(i2) += fn;
  }
  n.rowwise().normalize();
  return n;
}

// Per-sample depth and colour over the screen rectangle the mesh projects to.
struct SampleBuffer {
  int x0, y0, w, h;
  std::vector<float> depth;  // kSamples per pixel
  std::vector<float> rgb;    // 3 per sample

  SampleBuffer(int x0_, int y0_, int w_, int h_)
      : x0(x0_), y0(y0_), w(w_), h(h_), depth(static_cast<std::size_t>(w_) * h_ * kSamples, std::numeric_limits<float>::infinity()),
        rgb(depth.size() * 3, 0.f) {}
  std::size_t sample(int x, int y, int s) const {
    return (static_cast<std::size_t>(y - y0) * w + (x - x0)) * kSamples + s;
  }
};

}  // namespace

MeshOutline raster_mesh(FrameBuffer& fb, const TriMesh& mesh, const Camera& camera, const SkinShading& shading,
                        const std::function<float(const Eigen::Vector3f&)>& light_visibility) {
  MeshOutline outline;
  const Eigen::Index nv = mesh.V.rows();
  if (mesh.F.rows() == 0) return outline;
  if (mesh.F.minCoeff() < 0 || mesh.F.maxCoeff() >= nv)
    throw ShapeError("raster_mesh: face index out of range for a mesh of " + std::to_string(nv) + " vertices");
  RowMatrixX3f screen(nv, 3);
  for (Eigen::Index i = 0; i < nv; ++i) screen.row(i) = camera.project(mesh.V.row(i).transpose()).transpose();
  const Eigen::Vector3f lo = screen.colwise().minCoeff().transpose(), hi = screen.colwise().maxCoeff().transpose();
  if (!(lo.x() < fb.width && lo.y() < fb.height && hi.x() >= 0.f && hi.y() >= 0.f)) return outline;
  const int bx0 = floor_clamped(lo.x(), 0, fb.width - 1), by0 = floor_clamped(lo.y(), 0, fb.height - 1);
  const int bx1 = floor_clamped(hi.x(), 0, fb.width - 1), by1 = floor_clamped(hi.y(), 0, fb.height - 1);
  SampleBuffer sb(bx0, by0, bx1 - bx0 + 1, by1 - by0 + 1);

  const RowMatrixX3f normals = vertex_normals(mesh);
  const Eigen::Vector3f to_eye = -camera.forward;
  const Eigen::Vector3f half = (shading.to_light + to_eye).normalized();

  for (Eigen::Index f = 0; f < mesh.F.rows(); ++f) {
    const int v[3] = {mesh.F(f, 0), mesh.F(f, 1), mesh.F(f, 2)};
    const Eigen::Vector3f s0 = screen.row(v[0]).transpose(), s1 = screen.row(v[1]).transpose(),
                          s2 = screen.row(v[2]).transpose();
    const float area = (s1.x() - s0.x()) * (s2.y() - s0.y()) - (s2.x() - s0.x()) * (s1.y() - s0.y());
    if (!(std::abs(area) >= 1e-12f && std::isfinite(area))) continue;
    const float inv_area = 1.f / area;
    // Barycentrics from edge functions; dividing by the signed area makes both windings positive inside.
    const auto weights = [&](float px, float py) {
      const float w0 = ((s1.x() - px) * (s2.y() - py) - (s2.x() - px) * (s1.y() - py)) * inv_area;
      const float w1 = ((s2.x() - px) * (s0.y() - py) - (s0.x() - px) * (s2.y() - py)) * inv_area;
      return Eigen::Vector3f(w0, w1, 1.f - w0 - w1);
    };
    const int x_lo = floor_clamped(std::min({s0.x(), s1.x(), s2.x()}), bx0, bx1);
    const int x_hi = floor_clamped(std::max({s0.x(), s1.x(), s2.x()}), bx0, bx1);
    const int y_lo = floor_clamped(std::min({s0.y(), s1.y(), s2.y()}), by0, by1);
    const int y_hi = floor_clamped(std::max({s0.y(), s1.y(), s2.y()}), by0, by1);
    for (int y = y_lo; y <= y_hi; ++y)
      for (int x = x_lo; x <= x_hi; ++x) {
        int passed[kSamples], n = 0;
        float cx = 0.f, cy = 0.f;
        for (int s = 0; s < kSamples; ++s) {
          const float px = static_cast<float>(x) + kSampleX[s], py = static_cast<float>(y) + kSampleY[s];
          const Eigen::Vector3f w = weights(px, py);
          if (w.minCoeff() < 0.f) continue;
          const float z = w.x() * s0.z() + w.y() * s1.z() + w.z() * s2.z();
          float& d = sb.depth[sb.sample(x, y, s)];
          if (z >= d) continue;
          d = z;
          passed[n++] = s;
          cx += px;
          cy += py;
        }
        if (n == 0) continue;
        // Shade once per pixel and triangle, at the centroid of the samples it won: inside the triangle,
        // so normals and positions are interpolated, never extrapolated.
        const Eigen::Vector3f w = weights(cx / n, cy / n);
        Eigen::Vector3f nrm = (w.x() * normals.row(v[0]) + w.y() * normals.row(v[1]) + w.z() * normals.row(v[2])).transpose();
        nrm.normalize();
        if (nrm.dot(to_eye) < 0.f) nrm = -nrm;
        const Eigen::Vector3f p = (w.x() * mesh.V.row(v[0]) + w.y() * mesh.V.row(v[1]) + w.z() * mesh.V.row(v[2])).transpose();
        const float visible = light_visibility(p);
        const float direct = std::max(0.f, nrm.dot(shading.to_light)) * visible;
        // Hemisphere ambient: surfaces facing up see more sky, which keeps the unlit side from going flat.
        const float ambient = shading.ambient * (0.75f + 0.25f * nrm.y());
        const float spec = 0.04f * std::pow(std::max(0.f, nrm.dot(half)), 24.f) * visible;
        const Eigen::Vector3f c = shading.albedo * (direct + ambient) + Eigen::Vector3f::Constant(spec);
        for (int k = 0; k < n; ++k) std::copy(c.data(), c.data() + 3, &sb.rgb[3 * sb.sample(x, y, passed[k])]);
      }
  }

  for (int y = sb.y0; y <= by1; ++y)
    for (int x = sb.x0; x <= bx1; ++x) {
      Eigen::Vector3f sum = Eigen::Vector3f::Zero();
      float nearest = std::numeric_limits<float>::infinity();
      int n = 0;
      for (int s = 0; s < kSamples; ++s) {
        const std::size_t k = sb.sample(x, y, s);
        if (!(sb.depth[k] < std::numeric_limits<float>::infinity())) continue;
        sum += Eigen::Vector3f(sb.rgb[3 * k], sb.rgb[3 * k + 1], sb.rgb[3 * k + 2]);
        nearest = std::min(nearest, sb.depth[k]);
        ++n;
      }
      if (n == 0) continue;
      const std::size_t idx = static_cast<std::size_t>(y) * fb.width + x;
      const Eigen::Vector3f c = sum / static_cast<float>(n);
      if (n == kSamples) {
        std::copy(c.data(), c.data() + 3, &fb.rgb[3 * idx]);
        fb.depth[idx] = nearest;
      } else {
        outline.pixels.push_back({idx, c.x(), c.y(), c.z(), static_cast<float>(n) / kSamples, nearest});
      }
    }
  return outline;
}

void composite_outline(FrameBuffer& fb, const MeshOutline& outline, float depth_bias) {
  for (const MeshOutline::Pixel& p : outline.pixels) {
    if (fb.depth[p.index] <= p.depth + depth_bias) continue;
    float* c = &fb.rgb[3 * p.index];
    c[0] += p.cover * (p.r - c[0]);
    c[1] += p.cover * (p.g - c[1]);
    c[2] += p.cover * (p.b - c[2]);
  }
}

}  // namespace haar
