# Paper scale (configs/paper.yaml) with the T-RO framework's additions switched on:
# novelty acquisition, the informed map prior, the continuous sensor stream at 0.2 Hz,
# log-odds semantic fusion, the T-RO frontier/MCTS values and the top-left start.
# Needs a GPU (see docs/PERFORMANCE.md, "Paper scale").
extends: paper.yaml

simulator:
  sensor:
    frequency: 0.2

mapper:
  fusion: log_odds
  map_continuous_sensor_stream: true

planner:
  objective_fn: representation
  informed_map_prior: true
  value_rule: tro
  starting_position: top_left
  representation_prior_const: 0.7
  score_fn:
    name: cosine_distance
    mode: density
    params: { knn_number: 20, distance_based: true }
