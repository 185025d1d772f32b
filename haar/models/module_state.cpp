#include "haar/models/module_state.h"

#include "haar/core/error.h"

namespace haar {

TensorMap named_state(torch::nn::Module& m, const std::string& prefix) {
  TensorMap out;
  for (const auto& p : m.named_parameters(true)) out[prefix + p.key()] = p.value().detach();
  for (const auto& b : m.named_buffers(true)) out[prefix + b.key()] = b.value().detach();
  return out;
}

namespace {

// Copies prefix+name of `tensors` into each parameter and buffer of `m` that it holds; returns the names
// it does not hold.
std::vector<std::string> copy_present(torch::nn::Module& m, const TensorMap& tensors, const std::string& prefix, const std::filesystem::path& file) {
  torch::NoGradGuard no_grad;
  std::vector<std::string> absent;
  const auto copy = [&](const std::string& name, torch::Tensor& target) {
    const auto it = tensors.find(prefix + name);
    if (it == tensors.end()) {
      absent.push_back(name);
      return;
    }
    if (it->second.sizes() != target.sizes())
      throw IoError(file.string() + ": '" + prefix + name + "' has shape " + c10::str(it->second.sizes()) + ", the model wants " +
                    c10::str(target.sizes()) + " (was the config changed?)");
    // copy_ would convert silently: an I32 relabelling of F32 weights must not load as numbers. Floating
    // types convert (fp32 weights into a bf16 inference model).
    if (it->second.scalar_type() != target.scalar_type() && !(it->second.is_floating_point() && target.is_floating_point()))
      throw IoError(file.string() + ": '" + prefix + name + "' is stored as " + std::string(c10::toString(it->second.scalar_type())) +
                    ", the model wants " + c10::toString(target.scalar_type()) + " (a corrupted or foreign file)");
    target.copy_(it->second);
  };
  for (auto& p : m.named_parameters(true)) copy(p.key(), p.value());
  for (auto& b : m.named_buffers(true)) copy(b.key(), b.value());
  return absent;
}

}  // namespace

void restore_state(torch::nn::Module& m, const TensorMap& tensors, const std::string& prefix, const std::filesystem::path& file) {
  const std::vector<std::string> absent = copy_present(m, tensors, prefix, file);
  if (!absent.empty()) throw IoError(file.string() + ": missing tensor '" + prefix + absent.front() + "'");
}

std::vector<std::string> restore_state_keeping_new(torch::nn::Module& m, const TensorMap& tensors, const std::filesystem::path& file) {
  const TensorMap own = named_state(m);
  for (const auto& [name, t] : tensors)
    if (!own.count(name))
      throw IoError(file.string() + ": holds '" + name + "', which the configured model lacks; a warm start may only add modules");
  return copy_present(m, tensors, "", file);
}

void ema_update(torch::nn::Module& ema, torch::nn::Module& model, double decay) {
  torch::NoGradGuard no_grad;
  const auto apply = [](const std::vector<torch::Tensor>& dst, const std::vector<torch::Tensor>& src, const auto& op) {
    if (dst.size() != src.size())
      throw ShapeError("ema_update: the EMA and the model hold different numbers of tensors (built from different configs?)");
    for (std::size_t i = 0; i < src.size(); ++i) {
      if (dst[i].sizes() != src[i].sizes())
        throw ShapeError("ema_update: tensor " + std::to_string(i) + " is " + c10::str(dst[i].sizes()) + " in the EMA but " +
                         c10::str(src[i].sizes()) + " in the model");
      op(dst[i], src[i]);
    }
  };
  apply(ema.parameters(true), model.parameters(true), [&](torch::Tensor d, const torch::Tensor& s) { d.lerp_(s, 1.0 - decay); });
  apply(ema.buffers(true), model.buffers(true), [](torch::Tensor d, const torch::Tensor& s) { d.copy_(s); });
}

}  // namespace haar
