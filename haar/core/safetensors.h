#pragma once
// safetensors (https://huggingface.co/docs/safetensors) read/write for model weights: an 8-byte
// little-endian header length, a JSON header {name: {dtype, shape, data_offsets}, "__metadata__":
// {str: str}}, then the raw little-endian tensor bytes. Python reads these with numpy or safetensors.
#include <filesystem>
#include <map>
#include <string>

#include <torch/types.h>

namespace haar {

using TensorMap = std::map<std::string, torch::Tensor>;
using Metadata = std::map<std::string, std::string>;

// Writes atomically; tensors may live on any device and need not be contiguous.
void write_safetensors(const std::filesystem::path& path, const TensorMap& tensors, const Metadata& metadata = {});

// Validates the header against the file size before allocating; throws IoError naming the file and entry.
TensorMap read_safetensors(const std::filesystem::path& path, Metadata* metadata = nullptr);

}  // namespace haar
