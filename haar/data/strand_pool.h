#pragma once
// Training strands for the strand VAE: from each hairstyle of a dataset split, the strands of a seeded
// random set of hair-map texels, root-snapped and in their face's local frame (exactly what the VAE
// encodes when a hair map is built), gathered into tensors once so training never regrows hair.
#include <torch/torch.h>

#include <cstdint>

#include "haar/data/dataset.h"

namespace haar {

struct ScalpMap;

struct StrandPoolOptions {
  int per_hairstyle = 512;  // texels drawn per hairstyle (all valid ones if fewer)
  int max_hairstyles = 0;   // 0 = every record of the split
  int threads = 0;          // 0 = all cores
};

struct StrandPool {
  torch::Tensor strands;    // [N, P, 3] float32, local frame, row 0 = 0
  torch::Tensor texture;    // [N] int64: Texture of the source hairstyle, −1 when unlabelled
  torch::Tensor hairstyle;  // [N] int64: dataset record index
  std::int64_t size() const { return strands.defined() ? strands.size(0) : 0; }
};

// Deterministic in (dataset, scalp, split, options, seed) whatever the thread count.
StrandPool build_strand_pool(const Dataset& dataset, const ScalpMap& scalp, Split split,
                             const StrandPoolOptions& options, std::uint64_t seed);

}  // namespace haar
