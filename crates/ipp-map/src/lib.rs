//! Terrain mapping: Kalman-filtered semantic map, running-mean uncertainty map, hit map
