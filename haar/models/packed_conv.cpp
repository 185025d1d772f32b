#include "haar/models/packed_conv.h"

namespace haar {

PackedConv2dImpl::PackedConv2dImpl(int in, int out, int kernel, int stride)
    : torch::nn::Conv2dImpl(torch::nn::Conv2dOptions(in, out, kernel).stride(stride).padding(kernel / 2)), pad_(kernel / 2), stride_(stride) {}

void PackedConv2dImpl::set_packing(bool on) {
  packing_ = on && at::hasMKLDNN() && weight.device().is_cpu();
  packed_ = torch::Tensor();
  packed_from_ = nullptr;
}

torch::Tensor PackedConv2dImpl::forward(const torch::Tensor& input) {
  // bf16 inference hands float32 residual-stream tensors to some convolutions (unet.cpp).
  const torch::Tensor x = input.scalar_type() == weight.scalar_type() ? input : input.to(weight.scalar_type());
  if (!packing_ || torch::GradMode::is_enabled() || !x.device().is_cpu()) return torch::nn::Conv2dImpl::forward(x);
  // Inference tensors carry no version counter; weights made under InferenceMode cannot change in place.
  const int64_t version = weight.is_inference() ? 0 : static_cast<int64_t>(weight._version());
  if (!packed_.defined() || packed_from_ != weight.data_ptr() || packed_version_ != version) {
    packed_ = at::mkldnn_reorder_conv2d_weight(weight.to_mkldnn(), {pad_, pad_}, {stride_, stride_}, {1, 1}, 1);
    packed_from_ = weight.data_ptr();
    packed_version_ = version;
  }
  return at::mkldnn_convolution(x.contiguous(), packed_, bias, {pad_, pad_}, {stride_, stride_}, {1, 1}, 1);
}

void set_conv_packing(torch::nn::Module& module, bool on) {
  for (const auto& m : module.modules())
    if (auto* c = m->as<PackedConv2dImpl>()) c->set_packing(on);
}

}  // namespace haar
