#include "haar/models/packed_conv.h"

namespace haar {
namespace {

int64_t version_of(const torch::Tensor& t) { return t.is_inference() ? 0 : static_cast<int64_t>(t._version()); }

// oneDNN refuses some dtypes on some CPUs (bf16 needs AVX-512 BW/VL/DQ) where the dense convolution
// quietly takes a slower path, so try a 1×1 convolution once per dtype.
bool probe_packing(torch::Dtype dtype) {
  try {
    torch::NoGradGuard no_grad;
    const torch::Tensor w = torch::ones({1, 1, 1, 1}, torch::TensorOptions().dtype(dtype));
    const torch::Tensor packed = at::mkldnn_reorder_conv2d_weight(w.to_mkldnn(), {0, 0}, {1, 1}, {1, 1}, 1);
    at::mkldnn_convolution(torch::ones({1, 1, 2, 2}, w.options()), packed, c10::nullopt, {0, 0}, {1, 1}, {1, 1}, 1);
    return true;
  } catch (const c10::Error&) {
    return false;
  }
}

bool packing_supported(torch::Dtype dtype) {
  if (!at::hasMKLDNN() || !at::globalContext().userEnabledMkldnn()) return false;
  static const bool fp32 = probe_packing(torch::kFloat), bf16 = probe_packing(torch::kBFloat16);
  return dtype == torch::kFloat ? fp32 : dtype == torch::kBFloat16 ? bf16 : false;
}

}  // namespace

PackedConv2dImpl::PackedConv2dImpl(int in, int out, int kernel, int stride)
    : torch::nn::Conv2dImpl(torch::nn::Conv2dOptions(in, out, kernel).stride(stride).padding(kernel / 2)), pad_(kernel / 2), stride_(stride) {}

void PackedConv2dImpl::set_packing(bool on) {
  packing_ = on && weight.device().is_cpu() && packing_supported(weight.scalar_type());
  packed_ = torch::Tensor();
  packed_from_ = c10::Storage();
  if (packing_) pack();
}

void PackedConv2dImpl::pack() {
  torch::NoGradGuard no_grad;
  packed_ = at::mkldnn_reorder_conv2d_weight(weight.to_mkldnn(), {pad_, pad_}, {stride_, stride_}, {1, 1}, 1);
  packed_from_ = weight.storage();
  packed_offset_ = weight.storage_offset();
  packed_version_ = version_of(weight);
}

bool PackedConv2dImpl::pack_current() const {
  return packed_.defined() && weight.storage().unsafeGetStorageImpl() == packed_from_.unsafeGetStorageImpl() &&
         weight.storage_offset() == packed_offset_ && version_of(weight) == packed_version_;
}

torch::Tensor PackedConv2dImpl::forward(const torch::Tensor& input) {
  // bf16 inference hands float32 residual-stream tensors to some convolutions (unet.cpp).
  const torch::Tensor x = input.scalar_type() == weight.scalar_type() ? input : input.to(weight.scalar_type());
  if (!packing_ || torch::GradMode::is_enabled() || !x.device().is_cpu() || !weight.device().is_cpu()) return torch::nn::Conv2dImpl::forward(x);
  if (!pack_current()) {
    if (!packing_supported(weight.scalar_type())) return torch::nn::Conv2dImpl::forward(x);  // its dtype changed
    pack();
  }
  return at::mkldnn_convolution(x.contiguous(), packed_, bias, {pad_, pad_}, {stride_, stride_}, {1, 1}, 1);
}

void set_conv_packing(torch::nn::Module& module, bool on) {
  for (const auto& m : module.modules())
    if (auto* c = m->as<PackedConv2dImpl>()) c->set_packing(on);
}

}  // namespace haar
