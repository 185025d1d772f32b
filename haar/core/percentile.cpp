#include "haar/core/percentile.h"

#include <algorithm>
#include <cmath>
#include <cstddef>

namespace haar {

float percentile(std::vector<float> v, double q) {
  if (v.empty()) return 0.f;
  const auto k = static_cast<std::ptrdiff_t>(std::lround(q * static_cast<double>(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[static_cast<std::size_t>(k)];
}

}  // namespace haar
