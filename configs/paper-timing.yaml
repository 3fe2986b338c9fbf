# Times the paper-scale experiment's pieces on this machine (meant for a GPU), for
# `ipp experiment wall-time --timed RUN --config configs/paper.yaml`: one mission of
# configs/paper.yaml (1800 s, T = 50 at 400 x 400 px, the full-width network), one
# retraining epoch, and evaluations on 200 validation and 100 test images instead of
# 1000 and 3500. The network is pretrained for one epoch on 16 images, so the metrics
# mean nothing: only timings.csv counts.
#   ipp run --config configs/paper-timing.yaml --out runs/paper-timing
extends: paper.yaml

active_learning:
  num_missions: 1

training:
  max_epoch: 1
  patience: 1

evaluation:
  dataset:
    counts: { training_set: 0, validation_set: 200, test_set: 100 }

pretraining:
  dataset:
    counts: { training_set: 16, validation_set: 8, test_set: 0 }
  training:
    max_epoch: 1
    patience: 1
