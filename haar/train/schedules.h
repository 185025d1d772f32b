#pragma once
// Learning-rate and EMA-decay schedules of k-diffusion, as HAAR trains with them
// (../shared/reference/haar-python-reference.md §4; test vectors in §11).
#include <cstdint>

namespace haar {

struct InverseLrParams {
  double inv_gamma = 20000.0;  // steps over which the rate halves (power 1)
  double power = 1.0;
  double warmup = 0.99;        // warm-up factor (1 − warmup^{k+1}): ~1/(1−warmup) steps to reach full rate
  double min_lr = 0.0;
};

// InverseLR at optimizer step k = 0, 1, …:
//   lr_k = (1 − warmup^{k+1}) · max(min_lr, base · (1 + k/inv_gamma)^{−power}).
double inverse_lr(double base_lr, std::int64_t k, const InverseLrParams& p = {});

struct EmaWarmupParams {
  double inv_gamma = 1.0;
  double power = 0.6667;  // as the reference writes it (not 2/3: the §11 vectors depend on it)
  double min_value = 0.0;
  double max_value = 0.9999;
  std::int64_t start_at = 0;  // updates before this one copy the weights (decay 0)
};

// EMA decay before update n (= updates already done, from 0):
//   decay_n = clamp(1 − (1 + (n − start_at)/inv_gamma)^{−power}, min, max), 0 before start_at.
// With min 0 the first update has decay 0 and copies the weights.
double ema_warmup_decay(std::int64_t n, const EmaWarmupParams& p = {});

}  // namespace haar
