# Paper scale (Rückin et al., IROS 2022, Sec. V-B): a 900 m x 900 m world at
# 0.15 m/px, 400 x 400 px images from 30 m, the full Bayesian ERFNet (all, p = 0.5)
# with T = 50, 10 missions of 1800 s, the reference training schedule. Needs a GPU
# (or days of CPU): run with `ipp run --config configs/paper.yaml`. These are the
# defaults: a key missing from any config (one without `extends`) takes its value here.
seed: 0
cache_dir: cache

simulator:
  name: synthetic          # or potsdam with simulator.potsdam.path_to_orthomosaic / path_to_anno
  gsd: 0.15
  world_range: [6000, 6000]
  sensor:
    resolution: [400, 400]
    angle: [45, 45]
  synthetic: { seed: 1, style: potsdam }

mapper:
  map_boundary: [6000, 6000]
  ground_resolution: [0.15, 0.15]
  class_number: 7
  prior_variance: 0.1

# The loop: 10 missions of 1800 s of flight (the reference keeps these two keys
# under `planner`, which is read too).
active_learning:
  num_missions: 10
  budget: 1800.0

planner:
  type: fixed-horizon
  altitude: 30.0
  starting_position: [30.0, 30.0, 30.0]
  step_size: 50.0
  step_sizes: [30.0, 50.0, 70.0]
  lattice_step_size: 40.0
  horizon_length: 5
  max_iter: 45
  population_size: 12
  sigma0: [30.0, 30.0, 0.01]
  edge_width: 10
  frontier_step_size: 15.0
  uav_specifications: { max_v: 2.0, max_a: 2.0 }

network:
  num_classes: 7
  epistemic_version: all
  dropout_prob: 0.5
  width_multiplier: 1.0
  num_mc_epistemic: 50
  mc_batch_size: 10
  channels_last: true
  precision: auto         # bf16 on CUDA and AVX512-BF16/AMX CPUs (half the time of the reference's f32), else f32

training:
  lr: 0.0001
  batch_size: 8
  max_epoch: 500
  patience: 500

# 1000 validation and 3500 test images from a disjoint area (here: another town).
evaluation:
  simulator:
    name: synthetic
    gsd: 0.15
    world_range: [6000, 6000]
    sensor: { resolution: [400, 400], angle: [45, 45] }
    synthetic: { seed: 101, style: potsdam }
  dataset:
    altitude: 30.0
    counts: { training_set: 0, validation_set: 1000, test_set: 3500 }
    fractions: { training_set: 0.0, validation_set: 0.3, test_set: 0.7 }
    seed: 11

# The paper pretrains on Cityscapes; here on the differently styled source town.
pretraining:
  simulator:
    name: synthetic
    gsd: 0.15
    world_range: [6000, 6000]
    sensor: { resolution: [400, 400], angle: [45, 45] }
    synthetic: { seed: 7, style: source }
  dataset:
    altitude: 30.0
    counts: { training_set: 4000, validation_set: 1000, test_set: 0 }
    fractions: { training_set: 0.8, validation_set: 0.2, test_set: 0.0 }
    seed: 12
  training:
    lr: 0.0001
    batch_size: 8
    max_epoch: 500
    patience: 500
    weight_decay: 0.001
