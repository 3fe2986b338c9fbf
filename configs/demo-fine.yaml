# A candidate for the next embedded demo, in which every class is learnable: the demo's
# 900 m town and 96 x 96 px images, but at 0.2 m/px instead of 0.625 m/px, so a car is
# about 22 x 9 px (3 x 1 cells of the encoder's 8x-downsampled grid) instead of 7 x 3 px.
# Images are taken from 9.6 m (a 19.2 m footprint); every planner length and the UAV's
# speed and acceleration are the demo's times 0.32, so a 600 s mission flies the same
# pattern at the new scale. The network is half-width in bf16 autocast (a quarter-width
# net does not learn cars here), and retraining uses the converging schedule of
# demo-converge.yaml. Measured in docs/RESULTS.md, section 5; not yet the default because
# a run takes longer than the 15 minutes the demo is allowed.
extends: demo-converge.yaml
simulator:
  gsd: 0.2
  world_range: [4500, 4500]
mapper:
  map_boundary: [4500, 4500]
  ground_resolution: [0.2, 0.2]
planner:
  altitude: 9.6
  starting_position: [9.6, 9.6, 9.6]
  step_size: 16.0
  step_sizes: [9.6, 16.0, 22.4]
  lattice_step_size: 12.8
  sigma0: [9.6, 9.6, 0.01]
  frontier_step_size: 4.8
  uav_specifications: { max_v: 0.64, max_a: 0.64 }
  mcts: { step_sizes: [9.6, 22.4, 38.4, 57.6, 80.0] }
network:
  width_multiplier: 0.5
  precision: bf16
evaluation:
  simulator: { gsd: 0.2, world_range: [4500, 4500] }
  dataset: { altitude: 9.6 }
pretraining:
  simulator: { gsd: 0.2, world_range: [4500, 4500] }
  dataset: { altitude: 9.6 }
