# A whole experiment in seconds, for the end-to-end tests: 120 m world, 32 px
# images from 10 m, an 1/8-width ERFNet, one-epoch trainings.
seed: 3
cache_dir: cache
simulator:
  name: synthetic
  gsd: 0.625
  world_range: [192, 192]
  sensor: { resolution: [32, 32], angle: [45, 45] }
  synthetic: { seed: 1, style: potsdam }
mapper:
  map_boundary: [192, 192]
  ground_resolution: [0.625, 0.625]
  class_number: 7
active_learning:
  num_missions: 2
  budget: 40.0
planner:
  type: fixed-horizon
  altitude: 10.0
  starting_position: [11.0, 11.0, 10.0]
  lattice_step_size: 20.0
  max_iter: 4
network:
  width_multiplier: 0.125
  num_mc_epistemic: 2
  mc_batch_size: 2
training: { lr: 0.001, batch_size: 4, max_epoch: 1, patience: 1, progress: false }
evaluation:
  simulator:
    name: synthetic
    gsd: 0.625
    world_range: [192, 192]
    sensor: { resolution: [32, 32], angle: [45, 45] }
    synthetic: { seed: 2, style: potsdam }
  dataset:
    altitude: 10.0
    counts: { training_set: 0, validation_set: 4, test_set: 6 }
    fractions: { training_set: 0.0, validation_set: 0.4, test_set: 0.6 }
pretraining:
  simulator:
    name: synthetic
    gsd: 0.625
    world_range: [192, 192]
    sensor: { resolution: [32, 32], angle: [45, 45] }
    synthetic: { seed: 3, style: source }
  dataset:
    altitude: 10.0
    counts: { training_set: 8, validation_set: 4, test_set: 0 }
    fractions: { training_set: 0.6, validation_set: 0.4, test_set: 0.0 }
  training: { lr: 0.001, batch_size: 4, max_epoch: 1, patience: 1, progress: false }
