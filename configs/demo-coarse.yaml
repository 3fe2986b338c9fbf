# The embedded demo as it was before it moved to 0.2 m/px: the paper's system at
# 0.625 m/px, 96 px images from 30 m, a quarter-width ERFNet with dropout p = 0.2, T = 10
# MC samples, 600 s missions, and a short CPU schedule (15 epochs, lr 1e-3 / 2e-3). At
# this ground resolution a car is about 7 x 3 px, less than one cell of the encoder's
# output grid, and the network never learns cars. The planner comparison and the network
# studies of docs/RESULTS.md sections 1-3 ran on it.
seed: 0
cache_dir: cache

# The mission world: a 900 m x 900 m synthetic Potsdam-like town.
simulator:
  name: synthetic
  gsd: 0.625
  world_range: [1440, 1440]
  sensor:
    resolution: [96, 96]   # 60 m footprint at 30 m -> 0.625 m/px, image = world pixels 1:1
    angle: [45, 45]        # half angle, as the reference
  synthetic:
    seed: 1
    style: potsdam

mapper:
  map_boundary: [1440, 1440]
  ground_resolution: [0.625, 0.625]
  class_number: 7
  prior_variance: 0.1

active_learning:
  num_missions: 10
  budget: 600.0

planner:
  type: fixed-horizon
  altitude: 30.0
  starting_position: [30.0, 30.0, 30.0]
  uav_specifications:
    max_v: 2.0
    max_a: 2.0

network:
  num_classes: 7
  epistemic_version: all
  dropout_prob: 0.2        # p = 0.5 in every layer starves a quarter-width net (it learns 2 classes)
  width_multiplier: 0.25
  num_mc_epistemic: 10
  mc_batch_size: 10
  channels_last: true
  precision: auto          # bf16 where the CPU computes it natively, else f32 (docs/PERFORMANCE.md)

# Retraining after every mission, from the pretrained checkpoint.
training:
  lr: 0.001
  batch_size: 8
  max_epoch: 15
  patience: 5
  min_epoch_images: 200    # >= 25 steps per epoch however few images are labelled
  progress: true

# Validation and test images: another town of the same style (disjoint from the
# mission area, as the paper's Potsdam val/test areas).
evaluation:
  simulator:
    name: synthetic
    gsd: 0.625
    world_range: [1440, 1440]
    sensor: { resolution: [96, 96], angle: [45, 45] }
    synthetic: { seed: 101, style: potsdam }
  dataset:
    altitude: 30.0
    counts: { training_set: 0, validation_set: 48, test_set: 100 }
    fractions: { training_set: 0.0, validation_set: 0.3, test_set: 0.7 }
    seed: 11

# The starting network: trained from scratch on a differently styled source town
# (the paper pretrains on Cityscapes).
pretraining:
  simulator:
    name: synthetic
    gsd: 0.625
    world_range: [1440, 1440]
    sensor: { resolution: [96, 96], angle: [45, 45] }
    synthetic: { seed: 7, style: source }
  dataset:
    altitude: 30.0
    counts: { training_set: 320, validation_set: 48, test_set: 0 }
    fractions: { training_set: 0.8, validation_set: 0.2, test_set: 0.0 }
    seed: 12
  training:
    lr: 0.002
    batch_size: 8
    max_epoch: 40
    patience: 10
    progress: true
