#include "haar/eval/attributes.h"

#include <Eigen/Geometry>

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>

#include "haar/core/error.h"
#include "haar/core/percentile.h"
#include "haar/data/synth_length.h"
#include "haar/geometry/point_cloud.h"

namespace haar {
namespace {

// ---- thresholds -------------------------------------------------------------------------------------
// Distances in metres, curvatures in 1/m. Calibrated on hand-made strand sets (tests/test_attributes.cpp)
// against the default head's landmarks; check them against the synthesiser's agreement rates.

// Length classes are the height bands of haar/data/synth_length.h (the one definition the synthesiser
// cuts to); buzz cuts are told by their strand length (kBuzzMaxLength there), afros by their size.
// Percentiles: the longest 10 % of strands define the cut (layers and short nape hair are shorter), but
// not the single longest, which may be a flyaway.
constexpr double kLongArcPercentile = 0.90;
constexpr double kTipPercentile = 0.10;

// Scalp regions in UV (u: front hairline -1 .. nape +1; v across). Bangs grow from the front section;
// the length is read from the sides and back so that bangs cannot pass for a short cut; the parting
// from the top strip between the front section and the crown.
constexpr float kFrontMaxU = -0.55f;
constexpr float kFrontMaxAbsV = 0.55f;
constexpr float kLengthMinU = -0.3f;
constexpr float kTopMinU = -0.55f, kTopMaxU = 0.3f, kTopMaxAbsV = 0.75f;

// Texture. Waves of amplitude A and period λ have a mean curvature of about (2/π)·A·(2π/λ)² (1 cm and
// 8 cm: 39/m); helical curls of radius r and pitch p have r / (r² + (p/2π)²) (8 mm and 3 cm: 92/m;
// coils of 3 mm and 8 mm: 280/m). Straight hair only bends around the skull (radius ~9 cm, so < 12/m
// where it touches it and ~0 where it hangs).
// Curvature alone mixes curl size with strand length (a polyline of fixed point count cannot hold
// tight coils on a long strand), so the classes are told apart by the curl radius first:
// - texture is periodic when most strands turn back on themselves within kMaxCurlPeriod; without that
//   (straight hair, or strands shorter than one wave) only strong bending reads as wavy (straight
//   pixies bend ≤ 30/m around the skull, wavy ones ~50/m);
// - periodic hair below kCurlyMinCurvature is wavy (waves ≤ 45/m, curls ≥ 60/m even when stretched);
// - curls tighter than a 5.4 mm radius (an 11 mm coil, crochet-needle size) are kinky coils.
constexpr float kMinPeriodicFraction = 0.5f;
constexpr float kAperiodicWavyMinCurvature = 40.f;
constexpr float kCurlyMinCurvature = 55.f;
constexpr float kKinkyMaxRadius = 0.0054f;
constexpr float kRootZone = 0.02f;       // combing bends strands near the root; curls start after it
constexpr float kMinTextureArc = 0.03f;  // shorter remainders hold less than a curl
constexpr float kTextureStep = 0.0025f;  // resampling step: finer than a 3 mm coil's quarter turn
constexpr std::size_t kMaxTextureStrands = 1500;  // a uniform subset is plenty for a median
constexpr std::size_t kMaxRadiusStrands = 300;
constexpr float kMaxCurlPeriod = 0.15f;  // longer undulations are drape, not texture

// Bangs: a front strand is a bang when it crosses in front of the forehead: below the hairline, above
// the brow, within the forehead's width (hair framing the face passes outside it), near the face plane
// and in front of its root (hair combed back goes behind it). Side-swept bangs end at the temple, so the tips alone would miss them. Bangs are present when a
// good share of the front section does that.
constexpr float kBangBelowHairline = 0.01f;
constexpr float kBangBelowBrow = 0.005f;
constexpr float kBangFrontDepth = 0.035f;  // z ≥ face_front_z − this
constexpr float kForeheadHalfWidth = 0.6f;  // share of the cranium's half-width
// Hair without bangs sends < 1 % of the front section there; side-swept bangs ≥ 10 % (most of the
// section sweeps past the forehead's edge).
constexpr float kBangsMinFraction = 0.08f;
// Kinds: side-swept tips move ≥ 2 cm one way (most of them the same way); curtain tips move ≥ 1.5 cm
// away from the centre line on both sides; choppy tips differ in height by more than a blunt cut's
// few millimetres of jitter (curls blur both, so the two overlap a little).
constexpr float kSideSweepMin = 0.02f;
constexpr float kSideSweepConsensus = 0.8f;
constexpr float kCurtainOutwardMin = 0.015f;
constexpr float kChoppyMinTipSpread = 0.0045f;

// Parting: strands leave a parting sideways; the direction is taken over the first 1.5 cm of each
// strand. Sideways means a lateral component above 0.35 of that direction. Without enough sideways top
// strands, or without a clean flip of direction across one line, there is no parting; a line within
// 1.2 cm of the centre (≈ v ± 0.12) is a centre parting.
constexpr float kDirectionArc = 0.015f;
constexpr float kLateralMin = 0.35f;
constexpr float kMinLateralFraction = 0.35f;
constexpr float kMinPartingAgreement = 0.8f;
constexpr float kCentreBand = 0.012f;

// Volume: mean offset from the scalp of the hair above the ear lobes. Hair lying on the scalp sits a
// few millimetres off it (its own thickness and a collision margin, up to 1 cm with curls); natural hair
// 1–1.9 cm (short normal cuts sit near 1.1 cm, next to the fullest flat ones); a voluminous mass 2–3 cm. An afro is a curly or kinky mass whose outer layer stands more
// than 5 cm off (voluminous curls reach < 4.7 cm).
constexpr float kFlatMaxOffset = 0.0104f;
constexpr float kVoluminousMinOffset = 0.0192f;
constexpr float kAfroMinOuterOffset = 0.05f;
constexpr double kOuterPercentile = 0.9;
constexpr std::size_t kMaxVolumeStrands = 1500;
constexpr std::size_t kVolumePointsPerStrand = 25;

// ---- helpers ----------------------------------------------------------------------------------------

// Indices 0, s, 2s, … of at most `max_count` of n items: a uniform subset independent of any ordering
// of the strands by region.
std::vector<std::size_t> strided_subset(std::size_t n, std::size_t max_count) {
  const std::size_t stride = std::max<std::size_t>(1, (n + max_count - 1) / max_count);
  std::vector<std::size_t> idx;
  for (std::size_t i = 0; i < n; i += stride) idx.push_back(i);
  return idx;
}

// The scalp as seen by the measurement: nearest-vertex UV and offset along the vertex normal. The
// scalp's vertex spacing (~7 mm) is far finer than the regions and offsets measured here.
class ScalpLookup {
 public:
  explicit ScalpLookup(const TriMesh& scalp)
      : V_(scalp.V), UV_(scalp.UV), N_(RowMatrix3f::Zero(scalp.V.rows(), 3)), cloud_{V_.data(), static_cast<std::size_t>(V_.rows())},
        tree_(3, cloud_, nanoflann::KDTreeSingleIndexAdaptorParams(10)) {
    for (Eigen::Index f = 0; f < scalp.num_faces(); ++f) {
      const Eigen::Vector3f a = V_.row(scalp.F(f, 0)), b = V_.row(scalp.F(f, 1)), c = V_.row(scalp.F(f, 2));
      const Eigen::Vector3f n = (b - a).cross(c - a);  // area-weighted
      for (int k = 0; k < 3; ++k) N_.row(scalp.F(f, k)) += n.transpose();
    }
    N_.rowwise().normalize();
    tree_.buildIndex();
  }
  std::uint32_t nearest(const Eigen::Vector3f& p) const {
    std::uint32_t idx = 0;
    float d2 = 0;
    nanoflann::KNNResultSet<float, std::uint32_t> result(1);
    result.init(&idx, &d2);
    tree_.findNeighbors(result, p.data(), nanoflann::SearchParams());
    return idx;
  }
  Eigen::Vector2f uv(std::uint32_t v) const { return UV_.row(v).transpose(); }
  Eigen::Vector3f normal(std::uint32_t v) const { return N_.row(v).transpose(); }
  float offset(std::uint32_t v, const Eigen::Vector3f& p) const {
    return (p - V_.row(v).transpose()).dot(N_.row(v).transpose());
  }

 private:
  RowMatrix3f V_;
  Eigen::Matrix<float, Eigen::Dynamic, 2, Eigen::RowMajor> UV_;
  RowMatrix3f N_;
  XyzCloud cloud_;
  XyzTree tree_;
};

// Arc-length resampling of one strand at a fixed step (the last sample may be closer), from arc `start`.
RowMatrix3f resample_step(const StrandView& s, float start, float step) {
  std::vector<Eigen::Vector3f> out;
  float walked = 0, next = start;
  for (Eigen::Index i = 0; i + 1 < s.rows(); ++i) {
    const Eigen::Vector3f a = s.row(i).transpose(), b = s.row(i + 1).transpose();
    const float len = (b - a).norm();
    while (len > 0 && next <= walked + len) {
      out.push_back(a + (b - a) * ((next - walked) / len));
      next += step;
    }
    walked += len;
  }
  RowMatrix3f m(static_cast<Eigen::Index>(out.size()), 3);
  for (std::size_t i = 0; i < out.size(); ++i) m.row(static_cast<Eigen::Index>(i)) = out[i].transpose();
  return m;
}

// [1 2 1]/4 along the strand, ends kept: removes the corners that resampling a coarser polyline leaves
// and high-frequency frizz, while a coil of 8 samples per turn keeps 85 % of its radius.
RowMatrix3f smooth(const RowMatrix3f& p) {
  RowMatrix3f q = p;
  for (Eigen::Index i = 1; i + 1 < p.rows(); ++i) q.row(i) = 0.25f * (p.row(i - 1) + 2 * p.row(i) + p.row(i + 1));
  return q;
}

}  // namespace

float mean_curvature(const RowMatrix3f& p) {
  float turning = 0, length = 0;
  for (Eigen::Index i = 0; i + 1 < p.rows(); ++i) {
    const Eigen::Vector3f d = (p.row(i + 1) - p.row(i)).transpose();
    length += d.norm();
    if (i == 0) continue;
    const Eigen::Vector3f e = (p.row(i) - p.row(i - 1)).transpose();
    turning += std::atan2(e.cross(d).norm(), e.dot(d));
  }
  return length > 0 ? turning / length : 0.f;
}

namespace {

// Curl period in samples: the lag at which tangents first point most nearly opposite (half a turn of
// a helix or half a wave), doubled. 0 when tangents never turn back (no periodic texture).
int curl_period(const RowMatrix3f& p, int max_lag) {
  const Eigen::Index n = p.rows() - 1;
  RowMatrix3f t = p.bottomRows(n) - p.topRows(n);
  t.rowwise().normalize();
  float prev = 1.f;
  for (int lag = 1; lag <= max_lag && lag < n; ++lag) {
    const float c = (t.topRows(n - lag).array() * t.bottomRows(n - lag).array()).rowwise().sum().mean();
    // A 1 cm, 8 cm wave dips to ~0.6 (J0 of twice its slope angle); drape alone never turns back.
    if (c > prev) return prev < 0.9f ? 2 * (lag - 1) : 0;
    prev = c;
  }
  return 0;
}

// Mean distance of the points from their moving average over one period: a helix's radius exactly,
// 2/π of a wave's amplitude.
float centreline_deviation(const RowMatrix3f& p, int period) {
  const Eigen::Index n = p.rows(), w = period;
  if (w < 2 || n <= w) return 0.f;
  float total = 0;
  Eigen::RowVector3f window = p.topRows(w).colwise().sum();
  for (Eigen::Index i = 0; i + w < n; ++i) {
    const Eigen::RowVector3f centre = window / static_cast<float>(w);
    total += (p.row(i + w / 2) - centre).norm();
    window += p.row(i + w) - p.row(i);
  }
  return total / static_cast<float>(n - w);
}

Texture classify_texture(const AttributeMeasurement& m) {
  if (m.periodic_fraction < kMinPeriodicFraction)
    return m.curvature >= kAperiodicWavyMinCurvature ? Texture::Wavy : Texture::Straight;
  if (m.curvature < kCurlyMinCurvature) return Texture::Wavy;
  return m.curl_radius < kKinkyMaxRadius ? Texture::Kinky : Texture::Curly;
}

LengthClass length_from_tips(float tip_y, const HeadLandmarks& l) {
  for (LengthClass c : all_length_classes()) {
    if (c == LengthClass::Buzz) continue;
    const HeightBand b = length_band(c, l);
    if (tip_y >= b.lo && tip_y < b.hi) return c;
  }
  return LengthClass::MidBack;
}

// The afro class whose ellipsoid radius is nearest the measured size.
LengthClass afro_length(float size, const HeadLandmarks& l) {
  LengthClass best = LengthClass::Pixie;
  float best_d = std::numeric_limits<float>::infinity();
  for (LengthClass c : all_length_classes()) {
    if (c == LengthClass::Buzz) continue;
    const float d = std::abs(afro_radius(c, l) - size);
    if (d < best_d) best_d = d, best = c;
  }
  return best;
}

// ---- per attribute ----------------------------------------------------------------------------------

struct StrandInfo {
  Eigen::Vector2f uv;
  Eigen::Vector3f normal;  // scalp normal at the root
  float arc = 0;
  float lowest_y = 0;
};

// Runs after measure_volume, which decides whether the hair is an afro.
void measure_length(const Strands& s, const std::vector<StrandInfo>& info, const HeadLandmarks& l,
                    AttributeMeasurement& m) {
  std::vector<float> arcs, tips, extents;
  arcs.reserve(info.size());
  const Eigen::Vector3f centre = afro_centre(l), scale(1.f, 1.f, kAfroDepthScale);
  for (std::size_t i = 0; i < info.size(); ++i) {
    arcs.push_back(info[i].arc);
    if (s.strand_size(i) < 2) continue;
    if (info[i].uv.x() >= kLengthMinU) tips.push_back(info[i].lowest_y);
    const StrandView p = s.strand(i);
    extents.push_back((p.row(p.rows() - 1).transpose() - centre).cwiseProduct(scale).norm());
  }
  m.long_arc_length = percentile(arcs, kLongArcPercentile);
  m.tip_height = percentile(tips, kTipPercentile);
  m.median_tip_height = median(tips);
  m.afro_size = percentile(extents, kLongArcPercentile);
  if (m.long_arc_length < kBuzzMaxLength) m.attributes.length = LengthClass::Buzz;
  else if (m.attributes.afro) m.attributes.length = afro_length(m.afro_size, l);
  else if (tips.empty()) m.attributes.length = LengthClass::Pixie;
  else m.attributes.length = length_from_tips(m.tip_height, l);
  m.length_from_tips = m.long_arc_length >= kBuzzMaxLength && !m.attributes.afro && !tips.empty();
  m.median_tip_length = m.length_from_tips ? length_from_tips(m.median_tip_height, l) : m.attributes.length;
}

void measure_texture(const Strands& s, const std::vector<StrandInfo>& info, AttributeMeasurement& m) {
  std::vector<float> curvatures, radii;
  std::size_t radius_tried = 0;
  const std::vector<std::size_t> subset = strided_subset(s.num_strands(), kMaxTextureStrands);
  const std::size_t radius_every = std::max<std::size_t>(1, subset.size() / kMaxRadiusStrands);
  for (std::size_t k = 0; k < subset.size(); ++k) {
    const std::size_t i = subset[k];
    if (info[i].arc < kRootZone + kMinTextureArc) continue;
    // Never finer than the input: resampling between a polyline's vertices adds nothing but corners.
    const float step = std::max(kTextureStep, info[i].arc / static_cast<float>(s.strand_size(i) - 1));
    const RowMatrix3f p = smooth(resample_step(s.strand(i), kRootZone, step));
    if (p.rows() < 4) continue;
    curvatures.push_back(mean_curvature(p));
    if (k % radius_every == 0) {
      ++radius_tried;
      const int period = curl_period(p, static_cast<int>(0.5f * kMaxCurlPeriod / step));
      if (period > 0) radii.push_back(centreline_deviation(p, period));
    }
  }
  m.curvature = median(curvatures);
  m.periodic_fraction = radius_tried ? static_cast<float>(radii.size()) / static_cast<float>(radius_tried) : 0.f;
  m.curl_radius = median(radii);
  m.attributes.texture = classify_texture(m);
  if (m.attributes.texture == Texture::Straight) m.curl_radius = 0.f;
  m.attributes.curl_radius = m.curl_radius;
}

void measure_bangs(const Strands& s, const std::vector<StrandInfo>& info, const HeadLandmarks& l, float centre_x,
                   AttributeMeasurement& m) {
  std::size_t front = 0;
  std::vector<float> dx, outward, tip_y;
  for (std::size_t i = 0; i < info.size(); ++i) {
    if (info[i].uv.x() > kFrontMaxU || std::abs(info[i].uv.y()) > kFrontMaxAbsV || s.strand_size(i) < 2) continue;
    ++front;
    const StrandView p = s.strand(i);
    const Eigen::Vector3f root = p.row(0).transpose(), tip = p.row(p.rows() - 1).transpose();
    bool over_forehead = false;
    for (Eigen::Index k = 1; k < p.rows() && !over_forehead; ++k)
      over_forehead = p(k, 1) < l.front_hairline_y - kBangBelowHairline && p(k, 1) > l.brow_y - kBangBelowBrow &&
                      p(k, 2) > std::max(root.z(), l.face_front_z - kBangFrontDepth) &&
                      std::abs(p(k, 0) - centre_x) < kForeheadHalfWidth * l.head_half_width;
    if (!over_forehead) continue;
    dx.push_back(tip.x() - root.x());
    const float side = root.x() - centre_x;
    outward.push_back(side >= 0 ? dx.back() : -dx.back());
    tip_y.push_back(tip.y());
  }
  m.bangs_fraction = front ? static_cast<float>(dx.size()) / static_cast<float>(front) : 0.f;
  if (m.bangs_fraction < kBangsMinFraction) {
    m.attributes.bangs = Bangs::None;
    return;
  }
  const auto mean = [](const std::vector<float>& v) {
    return std::accumulate(v.begin(), v.end(), 0.f) / static_cast<float>(v.size());
  };
  m.bangs_sweep = mean(dx);
  m.bangs_outward = mean(outward);
  // Interquartile range / 1.35: the std of a normal spread, unmoved by a few stray tips.
  m.bangs_tip_spread = (percentile(tip_y, 0.75) - percentile(tip_y, 0.25)) / 1.35f;
  const float same_way = static_cast<float>(std::count_if(dx.begin(), dx.end(), [&](float d) {
                           return d * m.bangs_sweep > 0;
                         })) / static_cast<float>(dx.size());
  if (std::abs(m.bangs_sweep) >= kSideSweepMin && same_way >= kSideSweepConsensus) m.attributes.bangs = Bangs::SideSwept;
  else if (m.bangs_outward >= kCurtainOutwardMin) m.attributes.bangs = Bangs::Curtain;
  else if (m.bangs_tip_spread >= kChoppyMinTipSpread) m.attributes.bangs = Bangs::Choppy;
  else m.attributes.bangs = Bangs::Blunt;
}

// Lateral (x) share of the direction in which strand i leaves its root, along the scalp: the part
// along the normal is how far the hair stands off (volume), and on the curved top it points sideways
// by itself, which would read every voluminous hairstyle as parted.
float lateral_direction(const StrandView& p, const Eigen::Vector3f& normal) {
  const Eigen::Vector3f root = p.row(0).transpose();
  Eigen::Vector3f d = Eigen::Vector3f::Zero();
  float walked = 0;
  for (Eigen::Index k = 1; k < p.rows() && walked < kDirectionArc; ++k) {
    walked += (p.row(k) - p.row(k - 1)).norm();
    d = p.row(k).transpose() - root;
  }
  d -= d.dot(normal) * normal;
  const float n = d.norm();
  return n > 0 ? d.x() / n : 0.f;
}

void measure_parting(const Strands& s, const std::vector<StrandInfo>& info, float centre_x, AttributeMeasurement& m) {
  std::vector<std::pair<float, int>> lateral;  // (root x, direction sign)
  std::size_t top = 0;
  for (std::size_t i = 0; i < info.size(); ++i) {
    const Eigen::Vector2f uv = info[i].uv;
    if (uv.x() < kTopMinU || uv.x() > kTopMaxU || std::abs(uv.y()) > kTopMaxAbsV || s.strand_size(i) < 2) continue;
    ++top;
    const float lat = lateral_direction(s.strand(i), info[i].normal);
    if (std::abs(lat) >= kLateralMin) lateral.emplace_back(s.strand(i)(0, 0) - centre_x, lat > 0 ? 1 : -1);
  }
  m.lateral_fraction = top ? static_cast<float>(lateral.size()) / static_cast<float>(top) : 0.f;
  m.attributes.parting = Parting::None;
  if (m.lateral_fraction < kMinLateralFraction) return;
  // Best split: strands left of the line (smaller x) go −x, right of it +x. Sweep the sorted roots,
  // counting agreeing strands on both sides.
  std::sort(lateral.begin(), lateral.end());
  const int n = static_cast<int>(lateral.size());
  int positive_right = static_cast<int>(std::count_if(lateral.begin(), lateral.end(), [](auto& e) { return e.second > 0; }));
  int negative_left = 0, best = positive_right, best_k = 0;
  for (int k = 0; k < n; ++k) {  // line between k and k+1
    if (lateral[static_cast<std::size_t>(k)].second > 0) --positive_right;
    else ++negative_left;
    if (negative_left + positive_right > best) best = negative_left + positive_right, best_k = k + 1;
  }
  const auto x_at = [&](int k) { return lateral[static_cast<std::size_t>(std::clamp(k, 0, n - 1))].first; };
  m.parting_x = 0.5f * (x_at(best_k - 1) + x_at(best_k));
  m.parting_agreement = static_cast<float>(best) / static_cast<float>(n);
  if (m.parting_agreement < kMinPartingAgreement) return;
  // The subject faces +z, so their left is +x.
  if (std::abs(m.parting_x) < kCentreBand) m.attributes.parting = Parting::Centre;
  else m.attributes.parting = m.parting_x > 0 ? Parting::Left : Parting::Right;
}

void measure_volume(const Strands& s, const ScalpLookup& scalp, const HeadLandmarks& l, AttributeMeasurement& m) {
  double total = 0;
  std::size_t count = 0;
  std::vector<float> offsets;
  for (std::size_t i : strided_subset(s.num_strands(), kMaxVolumeStrands)) {
    const StrandView p = s.strand(i);
    const Eigen::Index step = std::max<Eigen::Index>(1, p.rows() / static_cast<Eigen::Index>(kVolumePointsPerStrand));
    for (Eigen::Index k = 0; k < p.rows(); k += step) {
      const Eigen::Vector3f q = p.row(k).transpose();
      if (q.y() < l.ear_lobe_y) continue;
      offsets.push_back(std::max(0.f, scalp.offset(scalp.nearest(q), q)));  // inside the head is on it, not below it
      total += offsets.back();
      ++count;
    }
  }
  m.mean_offset = count ? static_cast<float>(total / static_cast<double>(count)) : 0.f;
  m.outer_offset = percentile(offsets, kOuterPercentile);
  m.attributes.volume = m.mean_offset < kFlatMaxOffset        ? Volume::Flat
                        : m.mean_offset < kVoluminousMinOffset ? Volume::Normal
                                                                : Volume::Voluminous;
  const Texture t = m.attributes.texture;
  m.attributes.afro = (t == Texture::Curly || t == Texture::Kinky) && m.outer_offset >= kAfroMinOuterOffset;
}

}  // namespace

AttributeMeasurement measure_hair(const Strands& strands, const Head& head, const HeadLandmarks& landmarks) {
  if (strands.empty()) throw ShapeError("measure_attributes: the hairstyle has no strands");
  if (!head.scalp.has_uv()) throw ShapeError("measure_attributes: " + head.source + " has a scalp without UVs");
  const ScalpLookup scalp(head.scalp);
  const float centre_x = 0.5f * (head.scalp.V.col(0).maxCoeff() + head.scalp.V.col(0).minCoeff());

  std::vector<StrandInfo> info(strands.num_strands());
  for (std::size_t i = 0; i < info.size(); ++i) {
    const StrandView p = strands.strand(i);
    const std::uint32_t v = scalp.nearest(p.row(0).transpose());
    info[i].uv = scalp.uv(v);
    info[i].normal = scalp.normal(v);
    info[i].arc = strand_length(strands, i);
    info[i].lowest_y = p.col(1).minCoeff();
  }
  AttributeMeasurement m;
  measure_texture(strands, info, m);
  measure_volume(strands, scalp, landmarks, m);
  measure_length(strands, info, landmarks, m);
  measure_bangs(strands, info, landmarks, centre_x, m);
  measure_parting(strands, info, centre_x, m);
  return m;
}

AttributeAgreement compare_attributes(const HairAttributes& expected, const HairAttributes& measured) {
  AttributeAgreement a;
  a.length = expected.length == measured.length;
  a.length_within_one = std::abs(static_cast<int>(expected.length) - static_cast<int>(measured.length)) <= 1;
  a.texture = expected.texture == measured.texture;
  a.bangs = expected.bangs == measured.bangs;
  a.parting = expected.parting == measured.parting;
  a.volume = expected.volume == measured.volume;
  a.afro = expected.afro == measured.afro;
  return a;
}

void AgreementTally::add(const AttributeAgreement& a) {
  ++count;
  length += a.length;
  length_within_one += a.length_within_one;
  texture += a.texture;
  bangs += a.bangs;
  parting += a.parting;
  volume += a.volume;
  afro += a.afro;
}

double AgreementTally::min_rate() const {
  if (count == 0) return 1.0;
  return static_cast<double>(std::min({length, texture, bangs, parting, volume, afro})) / count;
}

std::string AgreementTally::report() const {
  std::ostringstream out;
  const std::pair<const char*, int> fields[] = {{"length", length},   {"length_within_one", length_within_one},
                                                {"texture", texture}, {"bangs", bangs},
                                                {"parting", parting}, {"volume", volume},
                                                {"afro", afro}};
  out.precision(3);
  for (const auto& [name, n] : fields)
    out << name << ' ' << (count ? static_cast<double>(n) / count : 1.0) << " (" << n << '/' << count << ")\n";
  return out.str();
}

}  // namespace haar
