# The embedded demo as the semi-supervised successor runs it (Rückin et al., RA-L 2024,
# dmar-bonn/ipp-ssl): a person labels 58 chosen pixels of each image (the reference's
# 1000 of 160,000, 0.625 %, of the demo's 9,216), every mission's stream images get
# pseudo labels from that mission's map, and the successor's frontier planner flies.
# Sizes and network are the demo's, the schedule its batch-16 one (configs/demo-batch16.yaml,
# which the study in scripts/ssl-study.sh runs with); lengths are the reference's times 0.32.
#   ipp run --config configs/ssl-demo.yaml
extends: demo-batch16.yaml

simulator:
  sensor:
    frequency: 0.1            # Hz: at 0.64 m/s a stream image every 6.42 m (ipp-ssl: 20.01 m)

mapper:
  fusion: log_odds
  map_continuous_sensor_stream: true
  stream_spacing: distance

planner:
  type: ssl-frontier
  informed_map_prior: true
  unknown_uncertainty: 0.2
  ssl_frontier: { step_size: 24 }   # contour points: 4.8 m of 0.2 m cells (ipp-ssl: 100 x 0.15 m)

annotations:
  human:
    sparse_annotations: true
    pixels_per_image: 58
    uncertainty_source: prediction
    sampling_method: { name: region_impurity_random, pixel_share: 0.05, kernel_size: 3 }
  pseudo:
    use_pseudo_labels: true
    uncertainty_source: map
    image_source: in_between
    uncertainty_threshold: 10.0
    sparse_annotations: true
    min_pixels_per_image: 58
    max_pixels_per_image: 58
    sampling_method: { name: uncertainty_random, pixel_share: 0.05 }

training:
  pseudo_batch_size: 4        # 12 human + 4 pseudo images per batch of 16 (ipp-ssl: 6 + 2 of 8)
