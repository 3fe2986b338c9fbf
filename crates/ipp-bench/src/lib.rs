//! Benchmark harnesses of the ipp crates, behind `ipp bench`: none of this is needed to
//! run an experiment, so the library crates do not carry it.
//!
//! - [`map`]: mapper init and update times on a synthetic sweep (`examples/map_bench.rs`),
//!   and the seeded synthetic predictions every harness here feeds the map.
//! - [`plan`]: one network-free mission per planner (`ipp bench plan`).
//! - [`prior`]: the informed prior's replay cost per image beyond the segmenter
//!   (`examples/prior_bench.rs`).
//! - [`growth`]: how each cost grows with its work (`ipp bench growth`).
//! - [`novelty`]: exact against approximate novelty scoring (`ipp bench novelty`).
//! - `net` (feature `net`, libtorch): the network against PyTorch (`ipp bench net`) and
//!   MC inference against the number of samples.
//!
//! Everything here uses only the crates' public API.

pub mod growth;
pub mod map;
#[cfg(feature = "net")]
pub mod net;
pub mod novelty;
pub mod plan;
pub mod prior;
