# Attribute classifier for classifier guidance (haar_sample --classifier-scale), CPU preset: noisy guide
# maps in the shipped model's latent space → length, texture and bangs. Every key: docs/config.md, "Attribute classifier"
model: data/models/default            # diffusion model directory: latent normalisation, guide resolution, σ_data
data:
  dataset: out/data/synth_train.h5    # with its latent store out/data/synth_train.latents.h5 (haar_data encode)
  latents: ""                         # empty = <dataset stem>.latents.h5
  batch_size: 64
  max_train_hairstyles: 0             # 0 = all
  max_val_hairstyles: 256
  sigma_min: 0.02                     # training noise is log-uniform in [sigma_min, sigma_max]
  sigma_max: 80.0
  val_sigmas: [0.1, 0.5, 2, 8, 32]    # held-out accuracy is logged per head at each
classifier:
  width: 64
train:
  steps: 3000
  grad_accumulation: 1
  lr: 1.0e-3
  beta1: 0.9
  beta2: 0.999
  eps: 1.0e-8
  weight_decay: 1.0e-2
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
  checkpoint_every: 250
  keep_checkpoints: 2
  validate_every: 500
  preview_every: 0
