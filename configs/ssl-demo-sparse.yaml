# The semi-supervised study's middle arm (scripts/ssl-study.sh): configs/ssl-demo.yaml
# with the sparse human labels only, no pseudo labels from the map.
#   ipp sweep run --config configs/ssl-demo-sparse.yaml --planners fixed-horizon,ssl-frontier --out DIR
extends: ssl-demo.yaml

annotations:
  pseudo:
    use_pseudo_labels: false
