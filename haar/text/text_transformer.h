#pragma once
// The trainable text encoder of the paper's "Transf." ablation: token + position embeddings and a stack
// of pre-norm transformer layers (self-attention with the padding mask, GEGLU feed-forward), trained
// jointly with the U-Net. It turns tokenizer ids into the token sequence the U-Net cross-attends to.
#include <torch/torch.h>

#include "haar/text/text_condition.h"

namespace haar {

class ConfigReader;

struct TextTransformerOptions {
  std::int64_t vocab_size = 0;  // set from the vocabulary
  int width = 256;              // = the U-Net's context_dim
  int layers = 6;
  int heads = 4;
  int max_length = 64;          // tokens, [CLS] and [SEP] included
  // Keeps the seeded initialisation instead of training jointly: a fixed random encoder whose outputs
  // keep every word apart, where joint training lets the words the loss barely rewards drift together.
  bool frozen = false;
};

// Reads (and finishes) a `text:` section's transformer keys; vocab_size stays 0.
TextTransformerOptions read_text_transformer_options(ConfigReader& section);

class TextTransformerImpl : public torch::nn::Module {
 public:
  explicit TextTransformerImpl(const TextTransformerOptions& o);
  // ids [B, L] int64 (L ≤ max_length), mask [B, L] bool. Padding positions come out as zeros.
  TextCondition forward(const torch::Tensor& ids, const torch::Tensor& mask);
  const TextTransformerOptions& options() const { return options_; }

 private:
  TextTransformerOptions options_;
  torch::nn::Embedding token_embedding{nullptr}, position_embedding{nullptr};
  torch::nn::ModuleList blocks{nullptr};
  torch::nn::LayerNorm final_norm{nullptr};
};
TORCH_MODULE(TextTransformer);

}  // namespace haar
