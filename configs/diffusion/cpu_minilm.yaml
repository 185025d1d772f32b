# The shipped default moved onto the frozen pretrained all-MiniLM-L6-v2 (docs/eval/report.md, "A pretrained
# text encoder"; not the default yet: after these steps it follows free-form texture worse). Its 384-d token states reach the U-Net's
# 128-d cross-attention through a trained Linear (`context_proj`); the U-Net, its per-texel MLP and the prior
# mean (which now pools the same encoder's tokens) are warm-started and trained together. The captions are
# encoded once (cached in ~/.cache/haar/text-embeddings), so a step costs what it did. 2,033 steps, about
# 66 min on 2 cores. Every key: docs/config.md#diffusion
#   build/train_diffusion --config configs/diffusion/cpu_minilm.yaml --out runs/minilm
data:
  dataset: out/data/synth_train.h5    # latents from out/data/synth_train.latents.h5 (haar_data encode)
  latents: ""                         # empty = <dataset stem>.latents.h5
  batch_size: 16
  max_train_hairstyles: 0             # 0 = all
  max_val_hairstyles: 64
  condition_dropout: 0.1              # per sample, for classifier-free guidance
  sigma_density: cosine_interpolated  # cosine_interpolated (the reference) | log_normal (EDM)
  sigma_min: 0.001
  sigma_max: 1000.0
  p_mean: -1.2
  p_std: 1.2
model:
  unet:
    in_channels: 64
    out_channels: 64
    model_channels: 32
    num_res_blocks: 2
    attention_resolutions: [4]        # downsampling factors with a SpatialTransformer (32×32 / 4 = 8×8)
    channel_mult: [1, 2, 4]
    num_heads: 4
    transformer_depth: 1
    context_dim: 128
    sigma_embedding: raw              # raw (the reference) | quarter_log (EDM)
    texel_mlp_width: 512                # a per-texel MLP beside the output conv (docs/config.md)
    texel_mlp_depth: 3
    texel_mlp_text: true                # the pooled prompt into that MLP
  text:
    encoder: minilm                   # the pretrained all-MiniLM-L6-v2, frozen (scripts/install_deps.sh installs it)
  denoiser:
    sigma_data: 0.5
    weighting: uniform                # soft_min_snr (the reference) | min_snr | snr | uniform (EDM); docs/config.md
    min_snr_gamma: 5.0
  prior:                              # the text-conditioned data mean (docs/config.md)
    rank: 16
    width: 256
    loss_weight: 1.0
    text: shared                      # the prior pools the same frozen encoder's tokens
  latents:
    guide_resolution: 32
    normalise: whiten                 # scale (the reference: one global factor) | whiten (ZCA, per direction); docs/config.md
    scale: 0.0                        # 0 = measured: σ_data / std of the training latents
    whiten_floor: 1.0e-4              # whiten: eigenvalue floor relative to the largest
train:
  steps: 2033                         # where the shipped run stopped (interrupted at 2,032 and resumed; exact)
  grad_accumulation: 1
  lr: 3.0e-4
  beta1: 0.95
  beta2: 0.999
  eps: 1.0e-6
  weight_decay: 1.0e-3
  grad_clip: 1.0
  lr_schedule:
    inv_gamma: 20000.0
    power: 1.0
    warmup: 0.99
    min_lr: 0.0
  ema:
    inv_gamma: 1.0
    power: 0.6667
    min: 0.0
    max: 0.999
    start_at: 0
  log_every: 50
  checkpoint_every: 200
  keep_checkpoints: 2
  validate_every: 800
  preview_every: 1200
preview:
  prompts: ["short straight hair", "long straight hair", "long curly hair", "medium wavy hair with bangs"]
  steps: 25
  cfg_scale: 4.0                      # also the model's sampling.cfg_scale (haar_sample, haar_eval)
head:
  obj: ""
  scalp_resolution: 64
  cache_dir: ""
init_from: data/models/default      # the shipped model (stage 6 of scripts/make_default_model.sh)
objective: denoise
