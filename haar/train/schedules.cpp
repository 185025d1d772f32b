#include "haar/train/schedules.h"

#include <algorithm>
#include <cmath>

namespace haar {

double inverse_lr(double base_lr, std::int64_t k, const InverseLrParams& p) {
  const double step = static_cast<double>(k);
  const double warm = 1.0 - std::pow(p.warmup, step + 1.0);
  const double decayed = base_lr * std::pow(1.0 + step / p.inv_gamma, -p.power);
  return warm * std::max(p.min_lr, decayed);
}

double ema_warmup_decay(std::int64_t n, const EmaWarmupParams& p) {
  const double epoch = static_cast<double>(n - p.start_at);
  if (epoch < 0) return 0.0;
  return std::clamp(1.0 - std::pow(1.0 + epoch / p.inv_gamma, -p.power), p.min_value, p.max_value);
}

}  // namespace haar
