#include "haar/core/edm.h"

#include <algorithm>
#include <cmath>

#include "haar/core/error.h"

namespace haar::edm {

std::vector<double> karras_sigmas(int n, double sigma_min, double sigma_max, double rho) {
  if (n < 1 || !(sigma_min > 0) || !(sigma_max > sigma_min))
    throw ConfigError("karras_sigmas: need n >= 1 and 0 < sigma_min < sigma_max");
  std::vector<double> s(static_cast<std::size_t>(n) + 1, 0.0);
  const double a = std::pow(sigma_max, 1.0 / rho), b = std::pow(sigma_min, 1.0 / rho);
  for (int i = 0; i < n; ++i) {
    const double t = n == 1 ? 0.0 : static_cast<double>(i) / (n - 1);
    s[static_cast<std::size_t>(i)] = std::pow(a + t * (b - a), rho);
  }
  return s;
}

AncestralStep ancestral_step(double sigma, double sigma_next, double eta) {
  if (sigma_next <= 0) return {0.0, 0.0};
  const double up = std::min(sigma_next, eta * std::sqrt(sigma_next * sigma_next * (sigma * sigma - sigma_next * sigma_next) /
                                                         (sigma * sigma)));
  return {std::sqrt(sigma_next * sigma_next - up * up), up};
}

}  // namespace haar::edm
