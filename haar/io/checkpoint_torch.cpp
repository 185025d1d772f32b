#include "haar/io/checkpoint_torch.h"

#include "haar/core/error.h"

namespace haar {
namespace {

torch::ScalarType scalar_type(const std::string& dtype) {
  static const std::map<std::string, torch::ScalarType> kTypes = {
      {"float32", torch::kFloat32}, {"float64", torch::kFloat64}, {"float16", torch::kFloat16},
      {"bfloat16", torch::kBFloat16}, {"int64", torch::kInt64},   {"int32", torch::kInt32},
      {"int16", torch::kInt16},     {"int8", torch::kInt8},       {"uint8", torch::kUInt8},
      {"bool", torch::kBool}};
  const auto it = kTypes.find(dtype);
  if (it == kTypes.end()) throw ShapeError("checkpoint: unsupported dtype '" + dtype + "'");
  return it->second;
}

std::string shape_text(const std::vector<std::int64_t>& s) {
  std::string out = "[";
  for (std::size_t i = 0; i < s.size(); ++i) out += (i ? ", " : "") + std::to_string(s[i]);
  return out + "]";
}

}  // namespace

torch::Tensor to_torch(const CheckpointTensor& t) {
  torch::Tensor out = torch::empty(t.shape, torch::TensorOptions().dtype(scalar_type(t.dtype)));
  t.copy_contiguous(out.data_ptr());
  return out;
}

void load_state_dict(torch::nn::Module& module, const std::map<std::string, CheckpointTensor>& tensors,
                     const std::string& source) {
  std::map<std::string, torch::Tensor> targets;
  for (const auto& p : module.named_parameters(true)) targets[p.key()] = p.value();
  for (const auto& b : module.named_buffers(true)) targets[b.key()] = b.value();
  for (const auto& [name, target] : targets) {
    const auto it = tensors.find(name);
    if (it == tensors.end()) throw ShapeError(source + ": missing '" + name + "' " + c10::str(target.sizes()));
    if (it->second.shape != target.sizes().vec())
      throw ShapeError(source + ": '" + name + "' has shape " + shape_text(it->second.shape) + ", the model wants " +
                       c10::str(target.sizes()));
  }
  for (const auto& kv : tensors)
    if (!targets.count(kv.first))
      throw ShapeError(source + ": unexpected '" + kv.first + "' " + shape_text(kv.second.shape) +
                       " (the model has no such parameter or buffer; wrong model config?)");
  torch::NoGradGuard no_grad;
  for (auto& [name, target] : targets) target.copy_(to_torch(tensors.at(name)).to(target.dtype()));
}

}  // namespace haar
