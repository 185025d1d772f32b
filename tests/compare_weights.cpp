// compare_weights: how far two weight files (safetensors: checkpoints, models) are apart, for the tests of
// runs that must agree to a tolerance (data parallel against one process, tests/check_data_parallel.sh).
//   compare_weights A B --max-abs E --max-rel R
// exits 0 when no value differs by more than E and the relative L2 distance of all values together,
// ‖a − b‖ / ‖b‖, is at most R; 1 otherwise. Per-tensor relative distances are not used: tensors that start
// at zero (the U-Net's zero-initialised output layers) stay near zero, where rounding is all there is.
#include <spdlog/spdlog.h>

#include <cmath>

#include "haar/core/app.h"
#include "haar/core/error.h"
#include "haar/core/safetensors.h"

using namespace haar;

int main(int argc, char** argv) {
  CLI::App app{"compare_weights: largest absolute and overall relative L2 difference of two safetensors files"};
  std::string a, b;
  double max_abs = 0, max_rel = 0;
  app.add_option("a", a, "Weights")->required()->check(CLI::ExistingFile);
  app.add_option("b", b, "Reference weights")->required()->check(CLI::ExistingFile);
  app.add_option("--max-abs", max_abs, "Largest difference of one value allowed")->capture_default_str();
  app.add_option("--max-rel", max_rel, "Largest relative L2 distance of all values allowed")->capture_default_str();
  return run_app(app, argc, argv, [&] {
    const TensorMap x = read_safetensors(a), y = read_safetensors(b);
    if (x.size() != y.size()) throw ShapeError(a + " has " + std::to_string(x.size()) + " tensors, " + b + " " + std::to_string(y.size()));
    double worst = 0, sum_diff = 0, sum_ref = 0;
    std::string worst_name;
    for (const auto& [name, t] : x) {
      const auto it = y.find(name);
      if (it == y.end() || !t.sizes().equals(it->second.sizes())) throw ShapeError(name + ": missing or shaped differently in " + b);
      if (t.numel() == 0) continue;
      const torch::Tensor d = t.to(torch::kDouble) - it->second.to(torch::kDouble);
      sum_diff += d.pow(2).sum().item<double>();
      sum_ref += it->second.to(torch::kDouble).pow(2).sum().item<double>();
      const double m = d.abs().max().item<double>();
      if (m > worst) worst = m, worst_name = name;
    }
    const double rel = std::sqrt(sum_diff / std::max(sum_ref, 1e-300));
    std::printf("%zu tensors: largest difference %.3g (%s), relative L2 distance %.3g\n", x.size(), worst,
                worst_name.empty() ? "-" : worst_name.c_str(), rel);
    return worst <= max_abs && rel <= max_rel ? 0 : 1;
  });
}
