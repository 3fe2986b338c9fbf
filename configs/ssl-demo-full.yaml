# The semi-supervised study's reference arm (scripts/ssl-study.sh): configs/ssl-demo.yaml
# with every pixel of every collected image labelled, as the IROS and T-RO systems label them,
# and no pseudo labels. Map, stream and planners are the other arms'.
#   ipp sweep run --config configs/ssl-demo-full.yaml --planners fixed-horizon,ssl-frontier --out DIR
extends: ssl-demo.yaml

annotations:
  human:
    sparse_annotations: false
  pseudo:
    use_pseudo_labels: false
