#include "haar/models/module_state.h"

#include "haar/core/error.h"

namespace haar {

TensorMap named_state(torch::nn::Module& m, const std::string& prefix) {
  TensorMap out;
  for (const auto& p : m.named_parameters(true)) out[prefix + p.key()] = p.value().detach();
  for (const auto& b : m.named_buffers(true)) out[prefix + b.key()] = b.value().detach();
  return out;
}

void restore_state(torch::nn::Module& m, const TensorMap& tensors, const std::string& prefix, const std::filesystem::path& file) {
  torch::NoGradGuard no_grad;
  const auto copy = [&](const std::string& name, torch::Tensor& target) {
    const auto it = tensors.find(prefix + name);
    if (it == tensors.end()) throw IoError(file.string() + ": missing tensor '" + prefix + name + "'");
    if (it->second.sizes() != target.sizes())
      throw IoError(file.string() + ": '" + prefix + name + "' has shape " + c10::str(it->second.sizes()) +
                    ", the model wants " + c10::str(target.sizes()) + " (was the config changed?)");
    target.copy_(it->second);
  };
  for (auto& p : m.named_parameters(true)) copy(p.key(), p.value());
  for (auto& b : m.named_buffers(true)) copy(b.key(), b.value());
}

}  // namespace haar
