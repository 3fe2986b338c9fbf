# The embedded demo with each retraining continuing from the network of the mission
# before, instead of the paper's retraining from the pretrained network after every
# mission: the quickest look at the whole loop. Each later retraining starts from a
# network that already knows most of its images, so a run trains about 0.55 of the
# demo's epochs, and over three seeds it ended higher (docs/PERFORMANCE.md, "Less work per
# retraining"). The demo keeps the paper's rule: under it each mission's mIoU depends on
# its labelled set alone, which is what a planner comparison measures.
extends: demo
active_learning: { retrain_from: previous_mission }
