#pragma once
// What the U-Net's cross-attention reads: a batch of token sequences with a padding mask. Every text
// encoder (trainable transformer, precomputed embeddings, TorchScript) produces one, and the null
// condition of classifier-free guidance is one too.
#include <torch/torch.h>

#include <vector>

namespace haar {

struct TextCondition {
  torch::Tensor context;  // [B, L, D] float
  torch::Tensor mask;     // [B, L] bool, true = real token; every row has at least one true entry
  // The prior mean's own encoding of the same prompts (model.prior.text: own), or undefined where the
  // prior reads `context`. The null condition needs none: each encoder's null is the same zero token.
  torch::Tensor prior_context{}, prior_mask{};

  std::int64_t batch() const { return context.size(0); }
  std::int64_t dim() const { return context.size(2); }
  bool has_prior_encoding() const { return prior_context.defined(); }
  // What the prior mean reads: its own encoding, else `context`.
  TextCondition prior_view() const { return has_prior_encoding() ? TextCondition{prior_context, prior_mask} : TextCondition{context, mask}; }
  TextCondition to(torch::Device device) const;
};

// The reference's unconditional context: one all-zero token per sample.
TextCondition null_condition(std::int64_t batch, std::int64_t dim, torch::Device device = torch::kCPU);

// The functions below keep a prior encoding when any input has one (the others lend it their `context`).

// Rows of several conditions stacked into one batch, padded to the longest sequence (padding masked).
TextCondition concat_conditions(const std::vector<TextCondition>& parts);

// Row i replaced by the null condition where drop[i] is true (condition dropout for CFG training).
TextCondition drop_condition(const TextCondition& c, const torch::Tensor& drop);

// Rows selected by index, as in index_select.
TextCondition select_rows(const TextCondition& c, const torch::Tensor& index);

}  // namespace haar
