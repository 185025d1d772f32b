#pragma once
// A square-kernel Conv2d ("same" padding) that can keep its weight pre-packed in oneDNN's blocked layout
// for CPU inference. Eager LibTorch reorders a dense weight into that layout on every call; at the paper
// U-Net's 1280-channel levels in bf16 the reorder costs more than the convolution (`bench_unet
// --profile`). Parameters stay torch.nn.Conv2d's dense `weight` and `bias`, so state dicts are unchanged:
// the packed copy is a cache, rebuilt when the weight changes and bypassed while autograd records.
#include <torch/torch.h>

namespace haar {

class PackedConv2dImpl : public torch::nn::Conv2dImpl {
 public:
  PackedConv2dImpl(int in, int out, int kernel, int stride = 1);
  // Input of another floating dtype is cast to the weight's; the output has the weight's dtype.
  torch::Tensor forward(const torch::Tensor& x);
  // Packing needs MKLDNN and CPU weights; elsewhere (CUDA, builds without oneDNN) this leaves it off.
  void set_packing(bool on);

 private:
  int64_t pad_, stride_;
  bool packing_ = false;
  torch::Tensor packed_;
  const void* packed_from_ = nullptr;
  int64_t packed_version_ = -1;
};
TORCH_MODULE(PackedConv2d);

// set_packing on every PackedConv2d inside `module`.
void set_conv_packing(torch::nn::Module& module, bool on);

}  // namespace haar
