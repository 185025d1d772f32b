#include "haar/text/torchscript_encoder.h"

#include <torch/script.h>
#include <torch/torch.h>

#include <string>

#include "haar/core/error.h"
#include "haar/core/shape_string.h"

namespace haar {
namespace {

// One line of a LibTorch error: the first line, or for a TorchScript interpreter traceback the last
// non-empty one (the Python-style "RuntimeError: ..." line); the rest is backtrace and source context.
std::string one_line(std::string m) {
  if (m.find("Traceback of TorchScript") != std::string::npos) {
    while (!m.empty() && (m.back() == '\n' || m.back() == ' ')) m.pop_back();
    if (auto n = m.rfind('\n'); n != std::string::npos) m.erase(0, n + 1);
    while (!m.empty() && m.front() == ' ') m.erase(0, 1);
    return m;
  }
  if (auto n = m.find('\n'); n != std::string::npos) m.resize(n);
  return m;
}

}  // namespace

struct TorchScriptTextEncoder::Impl {
  torch::jit::Module module;
};

TorchScriptTextEncoder::TorchScriptTextEncoder(const std::filesystem::path& module_file, torch::Device device)
    : impl_(std::make_unique<Impl>()), path_(module_file), device_(device) {
  const std::string file = module_file.string();
  if (!std::filesystem::is_regular_file(module_file))
    throw IoError(file + ": cannot open TorchScript text encoder (no such file)");
  try {
    impl_->module = torch::jit::load(file, device);
  } catch (const c10::Error& e) {
    throw IoError(file + ": not a loadable TorchScript module (save it with torch.jit.script(...).save(FILE)): " +
                  one_line(e.what_without_backtrace()));
  } catch (const std::exception& e) {
    throw IoError(file + ": not a loadable TorchScript module: " + one_line(e.what()));
  }
  impl_->module.eval();
  if (!impl_->module.find_method("forward"))
    throw IoError(file + ": TorchScript module has no forward(ids, mask) method");
  if (impl_->module.hasattr("dim")) {
    const c10::IValue d = impl_->module.attr("dim");
    if (!d.isInt() || d.toInt() <= 0)
      throw IoError(file + ": TorchScript module attribute 'dim' must be a positive int");
    dim_ = d.toInt();
  }
}

TorchScriptTextEncoder::~TorchScriptTextEncoder() = default;
TorchScriptTextEncoder::TorchScriptTextEncoder(TorchScriptTextEncoder&&) noexcept = default;
TorchScriptTextEncoder& TorchScriptTextEncoder::operator=(TorchScriptTextEncoder&&) noexcept = default;

TextCondition TorchScriptTextEncoder::encode(const torch::Tensor& ids, const torch::Tensor& mask) {
  const std::string who = "TorchScriptTextEncoder(" + path_.string() + ")";
  if (!ids.defined() || ids.dim() != 2 || !c10::isIntegralType(ids.scalar_type(), /*includeBool=*/false))
    throw ShapeError(who + ": ids must be int64 [B, L], got " + shape_string(ids));
  if (!mask.defined() || mask.sizes() != ids.sizes())
    throw ShapeError(who + ": mask must be bool " + shape_string(ids) + " like ids, got " + shape_string(mask));
  const std::int64_t B = ids.size(0), L = ids.size(1);
  if (L == 0) throw ShapeError(who + ": ids have no tokens (L = 0)");
  const torch::Tensor m = mask.to(device_, torch::kBool);
  if (B > 0 && !m.any(1).all().item<bool>())
    throw ShapeError(who + ": every mask row needs at least one real token");
  const torch::Tensor x = ids.to(device_, torch::kLong);

  torch::Tensor out;
  {
    torch::InferenceMode guard;
    c10::IValue r;
    try {
      r = impl_->module.forward({x, m});
    } catch (const c10::Error& e) {
      throw ShapeError(who + ": forward(ids " + shape_string(x) + ", mask) failed: " + one_line(e.what_without_backtrace()));
    } catch (const std::exception& e) {  // torch::jit::JITException: an error raised inside the script
      throw ShapeError(who + ": forward(ids " + shape_string(x) + ", mask) failed: " + one_line(e.what()));
    }
    if (!r.isTensor())
      throw ShapeError(who + ": forward returned " + r.tagKind() + ", expected a Tensor [B, L, D]");
    out = r.toTensor();
  }
  if (out.dim() != 3 || out.size(0) != B || out.size(1) != L || out.size(2) == 0 ||
      !c10::isFloatingType(out.scalar_type()) || (dim_ > 0 && out.size(2) != dim_))
    throw ShapeError(who + ": forward returned " + std::string(c10::toString(out.scalar_type())) + " " +
                     shape_string(out) + ", expected floating point [" + std::to_string(B) + ", " + std::to_string(L) +
                     ", " + (dim_ > 0 ? std::to_string(dim_) : std::string("D")) + "]");
  if (dim_ < 0) dim_ = out.size(2);
  // A copy made outside inference mode: an ordinary tensor that autograd may save for backward.
  torch::Tensor context = out.to(device_, torch::kFloat32, /*non_blocking=*/false, /*copy=*/true);
  return {context, m};
}

std::int64_t TorchScriptTextEncoder::dim() {
  if (dim_ < 0) {
    const auto opt = torch::TensorOptions().device(device_);
    encode(torch::zeros({1, 1}, opt.dtype(torch::kLong)), torch::ones({1, 1}, opt.dtype(torch::kBool)));
  }
  return dim_;
}

}  // namespace haar
