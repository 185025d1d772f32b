#include "haar/core/precision.h"

#include "haar/core/error.h"

namespace haar {

Precision precision_from_string(const std::string& s) {
  if (s == "fp32") return Precision::FP32;
  if (s == "bf16") return Precision::BF16;
  throw ConfigError("precision '" + s + "': use fp32 or bf16");
}

}  // namespace haar
