#include "haar/render/layer_map.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>

namespace haar {
namespace {

// Marks cells no hair reached: no depth lies behind it.
constexpr float kEmpty = std::numeric_limits<float>::infinity();
// Points per cell (3x3 mean) at which hair counts as an opaque layer.
constexpr float kDensePoints = 6.f;

}  // namespace

LayerMap::LayerMap(int cols, int rows, float x0, float y0, float cell)
    : cols_(std::max(1, cols)), rows_(std::max(1, rows)), x0_(x0), y0_(y0), inv_cell_(1.f / cell),
      front_(static_cast<std::size_t>(cols_) * rows_, kEmpty),
      count_(front_.size(), 0.f) {}

namespace {

// 3x3 filter over a cols x rows grid; `combine` folds the neighbourhood of one cell into its value.
template <typename Combine>
std::vector<float> filter3x3(const std::vector<float>& in, int cols, int rows, Combine combine) {
  std::vector<float> out(in.size());
  for (int j = 0; j < rows; ++j)
    for (int i = 0; i < cols; ++i) {
      float acc[9] = {};
      int n = 0;
      for (int dj = std::max(0, j - 1); dj <= std::min(rows - 1, j + 1); ++dj)
        for (int di = std::max(0, i - 1); di <= std::min(cols - 1, i + 1); ++di)
          acc[n++] = in[static_cast<std::size_t>(dj) * cols + di];
      out[static_cast<std::size_t>(j) * cols + i] = combine(acc, n, in[static_cast<std::size_t>(j) * cols + i]);
    }
  return out;
}

float min_of(const float* v, int n, float) { return *std::min_element(v, v + n); }

float mean_of(const float* v, int n, float) { return std::accumulate(v, v + n, 0.f) / static_cast<float>(n); }

// Mean of the occupied neighbours; an empty cell stays empty.
float occupied_mean(const float* v, int n, float centre) {
  if (centre >= kEmpty) return kEmpty;
  float sum = 0.f;
  int count = 0;
  for (int k = 0; k < n; ++k)
    if (v[k] < kEmpty) {
      sum += v[k];
      ++count;
    }
  return sum / static_cast<float>(count);
}

}  // namespace

void LayerMap::finish() {
  // One 3x3 minimum closes the holes between the sparse points of a strand; that footprint is the
  // hair's coverage. A second grows the layer depth one cell past it, so the softened coverage edge
  // below always has a depth to pair with, and a 3x3 mean removes the steps of nearest-cell splatting.
  const std::vector<float> grown = filter3x3(front_, cols_, rows_, min_of);
  // A lone stray strand is not a layer: coverage saturates only where several points share a cell's
  // neighbourhood, so flyaways do not cast hard stripes of shadow.
  const std::vector<float> density = filter3x3(count_, cols_, rows_, mean_of);
  std::vector<float> covered(grown.size());
  for (std::size_t k = 0; k < grown.size(); ++k)
    covered[k] = grown[k] < kEmpty ? std::min(1.f, density[k] / kDensePoints) : 0.f;
  // Coverage blurred twice (a 5x5 tent) turns the cell-aligned border of the footprint into a ramp,
  // so a shadow cast by the hair outline has no staircase.
  coverage_ = filter3x3(filter3x3(covered, cols_, rows_, mean_of), cols_, rows_, mean_of);
  front_ = filter3x3(filter3x3(grown, cols_, rows_, min_of), cols_, rows_, occupied_mean);
}

float LayerMap::depth_below(float x, float y, float depth) const {
  // Bilinear between cell centres of the per-cell result rather than of the layer depth, so an empty
  // cell contributes "nothing ahead" instead of an infinite depth.
  const float fx = std::clamp((x - x0_) * inv_cell_ - 0.5f, 0.f, cols_ - 1.001f);
  const float fy = std::clamp((y - y0_) * inv_cell_ - 0.5f, 0.f, rows_ - 1.001f);
  const int i = static_cast<int>(fx), j = static_cast<int>(fy);
  const int i1 = std::min(i + 1, cols_ - 1), j1 = std::min(j + 1, rows_ - 1);
  const float tx = fx - i, ty = fy - j;
  const float* r0 = &front_[static_cast<std::size_t>(j) * cols_];
  const float* r1 = &front_[static_cast<std::size_t>(j1) * cols_];
  const float* c0 = &coverage_[static_cast<std::size_t>(j) * cols_];
  const float* c1 = &coverage_[static_cast<std::size_t>(j1) * cols_];
  const auto below = [depth](float front, float cover) { return cover > 0.f ? cover * std::max(0.f, depth - front) : 0.f; };
  return (1 - ty) * ((1 - tx) * below(r0[i], c0[i]) + tx * below(r0[i1], c0[i1])) +
         ty * ((1 - tx) * below(r1[i], c1[i]) + tx * below(r1[i1], c1[i1]));
}

}  // namespace haar
