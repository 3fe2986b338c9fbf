# The embedded demo (`ipp run` with no --config): the paper's system at a size a
# 2-core CPU runs end to end in minutes, in which every class is learnable. Same code
# paths as configs/paper.yaml; the differences are sizes and the CPU schedule:
# - a synthetic town at 0.2 m/px (the paper's Potsdam: 0.15 m/px), so a car is about
#   22 x 9 px, 3 x 1 cells of the encoder's 8x-downsampled grid;
# - 96 x 96 px images from 9.6 m (a 19.2 m footprint) instead of 400 x 400 px;
# - a 288 m x 288 m mission world: the paper's 900 m times 0.32, as the footprint, every
#   planner length and the UAV's speed (0.64 m/s), so a mission flies the paper's pattern
#   at this scale;
# - 5 missions of 1200 s instead of 10 of 1800 s: about 33 images each, so a mission
#   ranges over the whole world and its labelled images show every kind of terrain, the
#   building sites, storage yards, ponds and garden items of clutter included (every town
#   holds each kind: `synthetic.clutter: every_kind`; town seed 9 has 7.0 % clutter pixels,
#   seeds 1-12 at this size 2.5-7.0 %); 10 missions of 600 s stay within 180 m of the
#   start corner, where clutter IoU swung between 0 and 31 % from mission to mission;
# - a half-width ERFNet (dropout p = 0.2), T = 10 MC samples, in bf16 autocast where
#   the CPU computes bf16 natively and in f32 elsewhere (precision: auto);
# - retraining after every mission from the pretrained checkpoint (as the paper) with a
#   schedule that converges on a CPU: it stops on a validation plateau counted in
#   optimiser steps, with warm-up, learning-rate cuts and flip / 90-degree rotation
#   augmentation, validated on 150 images.
# Every key is documented in README.md. A config that changes only a few keys starts
# from this one with `extends: demo` (see configs/demo-lawnmower.yaml).
seed: 0
cache_dir: cache

# The mission world: a 288 m x 288 m synthetic Potsdam-like town.
simulator:
  name: synthetic
  gsd: 0.2
  world_range: [1440, 1440]
  sensor:
    resolution: [96, 96]   # 19.2 m footprint at 9.6 m -> 0.2 m/px, image = world pixels 1:1
    angle: [45, 45]        # half angle, as the reference
  synthetic:
    seed: 9
    style: potsdam

mapper:
  map_boundary: [1440, 1440]
  ground_resolution: [0.2, 0.2]
  class_number: 7
  prior_variance: 0.1

# 5 missions of 1200 s, each followed by a retraining.
active_learning:
  num_missions: 5
  budget: 1200.0

# Lengths are the reference's for a 60 m footprint times 0.32.
planner:
  type: fixed-horizon
  altitude: 9.6
  starting_position: [9.6, 9.6, 9.6]
  step_size: 16.0
  step_sizes: [9.6, 16.0, 22.4]
  lattice_step_size: 12.8
  sigma0: [9.6, 9.6, 0.01]
  frontier_step_size: 4.8
  uav_specifications:
    max_v: 0.64
    max_a: 0.64
  mcts: { step_sizes: [9.6, 22.4, 38.4, 57.6, 80.0] }
  global_random: { min_radius: 9.6, max_radius: 28.8 }
  local_random: { step_size: 16.0 }

network:
  num_classes: 7
  epistemic_version: all
  dropout_prob: 0.2        # p = 0.5 in every layer starves a narrow net
  width_multiplier: 0.5    # a quarter-width net never predicts a car, even at 0.2 m/px
  num_mc_epistemic: 10
  mc_batch_size: 10
  channels_last: true
  precision: auto          # bf16 where the CPU has AVX512-BF16 or AMX, else f32 (docs/PERFORMANCE.md)

# Retraining after every mission, from the pretrained checkpoint.
# Batches of 32 at sqrt(2) x the learning rate of batch 16 (sqrt(2) x that of batch 8),
# an epoch (and its validation) every 400 drawn images (13 steps, 416 images) and the fused
# optimiser; the plateau is 3,200 images after the best validation mIoU (100 steps, about 8
# validations), which stops few retrainings at a local plateau. Over six retrainings of one
# labelled set batches of 32 reached the mIoU of batches of 16 within its spread, with
# under a third of the spread, in fewer epochs at 0.9 of the time per image (docs/RESULTS.md
# section 4, docs/PERFORMANCE.md).
training:
  lr: 0.00198
  batch_size: 32
  max_epoch: 100           # a cap that rarely binds: the plateau rule stops the run
  patience_steps: 100      # stop 100 optimiser steps (3,200 images) after the best validation mIoU
  warmup_steps: 7
  plateau_lr_factor: 0.5   # halve the learning rate after 50 steps (1,600 images) without improvement
  plateau_lr_patience_steps: 50
  augmentation: dihedral   # the 8 flips and rotations of a square, image and label alike
  min_epoch_images: 400    # an epoch (and its validation) every 400 drawn images or more: 13 steps
  progress: true

# Validation and test images: another town of the same style (disjoint from the
# mission area, as the paper's Potsdam val/test areas).
evaluation:
  simulator:
    name: synthetic
    gsd: 0.2
    world_range: [4500, 4500]
    sensor: { resolution: [96, 96], angle: [45, 45] }
    synthetic: { seed: 101, style: potsdam }
  dataset:
    altitude: 9.6
    counts: { training_set: 0, validation_set: 150, test_set: 150 }
    fractions: { training_set: 0.0, validation_set: 0.3, test_set: 0.7 }
    seed: 11

# The starting network: trained from scratch on a differently styled source town
# (the paper pretrains on Cityscapes).
pretraining:
  simulator:
    name: synthetic
    gsd: 0.2
    world_range: [4500, 4500]
    sensor: { resolution: [96, 96], angle: [45, 45] }
    synthetic: { seed: 7, style: source }
  dataset:
    altitude: 9.6
    counts: { training_set: 320, validation_set: 48, test_set: 0 }
    fractions: { training_set: 0.8, validation_set: 0.2, test_set: 0.0 }
    seed: 12
  training:
    lr: 0.002
    batch_size: 8
    max_epoch: 40
    patience: 10
    progress: true
