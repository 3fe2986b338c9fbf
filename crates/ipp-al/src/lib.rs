//! Missions, the active-learning loop, experiment config, outputs, plots and resume
