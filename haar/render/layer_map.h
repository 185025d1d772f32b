#pragma once
// Depth of the outermost hair layer over a coarse grid laid on a view plane (the image, or the plane
// facing the light). How far a point lies behind that layer stands in for how much hair covers it: the
// cheap form of an opacity shadow map that lets dense hair darken towards its inside.
#include <vector>

namespace haar {

class LayerMap {
 public:
  // Grid of cells of side `cell` whose corner (0, 0) sits at plane coordinates (x0, y0).
  LayerMap(int cols, int rows, float x0, float y0, float cell);

  void add(float x, float y, float depth) {
    const int i = static_cast<int>((x - x0_) * inv_cell_), j = static_cast<int>((y - y0_) * inv_cell_);
    if (i < 0 || j < 0 || i >= cols_ || j >= rows_) return;
    const std::size_t k = static_cast<std::size_t>(j) * cols_ + i;
    if (depth < front_[k]) front_[k] = depth;
    count_[k] += 1.f;
  }

  // Closes gaps between splatted points and softens the outline of the hair; call once after the last add().
  void finish();

  // Distance of `depth` behind the outermost layer at (x, y), 0 where no hair lies ahead.
  float depth_below(float x, float y, float depth) const;

 private:
  int cols_, rows_;
  float x0_, y0_, inv_cell_;
  std::vector<float> front_;     // depth of the outermost layer, +inf where no hair lies
  std::vector<float> count_;     // points splatted per cell
  std::vector<float> coverage_;  // how much of a cell's neighbourhood the hair covers, in [0, 1]
};

}  // namespace haar
