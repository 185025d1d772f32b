#pragma once
// A hairstyle as a set of polylines, root first. Points of all strands live in one contiguous xyz
// buffer (strand after strand) with an offsets table, so ragged input from files costs no per-strand
// allocation and a uniform set (every strand with the same count) can be viewed as an [N, P, 3] tensor
// or Eigen matrix without copying (haar/geometry/strands_torch.h).
#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace haar {

using RowMatrix3f = Eigen::Matrix<float, Eigen::Dynamic, 3, Eigen::RowMajor>;
using StrandView = Eigen::Map<const RowMatrix3f>;
using StrandViewMut = Eigen::Map<RowMatrix3f>;

class Strands {
 public:
  Strands() : offsets_{0} {}

  std::size_t num_strands() const { return offsets_.size() - 1; }
  std::size_t num_points() const { return points_.size() / 3; }
  bool empty() const { return num_strands() == 0; }
  std::size_t strand_size(std::size_t i) const { return static_cast<std::size_t>(offsets_[i + 1] - offsets_[i]); }
  std::size_t strand_begin(std::size_t i) const { return static_cast<std::size_t>(offsets_[i]); }

  // Rows are points of strand i (root first).
  StrandView strand(std::size_t i) const {
    return StrandView(points_.data() + 3 * offsets_[i], static_cast<Eigen::Index>(strand_size(i)), 3);
  }
  StrandViewMut strand(std::size_t i) {
    return StrandViewMut(points_.data() + 3 * offsets_[i], static_cast<Eigen::Index>(strand_size(i)), 3);
  }
  Eigen::Vector3f root(std::size_t i) const { return strand(i).row(0).transpose(); }

  // Appends a strand of n points given as xyz triples.
  void add_strand(const float* xyz, std::size_t n);
  void add_strand(const RowMatrix3f& pts) { add_strand(pts.data(), static_cast<std::size_t>(pts.rows())); }
  void reserve(std::size_t strands, std::size_t points);
  void clear();

  // Point count shared by all strands, or 0 when the set is ragged or empty.
  std::size_t uniform_size() const;

  // All points as an [num_points, 3] row-major view.
  StrandView all_points() const { return StrandView(points_.data(), static_cast<Eigen::Index>(num_points()), 3); }
  StrandViewMut all_points() { return StrandViewMut(points_.data(), static_cast<Eigen::Index>(num_points()), 3); }

  const std::vector<float>& raw_points() const { return points_; }
  std::vector<float>& raw_points() { return points_; }
  const std::vector<std::int64_t>& offsets() const { return offsets_; }

  // Builds a uniform set of `count` strands of `points_per_strand` points from a flat xyz buffer.
  static Strands from_uniform(std::vector<float> xyz, std::size_t points_per_strand);

 private:
  std::vector<float> points_;          // 3 * num_points floats
  std::vector<std::int64_t> offsets_;  // num_strands + 1 entries, offsets_[0] == 0
};

// Arc-length resampling of every strand to `n` points (root and tip kept exactly). Strands of a
// single point or zero length become n copies of the root. Requires n >= 2.
Strands resample_arclength(const Strands& strands, std::size_t n = 100);

// `count` strands spread evenly through the set's order (strand ⌊i·N/count⌋ for i < count); a copy of
// all of them when count ≥ N. Generated hair is in scalp order, so the subset covers the scalp evenly.
Strands evenly_spaced_subset(const Strands& strands, std::size_t count);

// Total polyline length of strand i.
float strand_length(const Strands& strands, std::size_t i);

}  // namespace haar
