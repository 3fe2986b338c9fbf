//! How a training ended: the one record that the run journal, the learner, the
//! learning curves and the studies' rows share, so "kept epoch / epochs run" and
//! "stopped on the plateau" mean the same thing in every file.

use serde::{Deserialize, Serialize};

/// Where a training kept its weights and why it stopped.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct TrainingEnd {
    /// Epoch whose weights were kept (best validation mIoU), from 1; 0 for a network
    /// that was not trained.
    pub best_epoch: usize,
    /// Epochs the training ran (0 in records written before it was recorded).
    #[serde(default)]
    pub epochs_run: usize,
    /// The plateau rule stopped it before the epoch cap: it converged.
    #[serde(default)]
    pub stopped_on_plateau: bool,
}

impl TrainingEnd {
    /// The fields' names, as the CSV tables that carry them name their columns.
    pub const COLUMNS: [&'static str; 3] = ["best_epoch", "epochs_run", "stopped_on_plateau"];

    /// Whether a training ran at all (the pretrained network's record has no epochs).
    #[must_use]
    pub fn ran(&self) -> bool {
        self.epochs_run > 0
    }

    /// `kept / run`, with ` (cap)` when the epoch cap rather than the plateau ended it:
    /// the form every table and progress line uses.
    #[must_use]
    pub fn kept_of_run(&self) -> String {
        format!(
            "{} / {}{}",
            self.best_epoch,
            self.epochs_run,
            if self.stopped_on_plateau {
                ""
            } else {
                " (cap)"
            }
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kept_of_run_marks_the_cap() {
        let end = TrainingEnd {
            best_epoch: 3,
            epochs_run: 5,
            stopped_on_plateau: true,
        };
        assert_eq!(end.kept_of_run(), "3 / 5");
        let capped = TrainingEnd {
            stopped_on_plateau: false,
            ..end
        };
        assert_eq!(capped.kept_of_run(), "3 / 5 (cap)");
        assert!(end.ran() && !TrainingEnd::default().ran());
    }

    #[test]
    fn records_without_the_newer_fields_still_read() {
        let end: TrainingEnd = serde_json::from_str(r#"{"best_epoch": 4}"#).unwrap();
        assert_eq!(
            end,
            TrainingEnd {
                best_epoch: 4,
                ..TrainingEnd::default()
            }
        );
    }
}
