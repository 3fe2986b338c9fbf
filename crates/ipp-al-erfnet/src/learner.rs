//! The Bayesian ERFNet of ipp-seg as the loop's [`Learner`]: retraining with the
//! reference's active-learning weight decay, test-set evaluation with MC dropout or the
//! ensemble, safetensors checkpoints (an ensemble's members beside each other).

use ipp_al::{AlError, Learner, Pair, Retrained, StartWeights, TrainingSet};
use ipp_core::{Segmenter, TrainingEnd};
use ipp_metrics::SegmentationReport;
use ipp_seg::{
    BayesianSegmenter, FinetuneFrom, NetworkConfig, TrainReport, TrainingConfig, evaluate,
    finetune_network,
};
use std::path::{Path, PathBuf};

/// The Bayesian ERFNet of ipp-seg as a [`Learner`].
pub struct ErfnetLearner {
    network: NetworkConfig,
    training: TrainingConfig,
    pretrained: PathBuf,
    segmenter: BayesianSegmenter,
    validation: Vec<Pair>,
    test: Vec<Pair>,
}

/// How the training of one network (or of an ensemble's members) ended: an ensemble
/// reports its longest member's epochs, on the plateau only if every member stopped there.
pub(crate) fn how_training_ended(reports: &[TrainReport]) -> Retrained {
    let total = |seconds: fn(&ipp_seg::EpochStats) -> f64| -> f64 {
        reports.iter().flat_map(|r| &r.epochs).map(seconds).sum()
    };
    Retrained {
        end: TrainingEnd {
            best_epoch: reports.iter().map(|r| r.best_epoch).max().unwrap_or(0),
            epochs_run: reports.iter().map(|r| r.epochs.len()).max().unwrap_or(0),
            stopped_on_plateau: reports.iter().all(|r| r.stopped_early),
        },
        train_s: total(|e| e.train_s),
        validation_s: total(|e| e.validation_s),
    }
}

impl ErfnetLearner {
    /// Starts from the checkpoint at `pretrained`; `validation` picks the best
    /// epoch of each retraining, `test` scores it. Without a validation set each
    /// retraining runs its epoch cap and keeps its last weights; without a test set
    /// [`Learner::evaluate`] scores nothing (a survey, `evaluation.enabled: false`).
    pub fn new(
        network: &NetworkConfig,
        training: &TrainingConfig,
        pretrained: &Path,
        validation: Vec<Pair>,
        test: Vec<Pair>,
    ) -> Result<Self, AlError> {
        // An ensemble starts as copies of the pretrained network.
        let segmenter = BayesianSegmenter::load_copies(network, pretrained).map_err(boxed)?;
        Ok(Self {
            network: network.clone(),
            training: training.clone(),
            pretrained: pretrained.to_path_buf(),
            segmenter,
            validation,
            test,
        })
    }
}

fn boxed(e: ipp_seg::SegError) -> AlError {
    AlError::Learner(Box::new(e))
}

impl Learner for ErfnetLearner {
    fn segmenter(&mut self) -> &mut dyn Segmenter {
        &mut self.segmenter
    }

    fn retrain(
        &mut self,
        data: TrainingSet<'_>,
        seed: u64,
        start: StartWeights<'_>,
    ) -> Result<Retrained, AlError> {
        // The weight decay's N counts every image trained on, pseudo-labelled ones too
        // (as ipp-ssl's).
        let mut cfg = self.training.for_active_learning(
            self.network.dropout_prob,
            data.labelled.len() + data.pseudo.len(),
        );
        cfg.seed = seed;
        let from = match start {
            StartWeights::Pretrained => FinetuneFrom::Checkpoint(&self.pretrained),
            StartWeights::Saved(path) => FinetuneFrom::Saved(path),
        };
        let (segmenter, reports) = finetune_network(
            &self.network,
            from,
            &ipp_seg::TrainingSet {
                human: data.labelled,
                pseudo: data.pseudo,
                pseudo_uncertainty: data.pseudo_uncertainty,
            },
            &self.validation,
            &cfg,
        )
        .map_err(boxed)?;
        self.segmenter = segmenter;
        Ok(how_training_ended(&reports))
    }

    fn evaluate(&mut self, seed: u64) -> Result<Option<SegmentationReport>, AlError> {
        if self.test.is_empty() {
            return Ok(None);
        }
        self.segmenter.reseed(seed);
        let ignore = Some(self.training.ignore_index);
        let eval = evaluate(&mut self.segmenter, &self.test, ignore).map_err(boxed)?;
        Ok(Some(eval.report))
    }

    fn keep_pretrained(&mut self, path: &Path) -> Result<(), AlError> {
        if !path.exists() {
            let bytes =
                std::fs::read(&self.pretrained).map_err(|e| AlError::io(&self.pretrained, e))?;
            if let Some(folder) = path.parent() {
                std::fs::create_dir_all(folder).map_err(|e| AlError::io(folder, e))?;
            }
            ipp_core::fsutil::write_atomic_bytes(path, &bytes).map_err(|e| AlError::io(path, e))?;
        }
        self.segmenter = BayesianSegmenter::load_copies(&self.network, path).map_err(boxed)?;
        self.pretrained = path.to_path_buf();
        Ok(())
    }

    fn save(&self, path: &Path) -> Result<(), AlError> {
        self.segmenter.save(path).map_err(boxed)
    }

    fn load(&mut self, path: &Path) -> Result<(), AlError> {
        self.segmenter = BayesianSegmenter::load(&self.network, path).map_err(boxed)?;
        Ok(())
    }

    fn describe(&self) -> String {
        if self.network.ensemble_model {
            format!(
                "ensemble of {} networks of width {}",
                self.network.num_models, self.network.width_multiplier
            )
        } else {
            format!(
                "network width {} with T = {} MC samples",
                self.network.width_multiplier, self.network.num_mc_epistemic
            )
        }
    }

    fn ignore_class(&self) -> Option<u8> {
        Some(self.training.ignore_index)
    }

    fn precision(&self) -> String {
        let bf16 = self.segmenter.net().backend().bf16;
        if bf16 { "bf16" } else { "f32" }.to_owned()
    }
}
