# The coarse demo (configs/demo-coarse.yaml, 0.625 m/px) with a retraining schedule that
# converges on a 2-core CPU (the embedded demo uses it with a 200-step plateau): the
# plateau rule in optimiser steps (250 steps, i.e. 10 epochs of 200 draws, without a
# better validation mIoU), a cap that rarely binds, warm-up, halving the learning rate
# after 100 steps without improvement, and flip / 90-degree rotation augmentation.
# Retraining 173 labelled images with it: 60.2 % test mIoU instead of 42.1 %, both
# seeds stopped on the plateau (docs/RESULTS.md, section 4). Cars stay unlearnt at
# this ground resolution.
extends: demo-coarse.yaml
training:
  max_epoch: 100
  patience_steps: 250
  warmup_steps: 25
  plateau_lr_factor: 0.5
  plateau_lr_patience_steps: 100
  augmentation: dihedral
