#include "haar/geometry/strands.h"

#include <algorithm>
#include <cmath>

#include "haar/core/error.h"

namespace haar {

void Strands::add_strand(const float* xyz, std::size_t n) {
  points_.insert(points_.end(), xyz, xyz + 3 * n);
  offsets_.push_back(offsets_.back() + static_cast<std::int64_t>(n));
}

void Strands::reserve(std::size_t strands, std::size_t points) {
  offsets_.reserve(strands + 1);
  points_.reserve(3 * points);
}

void Strands::clear() {
  points_.clear();
  offsets_.assign(1, 0);
}

std::size_t Strands::uniform_size() const {
  if (empty()) return 0;
  const std::size_t n = strand_size(0);
  // Uniform iff offsets form an arithmetic progression; checking the total first is the common fast path.
  if (num_points() != n * num_strands()) return 0;
  for (std::size_t i = 1; i < offsets_.size(); ++i)
    if (offsets_[i] - offsets_[i - 1] != static_cast<std::int64_t>(n)) return 0;
  return n;
}

Strands Strands::from_uniform(std::vector<float> xyz, std::size_t points_per_strand) {
  if (points_per_strand == 0 || xyz.size() % (3 * points_per_strand) != 0)
    throw ShapeError("Strands::from_uniform: buffer of " + std::to_string(xyz.size()) +
                     " floats is not a whole number of strands of " + std::to_string(points_per_strand) + " points");
  Strands s;
  const std::size_t count = xyz.size() / (3 * points_per_strand);
  s.points_ = std::move(xyz);
  s.offsets_.resize(count + 1);
  for (std::size_t i = 0; i <= count; ++i) s.offsets_[i] = static_cast<std::int64_t>(i * points_per_strand);
  return s;
}

Strands evenly_spaced_subset(const Strands& strands, std::size_t count) {
  const std::size_t n = strands.num_strands();
  if (count >= n) return strands;
  std::vector<std::size_t> pick(count);
  std::size_t points = 0;
  for (std::size_t i = 0; i < count; ++i) {
    pick[i] = i * n / count;
    points += strands.strand_size(pick[i]);
  }
  Strands out;
  out.reserve(count, points);
  for (std::size_t s : pick) out.add_strand(strands.strand(s).data(), strands.strand_size(s));
  return out;
}

float strand_length(const Strands& strands, std::size_t i) {
  const StrandView p = strands.strand(i);
  float len = 0.f;
  for (Eigen::Index k = 1; k < p.rows(); ++k) len += (p.row(k) - p.row(k - 1)).norm();
  return len;
}

Strands resample_arclength(const Strands& strands, std::size_t n) {
  if (n < 2) throw ShapeError("resample_arclength: need at least 2 points per strand, got " + std::to_string(n));
  const std::size_t count = strands.num_strands();
  std::vector<float> out(count * n * 3);
  std::vector<float> cum;
  for (std::size_t s = 0; s < count; ++s) {
    const StrandView p = strands.strand(s);
    float* dst = out.data() + s * n * 3;
    const Eigen::Index m = p.rows();
    cum.assign(static_cast<std::size_t>(m), 0.f);
    for (Eigen::Index k = 1; k < m; ++k) cum[k] = cum[k - 1] + (p.row(k) - p.row(k - 1)).norm();
    const float total = m > 0 ? cum[m - 1] : 0.f;
    if (m == 0) throw ShapeError("resample_arclength: strand " + std::to_string(s) + " has no points");
    if (!(total > 0.f)) {
      for (std::size_t j = 0; j < n; ++j)
        for (int c = 0; c < 3; ++c) dst[3 * j + c] = p(0, c);
      continue;
    }
    // Walk the polyline once: targets are increasing, so the segment index only moves forward.
    Eigen::Index seg = 1;
    for (std::size_t j = 0; j < n; ++j) {
      const float target = total * static_cast<float>(j) / static_cast<float>(n - 1);
      while (seg < m - 1 && cum[seg] < target) ++seg;
      const float a = cum[seg - 1], b = cum[seg];
      const float t = b > a ? std::clamp((target - a) / (b - a), 0.f, 1.f) : 0.f;
      for (int c = 0; c < 3; ++c) dst[3 * j + c] = p(seg - 1, c) + t * (p(seg, c) - p(seg - 1, c));
    }
    // Exact endpoints regardless of float accumulation.
    for (int c = 0; c < 3; ++c) dst[3 * (n - 1) + c] = p(m - 1, c);
  }
  return Strands::from_uniform(std::move(out), n);
}

}  // namespace haar
