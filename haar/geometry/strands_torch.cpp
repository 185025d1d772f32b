#include "haar/geometry/strands_torch.h"

#include <torch/torch.h>

#include "haar/core/error.h"

namespace haar {

torch::Tensor strands_as_tensor(const Strands& strands) {
  const std::size_t p = strands.uniform_size();
  if (p == 0)
    throw ShapeError("strands_as_tensor: strands must all have the same point count (use resample_arclength first)");
  // from_blob wants a mutable pointer; callers that need to write go through the mutable raw_points().
  float* data = const_cast<float*>(strands.raw_points().data());
  return torch::from_blob(data, {static_cast<std::int64_t>(strands.num_strands()), static_cast<std::int64_t>(p), 3},
                          torch::TensorOptions().dtype(torch::kFloat32));
}

Strands strands_from_tensor(const torch::Tensor& points) {
  if (points.dim() != 3 || points.size(2) != 3)
    throw ShapeError("strands_from_tensor: expected an [N, P, 3] tensor, got " + c10::str(points.sizes()));
  if (points.size(1) < 1) throw ShapeError("strands_from_tensor: strands need at least one point");
  const torch::Tensor c = points.detach().to(torch::kCPU, torch::kFloat32).contiguous();
  const float* src = c.data_ptr<float>();
  std::vector<float> buf(src, src + c.numel());
  return Strands::from_uniform(std::move(buf), static_cast<std::size_t>(points.size(1)));
}

}  // namespace haar
