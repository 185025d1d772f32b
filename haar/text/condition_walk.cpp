#include "haar/text/condition_walk.h"

#include "haar/core/error.h"

namespace haar {
namespace {

TextCondition walk_rows(const TextCondition& ab, const std::vector<double>& weights) {
  std::vector<torch::Tensor> ctx, mask;
  for (double w : weights) {
    ctx.push_back(ab.context[0] * (1 - w) + ab.context[1] * w);
    mask.push_back(w == 0 ? ab.mask[0] : w == 1 ? ab.mask[1] : ab.mask[0] | ab.mask[1]);
  }
  return {torch::stack(ctx), torch::stack(mask)};
}

}  // namespace

TextCondition walk_conditions(const TextCondition& a, const TextCondition& b, const std::vector<double>& weights) {
  if (a.batch() != 1 || b.batch() != 1)
    throw ShapeError("walk_conditions: the two ends must be one row each, got " + std::to_string(a.batch()) + " and " + std::to_string(b.batch()));
  if (weights.empty()) throw ShapeError("walk_conditions: no weights");
  const TextCondition ab = concat_conditions({a, b});
  TextCondition out = walk_rows(ab, weights);
  if (ab.has_prior_encoding()) {
    const TextCondition p = walk_rows(ab.prior_view(), weights);
    out.prior_context = p.context, out.prior_mask = p.mask;
  }
  return out;
}

}  // namespace haar
