#include "haar/geometry/head_builder.h"

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "haar/core/error.h"

// Construction: the surface is parametrised by an azimuth phi around the vertical axis (0 = front, +z;
// pi/2 = +x) and a meridian coordinate m that runs from the crown down to the bottom cut. Above the
// widest level of the cranium (y = kCrownY) the head is a half-ellipsoid and m is its polar angle; below
// it m grows linearly as y falls, and each horizontal slice is a superellipse with separate front and
// back extents plus Gaussian bumps for the face. Rings of vertices are curves of m(phi): over the scalp
// they follow the hairline exactly (ring k is a fixed fraction of the way from the crown to it), which
// gives the scalp a clean boundary and a polar UV grid; below, they tilt back to horizontal by the chin.
// Everything is computed for phi in [0, pi] and mirrored, so the mesh is exactly symmetric in x.

namespace haar {
namespace {

constexpr double kPi = 3.14159265358979323846;
constexpr double kCrownY = 1.775;    // widest level of the cranium, where the ellipsoidal top starts
constexpr double kCapHeight = 0.113; // crown rises this much above kCrownY (skull top y = 1.888)
constexpr double kBottomY = 1.30;    // the bust is cut here and closed by a flat cap
constexpr double kLevelY = 1.61;     // rings are horizontal from here down (just below the chin)

// Monotone cubic interpolation (Fritsch-Carlson): it never overshoots its keyframes, so profiles do not
// bulge between the values they were given, and it has zero slope at keyframes that are local extrema.
class Pchip {
 public:
  Pchip(std::vector<double> x, std::vector<double> y) : x_(std::move(x)), y_(std::move(y)), d_(x_.size(), 0.0) {
    const std::size_t n = x_.size();
    std::vector<double> h(n - 1), delta(n - 1);
    for (std::size_t k = 0; k + 1 < n; ++k) {
      h[k] = x_[k + 1] - x_[k];
      delta[k] = (y_[k + 1] - y_[k]) / h[k];
    }
    d_[0] = delta[0];
    d_[n - 1] = delta[n - 2];
    for (std::size_t k = 1; k + 1 < n; ++k) {
      if (delta[k - 1] * delta[k] <= 0) continue;
      const double w1 = 2 * h[k] + h[k - 1], w2 = h[k] + 2 * h[k - 1];
      d_[k] = (w1 + w2) / (w1 / delta[k - 1] + w2 / delta[k]);
    }
  }

  double operator()(double t) const {
    t = std::clamp(t, x_.front(), x_.back());
    const std::size_t k = std::min<std::size_t>(
        static_cast<std::size_t>(std::upper_bound(x_.begin(), x_.end(), t) - x_.begin()), x_.size() - 1) - 1;
    const double h = x_[k + 1] - x_[k], s = (t - x_[k]) / h;
    const double s2 = s * s, s3 = s2 * s;
    return (2 * s3 - 3 * s2 + 1) * y_[k] + (s3 - 2 * s2 + s) * h * d_[k] + (-2 * s3 + 3 * s2) * y_[k + 1] +
           (s3 - s2) * h * d_[k + 1];
  }

 private:
  std::vector<double> x_, y_, d_;
};

double gauss(double x, double mu, double sigma) {
  const double t = (x - mu) / sigma;
  return std::exp(-0.5 * t * t);
}

class BustShape {
 public:
  // Keyframes by height (ascending). Per slice: x half-width, z of the front and of the back, z of the
  // widest points (the centre the superellipse is drawn around) and the superellipse exponent.
  BustShape()
      : half_width_(kY, {0.222, 0.222, 0.217, 0.198, 0.142, 0.082, 0.066, 0.063, 0.064, 0.067, 0.070, 0.073, 0.078,
                         0.083, 0.091, 0.096, 0.099, 0.101, 0.101}),
        front_(kY, {0.110, 0.105, 0.098, 0.085, 0.066, 0.052, 0.045, 0.042, 0.045, 0.066, 0.086, 0.093, 0.099,
                    0.103, 0.108, 0.110, 0.111, 0.107, 0.107}),
        back_(kY, {-0.105, -0.103, -0.100, -0.094, -0.086, -0.079, -0.072, -0.068, -0.068, -0.069, -0.070, -0.070,
                   -0.074, -0.082, -0.100, -0.110, -0.116, -0.119, -0.119}),
        centre_(kY, {-0.010, -0.010, -0.012, -0.014, -0.016, -0.018, -0.020, -0.020, -0.018, -0.016, -0.013, -0.010,
                     -0.008, -0.006, -0.005, -0.005, -0.005, -0.005, -0.005}),
        exponent_(kY, {3.0, 3.0, 2.8, 2.6, 2.3, 2.1, 2.0, 2.0, 2.0, 2.0, 2.1, 2.2, 2.3, 2.3, 2.2, 2.1, 2.0, 2.0, 2.0}),
        nose_height_({1.645, 1.653, 1.662, 1.670, 1.690, 1.712, 1.728}, {0.0, 0.008, 0.019, 0.022, 0.015, 0.006, 0.0}),
        nose_width_({1.645, 1.660, 1.670, 1.700, 1.728}, {0.17, 0.15, 0.11, 0.085, 0.09}),
        // Hairline height against |phi|, padded with mirrored keyframes so it is smooth through the
        // front (phi = 0) and the nape (phi = pi): low at the nape, above the ears, highest at the front.
        hairline_({-0.35, 0.0, 0.35, 0.70, 1.00, 1.25, 1.55, 1.90, 2.30, 2.75, kPi, 2 * kPi - 2.75},
                  {1.771, 1.772, 1.771, 1.762, 1.745, 1.728, 1.735, 1.728, 1.705, 1.688, 1.682, 1.688}) {}

  // Surface point at meridian coordinate m and azimuth phi in [0, pi].
  Eigen::Vector3d point(double m, double phi) const {
    double y, rho, zc;
    if (m <= 0.5 * kPi) {
      y = kCrownY + kCapHeight * std::cos(m);
      rho = std::sin(m) * radius(kCrownY, phi);
      zc = centre_(kCrownY);
    } else {
      y = kCrownY - kCapHeight * (m - 0.5 * kPi);
      rho = radius(y, phi);
      zc = centre_(y);
    }
    return {rho * std::sin(phi), y, zc + rho * std::cos(phi)};
  }

  static double m_at_height(double y) {
    return y <= kCrownY ? 0.5 * kPi + (kCrownY - y) / kCapHeight
                        : std::acos(std::clamp((y - kCrownY) / kCapHeight, -1.0, 1.0));
  }
  double hairline_m(double phi) const { return m_at_height(hairline_(phi)); }
  double bottom_z() const { return centre_(kBottomY); }

 private:
  static inline const std::vector<double> kY = {1.300, 1.360, 1.390, 1.420, 1.445, 1.470, 1.500,
                                                 1.540, 1.565, 1.580, 1.595, 1.610, 1.630, 1.660,
                                                 1.700, 1.725, 1.750, 1.775, 1.800};

  // Horizontal distance from the slice centre to the surface in direction phi.
  double radius(double y, double phi) const {
    const double c = std::cos(phi), s = std::sin(phi), zc = centre_(y), p = exponent_(y);
    const double depth = c >= 0 ? front_(y) - zc : zc - back_(y);
    const double r = std::pow(std::pow(std::abs(s) / half_width_(y), p) + std::pow(std::abs(c) / depth, p), -1.0 / p);
    return r + face_relief(y, phi);
  }

  // Small radial bumps (metres) for the features a viewer reads as a face; they vanish above the brow.
  double face_relief(double y, double phi) const {
    const double a = std::abs(phi);
    double r = nose_height_(y) * gauss(a, 0.0, nose_width_(y));
    r -= 0.010 * gauss(y, 1.703, 0.011) * gauss(a, 0.36, 0.13);  // eye sockets
    r += 0.004 * gauss(y, 1.727, 0.008) * gauss(a, 0.0, 0.50);   // brow ridge
    r += 0.004 * gauss(y, 1.680, 0.014) * gauss(a, 0.62, 0.20);  // cheekbones
    r += 0.005 * gauss(y, 1.633, 0.008) * gauss(a, 0.0, 0.22);   // lips
    r += 0.006 * gauss(y, 1.598, 0.008) * gauss(a, 0.0, 0.25);   // chin
    return r;
  }

  Pchip half_width_, front_, back_, centre_, exponent_, nose_height_, nose_width_, hairline_;
};

// Arc-length table of the meridian at `phi` between m0 and m1, sampled finely enough to resolve the relief.
std::vector<double> arc_lengths(const BustShape& shape, double phi, double m0, double m1, int steps,
                                std::vector<double>& m_out) {
  std::vector<double> s(static_cast<std::size_t>(steps) + 1, 0.0);
  m_out.resize(s.size());
  Eigen::Vector3d prev = shape.point(m0, phi);
  m_out[0] = m0;
  for (int i = 1; i <= steps; ++i) {
    const double m = m0 + (m1 - m0) * i / steps;
    const Eigen::Vector3d p = shape.point(m, phi);
    s[static_cast<std::size_t>(i)] = s[static_cast<std::size_t>(i) - 1] + (p - prev).norm();
    m_out[static_cast<std::size_t>(i)] = m;
    prev = p;
  }
  return s;
}

// Parameter values that split a monotone table (param -> cumulative length) into `count` equal parts.
std::vector<double> equal_parts(const std::vector<double>& param, const std::vector<double>& length, int count) {
  std::vector<double> out;
  for (int i = 1; i <= count; ++i) {
    const double target = length.back() * i / count;
    const std::size_t k = std::min<std::size_t>(
        static_cast<std::size_t>(std::lower_bound(length.begin(), length.end(), target) - length.begin()),
        length.size() - 1);
    if (k == 0 || i == count) {
      out.push_back(i == count ? param.back() : param.front());
      continue;
    }
    const double t = (target - length[k - 1]) / std::max(length[k] - length[k - 1], 1e-300);
    out.push_back(param[k - 1] + t * (param[k] - param[k - 1]));
  }
  return out;
}

void check_options(const HeadBuildOptions& o) {
  const auto bad = [](const std::string& what) { throw ShapeError("build_default_head: " + what); };
  if (o.azimuth_segments < 16 || o.azimuth_segments % 2 != 0)
    bad("azimuth_segments must be even and >= 16 (got " + std::to_string(o.azimuth_segments) + ")");
  for (double s : {o.scalp_spacing, o.face_spacing, o.body_spacing})
    if (!(s >= 1e-3 && s <= 0.1)) bad("ring spacings must lie in [0.001, 0.1] m (got " + std::to_string(s) + ")");
  if (!(o.uv_squareness >= 1.0 && o.uv_squareness <= 64.0))
    bad("uv_squareness must lie in [1, 64] (got " + std::to_string(o.uv_squareness) + ")");
}

}  // namespace

Head build_default_head(const HeadBuildOptions& options) {
  check_options(options);
  const BustShape shape;
  const int n = options.azimuth_segments, half = n / 2;
  std::vector<double> phi(static_cast<std::size_t>(half) + 1), hair_m(phi.size());
  for (int j = 0; j <= half; ++j) {
    phi[static_cast<std::size_t>(j)] = 2 * kPi * j / n;
    hair_m[static_cast<std::size_t>(j)] = shape.hairline_m(phi[static_cast<std::size_t>(j)]);
  }
  constexpr int kSteps = 2000;
  std::vector<double> m_table;

  // Scalp rings: fractions of the way from the crown to the hairline, as many as the longest meridian needs.
  double longest_scalp = 0;
  for (int j = 0; j <= half; j += std::max(1, half / 16))
    longest_scalp = std::max(longest_scalp, arc_lengths(shape, phi[static_cast<std::size_t>(j)], 0.0,
                                                        hair_m[static_cast<std::size_t>(j)], kSteps, m_table).back());
  const int scalp_rings = static_cast<int>(std::ceil(longest_scalp / options.scalp_spacing));

  // Rings from the hairline down to the level y = kLevelY, spaced by arc length along the face's midline
  // (where the relief is) and applied as the same fractions at every azimuth.
  const double level_m = BustShape::m_at_height(kLevelY);
  const std::vector<double> front = arc_lengths(shape, 0.0, hair_m[0], level_m, kSteps, m_table);
  const int tilt_rings = static_cast<int>(std::ceil(front.back() / options.face_spacing));
  std::vector<double> tilt_fraction;
  for (double m : equal_parts(m_table, front, tilt_rings)) tilt_fraction.push_back((m - hair_m[0]) / (level_m - hair_m[0]));

  // Horizontal rings below: the widest meridian step decides, with the spacing relaxed over the body.
  const double bottom_m = BustShape::m_at_height(kBottomY);
  std::vector<double> lower_m(kSteps + 1), lower_len(kSteps + 1, 0.0);
  for (int i = 0; i <= kSteps; ++i) {
    const double m = level_m + (bottom_m - level_m) * i / kSteps;
    lower_m[static_cast<std::size_t>(i)] = m;
    if (i == 0) continue;
    const double prev_m = lower_m[static_cast<std::size_t>(i) - 1];
    double step = 0;
    for (int j = 0; j <= half; j += std::max(1, half / 16))
      step = std::max(step, (shape.point(m, phi[static_cast<std::size_t>(j)]) -
                             shape.point(prev_m, phi[static_cast<std::size_t>(j)])).norm());
    const double y = kCrownY - kCapHeight * (m - 0.5 * kPi);
    const double w = std::clamp((1.50 - y) / (1.50 - 1.44), 0.0, 1.0);
    const double spacing = options.face_spacing + w * (options.body_spacing - options.face_spacing);
    lower_len[static_cast<std::size_t>(i)] = lower_len[static_cast<std::size_t>(i) - 1] + step / spacing;
  }
  const std::vector<double> level_rings = equal_parts(lower_m, lower_len, static_cast<int>(std::ceil(lower_len.back())));

  // ring_m[r][j]: meridian coordinate of ring r at azimuth j (j in [0, half]).
  std::vector<std::vector<double>> ring_m;
  for (int k = 1; k <= scalp_rings; ++k) {
    std::vector<double> r(phi.size());
    for (std::size_t j = 0; j < phi.size(); ++j) r[j] = hair_m[j] * k / scalp_rings;
    ring_m.push_back(std::move(r));
  }
  for (double t : tilt_fraction) {
    std::vector<double> r(phi.size());
    for (std::size_t j = 0; j < phi.size(); ++j) r[j] = hair_m[j] + t * (level_m - hair_m[j]);
    ring_m.push_back(std::move(r));
  }
  for (double m : level_rings) ring_m.push_back(std::vector<double>(phi.size(), m));

  const int rings = static_cast<int>(ring_m.size());
  const int num_vertices = 1 + rings * n + 1;
  const auto vid = [n](int ring, int j) { return 1 + ring * n + (j % n); };  // ring 0 is the first below the pole
  Head head;
  head.source = "haar::build_default_head()";
  TriMesh& mesh = head.mesh;
  mesh.V.resize(num_vertices, 3);
  const Eigen::Vector3d pole = shape.point(0.0, 0.0);
  mesh.V.row(0) << 0.f, static_cast<float>(pole.y()), static_cast<float>(pole.z());
  for (int r = 0; r < rings; ++r)
    for (int j = 0; j <= half; ++j) {
      const Eigen::Vector3f p = shape.point(ring_m[static_cast<std::size_t>(r)][static_cast<std::size_t>(j)],
                                            phi[static_cast<std::size_t>(j)]).cast<float>();
      const bool on_midline = j == 0 || j == half;
      mesh.V.row(vid(r, j)) << (on_midline ? 0.f : p.x()), p.y(), p.z();
      if (!on_midline) mesh.V.row(vid(r, n - j)) << -p.x(), p.y(), p.z();
    }
  mesh.V.row(num_vertices - 1) << 0.f, static_cast<float>(kBottomY), static_cast<float>(shape.bottom_z());

  // Faces: the crown fan, then quads ring to ring, then the bottom cap. Quads on the +x side split along
  // one diagonal and their mirror images along the other, so the triangulation is symmetric too.
  std::vector<Eigen::Vector3i> faces;
  faces.reserve(static_cast<std::size_t>(2 * n * (rings + 1)));
  for (int j = 0; j < n; ++j) faces.emplace_back(0, vid(0, j), vid(0, j + 1));
  for (int r = 0; r + 1 < rings; ++r)
    for (int j = 0; j < n; ++j) {
      const int a = vid(r, j), d = vid(r, j + 1), b = vid(r + 1, j), c = vid(r + 1, j + 1);
      if (j < half) {
        faces.emplace_back(a, b, c);
        faces.emplace_back(a, c, d);
      } else {
        faces.emplace_back(a, b, d);
        faces.emplace_back(b, c, d);
      }
    }
  for (int j = 0; j < n; ++j) faces.emplace_back(vid(rings - 1, j), num_vertices - 1, vid(rings - 1, j + 1));
  mesh.F.resize(static_cast<Eigen::Index>(faces.size()), 3);
  for (std::size_t f = 0; f < faces.size(); ++f) mesh.F.row(static_cast<Eigen::Index>(f)) = faces[f].transpose();

  // Scalp: the pole and the first scalp_rings rings, whose faces come first in the head.
  const int scalp_vertices = 1 + scalp_rings * n;
  const int scalp_faces = n + 2 * n * (scalp_rings - 1);
  head.scalp.V = mesh.V.topRows(scalp_vertices);
  head.scalp.F = mesh.F.topRows(scalp_faces);
  head.scalp_to_head.resize(static_cast<std::size_t>(scalp_vertices));
  for (int i = 0; i < scalp_vertices; ++i) head.scalp_to_head[static_cast<std::size_t>(i)] = i;

  // UV: azimuthal projection around the crown (radius = fraction of the way to the hairline), stretched
  // radially so the hairline lands on a superellipse that fills most of the square. The stretch only
  // rescales radii by a positive function of the angle, so it cannot fold triangles over.
  head.scalp.UV.resize(scalp_vertices, 2);
  head.scalp.UV.row(0) << 0.f, 0.f;
  const double q = options.uv_squareness;
  for (int k = 1; k <= scalp_rings; ++k)
    for (int j = 0; j <= half; ++j) {
      const double a = phi[static_cast<std::size_t>(j)], c = std::cos(a), s = std::sin(a);
      const double rho = static_cast<double>(k) / scalp_rings * std::pow(std::pow(std::abs(c), q) + std::pow(std::abs(s), q), -1.0 / q);
      const bool on_midline = j == 0 || j == half;
      const float u = static_cast<float>(std::clamp(-rho * c, -1.0, 1.0));
      const float v = on_midline ? 0.f : static_cast<float>(std::clamp(-rho * s, -1.0, 1.0));
      head.scalp.UV.row(vid(k - 1, j)) << u, v;
      if (!on_midline) head.scalp.UV.row(vid(k - 1, n - j)) << u, -v;
    }
  return head;
}

}  // namespace haar
