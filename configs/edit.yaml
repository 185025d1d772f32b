# haar_edit defaults (Imagic-style editing; haar-python-reference §7.2). Flags override them.
# Every key: docs/config.md#edit
edit:
  inversion_steps: 300  # stage 1, textual inversion (Adam); the reference: 1500 at lr 1e-3
  inversion_lr: 5.0e-2  # at 1e-3 the embedding moves too little for α to matter (docs/eval/report.md#editing)
  finetune_steps: 600   # stage 2, fine-tuning a copy of the denoiser (AdamW); 0 = skip
  finetune_lr: 1.0e-4
  finetune: true
  beta1: 0.95           # AdamW of stage 2
  beta2: 0.999
  eps: 1.0e-6
  weight_decay: 1.0e-3
  finetune_ema: 0.9997  # stage 3 samples an EMA of the fine-tuned weights, as the reference's EMA does; 0 = the weights themselves
  alphas: [0.0, 0.25, 0.5, 0.75, 1.0]
  sampling:
    steps: 50
    cfg_scale: 1.5
    sampler: euler      # euler_a (the reference) | euler | heun | dpmpp_2m
    start: inversion    # inversion (the input carried up the sampling ODE; deterministic samplers) | noise (fresh seeded noise, the reference)
