#pragma once
// The two halves of the strand VAE behind small interfaces, so the config picks an encoder and a decoder
// independently. Shapes: strands [B, P, 3] (root-relative, local frame, row 0 = 0) -> encoder ->
// [B, 2·latent] (μ then log σ²); decoder: z [B, latent] -> P−1 segment vectors [B, P−1, 3].
#include <torch/torch.h>

#include <memory>
#include <string>

namespace haar {

class StrandEncoder : public torch::nn::Module {
 public:
  virtual torch::Tensor forward(const torch::Tensor& strands) = 0;
};

class StrandDecoder : public torch::nn::Module {
 public:
  virtual torch::Tensor forward(const torch::Tensor& z) = 0;
};

struct CodecOptions {
  int latent = 64;
  int points = 100;
  int width = 256;   // hidden width: SIREN/modulator width, MLP width, conv encoder's widest channels
  int layers = 8;    // SIREN depth / MLP hidden layers
};

// "resnet50": the reference 1-D ResNet-50 (parameter names of strand_ckpt.pth's `encoder`);
// "conv": a small strided 1-D conv net for CPU training; "pca": a fitted linear basis (strand_pca.h).
// Throws ConfigError for other names.
std::shared_ptr<StrandEncoder> make_strand_encoder(const std::string& kind, const CodecOptions& o);

// "siren": the reference modulated SIREN (names of strand_ckpt.pth's `decoder`);
// "mlp": all segments from one MLP pass — the fast decoder; "pca": the fitted basis. Throws ConfigError
// for other names.
std::shared_ptr<StrandDecoder> make_strand_decoder(const std::string& kind, const CodecOptions& o);

}  // namespace haar
