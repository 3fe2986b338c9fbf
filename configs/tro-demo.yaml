# The embedded demo with the T-RO framework's additions switched on (Rückin et al.,
# T-RO 2023): novelty ("representation") acquisition instead of model uncertainty, the
# informed map prior, the continuous sensor stream and log-odds semantic fusion, with
# the T-RO frontier/MCTS values. Sizes, network and schedule are the demo's.
#   ipp run --config configs/tro-demo.yaml
#   ipp compare --config configs/tro-demo.yaml \
#     --planners lawnmower,fixed-horizon+uncertainty,fixed-horizon+representation
extends: demo

simulator:
  sensor:
    frequency: 0.2            # Hz; the demo's 0.32x speed and lengths keep the T-RO count per hop

mapper:
  fusion: log_odds
  map_continuous_sensor_stream: true

planner:
  objective_fn: representation
  informed_map_prior: true
  value_rule: tro
  representation_prior_const: 0.7
  score_fn:
    name: cosine_distance
    mode: density
    params: { knn_number: 20, distance_based: true }
