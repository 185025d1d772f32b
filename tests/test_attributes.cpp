#include <catch2/catch.hpp>

#include <Eigen/Geometry>

#include <chrono>
#include <cmath>
#include <functional>
#include <random>

#include "haar/core/error.h"
#include "haar/data/synth_length.h"
#include "haar/eval/attributes.h"
#include "haar/geometry/head_builder.h"

using namespace haar;

namespace {

const Head& head() {
  static const Head h = build_default_head();
  return h;
}
const HeadLandmarks& marks() {
  static const HeadLandmarks l = head_landmarks(head());
  return l;
}

// Outward, area-weighted normals of the scalp vertices.
const RowMatrix3f& scalp_normals() {
  static const RowMatrix3f N = [] {
    const TriMesh& s = head().scalp;
    RowMatrix3f n = RowMatrix3f::Zero(s.V.rows(), 3);
    for (Eigen::Index f = 0; f < s.num_faces(); ++f) {
      const Eigen::Vector3f a = s.V.row(s.F(f, 0)), b = s.V.row(s.F(f, 1)), c = s.V.row(s.F(f, 2));
      for (int k = 0; k < 3; ++k) n.row(s.F(f, k)) += (b - a).cross(c - a).transpose();
    }
    n.rowwise().normalize();
    return n;
  }();
  return N;
}

struct Root {
  Eigen::Vector3f p, n;
  float u, v;
};

// Scalp vertices whose UV passes `keep`, as strand roots.
std::vector<Root> roots(const std::function<bool(float u, float v)>& keep) {
  const TriMesh& s = head().scalp;
  std::vector<Root> r;
  for (Eigen::Index i = 0; i < s.V.rows(); ++i)
    if (keep(s.UV(i, 0), s.UV(i, 1))) r.push_back({s.V.row(i).transpose(), scalp_normals().row(i).transpose(), s.UV(i, 0), s.UV(i, 1)});
  return r;
}

// A polyline through `knots`, finely sampled, with `offset(arc, point)` added along the way.
using Offset = std::function<Eigen::Vector3f(float arc)>;
RowMatrix3f polyline(const std::vector<Eigen::Vector3f>& knots, int n, const Offset& offset = nullptr) {
  std::vector<float> cum{0.f};
  for (std::size_t i = 1; i < knots.size(); ++i) cum.push_back(cum.back() + (knots[i] - knots[i - 1]).norm());
  RowMatrix3f out(n, 3);
  std::size_t seg = 0;
  for (int k = 0; k < n; ++k) {
    const float s = cum.back() * static_cast<float>(k) / static_cast<float>(n - 1);
    while (seg + 2 < knots.size() && s > cum[seg + 1]) ++seg;
    const float t = (s - cum[seg]) / std::max(1e-9f, cum[seg + 1] - cum[seg]);
    Eigen::Vector3f p = knots[seg] + t * (knots[seg + 1] - knots[seg]);
    if (offset) p += offset(s);
    out.row(k) = p.transpose();
  }
  return out;
}

// Root -> a little way out along the normal -> straight down to `tip_y`.
std::vector<Eigen::Vector3f> hanging(const Root& r, float tip_y) {
  const Eigen::Vector3f out = r.p + 0.015f * r.n;
  return {r.p, out, Eigen::Vector3f(out.x(), tip_y, out.z())};
}

Offset helix(float radius, float pitch, float start = 0.03f) {
  return [=](float s) -> Eigen::Vector3f {
    if (s < start) return Eigen::Vector3f::Zero();
    const float phi = 2.f * static_cast<float>(M_PI) * (s - start) / pitch;
    const float ramp = std::min(1.f, (s - start) / 0.01f);
    return ramp * radius * Eigen::Vector3f(std::cos(phi) - 1.f, 0, std::sin(phi));
  };
}

Offset wave(float amplitude, float period, float start = 0.03f) {
  return [=](float s) -> Eigen::Vector3f {
    if (s < start) return Eigen::Vector3f::Zero();
    return Eigen::Vector3f(amplitude * std::sin(2.f * static_cast<float>(M_PI) * (s - start) / period), 0, 0);
  };
}

bool side_or_back(float u, float) { return u >= -0.3f; }
bool everywhere(float, float) { return true; }

}  // namespace

TEST_CASE("length class from where the side and back strands end", "[attributes]") {
  const HeadLandmarks& l = marks();
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> jitter(-0.01f, 0.01f);
  for (LengthClass expected : {LengthClass::Ear, LengthClass::Chin, LengthClass::Neck, LengthClass::Shoulder,
                               LengthClass::Armpit, LengthClass::MidBack}) {
    const float tip = length_cut_y(expected, l);  // the synthesiser's cut height for the class
    Strands s;
    int k = 0;
    for (const Root& r : roots(side_or_back)) {
      // A few flyaways far below the cut must not lengthen it; ragged point counts are fine.
      const float t = (++k % 97 == 0) ? 1.0f : tip + jitter(rng);
      s.add_strand(polyline(hanging(r, std::min(t, r.p.y() - 0.02f)), 30 + k % 90));
    }
    INFO(to_string(expected));
    CHECK(measure_attributes(s, head(), l).length == expected);
  }

  Strands buzz, pixie;
  for (const Root& r : roots(everywhere)) {
    buzz.add_strand(polyline({r.p, r.p + 0.012f * r.n}, 10));
    pixie.add_strand(polyline({r.p, r.p + 0.01f * r.n, r.p + 0.01f * r.n - Eigen::Vector3f(0, 0.06f, 0)}, 40));
  }
  CHECK(measure_attributes(buzz, head(), l).length == LengthClass::Buzz);
  CHECK(measure_attributes(pixie, head(), l).length == LengthClass::Pixie);
}

TEST_CASE("ragged ends: the class reads the longest tenth, the median tip the bulk", "[attributes]") {
  const HeadLandmarks& l = marks();
  const float shoulder = length_cut_y(LengthClass::Shoulder, l), armpit = length_cut_y(LengthClass::Armpit, l);
  Strands s;
  int k = 0;
  for (const Root& r : roots(side_or_back)) {
    const float t = (++k % 5 == 0) ? armpit : shoulder;  // one strand in five hangs a class lower
    s.add_strand(polyline(hanging(r, std::min(t, r.p.y() - 0.02f)), 40));
  }
  const AttributeMeasurement m = measure_hair(s, head(), l);
  CHECK(m.attributes.length == LengthClass::Armpit);
  CHECK(m.median_tip_length == LengthClass::Shoulder);
  CHECK(m.median_tip_height == Approx(shoulder).margin(1e-3));
  CHECK(m.tip_height < m.median_tip_height);

  Strands buzz;
  for (const Root& r : roots(everywhere)) buzz.add_strand(polyline({r.p, r.p + 0.012f * r.n}, 10));
  CHECK(m.length_from_tips);
  const AttributeMeasurement b = measure_hair(buzz, head(), l);
  CHECK(!b.length_from_tips);
  CHECK(b.median_tip_length == LengthClass::Buzz);  // not read from tips
}

TEST_CASE("texture and curl radius from curvature along the strands", "[attributes]") {
  const HeadLandmarks& l = marks();
  struct Case {
    Texture texture;
    Offset offset;
    float drop;
    float radius;
  };
  const Case cases[] = {{Texture::Straight, nullptr, 0.30f, 0.f},
                        {Texture::Wavy, wave(0.01f, 0.08f), 0.30f, 0.01f * 2.f / static_cast<float>(M_PI)},
                        {Texture::Curly, helix(0.008f, 0.03f), 0.20f, 0.008f},
                        {Texture::Kinky, helix(0.003f, 0.008f), 0.08f, 0.003f}};
  for (const Case& c : cases) {
    Strands s;
    for (const Root& r : roots(side_or_back)) {
      RowMatrix3f fine = polyline(hanging(r, r.p.y() - c.drop), 2000, c.offset);
      Strands one;
      one.add_strand(fine);
      s.add_strand(resample_arclength(one, 100).strand(0));
    }
    const AttributeMeasurement m = measure_hair(s, head(), l);
    INFO(to_string(c.texture) << ": curvature " << m.curvature << " radius " << m.curl_radius);
    CHECK(m.attributes.texture == c.texture);
    if (c.radius > 0) CHECK(m.curl_radius == Approx(c.radius).epsilon(0.3));
    if (c.texture == Texture::Straight) CHECK(m.curl_radius == 0.f);
  }
}

TEST_CASE("bangs and their kind from the front strands' tips", "[attributes]") {
  const HeadLandmarks& l = marks();
  std::mt19937 rng(5);
  std::uniform_real_distribution<float> U(0.f, 1.f);
  const float z = l.face_front_z + 0.01f;
  const std::pair<Bangs, std::function<Eigen::Vector2f(const Root&)>> cases[] = {
      {Bangs::Blunt, [&](const Root& r) { return Eigen::Vector2f(r.p.x(), l.brow_y + 0.005f + 0.002f * U(rng)); }},
      {Bangs::SideSwept, [&](const Root& r) { return Eigen::Vector2f(r.p.x() + 0.04f, l.brow_y + 0.01f + 0.2f * r.p.x()); }},
      {Bangs::Curtain, [&](const Root& r) { return Eigen::Vector2f(r.p.x() + std::copysign(0.035f, r.p.x()), l.eye_y); }},
      {Bangs::Choppy, [&](const Root& r) { return Eigen::Vector2f(r.p.x(), l.brow_y + 0.03f * U(rng)); }},
      {Bangs::None, nullptr}};
  for (const auto& [expected, tip_of] : cases) {
    Strands s;
    for (const Root& r : roots(everywhere)) {
      const bool front = r.u < -0.6f && std::abs(r.v) < 0.5f;
      if (front && tip_of) {
        const Eigen::Vector2f t = tip_of(r);
        s.add_strand(polyline({r.p, r.p + Eigen::Vector3f(0, 0.005f, 0.02f), Eigen::Vector3f(t.x(), t.y(), z)}, 50));
      } else {  // combed back
        s.add_strand(polyline({r.p, r.p + 0.01f * r.n, r.p + Eigen::Vector3f(0, -0.15f, -0.08f)}, 50));
      }
    }
    const AttributeMeasurement m = measure_hair(s, head(), l);
    INFO(to_string(expected) << ": fraction " << m.bangs_fraction << " sweep " << m.bangs_sweep << " outward "
                             << m.bangs_outward << " spread " << m.bangs_tip_spread);
    CHECK(m.attributes.bangs == expected);
  }
}

TEST_CASE("parting from the direction strands leave the top of the scalp", "[attributes]") {
  const HeadLandmarks& l = marks();
  const std::pair<float, Parting> cases[] = {{0.f, Parting::Centre}, {0.035f, Parting::Left}, {-0.035f, Parting::Right},
                                             {NAN, Parting::None}};
  for (const auto& [x_part, expected] : cases) {
    Strands s;
    for (const Root& r : roots(everywhere)) {
      const Eigen::Vector3f dir = std::isnan(x_part) ? Eigen::Vector3f(0, 0.2f, -1.f)
                                                     : Eigen::Vector3f(r.p.x() >= x_part ? 1.f : -1.f, 0.2f, -0.3f);
      const Eigen::Vector3f out = r.p + 0.02f * dir.normalized() + 0.005f * r.n;
      s.add_strand(polyline({r.p, out, out - Eigen::Vector3f(0, 0.2f, 0)}, 60));
    }
    const AttributeMeasurement m = measure_hair(s, head(), l);
    INFO(to_string(expected) << ": lateral " << m.lateral_fraction << " x " << m.parting_x << " agreement "
                             << m.parting_agreement);
    CHECK(m.attributes.parting == expected);
  }
}

TEST_CASE("volume from the hair's offset off the scalp, and afro", "[attributes]") {
  const HeadLandmarks& l = marks();
  const std::pair<float, Volume> cases[] = {{0.005f, Volume::Flat}, {0.014f, Volume::Normal}, {0.03f, Volume::Voluminous}};
  for (const auto& [mean_offset, expected] : cases) {
    Strands s;
    for (const Root& r : roots(everywhere)) s.add_strand(polyline({r.p, r.p + 2 * mean_offset * r.n}, 20));
    const AttributeMeasurement m = measure_hair(s, head(), l);
    INFO(to_string(expected) << ": offset " << m.mean_offset);
    CHECK(m.mean_offset == Approx(mean_offset).epsilon(0.2));
    CHECK(m.attributes.volume == expected);
    CHECK_FALSE(m.attributes.afro);
  }
  Strands afro;
  for (const Root& r : roots(everywhere)) {
    const Eigen::Vector3f e1 = r.n.unitOrthogonal(), e2 = r.n.cross(e1);
    afro.add_strand(polyline({r.p, r.p + 0.1f * r.n}, 400, [&](float s) -> Eigen::Vector3f {
      const float phi = 2.f * static_cast<float>(M_PI) * s / 0.008f;
      return 0.003f * ((std::cos(phi) - 1.f) * e1 + std::sin(phi) * e2);
    }));
  }
  const AttributeMeasurement m = measure_hair(afro, head(), l);
  INFO("curvature " << m.curvature << " offset " << m.mean_offset);
  CHECK(m.attributes.texture == Texture::Kinky);
  CHECK(m.attributes.afro);
  CHECK(m.attributes.volume == Volume::Voluminous);
}

TEST_CASE("measuring 20k strands is fast and deterministic", "[attributes]") {
  const std::vector<Root> all = roots(everywhere);
  Strands s;
  for (int i = 0; i < 20000; ++i) {
    const Root& r = all[static_cast<std::size_t>(i) % all.size()];
    s.add_strand(polyline(hanging(r, marks().shoulder_y - 0.001f * static_cast<float>(i % 20)), 100, wave(0.01f, 0.08f)));
  }
  const auto t0 = std::chrono::steady_clock::now();
  const AttributeMeasurement a = measure_hair(s, head(), marks());
  const double ms = std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - t0).count();
  WARN("measure_hair on 20k strands x 100 points: " << ms << " ms");
  CHECK(ms < 500);  // ~tens of ms in Release; loose so a busy machine does not fail it
  CHECK(measure_hair(s, head(), marks()).attributes == a.attributes);
  CHECK_THROWS_AS(measure_hair(Strands{}, head(), marks()), ShapeError);
}

TEST_CASE("attribute agreement per field", "[attributes]") {
  HairAttributes a, b;
  b.length = LengthClass::Armpit;  // next to shoulder
  b.bangs = Bangs::Curtain;
  const AttributeAgreement g = compare_attributes(a, b);
  CHECK_FALSE(g.length);
  CHECK(g.length_within_one);
  CHECK_FALSE(g.bangs);
  CHECK(g.texture);
  AgreementTally tally;
  tally.add(g);
  tally.add(compare_attributes(a, a));
  CHECK(tally.min_rate() == Approx(0.5));
  CHECK(tally.report().find("bangs 0.5 (1/2)") != std::string::npos);
}
