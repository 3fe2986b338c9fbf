//! The retraining seam of the loop: from which weights the retraining after each
//! mission starts. The paper retrains from the pretrained checkpoint every time;
//! continuing from the previous mission's network is the other policy a user can pick.

use serde::{Deserialize, Serialize};
use std::path::Path;

/// From which weights the retraining after each mission starts
/// (`active_learning.retrain_from`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum RetrainFrom {
    /// The pretrained network, after every mission (the paper).
    #[default]
    Pretrained,
    /// The network retrained after the previous mission (after the first mission: the
    /// pretrained one), so each retraining continues the last.
    PreviousMission,
}

impl RetrainFrom {
    /// The start of a retraining under this policy, where `previous` is the saved
    /// network of the mission before (none before the first mission).
    #[must_use]
    pub fn start(self, previous: Option<&Path>) -> StartWeights<'_> {
        match (self, previous) {
            (Self::PreviousMission, Some(path)) => StartWeights::Saved(path),
            _ => StartWeights::Pretrained,
        }
    }
}

/// The weights one retraining starts from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum StartWeights<'a> {
    /// The learner's pretrained network.
    Pretrained,
    /// A network this learner saved ([`Learner::save`](crate::Learner::save)).
    Saved(&'a Path),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_the_previous_mission_policy_continues_a_saved_network() {
        let previous = Path::new("models/mission_00.safetensors");
        assert_eq!(
            RetrainFrom::Pretrained.start(Some(previous)),
            StartWeights::Pretrained
        );
        assert_eq!(
            RetrainFrom::PreviousMission.start(Some(previous)),
            StartWeights::Saved(previous)
        );
        // Before the first mission there is nothing to continue.
        assert_eq!(
            RetrainFrom::PreviousMission.start(None),
            StartWeights::Pretrained
        );
        let yaml: RetrainFrom = serde_yaml_ng::from_str("previous_mission").unwrap();
        assert_eq!(yaml, RetrainFrom::PreviousMission);
    }
}
