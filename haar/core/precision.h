#pragma once
// Inference precision of the networks (`--precision`): fp32, or bf16 weights and activations where each
// network says which parts stay float32 (UNetImpl::set_precision, StrandVAEImpl::set_decoder_precision).
// Training stays float32.
#include <string>

namespace haar {

enum class Precision { FP32, BF16 };
Precision precision_from_string(const std::string& s);  // "fp32" | "bf16"; ConfigError otherwise

}  // namespace haar
