#include "haar/text/text_condition.h"

#include <torch/torch.h>

#include <algorithm>
#include <string>

#include "haar/core/error.h"
#include "haar/core/shape_string.h"

namespace haar {
namespace {

// context [B, L, D] and mask [B, L]; `what` names the caller for the message.
void check_condition(const TextCondition& c, const std::string& what) {
  if (!c.context.defined() || c.context.dim() != 3)
    throw ShapeError(what + ": context must be [B, L, D], got " + shape_string(c.context));
  if (!c.mask.defined() || c.mask.dim() != 2 || c.mask.size(0) != c.context.size(0) ||
      c.mask.size(1) != c.context.size(1))
    throw ShapeError(what + ": mask must be [B, L] = [" + std::to_string(c.context.size(0)) + ", " +
                     std::to_string(c.context.size(1)) + "] to match context " + shape_string(c.context) + ", got " +
                     shape_string(c.mask));
}

TextCondition concat_plain(const std::vector<TextCondition>& parts) {
  if (parts.empty()) throw ShapeError("concat_conditions: no conditions to concatenate");
  for (std::size_t i = 0; i < parts.size(); ++i)
    check_condition(parts[i], "concat_conditions: part " + std::to_string(i));
  const TextCondition& first = parts.front();
  const std::int64_t D = first.dim();
  const torch::Device device = first.context.device();
  std::int64_t L = 0;
  for (std::size_t i = 0; i < parts.size(); ++i) {
    const TextCondition& p = parts[i];
    if (p.dim() != D)
      throw ShapeError("concat_conditions: part " + std::to_string(i) + " has context dim " +
                       std::to_string(p.dim()) + " but part 0 has " + std::to_string(D));
    if (p.context.device() != device || p.mask.device() != device)
      throw ShapeError("concat_conditions: part " + std::to_string(i) + " is on " + p.context.device().str() +
                       " but part 0 is on " + device.str() + "; move them to one device first");
    L = std::max(L, p.context.size(1));
  }
  std::vector<torch::Tensor> contexts, masks;
  contexts.reserve(parts.size());
  masks.reserve(parts.size());
  for (const auto& p : parts) {
    const std::int64_t pad = L - p.context.size(1);
    torch::Tensor c = p.context.to(first.context.scalar_type());
    torch::Tensor m = p.mask.to(torch::kBool);
    if (pad > 0) {
      c = torch::cat({c, torch::zeros({c.size(0), pad, D}, c.options())}, 1);
      m = torch::cat({m, torch::zeros({m.size(0), pad}, m.options())}, 1);
    }
    contexts.push_back(c);
    masks.push_back(m);
  }
  return {torch::cat(contexts, 0), torch::cat(masks, 0)};
}

TextCondition drop_plain(const TextCondition& c, const torch::Tensor& drop) {
  check_condition(c, "drop_condition");
  const std::int64_t B = c.batch(), L = c.context.size(1);
  if (!drop.defined() || drop.dim() != 1 || drop.size(0) != B)
    throw ShapeError("drop_condition: drop must be [B] = [" + std::to_string(B) + "], got " + shape_string(drop));
  const torch::Tensor d = drop.to(c.context.device()).to(torch::kBool);
  // The null row: token 0 is a real (all-zero) token, the rest is padding.
  torch::Tensor null_mask = torch::zeros({1, L}, c.mask.options().dtype(torch::kBool));
  if (L > 0) null_mask.index_fill_(1, torch::zeros({1}, d.options().dtype(torch::kLong)), true);
  torch::Tensor context = torch::where(d.view({B, 1, 1}), torch::zeros({}, c.context.options()), c.context);
  torch::Tensor mask = torch::where(d.view({B, 1}), null_mask, c.mask.to(torch::kBool));
  return {context, mask};
}

TextCondition select_plain(const TextCondition& c, const torch::Tensor& index) {
  check_condition(c, "select_rows");
  if (!index.defined() || index.dim() != 1 || !(index.scalar_type() == torch::kLong || index.scalar_type() == torch::kInt))
    throw ShapeError("select_rows: index must be a 1-D int64/int32 tensor, got " + shape_string(index));
  if (index.numel() > 0) {
    const std::int64_t lo = index.min().item<std::int64_t>(), hi = index.max().item<std::int64_t>();
    if (lo < 0 || hi >= c.batch())
      throw ShapeError("select_rows: index values must lie in [0, " + std::to_string(c.batch()) + "), got [" +
                       std::to_string(lo) + ", " + std::to_string(hi) + "]");
  }
  const torch::Tensor i = index.to(c.context.device(), torch::kLong);
  return {c.context.index_select(0, i), c.mask.index_select(0, i)};
}

// `main` with the prior encoding `op` gives on the inputs' prior views, where any input has one.
template <typename Op>
TextCondition keep_prior_encoding(TextCondition main, const std::vector<const TextCondition*>& inputs, const Op& op) {
  if (std::none_of(inputs.begin(), inputs.end(), [](const TextCondition* c) { return c->has_prior_encoding(); })) return main;
  std::vector<TextCondition> views;
  for (const TextCondition* c : inputs) views.push_back(c->prior_view());
  const TextCondition prior = op(views);
  main.prior_context = prior.context;
  main.prior_mask = prior.mask;
  return main;
}

}  // namespace

TextCondition null_condition(std::int64_t batch, std::int64_t dim, torch::Device device) {
  if (batch < 0 || dim <= 0)
    throw ShapeError("null_condition: batch must be >= 0 and dim > 0, got batch " + std::to_string(batch) + ", dim " + std::to_string(dim));
  const auto f = torch::TensorOptions().dtype(torch::kFloat32).device(device);
  return {torch::zeros({batch, 1, dim}, f), torch::ones({batch, 1}, f.dtype(torch::kBool))};
}

TextCondition TextCondition::to(torch::Device device) const {
  TextCondition c{context.to(device), mask.to(device)};
  if (has_prior_encoding()) c.prior_context = prior_context.to(device), c.prior_mask = prior_mask.to(device);
  return c;
}

TextCondition concat_conditions(const std::vector<TextCondition>& parts) {
  std::vector<const TextCondition*> inputs;
  for (const auto& p : parts) inputs.push_back(&p);
  return keep_prior_encoding(concat_plain(parts), inputs, [](const std::vector<TextCondition>& v) { return concat_plain(v); });
}

TextCondition drop_condition(const TextCondition& c, const torch::Tensor& drop) {
  return keep_prior_encoding(drop_plain(c, drop), {&c}, [&](const std::vector<TextCondition>& v) { return drop_plain(v[0], drop); });
}

TextCondition select_rows(const TextCondition& c, const torch::Tensor& index) {
  return keep_prior_encoding(select_plain(c, index), {&c}, [&](const std::vector<TextCondition>& v) { return select_plain(v[0], index); });
}

}  // namespace haar
