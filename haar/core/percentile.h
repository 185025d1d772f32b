#pragma once
#include <vector>

namespace haar {

// The q-quantile (0 ≤ q ≤ 1) of v by the nearest rank, round(q·(n − 1)); 0 for an empty v.
float percentile(std::vector<float> v, double q);
inline float median(std::vector<float> v) { return percentile(std::move(v), 0.5); }

}  // namespace haar
