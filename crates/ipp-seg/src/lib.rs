//! Bayesian ERFNet on libtorch: MC-dropout inference, training, checkpoints
