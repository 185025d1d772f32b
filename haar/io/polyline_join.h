#pragma once
// Rebuilds strands from polylines given as runs of vertex indices (PLY edges, OBJ `l` elements). A run
// whose first index is the last index of the run before it continues that strand: that is how strands
// written as one 2-point segment after another (Blender's importers, Perm's OBJ) come back whole.
#include <cstddef>
#include <cstdint>
#include <vector>

#include "haar/geometry/strands.h"
#include "haar/io/hair_io.h"

namespace haar::io {

class PolylineJoiner {
 public:
  void add(const std::uint32_t* indices, std::size_t n);
  bool empty() const { return starts_.empty(); }
  std::size_t num_indices() const { return indices_.size(); }

  // Strands with positions from `xyz` (3 floats per vertex, every index already checked to be in range).
  // Runs of a single point are dropped and counted in report.dropped_empty; vertices on no run are counted
  // in report.unused_vertices.
  Strands build(const std::vector<float>& xyz, ReadReport& report) const;

 private:
  std::vector<std::uint32_t> indices_;
  std::vector<std::size_t> starts_;  // where each joined run begins in indices_
};

}  // namespace haar::io
