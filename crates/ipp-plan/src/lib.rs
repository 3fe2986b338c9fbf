//! Informative path planners behind one trait, and CMA-ES
