#pragma once
// A frozen text encoder exported from Python as TorchScript (torch.jit.script / torch.jit.trace, then
// .save(FILE)), run from C++ without Python.
//
// Module contract:
//   forward(ids: Tensor, mask: Tensor) -> Tensor
//     ids   int64 [B, L]  token ids from the tokenizer the module was exported with
//     mask  bool  [B, L]  true = real token, false = padding (every row has at least one real token)
//     returns     [B, L, D] floating point token embeddings (converted to float32 here)
//   Optional: an int attribute `dim` = D; without it dim() runs forward once on a one-token input (id 0).
//
// Example export:
//   class Enc(torch.nn.Module):
//       def __init__(self, clip): super().__init__(); self.clip = clip; self.dim = 768
//       def forward(self, ids, mask): return self.clip(input_ids=ids, attention_mask=mask.long())[0]
//   torch.jit.trace(Enc(clip).eval(), (ids, mask)).save("clip_text.pt")
//
// The module runs in eval mode under torch::InferenceMode; the returned context is an ordinary tensor
// (copied out of inference mode), so it can feed a model that is being trained.
#include <torch/torch.h>

#include <cstdint>
#include <filesystem>
#include <memory>

#include "haar/text/text_condition.h"

namespace haar {

class TorchScriptTextEncoder {
 public:
  // Loads the module onto `device`; IoError naming the file when it is missing or not TorchScript.
  explicit TorchScriptTextEncoder(const std::filesystem::path& module_file, torch::Device device = torch::kCPU);
  ~TorchScriptTextEncoder();
  TorchScriptTextEncoder(TorchScriptTextEncoder&&) noexcept;
  TorchScriptTextEncoder& operator=(TorchScriptTextEncoder&&) noexcept;

  // context [B, L, D] float32 and the mask, both on the encoder's device. ShapeError on bad inputs or
  // when the module returns anything but a [B, L, D] floating-point tensor.
  TextCondition encode(const torch::Tensor& ids, const torch::Tensor& mask);

  // D: the module's `dim` attribute, else the width of one probe forward (cached).
  std::int64_t dim();

  torch::Device device() const { return device_; }
  const std::filesystem::path& path() const { return path_; }

 private:
  struct Impl;  // holds the torch::jit::Module, so <torch/script.h> stays out of this header
  std::unique_ptr<Impl> impl_;
  std::filesystem::path path_;
  torch::Device device_;
  std::int64_t dim_ = -1;
};

}  // namespace haar
