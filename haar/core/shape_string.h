#pragma once
// Tensor shapes in error messages: "[2, 64, 32, 32]", or "undefined" for an empty tensor handle.
#include <torch/torch.h>

#include <string>

namespace haar {

inline std::string shape_string(const torch::Tensor& t) { return t.defined() ? c10::str(t.sizes()) : "undefined"; }

}  // namespace haar
