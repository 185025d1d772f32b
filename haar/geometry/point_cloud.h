#pragma once
// nanoflann's dataset interface over n points stored as consecutive xyz floats (a RowMatrix3f's data, or a
// flat vector), and the kd-tree type over it: one adaptor for every nearest-point query in haar.
#include <cstddef>
#include <cstdint>
#include <nanoflann.hpp>

namespace haar {

struct XyzCloud {
  const float* xyz = nullptr;
  std::size_t n = 0;
  std::size_t kdtree_get_point_count() const { return n; }
  float kdtree_get_pt(std::size_t i, std::size_t d) const { return xyz[3 * i + d]; }
  template <class BBox>
  bool kdtree_get_bbox(BBox&) const {
    return false;  // let nanoflann compute the bounds
  }
};

using XyzTree = nanoflann::KDTreeSingleIndexAdaptor<nanoflann::L2_Simple_Adaptor<float, XyzCloud>, XyzCloud, 3, std::uint32_t>;

}  // namespace haar
