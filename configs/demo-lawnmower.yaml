# The embedded demo flown by the coverage planner, three missions: a config holds
# only the keys it changes. `extends: demo` starts from configs/demo.yaml (embedded
# in the binary); `extends: PATH` starts from another file, relative to this one.
# Without `extends`, every missing key takes its paper-scale default
# (configs/paper.yaml).
extends: demo
planner: { type: lawnmower }
active_learning: { num_missions: 3 }
