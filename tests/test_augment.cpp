#include <catch2/catch.hpp>

#include <Eigen/Geometry>
#include <cmath>

#include "haar/core/config.h"
#include "haar/data/augment.h"
#include "haar/geometry/head_builder.h"
#include "test_util.h"

using namespace haar;

namespace {

// A straight strand of P points hanging from `root` along `dir`, `length` metres long.
Strands straight(int n, int P, float length, const Eigen::Vector3f& dir = -Eigen::Vector3f::UnitY()) {
  Strands s;
  for (int i = 0; i < n; ++i) {
    RowMatrix3f pts(P, 3);
    const Eigen::Vector3f root(0.01f * static_cast<float>(i), 1.8f, 0.f);
    for (int p = 0; p < P; ++p) pts.row(p) = (root + dir.normalized() * length * static_cast<float>(p) / static_cast<float>(P - 1)).transpose();
    s.add_strand(pts);
  }
  return s;
}

// The same strands with every root moved to the origin (the augmentations' input frame).
Strands root_relative(Strands s) {
  for (std::size_t i = 0; i < s.num_strands(); ++i) {
    auto S = s.strand(i);
    const Eigen::RowVector3f r = S.row(0);
    for (Eigen::Index p = 0; p < S.rows(); ++p) S.row(p) -= r;
  }
  return s;
}

}  // namespace

TEST_CASE("stretch scales every strand about its own root", "[augment]") {
  const Strands q0 = root_relative(straight(3, 100, 0.3f, Eigen::Vector3f(1, -2, 0.5f)));
  Strands q = q0;
  const Eigen::Vector3f a(1.2f, 0.8f, 1.1f);
  stretch_strands(q, a);
  for (std::size_t i = 0; i < q.num_strands(); ++i) {
    CHECK(q.strand(i).row(0).norm() == 0.f);
    for (Eigen::Index p = 0; p < 100; ++p)
      CHECK((q.strand(i).row(p) - q0.strand(i).row(p).cwiseProduct(a.transpose())).norm() < 1e-6f);
  }
}

TEST_CASE("cut keeps the first L points resampled to the point count", "[augment]") {
  const Strands q = root_relative(straight(2, 100, 0.99f));
  const Strands c = cut_strands(q, 50);
  REQUIRE(c.uniform_size() == 100);
  for (std::size_t i = 0; i < c.num_strands(); ++i) {
    CHECK((c.strand(i).row(0) - q.strand(i).row(0)).norm() < 1e-7f);
    CHECK((c.strand(i).row(99) - q.strand(i).row(49)).norm() < 1e-6f);  // the tip is old point L-1
    CHECK(strand_length(c, i) == Approx(0.49f).margin(1e-5));
  }
  CHECK_THROWS_AS(cut_strands(q, 1), ShapeError);
}

TEST_CASE("curl keeps the root fixed and displaces by at most the radius", "[augment]") {
  const Strands q0 = root_relative(straight(4, 100, 0.4f, Eigen::Vector3f(0.3f, -1, 0.2f)));
  Strands q = q0;
  const float R = 0.0025f;
  curl_strands(q, R, 8.f, 20, 32);
  float max_d = 0.f;
  for (std::size_t i = 0; i < q.num_strands(); ++i) {
    CHECK(q.strand(i).row(0).norm() < 1e-7f);
    for (Eigen::Index p = 0; p < 100; ++p) max_d = std::max(max_d, (q.strand(i).row(p) - q0.strand(i).row(p)).norm());
  }
  CHECK(max_d <= R * (1 + 1e-4f));
  CHECK(max_d > 0.9f * R);  // a straight strand curls too (the reference's binormal vanishes there)
  for (std::size_t i = 0; i < q.num_strands(); ++i)
    for (Eigen::Index p = 0; p < 100; ++p) REQUIRE(std::isfinite(q.strand(i)(p, 0)));
}

TEST_CASE("the patch frame G is a proper rotation", "[augment]") {
  Eigen::Matrix3f m;
  m << 0.9f, 0.2f, 0.1f, -0.1f, 0.8f, 0.3f, 0.05f, -0.2f, 0.7f;
  for (const Eigen::Matrix3f& G : {nearest_rotation(m), patch_frame(build_default_head({}).scalp)}) {
    CHECK((G * G.transpose() - Eigen::Matrix3f::Identity()).norm() < 1e-5f);
    CHECK(G.determinant() == Approx(1.f).margin(1e-5));
  }
  const Eigen::Matrix3f R = Eigen::AngleAxisf(0.7f, Eigen::Vector3f(1, 2, 3).normalized()).toRotationMatrix();
  CHECK((nearest_rotation(R) - R).norm() < 1e-5f);
}

TEST_CASE("augmenter variants are seeded and update attributes", "[augment]") {
  const Head head = build_default_head({});
  AugmentConfig cfg;
  cfg.stretch.enabled = false;
  cfg.cut.probability = 1.f;
  cfg.cut.min_keep = 30;
  cfg.curl.enabled = true;
  cfg.curl.max_curls = 40.f;
  cfg.curl.max_radius = 0.004f;
  const Augmenter aug(head, cfg);
  const Strands hair = straight(40, 100, 0.55f);  // from y = 1.8 down to 1.25: armpit length
  HairAttributes a;
  a.length = LengthClass::Armpit;
  a.texture = Texture::Straight;

  const auto v1 = aug.apply(hair, a, 7, 3), v2 = aug.apply(hair, a, 7, 3), v3 = aug.apply(hair, a, 7, 4);
  CHECK(v1.strands.raw_points() == v2.strands.raw_points());
  CHECK(v1.strands.raw_points() != v3.strands.raw_points());
  REQUIRE(v1.attributes);
  REQUIRE(v1.draw.keep >= 30);
  CHECK(v1.draw.keep < 100);
  const HeadLandmarks lm = head_landmarks(head);
  const int shift = static_cast<int>(measure_length_class(v1.strands, lm)) - static_cast<int>(measure_length_class(hair, lm));
  CHECK(static_cast<int>(v1.attributes->length) == static_cast<int>(a.length) + shift);
  std::uint64_t j = 0;
  while (aug.draw(7, j, 100).keep >= 50) ++j;  // a deep cut: to above the shoulders
  CHECK(static_cast<int>(aug.apply(hair, a, 7, j).attributes->length) < static_cast<int>(LengthClass::Shoulder));
  if (v1.draw.curl_radius >= 0.0005f) CHECK(v1.attributes->texture != Texture::Straight);
  for (std::size_t i = 0; i < hair.num_strands(); ++i) CHECK((v1.strands.root(i) - hair.root(i)).norm() < 1e-6f);

  // Switching curl off leaves the cut draw unchanged: each augmentation has its own stream.
  AugmentConfig no_curl = cfg;
  no_curl.curl.enabled = false;
  CHECK(Augmenter(head, no_curl).draw(7, 3, 100).keep == v1.draw.keep);
  CHECK(!aug.apply(hair, std::nullopt, 7, 3).attributes);
}

TEST_CASE("length class follows the landmarks", "[augment]") {
  const HeadLandmarks lm = default_head_landmarks();
  CHECK(measure_length_class(straight(5, 100, 0.02f), lm) == LengthClass::Buzz);
  CHECK(measure_length_class(straight(5, 100, 0.06f), lm) == LengthClass::Pixie);
  CHECK(measure_length_class(straight(5, 100, 1.8f - lm.chin_y), lm) == LengthClass::Chin);
  CHECK(measure_length_class(straight(5, 100, 1.8f - lm.shoulder_y), lm) == LengthClass::Shoulder);
  CHECK(measure_length_class(straight(5, 100, 1.8f - lm.mid_back_y), lm) == LengthClass::MidBack);
}

TEST_CASE("augment config rejects unknown keys", "[augment]") {
  auto c = ConfigReader::from_string("augment:\n  cut:\n    probabilty: 0.5\n");
  CHECK_THROWS_AS(read_augment_config(c.section("augment")), ConfigError);
  auto ok = ConfigReader::from_string("augment:\n  curl:\n    enabled: true\n    max_radius: 0.001\n");
  const AugmentConfig a = read_augment_config(ok.section("augment"));
  CHECK(a.curl.enabled);
  CHECK(a.curl.max_radius == Approx(0.001f));
}
