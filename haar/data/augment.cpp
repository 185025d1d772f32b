#include "haar/data/augment.h"

#include <Eigen/Geometry>
#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <random>

#include "haar/core/config.h"
#include "haar/core/error.h"
#include "haar/core/percentile.h"
#include "haar/core/rng.h"
#include "haar/geometry/head.h"
#include "haar/geometry/scalp.h"

namespace haar {
namespace {

constexpr float kPi = 3.14159265358979f;

using Vec3 = Eigen::Vector3f;
using Points = std::vector<Vec3>;

// Trailing moving average of `window` samples; the front is padded with copies of the first element
// (the reference's A_32).
Points trailing_mean(const Points& x, int window) {
  Points out(x.size());
  Vec3 sum = static_cast<float>(window) * x[0];
  for (std::size_t p = 0; p < x.size(); ++p) {
    sum += x[p] - x[p >= static_cast<std::size_t>(window) ? p - static_cast<std::size_t>(window) : 0];
    out[p] = sum / static_cast<float>(window);
  }
  return out;
}

// The unit axis least aligned with `d`: crossing with it gives a well-defined perpendicular.
Vec3 least_aligned_axis(const Vec3& d) {
  Eigen::Index k;
  d.cwiseAbs().minCoeff(&k);
  return Vec3::Unit(k);
}

// Texture that a helix of radius r and `period` metres per turn reads as.
std::optional<Texture> texture_for_curl(float radius, float period) {
  if (radius < 0.0005f || !(period > 0.f)) return std::nullopt;
  if (period >= 0.08f) return Texture::Wavy;
  if (period >= 0.02f) return Texture::Curly;
  return Texture::Kinky;
}

void require_uniform(const Strands& s, const char* what) {
  if (!s.empty() && s.uniform_size() < 2)
    throw ShapeError(std::string(what) + ": strands must all have the same number of points (>= 2); resample them first");
}

}  // namespace

AugmentConfig read_augment_config(ConfigReader section) {
  AugmentConfig c;
  {
    ConfigReader s = section.section("stretch");
    c.stretch.enabled = s.get<bool>("enabled", c.stretch.enabled);
    c.stretch.sigma = s.get_in_range<float>("sigma", c.stretch.sigma, 0.f, 1.f);
    c.stretch.squeeze_probability = s.get_in_range<float>("squeeze_probability", c.stretch.squeeze_probability, 0.f, 1.f);
    s.finish();
  }
  {
    ConfigReader s = section.section("rotation");
    c.rotation.enabled = s.get<bool>("enabled", c.rotation.enabled);
    c.rotation.max_angle = s.get_in_range<float>("max_angle", c.rotation.max_angle, 0.f, 2 * kPi);
    s.finish();
  }
  {
    ConfigReader s = section.section("curl");
    c.curl.enabled = s.get<bool>("enabled", c.curl.enabled);
    c.curl.max_radius = s.get_in_range<float>("max_radius", c.curl.max_radius, 0.f, 0.05f);
    c.curl.max_curls = s.get_in_range<float>("max_curls", c.curl.max_curls, 0.f, 100.f);
    c.curl.root_points = s.get_in_range<int>("root_points", c.curl.root_points, 2, 10000);
    c.curl.smooth_window = s.get_in_range<int>("smooth_window", c.curl.smooth_window, 1, 10000);
    s.finish();
  }
  {
    ConfigReader s = section.section("cut");
    c.cut.enabled = s.get<bool>("enabled", c.cut.enabled);
    c.cut.probability = s.get_in_range<float>("probability", c.cut.probability, 0.f, 1.f);
    c.cut.min_keep = s.get_in_range<int>("min_keep", c.cut.min_keep, 2, 10000);
    s.finish();
  }
  section.finish();
  return c;
}

Eigen::Matrix3f nearest_rotation(const Eigen::Matrix3f& m) {
  const Eigen::JacobiSVD<Eigen::Matrix3f> svd(m, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3f d = Eigen::Matrix3f::Identity();
  d(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.f : 1.f;
  return svd.matrixU() * d * svd.matrixV().transpose();
}

Eigen::Matrix3f patch_frame(const TriMesh& scalp) {
  const std::vector<Eigen::Matrix3f> frames = face_frames(scalp);
  Eigen::Matrix3f sum = Eigen::Matrix3f::Zero();
  for (Eigen::Index f = 0; f < scalp.num_faces(); ++f) {
    const Eigen::Vector2f a = scalp.UV.row(scalp.F(f, 0)), b = scalp.UV.row(scalp.F(f, 1)), c = scalp.UV.row(scalp.F(f, 2));
    const Eigen::Vector2f e1 = b - a, e2 = c - a;
    sum += 0.5f * std::abs(e1.x() * e2.y() - e1.y() * e2.x()) * frames[static_cast<std::size_t>(f)];
  }
  return nearest_rotation(sum);
}

void stretch_strands(Strands& q, const Eigen::Vector3f& scale) {
  auto pts = q.all_points();
  for (Eigen::Index r = 0; r < pts.rows(); ++r) pts.row(r) = pts.row(r).cwiseProduct(scale.transpose());
}

void rotate_strands(Strands& q, float angle) {
  const Eigen::Matrix3f R = Eigen::AngleAxisf(angle, Vec3::UnitZ()).toRotationMatrix();
  auto pts = q.all_points();
  for (Eigen::Index r = 0; r < pts.rows(); ++r) pts.row(r) = (R * pts.row(r).transpose()).transpose();
}

void curl_strands(Strands& q, float radius, float half_turns, int root_points, int smooth_window) {
  if (radius <= 0.f) return;
  for (std::size_t s = 0; s < q.num_strands(); ++s) {
    auto S = q.strand(s);
    const int P = static_cast<int>(S.rows());
    if (P < 3) continue;
    Points t(static_cast<std::size_t>(P));
    for (int p = 0; p + 1 < P; ++p) t[static_cast<std::size_t>(p)] = (S.row(p + 1) - S.row(p)).transpose();
    t[static_cast<std::size_t>(P - 1)] = t[static_cast<std::size_t>(P - 2)];
    t = trailing_mean(t, smooth_window);
    for (auto& v : t) v /= v.norm() + 1e-4f;

    // A straight strand has no curvature binormal; a fixed perpendicular of its overall direction
    // stands in (weighted so it only decides where the curvature term vanishes).
    const Vec3 axis = least_aligned_axis((S.row(P - 1) - S.row(0)).transpose());
    Points b(static_cast<std::size_t>(P));
    for (int p = 1; p < P; ++p) b[static_cast<std::size_t>(p)] = t[static_cast<std::size_t>(p - 1)].cross(t[static_cast<std::size_t>(p)]);
    b[0] = b[1];
    b = trailing_mean(b, smooth_window);
    Points n(static_cast<std::size_t>(P));
    for (std::size_t p = 0; p < b.size(); ++p) {
      const Vec3 fallback = t[p].cross(axis).normalized();
      Vec3 v = b[p] + 1e-3f * fallback;
      v -= v.dot(t[p]) * t[p];
      b[p] = v.norm() > 1e-8f ? v.normalized() : fallback;
      n[p] = t[p].cross(b[p]);
    }
    n = trailing_mean(n, smooth_window);
    for (int p = 0; p < P; ++p) {
      const auto k = static_cast<std::size_t>(p);
      Vec3 v = n[k] - n[k].dot(b[k]) * b[k];
      v = v.norm() > 1e-8f ? v.normalized() : t[k].cross(b[k]);
      const float phi = half_turns * kPi * static_cast<float>(p) / static_cast<float>(P - 1);
      const float w = p < root_points ? std::sin(0.5f * kPi * static_cast<float>(p) / static_cast<float>(root_points - 1)) : 1.f;
      S.row(p) += (radius * w * (std::cos(phi) * b[k] + std::sin(phi) * v)).transpose();
    }
  }
}

Strands cut_strands(const Strands& q, int keep) {
  require_uniform(q, "cut");
  if (q.empty()) return q;
  const int P = static_cast<int>(q.uniform_size());
  if (keep < 2 || keep > P) throw ShapeError("cut: keep " + std::to_string(keep) + " must lie in [2, " + std::to_string(P) + "]");
  std::vector<float> xyz(3 * q.num_points());
  for (std::size_t s = 0; s < q.num_strands(); ++s) {
    const auto S = q.strand(s);
    for (int k = 0; k < P; ++k) {
      const float x = static_cast<float>(k) * static_cast<float>(keep - 1) / static_cast<float>(P - 1);
      const int i0 = std::min(static_cast<int>(x), keep - 2);
      const float f = x - static_cast<float>(i0);
      const Eigen::RowVector3f p = (1.f - f) * S.row(i0) + f * S.row(i0 + 1);
      std::copy(p.data(), p.data() + 3, xyz.data() + 3 * (s * static_cast<std::size_t>(P) + static_cast<std::size_t>(k)));
    }
  }
  return Strands::from_uniform(std::move(xyz), static_cast<std::size_t>(P));
}

LengthClass measure_length_class(const Strands& strands, const HeadLandmarks& l) {
  std::vector<float> lengths(strands.num_strands()), lowest(strands.num_strands());
  for (std::size_t i = 0; i < strands.num_strands(); ++i) {
    lengths[i] = strand_length(strands, i);
    lowest[i] = strands.strand(i).col(1).minCoeff();
  }
  const float long_length = percentile(lengths, 0.9f);
  if (long_length < 0.03f) return LengthClass::Buzz;
  if (long_length < 0.09f) return LengthClass::Pixie;
  const float ends = percentile(lowest, 0.1f);
  const std::pair<float, LengthClass> marks[] = {{l.ear_lobe_y, LengthClass::Ear},     {l.chin_y, LengthClass::Chin},
                                                 {l.neck_mid_y, LengthClass::Neck},    {l.shoulder_y, LengthClass::Shoulder},
                                                 {l.armpit_y, LengthClass::Armpit},    {l.mid_back_y, LengthClass::MidBack}};
  LengthClass best = LengthClass::Ear;
  float best_d = INFINITY;
  for (const auto& [y, c] : marks)
    if (std::abs(ends - y) < best_d) best_d = std::abs(ends - y), best = c;
  return best;
}

Augmenter::Augmenter(const Head& head, AugmentConfig config)
    : config_(config), frame_(patch_frame(head.scalp)), landmarks_(head_landmarks(head)) {}

AugmentDraw Augmenter::draw(std::uint64_t seed, std::uint64_t variant, std::size_t points) const {
  AugmentDraw d;
  std::uniform_real_distribution<float> U(0.f, 1.f);
  if (config_.stretch.enabled) {
    Rng rng = make_rng(seed, "augment/stretch", variant);
    std::normal_distribution<float> N(0.f, 1.f);
    for (int c = 0; c < 3; ++c) {
      const float a = 1.f + config_.stretch.sigma * std::abs(N(rng));
      d.scale[c] = U(rng) < config_.stretch.squeeze_probability ? 1.f / a : a;
    }
  }
  if (config_.rotation.enabled) {
    Rng rng = make_rng(seed, "augment/rotation", variant);
    d.angle = config_.rotation.max_angle * U(rng);
  }
  if (config_.curl.enabled) {
    Rng rng = make_rng(seed, "augment/curl", variant);
    d.curl_half_turns = config_.curl.max_curls * U(rng);
    d.curl_radius = config_.curl.max_radius * U(rng);
  }
  if (config_.cut.enabled && points >= 3) {
    Rng rng = make_rng(seed, "augment/cut", variant);
    const int lo = std::min(config_.cut.min_keep, static_cast<int>(points) - 1);
    if (U(rng) < config_.cut.probability) d.keep = std::uniform_int_distribution<int>(lo, static_cast<int>(points) - 1)(rng);
  }
  return d;
}

Augmenter::Variant Augmenter::apply(const Strands& strands, const std::optional<HairAttributes>& attributes,
                                    std::uint64_t seed, std::uint64_t variant) const {
  require_uniform(strands, "augment");
  Variant out;
  out.draw = draw(seed, variant, strands.uniform_size());
  const AugmentDraw& d = out.draw;

  Strands q = strands;
  for (std::size_t s = 0; s < q.num_strands(); ++s) {
    auto S = q.strand(s);
    const Eigen::RowVector3f root = S.row(0);
    for (Eigen::Index p = 0; p < S.rows(); ++p) S.row(p) = (frame_ * (S.row(p) - root).transpose()).transpose();
  }
  stretch_strands(q, d.scale);
  if (d.angle != 0.f) rotate_strands(q, d.angle);
  curl_strands(q, d.curl_radius, d.curl_half_turns, config_.curl.root_points, config_.curl.smooth_window);
  if (d.keep > 0) q = cut_strands(q, d.keep);
  for (std::size_t s = 0; s < q.num_strands(); ++s) {
    auto S = q.strand(s);
    const Eigen::RowVector3f root = strands.strand(s).row(0);
    for (Eigen::Index p = 0; p < S.rows(); ++p) S.row(p) = (frame_.transpose() * S.row(p).transpose()).transpose() + root;
  }
  out.strands = std::move(q);

  if (attributes) {
    HairAttributes a = *attributes;
    if (d.keep > 0 || d.scale != Vec3::Ones()) {
      // Moving by the measured change keeps the label consistent with its source even where the
      // measurement and the label disagree on the unaugmented hairstyle.
      const int shift = static_cast<int>(measure_length_class(out.strands, landmarks_)) -
                        static_cast<int>(measure_length_class(strands, landmarks_));
      const int n = static_cast<int>(all_length_classes().size());
      a.length = static_cast<LengthClass>(std::clamp(static_cast<int>(a.length) + shift, 0, n - 1));
    }
    if (d.curl_half_turns > 0.f) {
      double mean_length = 0;
      for (std::size_t s = 0; s < out.strands.num_strands(); ++s) mean_length += strand_length(strands, s);
      mean_length /= std::max<std::size_t>(1, out.strands.num_strands());
      if (d.keep > 0) mean_length *= static_cast<double>(d.keep - 1) / static_cast<double>(strands.uniform_size() - 1);
      const auto added = texture_for_curl(d.curl_radius, static_cast<float>(2.0 * mean_length / d.curl_half_turns));
      if (added && *added > a.texture) a.texture = *added;
      if (added) a.curl_radius = std::max(a.curl_radius, d.curl_radius);
    }
    out.attributes = a;
  }
  return out;
}

}  // namespace haar
