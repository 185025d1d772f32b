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

void ema_update(torch::nn::Module& ema, torch::nn::Module& model, double decay) {
  torch::NoGradGuard no_grad;
  auto src = model.parameters(true);
  auto dst = ema.parameters(true);
  for (std::size_t i = 0; i < src.size(); ++i) dst[i].lerp_(src[i], 1.0 - decay);
  auto sb = model.buffers(true);
  auto db = ema.buffers(true);
  for (std::size_t i = 0; i < sb.size(); ++i) db[i].copy_(sb[i]);
}

}  // namespace haar
