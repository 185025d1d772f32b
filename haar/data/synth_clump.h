#pragma once
// Clumping: strands are pulled toward their clump's centre strand, not at all at the root and most
// toward the tip, where a share of the pull is released again (tip spread) so clumps end in
// feathered points. Curly hair clumps strongly, which together with a per-clump curl phase forms
// ringlets.
#include <Eigen/Core>

#include <vector>

namespace haar {

struct ClumpParams {
  float factor = 0.4f;      // pull at the tip before the spread, 0..1
  float tip_spread = 0.3f;  // share of the pull released at the very tip, 0..1
};

// Pull weight at fraction t (0 root .. 1 tip) of the strand.
float clump_weight(float t, const ClumpParams& p);

// Moves each point k of `strand` toward point k of `centre` (both n points) by clump_weight(k/(n−1)).
void clump_strand(float* strand, const float* centre, int n, const ClumpParams& p);

// For every root, the nearest centre (index into `centres`, which index into `roots`) of the same
// group, or -1. Centres come from a uniform grid over root positions so the search stays local.
std::vector<int> assign_clumps(const std::vector<Eigen::Vector3f>& roots, const std::vector<int>& groups,
                               const std::vector<int>& centres);

}  // namespace haar
