//! The run seed (`seed` in the config) drives every random choice of a run: the
//! planner's generator ([`Stream::Planner`]), the MC-dropout masks of each mission step
//! ([`Stream::Inference`]), each retraining's shuffling, augmentation and dropout
//! ([`Stream::Training`]), each evaluation's masks ([`Stream::Evaluation`]), and the masks
//! of the sensor stream's images ([`Stream::SensorStream`]) and of the informed prior's
//! replay ([`Stream::Prior`]), and of the novelty bank's images ([`Stream::FeatureBank`]), and the sparse and pseudo labels' pixel draws. Each
//! consumer draws from its own stream, derived from (run seed, stream, mission, step) by
//! SplitMix64 mixing, so adding a consumer or resuming a run never shifts another
//! consumer's numbers.
//!
//! Worlds, datasets and the pretraining are not derived from the run seed: they have
//! their own seeds in the config (`simulator.synthetic.seed`, `*.dataset.seed`,
//! `pretraining.training.seed`), so every run seed flies over the same terrain with the
//! same starting network. `World`, `Dataset` and `Pretrain` are reserved stream numbers
//! that nothing derives.

/// Who consumes a derived seed.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stream {
    /// Reserved: worlds have their own seed (`simulator.synthetic.seed`).
    World = 1,
    /// Reserved: datasets have their own seeds (`*.dataset.seed`).
    Dataset = 2,
    /// Reserved: the pretraining has its own seed (`pretraining.training.seed`).
    Pretrain = 3,
    /// The planner's generator, one per run (mission 0, step 0).
    Planner = 4,
    /// MC masks of each mission step's image (step: its number in the mission).
    Inference = 5,
    /// Shuffling, augmentation and dropout of the retraining after each mission (step 0).
    Training = 6,
    /// MC masks of each evaluation on the test set (mission 0: the pretrained network,
    /// `m + 1`: after mission `m`; step 0).
    Evaluation = 7,
    /// MC masks of the continuous sensor stream's images (step: the image's number in
    /// its mission).
    SensorStream = 8,
    /// MC masks of the informed prior's replay before a mission (step: the image's
    /// place in the replay).
    Prior = 9,
    /// MC masks of the labelled images whose features fill a mission's novelty bank
    /// (step: the image's number).
    FeatureBank = 10,
    /// The draw of the pixels a sparse labelling chooses in each mission step's image
    /// (step: its number in the mission).
    Annotation = 11,
    /// The draw of the pseudo-labelled pixels of each image after a mission (step: the
    /// image's place among the mission's pseudo-labelled images).
    PseudoLabels = 12,
    /// MC masks of the prediction each pseudo-labelled image is scored by, under
    /// `annotations.pseudo.uncertainty_source: prediction` (step as above).
    PseudoInference = 13,
}

/// SplitMix64 finaliser: a bijective, well-mixing 64-bit hash.
fn mix(mut z: u64) -> u64 {
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// The seed of `stream` for `mission` and `step` of the run seeded with `run_seed`.
#[must_use]
pub fn derive(run_seed: u64, stream: Stream, mission: usize, step: usize) -> u64 {
    let mut h = mix(run_seed);
    for v in [stream as u64, mission as u64, step as u64] {
        h = mix(h ^ v);
    }
    h
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn streams_differ_and_repeat() {
        let a = derive(7, Stream::Inference, 0, 0);
        assert_eq!(a, derive(7, Stream::Inference, 0, 0));
        assert_ne!(a, derive(7, Stream::Inference, 0, 1));
        assert_ne!(a, derive(7, Stream::Inference, 1, 0));
        assert_ne!(a, derive(7, Stream::Training, 0, 0));
        assert_ne!(a, derive(8, Stream::Inference, 0, 0));
        assert_ne!(a, derive(7, Stream::SensorStream, 0, 0));
        assert_ne!(a, derive(7, Stream::Prior, 0, 0));
    }
}
