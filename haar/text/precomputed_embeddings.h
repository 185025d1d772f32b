#pragma once
// Text conditions computed beforehand by an external frozen encoder (BLIP-2, CLIP, ...) for a fixed set
// of captions, so training and sampling need neither the encoder nor Python.
//
// File layout (safetensors, haar/core/safetensors.h; also documented in docs/dataset.md):
//
//   tensor   embeddings   float32 | float16 | bfloat16   [N, L, D]  token embeddings of caption n
//                                                        or [N, D]  one vector per caption (L = 1)
//   tensor   mask         bool | uint8 (0/1)  [N, L]     optional; true = real token, absent = all real;
//                                                        every row needs at least one real token
//   metadata captions     JSON array of N strings: row n embeds captions[n] (exact, case-sensitive text;
//                                                        no duplicates)
//   metadata format       "haar-text-embeddings" (written by write(), not required when reading)
//
// In Python:
//   from safetensors.torch import save_file
//   save_file({"embeddings": emb.half().contiguous(), "mask": mask.bool()},
//             "captions.safetensors", metadata={"captions": json.dumps(captions)})
//
// A single condition for `haar_sample --condition FILE` (load_condition_file) is a safetensors file with
// a tensor `embedding` [D] or [L, D] (float32/float16/bfloat16; optional `mask` [L]), or a file of the
// layout above holding exactly one row.
#include <torch/torch.h>

#include <cstdint>
#include <filesystem>
#include <map>
#include <string>
#include <unordered_map>
#include <vector>

#include "haar/text/text_condition.h"

namespace haar {

class PrecomputedEmbeddings {
 public:
  // Reads and validates the whole file; IoError naming the file and the offending tensor or key.
  explicit PrecomputedEmbeddings(const std::filesystem::path& path);

  std::int64_t dim() const { return embeddings_.size(2); }                    // D
  std::int64_t tokens() const { return embeddings_.size(1); }                 // L as stored
  std::size_t size() const { return captions_.size(); }                       // N
  const std::vector<std::string>& captions() const { return captions_; }
  const std::filesystem::path& path() const { return path_; }
  bool contains(const std::string& caption) const { return rows_.count(caption) != 0; }

  // The captions' rows as one batch: context [B, L', D] float32 on the CPU, mask [B, L'] bool, where L'
  // drops the trailing token columns that are padding in every selected row. IoError naming the file and
  // the first caption that has no embedding (and how to make one).
  TextCondition lookup(const std::vector<std::string>& captions) const;

  // Writes the layout above atomically. embeddings [N, L, D] or [N, D] floating point (float16 and
  // bfloat16 are kept, other types stored as float32); mask [N, L] (any dtype, nonzero = real token),
  // undefined = all real. ShapeError on inconsistent shapes, duplicate captions or an all-padding row.
  static void write(const std::filesystem::path& path, const std::vector<std::string>& captions,
                    const torch::Tensor& embeddings, const torch::Tensor& mask = {});

 private:
  friend TextCondition load_condition_file(const std::filesystem::path& path);
  PrecomputedEmbeddings(const std::filesystem::path& path, std::map<std::string, torch::Tensor> tensors,
                        const std::map<std::string, std::string>& metadata);

  std::filesystem::path path_;
  torch::Tensor embeddings_;  // [N, L, D] as stored (float32/float16/bfloat16)
  torch::Tensor mask_;        // [N, L] bool
  std::vector<std::string> captions_;
  std::unordered_map<std::string, std::int64_t> rows_;
};

// One precomputed condition for sampling: batch 1, context [1, L, D] float32, mask [1, L] bool.
// IoError naming the file and the expected layout (see the top of this header).
TextCondition load_condition_file(const std::filesystem::path& path);

}  // namespace haar
