# haar_edit with the authors' settings (haar-python-reference §7.2): textual inversion 1500 × lr 1e-3,
# fine-tuning 600 × lr 1e-4 sampled through the continued EMA, fresh noise and euler_a. configs/edit.yaml
# (the default) is tuned for the cpu model; the two are compared in docs/eval/report.md#editing.
# Every key: docs/config.md#edit
edit:
  inversion_steps: 1500
  inversion_lr: 1.0e-3
  finetune_steps: 600
  finetune_lr: 1.0e-4
  finetune: true
  beta1: 0.95
  beta2: 0.999
  eps: 1.0e-6
  weight_decay: 1.0e-3
  finetune_ema: 0.9997
  alphas: [0.0, 0.25, 0.5, 0.75, 1.0]
  sampling:
    steps: 50
    cfg_scale: 1.5
    sampler: euler_a
    start: noise
