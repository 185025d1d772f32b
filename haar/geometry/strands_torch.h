#pragma once
// Zero-copy bridges between Strands and LibTorch tensors, for the models' hot paths.
#include <torch/types.h>

#include "haar/geometry/strands.h"

namespace haar {

// [N, P, 3] float32 view of a uniform set's buffer (no copy). The tensor borrows the memory: it is valid
// while `strands` lives and is not resized. Throws ShapeError for ragged or empty sets.
torch::Tensor strands_as_tensor(const Strands& strands);

// Strands from an [N, P, 3] tensor on any device and dtype (one bulk copy into the buffer).
Strands strands_from_tensor(const torch::Tensor& points);

}  // namespace haar
