#pragma once
// The strand VAE: one strand (P points, root-relative, in the local frame of its scalp face) <-> a
// latent Gaussian. Submodules are named `encoder` and `decoder`, as the two state dicts of Neural
// Haircut's strand_ckpt.pth, so `load_strand_prior` can fill a resnet50 + siren model from it.
#include <torch/torch.h>

#include <filesystem>
#include <memory>
#include <string>

#include "haar/core/precision.h"
#include "haar/models/strand_codec.h"

namespace haar {

class ConfigReader;
struct Checkpoint;

struct StrandVAEOptions {
  std::string encoder = "conv";  // resnet50 | conv | pca (pca only with decoder pca)
  std::string decoder = "mlp";   // siren | mlp | pca
  int latent = 64;
  int points = 100;
  int encoder_width = 256;
  int decoder_width = 512;
  int decoder_layers = 4;
  // Strands are multiplied by this before encoding and decoded segments divided by it, so a network
  // sees O(1) numbers instead of metres. 1 for the published prior, which works in metres.
  double input_scale = 10.0;
};

// Reads (and finishes) a `model:` section.
StrandVAEOptions read_strand_vae_options(ConfigReader section);

struct StrandVAEOutput {
  torch::Tensor recon;           // [B, P, 3] metres, row 0 = 0
  torch::Tensor mu, logvar, z;   // [B, latent]
};

class StrandVAEImpl : public torch::nn::Module {
 public:
  explicit StrandVAEImpl(const StrandVAEOptions& options);

  // strands [B, P, 3] (metres) -> (μ, log σ²), each [B, latent].
  std::pair<torch::Tensor, torch::Tensor> encode(const torch::Tensor& strands);
  // z [B, latent] -> strands [B, P, 3] (metres): the prefix sum of the decoded segments from a zero root.
  torch::Tensor decode(const torch::Tensor& z);
  // Encodes, samples z = μ + exp(logvar / 2) · noise with noise [B, latent] (training; undefined: z = μ),
  // and decodes. The caller draws the noise: training draws it for a whole global batch, so that a rank's
  // shard of it sees the same numbers whatever the number of ranks.
  StrandVAEOutput forward(const torch::Tensor& strands, const torch::Tensor& noise);

  // pca codec only: fits the shared basis to strands [N, P, 3] (metres) in closed form; returns the
  // share of the strands' variance the latent keeps.
  double fit_pca(const torch::Tensor& strands);
  bool is_pca() const { return options_.encoder == "pca"; }

  // bf16: the mlp decoder's weights and layer activations in bfloat16 (3× faster on CPUs with AMX;
  // ≈ 0.2 mm mean point error for the cpu VAE); decode() still sums the segments and returns float32.
  // The others stay float32: siren's sin(30·x) needs more than bf16's 8 bits, and pca is a single
  // matmul already (its bf16-rounded mean strand would shift every strand alike). The encoder is never cast;
  // back to fp32, the decoder keeps its bf16-rounded weights (as UNetImpl::set_precision).
  void set_decoder_precision(Precision p);

  const StrandVAEOptions& options() const { return options_; }

 private:
  StrandVAEOptions options_;
  std::shared_ptr<StrandEncoder> encoder_;
  std::shared_ptr<StrandDecoder> decoder_;
  torch::Dtype decoder_dtype_ = torch::kFloat;  // set_decoder_precision's choice
};
TORCH_MODULE(StrandVAE);

// The first setting in which `recorded` and `actual` differ, as "input_scale is 10, not 1" (the actual
// value first), or "" when they agree.
std::string strand_vae_options_difference(const StrandVAEOptions& recorded, const StrandVAEOptions& actual);

// A trained VAE as one safetensors file: its weights plus its options in the metadata, so a model file
// is self-describing (haar_data encode and haar_sample rebuild it without the training config).
void save_strand_vae(const std::filesystem::path& path, StrandVAE& model);
StrandVAE load_strand_vae(const std::filesystem::path& path);

// Fills a model whose encoder is resnet50 and decoder siren from Neural Haircut's strand_ckpt.pth
// (`encoder` and `decoder` state dicts, names and shapes checked). Throws IoError/ShapeError naming the file.
// The prior works in metres: a model with input_scale ≠ 1 is refused (ConfigError), since it would load
// and then decode every strand scaled wrongly.
void load_strand_prior(StrandVAE& model, const std::filesystem::path& checkpoint);
// The same from a checkpoint already read; `source` names it in errors.
void load_strand_prior(StrandVAE& model, const Checkpoint& checkpoint, const std::string& source);

}  // namespace haar
