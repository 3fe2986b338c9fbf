# The embedded demo with its earlier retraining schedule: batches of 16 at 1.4e-3, the same
# plateau (3,200 images, 200 steps) and learning-rate cut (1,600 images, 100 steps) in
# images as the current batches of 32. docs/RESULTS.md sections 4 and 7 and the
# semi-supervised study (configs/ssl-demo.yaml) ran with it.
#   ipp run --config configs/demo-batch16.yaml
extends: demo

training:
  lr: 0.0014
  batch_size: 16
  patience_steps: 200
  warmup_steps: 13
  plateau_lr_patience_steps: 100
