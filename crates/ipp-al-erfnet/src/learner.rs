//! The Bayesian ERFNet of ipp-seg as the loop's [`Learner`]: retraining with the
//! reference's active-learning weight decay, test-set evaluation with MC dropout,
//! safetensors checkpoints.

use ipp_al::{AlError, Learner, Pair, Retrained};
use ipp_core::Segmenter;
use ipp_metrics::SegmentationReport;
use ipp_seg::{
    McDropoutSegmenter, NetworkConfig, TrainingConfig, evaluate, finetune, load_checkpoint,
    save_checkpoint,
};
use std::path::{Path, PathBuf};

/// The Bayesian ERFNet of ipp-seg as a [`Learner`].
pub struct ErfnetLearner {
    network: NetworkConfig,
    training: TrainingConfig,
    pretrained: PathBuf,
    segmenter: McDropoutSegmenter,
    validation: Vec<Pair>,
    test: Vec<Pair>,
}

impl ErfnetLearner {
    /// Starts from the checkpoint at `pretrained`; `validation` picks the best
    /// epoch of each retraining, `test` scores it.
    pub fn new(
        network: &NetworkConfig,
        training: &TrainingConfig,
        pretrained: &Path,
        validation: Vec<Pair>,
        test: Vec<Pair>,
    ) -> Result<Self, AlError> {
        let segmenter = Self::segmenter_from(network, pretrained)?;
        Ok(Self {
            network: network.clone(),
            training: training.clone(),
            pretrained: pretrained.to_path_buf(),
            segmenter,
            validation,
            test,
        })
    }

    fn segmenter_from(network: &NetworkConfig, path: &Path) -> Result<McDropoutSegmenter, AlError> {
        let net = load_checkpoint(path, &network.backend().map_err(boxed)?).map_err(boxed)?;
        McDropoutSegmenter::new(net, network.num_mc_epistemic, network.mc_batch_size).map_err(boxed)
    }
}

fn boxed(e: ipp_seg::SegError) -> AlError {
    AlError::Learner(Box::new(e))
}

impl Learner for ErfnetLearner {
    fn segmenter(&mut self) -> &mut dyn Segmenter {
        &mut self.segmenter
    }

    fn retrain(&mut self, pairs: &[Pair], seed: u64) -> Result<Retrained, AlError> {
        let mut cfg = self
            .training
            .for_active_learning(self.network.dropout_prob, pairs.len());
        cfg.seed = seed;
        let (net, report) = finetune(
            &self.pretrained,
            self.network.architecture(),
            &self.network.backend().map_err(boxed)?,
            pairs,
            &self.validation,
            &cfg,
        )
        .map_err(boxed)?;
        self.segmenter = McDropoutSegmenter::new(
            net,
            self.network.num_mc_epistemic,
            self.network.mc_batch_size,
        )
        .map_err(boxed)?;
        Ok(Retrained {
            best_epoch: report.best_epoch,
            epochs_run: report.epochs.len(),
            stopped_on_plateau: report.stopped_early,
        })
    }

    fn evaluate(&mut self, seed: u64) -> Result<SegmentationReport, AlError> {
        self.segmenter.reseed(seed);
        let ignore = Some(self.training.ignore_index);
        Ok(evaluate(&mut self.segmenter, &self.test, ignore)
            .map_err(boxed)?
            .report)
    }

    fn save(&self, path: &Path) -> Result<(), AlError> {
        save_checkpoint(self.segmenter.net(), path).map_err(boxed)
    }

    fn load(&mut self, path: &Path) -> Result<(), AlError> {
        self.segmenter = Self::segmenter_from(&self.network, path)?;
        Ok(())
    }

    fn describe(&self) -> String {
        format!(
            "network width {} with T = {} MC samples",
            self.network.width_multiplier, self.network.num_mc_epistemic
        )
    }
}
