#pragma once
// The published HAAR weights as a haar model directory (`haar_data import-checkpoint`,
// docs/published_weights.md): the U-Net of haar_diffusion.pth (train.py's checkpoint: `model_ema`, or
// `model`) and Neural Haircut's strand prior strand_ckpt.pth (`encoder` = resnet50, `decoder` = siren)
// become model.yaml + diffusion.safetensors + vae.safetensors, sampled by haar_sample like any other model.
//
// The U-Net's settings are read off the state dict itself (channels, levels, blocks per level, where the
// SpatialTransformers are, context width, transformer depth), so any UNetModel checkpoint of the
// reference layout imports; only the head count cannot be seen in the weights and comes from the
// checkpoint's `config.model.num_heads` or the caller. The reference's conventions are fixed: σ is
// embedded raw (c_noise = σ), 32 norm groups, no per-texel head, no prior mean, latents unnormalised
// (scale 1, the raw encoder means), σ_data 0.5. The codec works in metres (input_scale 1).
#include <filesystem>
#include <map>
#include <optional>
#include <string>

#include "haar/diffusion/diffusion_model.h"
#include "haar/io/torch_checkpoint.h"

namespace haar {

struct CheckpointImportOptions {
  bool use_ema = true;             // the U-Net's `model_ema` state dict (what the authors sample with), else `model`
  std::optional<int> num_heads;    // attention heads; unset = the checkpoint's config.model.num_heads
  // The text side. None of them: the model samples from condition files only (haar_sample --condition).
  std::filesystem::path embeddings;    // precomputed caption embeddings (precomputed_embeddings.h), or
  std::filesystem::path text_encoder;  // a TorchScript text encoder (torchscript_encoder.h) with
  std::filesystem::path vocab;         // its WordPiece vocab.txt
  double cfg_scale = 1.5;              // the guidance the model is sampled with (the authors' infer.sh)
};

// The U-Net options that a reference state dict (`sd`: keys as UNetModel.state_dict() names them) was
// built with. `config` holds the checkpoint's scalars (Checkpoint::scalars); where it records a setting
// (config.model.model_channels, …) the weights must agree. IoError naming `source` and the key otherwise.
UNetOptions reference_unet_options(const std::map<std::string, CheckpointTensor>& sd,
                                   const std::map<std::string, std::string>& config, const std::string& source,
                                   std::optional<int> num_heads);

// The strand-codec options of a strand_ckpt.pth layout (latent width from encoder.fc, points from the
// SIREN's grid), with input_scale 1. IoError naming `source` when the layout is not the published one.
StrandVAEOptions strand_prior_options(const Checkpoint& prior, const std::string& source);

// Builds both networks from checkpoints already read (strict: every key and shape must match; errors
// name the file and the key) and writes the model directory `out`. Nothing is left under `out` unless
// every file was written: the directory is assembled beside it and renamed into place. Refuses an `out`
// that exists and is not empty.
void import_checkpoints(const Checkpoint& unet, const std::string& unet_source, const Checkpoint& prior,
                        const std::string& prior_source, const CheckpointImportOptions& o, const std::filesystem::path& out);

// The same from the two files.
void import_checkpoint_files(const std::filesystem::path& unet, const std::filesystem::path& prior,
                             const CheckpointImportOptions& o, const std::filesystem::path& out);

}  // namespace haar
