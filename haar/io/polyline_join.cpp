#include "haar/io/polyline_join.h"

namespace haar::io {

void PolylineJoiner::add(const std::uint32_t* indices, std::size_t n) {
  if (n == 0) return;
  if (!indices_.empty() && indices_.back() == indices[0]) {
    indices_.insert(indices_.end(), indices + 1, indices + n);
    return;
  }
  starts_.push_back(indices_.size());
  indices_.insert(indices_.end(), indices, indices + n);
}

Strands PolylineJoiner::build(const std::vector<float>& xyz, ReadReport& report) const {
  const std::size_t num_vertices = xyz.size() / 3;
  std::vector<bool> used(num_vertices, false);
  for (std::uint32_t i : indices_) used[i] = true;
  std::size_t num_used = 0;
  for (bool u : used) num_used += u;
  report.unused_vertices += num_vertices - num_used;

  Strands out;
  out.reserve(starts_.size(), indices_.size());
  std::vector<float> pts;
  for (std::size_t r = 0; r < starts_.size(); ++r) {
    const std::size_t begin = starts_[r];
    const std::size_t end = r + 1 < starts_.size() ? starts_[r + 1] : indices_.size();
    const std::size_t n = end - begin;
    if (n < 2) {
      ++report.dropped_empty;
      continue;
    }
    pts.resize(3 * n);
    for (std::size_t k = 0; k < n; ++k)
      for (std::size_t c = 0; c < 3; ++c) pts[3 * k + c] = xyz[3 * std::size_t{indices_[begin + k]} + c];
    out.add_strand(pts.data(), n);
  }
  return out;
}

}  // namespace haar::io
