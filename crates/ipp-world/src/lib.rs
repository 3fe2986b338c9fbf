//! Worlds (ISPRS Potsdam tiles, generic image + label pairs, the synthetic generator), the simulated camera and oracle, dataset generation
