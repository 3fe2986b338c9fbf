seed: 2
cache_dir: /work/main/cache
simulator:
  name: synthetic
  gsd: 0.2
  world_range:
  - 1440
  - 1440
  sensor:
    resolution:
    - 96
    - 96
    angle:
    - 45.0
    - 45.0
    frequency: 0.1
  potsdam:
    path_to_orthomosaic: /work/main/configs/data/potsdam/2_Ortho_RGB
    path_to_anno: /work/main/configs/data/potsdam/5_Labels_all
    orth_tile_list:
    - - 2_10
      - 2_11
      - 2_12
    - - 3_10
      - 3_11
      - 3_12
    - - 4_10
      - 4_11
      - 4_12
    resize_flag: true
    resize:
    - 2000
    - 2000
  generic:
    path_to_orthomosaic: ''
    path_to_anno: ''
    anno_format: colour
    palette: null
  synthetic:
    seed: 9
    style: potsdam
    clutter: every_kind
  max_off_palette_fraction: 0.05
mapper:
  map_boundary:
  - 1440
  - 1440
  ground_resolution:
  - 0.2
  - 0.2
  class_number: 7
  prior_variance: 0.10000000149011612
  fusion: log_odds
  map_continuous_sensor_stream: true
  stream_spacing: distance
planner:
  type: ssl-frontier
  altitude: 9.6
  step_size: 16.0
  step_sizes:
  - 9.6
  - 16.0
  - 22.4
  lattice_step_size: 12.8
  horizon_length: 5
  max_iter: 45
  population_size: 12
  sigma0:
  - 9.6
  - 9.6
  - 0.01
  edge_width: 10
  frontier_step_size: 4.8
  unknown_uncertainty: 0.2
  objective_fn: uncertainty
  representation_prior_const: 0.7
  score_fn:
    name: cosine_distance
    mode: density
    params:
      knn_number: 20
      distance_based: true
    index: exact
  uav_specifications:
    max_v: 0.64
    max_a: 0.64
  starting_position:
  - 9.6
  - 9.6
  - 9.6
  informed_map_prior: true
  mcts:
    num_simulations: 1000
    discount_factor: 0.99
    exploration_constant: 4.0
    eps_greedy_prob: 0.0
    step_sizes:
    - 9.6
    - 22.4
    - 38.4
    - 57.6
    - 80.0
  global_random:
    min_radius: 9.6
    max_radius: 28.8
  local_random:
    step_size: 16.0
  ssl_frontier:
    step_size: 24
  value_rule: iros
active_learning:
  num_missions: 5
  budget: 1200.0
  retrain_from: pretrained
annotations:
  annotator: oracle
  format: png
  label_classes: {}
  human:
    sparse_annotations: false
    pixels_per_image: 58
    uncertainty_source: prediction
    sampling_method:
      name: region_impurity_random
      pixel_share: 0.05
      kernel_size: 3
  pseudo:
    use_pseudo_labels: false
    fine_tuning: false
    map_replay: false
    uncertainty_threshold: 10.0
    uncertainty_source: map
    image_source: in_between
    sparse_annotations: true
    min_pixels_per_image: 58
    max_pixels_per_image: 58
    sampling_method:
      name: uncertainty_random
      pixel_share: 0.05
      kernel_size: 3
flights:
  source: simulator
network:
  num_classes: 7
  epistemic_version: all
  dropout_prob: 0.2
  width_multiplier: 0.5
  num_mc_epistemic: 10
  mc_batch_size: 10
  path_to_checkpoint: null
  num_threads: 1
  channels_last: true
  device: auto
  precision: auto
  ensemble_model: false
  num_models: 3
training:
  lr: 0.0014
  weight_decay: 0.001
  batch_size: 16
  val_batch_size: 32
  max_epoch: 100
  patience: 500
  patience_steps: 200
  warmup_steps: 13
  plateau_lr_factor: 0.5
  plateau_lr_patience_steps: 100
  augmentation: dihedral
  min_epoch_images: 400
  train_shuffle: true
  pseudo_batch_size: 4
  ignore_index: 0
  progress: true
evaluation:
  enabled: true
  simulator:
    name: synthetic
    gsd: 0.2
    world_range:
    - 4500
    - 4500
    sensor:
      resolution:
      - 96
      - 96
      angle:
      - 45.0
      - 45.0
      frequency: 0.2
    potsdam:
      path_to_orthomosaic: /work/main/configs/data/potsdam/2_Ortho_RGB
      path_to_anno: /work/main/configs/data/potsdam/5_Labels_all
      orth_tile_list:
      - - 2_10
        - 2_11
        - 2_12
      - - 3_10
        - 3_11
        - 3_12
      - - 4_10
        - 4_11
        - 4_12
      resize_flag: true
      resize:
      - 2000
      - 2000
    generic:
      path_to_orthomosaic: ''
      path_to_anno: ''
      anno_format: colour
      palette: null
    synthetic:
      seed: 101
      style: potsdam
      clutter: every_kind
    max_off_palette_fraction: 0.05
  dataset:
    altitude: 9.6
    counts:
      training_set: 0
      validation_set: 150
      test_set: 150
    fractions:
      training_set: 0.0
      validation_set: 0.3
      test_set: 0.7
    split_axis: x
    seed: 11
pretraining:
  simulator:
    name: synthetic
    gsd: 0.2
    world_range:
    - 4500
    - 4500
    sensor:
      resolution:
      - 96
      - 96
      angle:
      - 45.0
      - 45.0
      frequency: 0.2
    potsdam:
      path_to_orthomosaic: /work/main/configs/data/potsdam/2_Ortho_RGB
      path_to_anno: /work/main/configs/data/potsdam/5_Labels_all
      orth_tile_list:
      - - 2_10
        - 2_11
        - 2_12
      - - 3_10
        - 3_11
        - 3_12
      - - 4_10
        - 4_11
        - 4_12
      resize_flag: true
      resize:
      - 2000
      - 2000
    generic:
      path_to_orthomosaic: ''
      path_to_anno: ''
      anno_format: colour
      palette: null
    synthetic:
      seed: 7
      style: source
      clutter: every_kind
    max_off_palette_fraction: 0.05
  dataset:
    altitude: 9.6
    counts:
      training_set: 320
      validation_set: 48
      test_set: 0
    fractions:
      training_set: 0.8
      validation_set: 0.2
      test_set: 0.0
    split_axis: x
    seed: 12
  training:
    lr: 0.002
    weight_decay: 0.001
    batch_size: 8
    val_batch_size: 32
    max_epoch: 40
    patience: 10
    patience_steps: null
    warmup_steps: 0
    plateau_lr_factor: 1.0
    plateau_lr_patience_steps: 0
    augmentation: none
    min_epoch_images: 0
    train_shuffle: true
    ignore_index: 0
    seed: 0
    progress: true
