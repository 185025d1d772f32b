#pragma once
// A module's parameters and buffers as a name → tensor map and back: what model files (safetensors) and
// training checkpoints store.
#include <torch/torch.h>

#include <filesystem>
#include <string>
#include <vector>

#include "haar/core/safetensors.h"

namespace haar {

// Detached parameters and buffers, named as named_parameters() gives them, each prefixed.
TensorMap named_state(torch::nn::Module& m, const std::string& prefix = "");

// Copies prefix+name of `tensors` into every parameter and buffer of `m`. A missing tensor or a shape
// mismatch throws IoError naming `file` and the tensor (the model was configured differently).
void restore_state(torch::nn::Module& m, const TensorMap& tensors, const std::string& prefix, const std::filesystem::path& file);

// Warm start from another model: copies every tensor of `tensors` into `m`, whose tensors that `tensors`
// lacks (modules the source did not have) keep their initialisation; returns their names. A tensor that
// `m` lacks, or a shape mismatch, throws IoError naming `file`: the two models differ in more than
// added modules.
std::vector<std::string> restore_state_keeping_new(torch::nn::Module& m, const TensorMap& tensors, const std::filesystem::path& file);

// One exponential-moving-average step, θ_ema ← θ_ema + (1 − decay)(θ − θ_ema), over the parameters of
// two identically built modules; buffers are copied.
void ema_update(torch::nn::Module& ema, torch::nn::Module& model, double decay);

}  // namespace haar
