#pragma once
// A square-kernel Conv2d ("same" padding) that can keep its weight pre-packed in oneDNN's blocked layout
// for CPU inference. Eager LibTorch reorders a dense weight into that layout on every call; at the paper
// U-Net's 1280-channel levels in bf16 the reorder costs more than the convolution (`bench_unet
// --profile`). Parameters stay torch.nn.Conv2d's dense `weight` and `bias`, so state dicts are unchanged:
// the packed copy is a cache, made by set_packing, rebuilt when the weight's storage or version changes
// (load_state_dict, set_data, Module::to) and bypassed while autograd records. Inference tensors carry no
// version counter: after changing such weights in place, call set_packing again.
#include <torch/torch.h>

namespace haar {

class PackedConv2dImpl : public torch::nn::Conv2dImpl {
 public:
  PackedConv2dImpl(int in, int out, int kernel, int stride = 1);
  // Input of another floating dtype is cast to the weight's; the output has the weight's dtype.
  torch::Tensor forward(const torch::Tensor& x);
  // Packs now when on. Stays off where oneDNN cannot run the weight's dtype: CUDA weights, builds
  // without MKLDNN, and bf16 on CPUs without AVX-512, where the dense path falls back on its own.
  void set_packing(bool on);
  bool packing() const { return packing_; }

 private:
  void pack();
  bool pack_current() const;

  int64_t pad_, stride_;
  bool packing_ = false;
  torch::Tensor packed_;
  c10::Storage packed_from_;  // held, so its address cannot be reused by a new weight
  int64_t packed_offset_ = 0, packed_version_ = 0;
};
TORCH_MODULE(PackedConv2d);

// set_packing on every PackedConv2d inside `module`.
void set_conv_packing(torch::nn::Module& module, bool on);

}  // namespace haar
