#pragma once
// From checkpoint tensors to LibTorch: conversion, and filling a module's parameters and buffers by name.
#include <torch/torch.h>

#include <map>
#include <string>

#include "haar/io/torch_checkpoint.h"

namespace haar {

// A contiguous CPU tensor holding a copy of `t`'s elements.
torch::Tensor to_torch(const CheckpointTensor& t);

// Copies `tensors` into the parameters and buffers of `module` (names as `named_parameters()` gives
// them), converting dtype where needed. Strict: a missing or unexpected key, or a shape mismatch, throws
// ShapeError naming `source`, the key and both shapes; nothing is modified unless every key matches.
void load_state_dict(torch::nn::Module& module, const std::map<std::string, CheckpointTensor>& tensors,
                     const std::string& source);

}  // namespace haar
