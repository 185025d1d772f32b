// LR and EMA schedules against the reference numbers (haar-python-reference.md §11).
#include <catch2/catch.hpp>

#include "haar/train/schedules.h"

TEST_CASE("InverseLR matches the reference vectors", "[train][schedules]") {
  const std::pair<std::int64_t, double> expected[] = {{0, 1.0000e-6},   {1, 1.9899e-6},     {10, 1.0461e-5},
                                                      {100, 6.3446e-5}, {458, 9.6791e-5},   {1000, 9.5234e-5},
                                                      {20000, 5.0e-5},  {100000, 1.6667e-5}};
  for (const auto& [k, lr] : expected) {
    INFO("k = " << k);
    CHECK(haar::inverse_lr(1e-4, k) == Approx(lr).epsilon(1e-4));
  }
  // The peak sits near k = 458.
  CHECK(haar::inverse_lr(1e-4, 458) > haar::inverse_lr(1e-4, 300));
  CHECK(haar::inverse_lr(1e-4, 458) > haar::inverse_lr(1e-4, 700));
  haar::InverseLrParams floor;
  floor.min_lr = 3e-5;
  CHECK(haar::inverse_lr(1e-4, 100000, floor) == Approx(3e-5).epsilon(1e-6));
}

TEST_CASE("EMA warm-up decay matches the reference vectors", "[train][schedules]") {
  const std::pair<std::int64_t, double> expected[] = {{0, 0.0},         {1, 0.370054},     {10, 0.797836},
                                                      {100, 0.953898},  {1000, 0.990009},  {10000, 0.997846},
                                                      {100000, 0.999536}};
  for (const auto& [n, d] : expected) {
    INFO("n = " << n);
    CHECK(haar::ema_warmup_decay(n) == Approx(d).margin(2e-6));
  }
  CHECK(haar::ema_warmup_decay(999309) == Approx(0.9999).margin(1e-7));
  CHECK(haar::ema_warmup_decay(5000000) == 0.9999);
  haar::EmaWarmupParams later;
  later.start_at = 10;
  CHECK(haar::ema_warmup_decay(5, later) == 0.0);
  CHECK(haar::ema_warmup_decay(11, later) == Approx(0.370054).margin(2e-6));
}
