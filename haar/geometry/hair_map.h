#pragma once
// Hair map of a hairstyle on the scalp texel grid (haar-python-reference §1.4–1.6): every on-scalp
// texel takes the strand whose root is nearest to the texel root, rigidly translated onto it; the
// map is then subsampled to one jittered texel per P×P cell for the latent map.
#include <cstdint>
#include <vector>

#include "haar/core/rng.h"
#include "haar/geometry/scalp.h"
#include "haar/geometry/strands.h"

namespace haar {

struct HairMap {
  int T = 0;
  std::vector<std::int32_t> texel_strand;  // T*T, row-major like ScalpMap; −1 = off-scalp, else source strand

  bool valid(int texel) const { return texel_strand[static_cast<std::size_t>(texel)] >= 0; }
  int num_valid() const;
};

// K = 1 nearest strand root (3-D Euclidean) of every on-scalp texel root; ties go to the lowest strand
// index. Strands must be uniform (same point count), as the strand VAE consumes them.
HairMap build_hair_map(const ScalpMap& scalp, const Strands& strands);

// Strands of the given on-scalp texels (flat row*T+col indices), in that order, in world space with the
// root snapped to the texel root: H[p] = S[p] + (O − S[0]).
Strands hair_strands_world(const HairMap& hair, const ScalpMap& scalp, const Strands& strands,
                           const std::vector<std::int32_t>& texels);
// The same strands root-relative in the texel's face frame, L[p] = R_f (H[p] − O), so L[0] = 0: the
// strand VAE's input. local_to_world with the texels' faces and roots gives hair_strands_world back.
Strands hair_strands_local(const HairMap& hair, const ScalpMap& scalp, const Strands& strands,
                           const std::vector<std::int32_t>& texels);

// One texel per cell of a P×P partition of the T×T grid (cell size k = T/P).
struct TexelSubsample {
  int T = 0, P = 0;
  std::vector<std::int32_t> texel;  // P*P, ordered [a][c]: flat texel index chosen in cell (a, c)
  std::vector<std::uint8_t> mask;   // P*P: the scalp mask at the chosen texel

  // Chosen texels that are on the scalp, in [a][c] order (the cells a latent map holds).
  std::vector<std::int32_t> valid_texels() const;
};

// Stratified jitter (§1.5): for each cell (a, c) an independent o ~ U{0 … k²−1} picks texel
// (a·k + o / k, c·k + o % k). Throws ShapeError unless P divides T.
TexelSubsample jitter_subsample(const ScalpMap& scalp, int P, Rng& rng);

// Inference mask (strand-prior-reference §3.6): cell (a, c) is 1 iff the cell lies wholly on the scalp,
// i.e. its texel is valid for every one of the k² jitter offsets. P*P, ordered [a][c].
std::vector<std::uint8_t> conservative_patch_mask(const ScalpMap& scalp, int P);

}  // namespace haar
