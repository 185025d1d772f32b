data:
  dataset: out/data/synth_train.h5
  per_hairstyle: 400
  max_train_hairstyles: 400
  max_val_hairstyles: 40
  batch_size: 256
model:
  encoder: conv
  decoder: mlp
  latent: 64
  points: 100
  encoder_width: 256
  decoder_width: 512
  decoder_layers: 4
  input_scale: 10
loss:
  position: 1
  direction: 0.5
  curvature: 0.001
  kl: 9.9999999999999995e-08
  kl_warmup: 1000
train:
  steps: 8000
  grad_accumulation: 1
  lr: 0.001
  beta1: 0.90000000000000002
  beta2: 0.999
  eps: 1e-08
  weight_decay: 0.0001
  grad_clip: 1
  lr_schedule:
    inv_gamma: 4000
    power: 1
    warmup: 0.98999999999999999
    min_lr: 0
  ema:
    inv_gamma: 1
    power: 0.66669999999999996
    min: 0
    max: 0.999
    start_at: 0
  log_every: 50
  checkpoint_every: 500
  keep_checkpoints: 2
  validate_every: 1000
  preview_every: 2000
head:
  obj: ""
  scalp_resolution: 128
  cache_dir: ""
