// Strands container, arc-length resampling and the zero-copy tensor bridge.
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include "haar/core/error.h"
#include "haar/geometry/strands.h"
#include "haar/geometry/strands_torch.h"

using namespace haar;

namespace {

Strands two_strands() {
  Strands s;
  const float a[] = {0, 0, 0, 1, 0, 0, 1, 2, 0};  // L-shape, length 3
  const float b[] = {5, 5, 5, 5, 6, 5};           // straight, length 1
  s.add_strand(a, 3);
  s.add_strand(b, 2);
  return s;
}

}  // namespace

TEST_CASE("strands keep a ragged layout with offsets", "[geometry][strands]") {
  const Strands s = two_strands();
  CHECK(s.num_strands() == 2);
  CHECK(s.num_points() == 5);
  CHECK(s.strand_size(0) == 3);
  CHECK(s.strand_begin(1) == 3);
  CHECK(s.uniform_size() == 0);
  CHECK(s.root(1) == Eigen::Vector3f(5, 5, 5));
  CHECK(strand_length(s, 0) == Approx(3.0f));
}

TEST_CASE("an evenly spaced subset picks strand floor(i*N/M) and keeps ragged strands whole", "[geometry][strands]") {
  Strands s;
  for (int i = 0; i < 10; ++i) {
    std::vector<float> xyz(3 * static_cast<std::size_t>(i + 1), static_cast<float>(i));
    s.add_strand(xyz.data(), xyz.size() / 3);
  }
  const Strands sub = evenly_spaced_subset(s, 4);  // strands 0, 2, 5, 7
  REQUIRE(sub.num_strands() == 4);
  const int expect[] = {0, 2, 5, 7};
  for (std::size_t k = 0; k < 4; ++k) {
    CHECK(sub.strand_size(k) == static_cast<std::size_t>(expect[k] + 1));
    CHECK(sub.root(k).x() == static_cast<float>(expect[k]));
  }
  CHECK(evenly_spaced_subset(s, 10).raw_points() == s.raw_points());
  CHECK(evenly_spaced_subset(s, 99).num_strands() == 10);
  CHECK(evenly_spaced_subset(s, 0).empty());
}

TEST_CASE("arc-length resampling spaces points evenly and keeps both ends", "[geometry][strands]") {
  const Strands r = resample_arclength(two_strands(), 7);
  REQUIRE(r.uniform_size() == 7);
  const auto a = r.strand(0);
  // Length 3 in 6 equal steps of 0.5: the corner (1,0,0) is point 2, the tip (1,2,0) is point 6.
  CHECK((a.row(2) - Eigen::RowVector3f(1, 0, 0)).norm() < 1e-6f);
  CHECK((a.row(3) - Eigen::RowVector3f(1, 0.5f, 0)).norm() < 1e-6f);
  CHECK(a.row(6) == Eigen::RowVector3f(1, 2, 0));
  CHECK(a.row(0) == Eigen::RowVector3f(0, 0, 0));
  for (int k = 1; k < 7; ++k) CHECK((a.row(k) - a.row(k - 1)).norm() == Approx(0.5f));
  CHECK(strand_length(r, 1) == Approx(1.0f));
}

TEST_CASE("resampling handles degenerate strands and rejects bad counts", "[geometry][strands]") {
  Strands s;
  const float p[] = {1, 2, 3};
  s.add_strand(p, 1);
  const float z[] = {1, 1, 1, 1, 1, 1};
  s.add_strand(z, 2);
  const Strands r = resample_arclength(s, 4);
  for (std::size_t i = 0; i < 2; ++i)
    for (int k = 0; k < 4; ++k) CHECK(r.strand(i).row(k) == s.strand(i).row(0));
  CHECK_THROWS_AS(resample_arclength(s, 1), ShapeError);
}

TEST_CASE("resampling a uniformly sampled straight strand is the identity", "[geometry][strands]") {
  Strands s;
  RowMatrix3f pts(100, 3);
  for (int k = 0; k < 100; ++k) pts.row(k) << 0.f, 1.8f - 0.003f * k, 0.1f;
  s.add_strand(pts);
  const Strands r = resample_arclength(s, 100);
  CHECK((r.strand(0) - s.strand(0)).cwiseAbs().maxCoeff() < 1e-5f);
}

TEST_CASE("tensor view shares memory, from_tensor copies once", "[geometry][strands][torch]") {
  Strands s = resample_arclength(two_strands(), 4);
  torch::Tensor t = strands_as_tensor(s);
  CHECK(t.sizes() == torch::IntArrayRef({2, 4, 3}));
  CHECK(t.data_ptr<float>() == s.raw_points().data());
  CHECK(t[1][0][1].item<float>() == 5.0f);
  const Strands back = strands_from_tensor(t * 2);
  CHECK(back.uniform_size() == 4);
  CHECK(back.root(1) == Eigen::Vector3f(10, 10, 10));
  CHECK_THROWS_AS(strands_as_tensor(two_strands()), ShapeError);
  CHECK_THROWS_AS(strands_from_tensor(torch::zeros({2, 3})), ShapeError);
}
