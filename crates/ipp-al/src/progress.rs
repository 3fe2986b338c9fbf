//! What a long run prints: a bar over missions, a spinner over the steps of the
//! current mission, messages, and one line per evaluated mission. Without a
//! terminal the bars are hidden (indicatif's default) and only the messages and
//! mission results are printed, as plain lines.

use crate::{MissionLog, Retrained};
use indicatif::{MultiProgress, ProgressBar, ProgressStyle};
use ipp_metrics::SegmentationReport;

/// The run's progress display (see the module): bars on a terminal, plain lines on
/// stderr otherwise, nothing but warnings when quiet. [`experiment::run`] drives it.
///
/// [`experiment::run`]: crate::experiment::run
pub struct Progress {
    multi: MultiProgress,
    missions: ProgressBar,
    steps: ProgressBar,
    quiet: bool,
}

impl Progress {
    /// `quiet` silences everything (tests, `ipp compare` workers).
    #[must_use]
    pub fn new(quiet: bool) -> Self {
        let multi = MultiProgress::new();
        if quiet {
            multi.set_draw_target(indicatif::ProgressDrawTarget::hidden());
        }
        let missions = multi.add(ProgressBar::new(0));
        missions.set_style(
            ProgressStyle::with_template("missions {bar:30.cyan/blue} {pos}/{len} {msg}")
                .expect("static template"),
        );
        let steps = multi.add(ProgressBar::new_spinner());
        steps.set_style(
            ProgressStyle::with_template("  {spinner} {msg} [{elapsed}]").expect("static template"),
        );
        Self {
            multi,
            missions,
            steps,
            quiet,
        }
    }

    /// Whether everything is silenced: a learner then hides its training's bars too.
    #[must_use]
    pub fn is_quiet(&self) -> bool {
        self.quiet
    }

    /// Sets the mission bar to `done` of `total` missions (a resume starts part-way).
    pub fn missions(&self, total: usize, done: usize) {
        self.missions.set_length(total as u64);
        self.missions.set_position(done as u64);
    }

    /// Announces that mission `mission` takes off with `budget` seconds of flight time,
    /// and restarts the spinner's clock.
    pub fn start_mission(&self, mission: usize, budget: f64) {
        self.log(&format!("mission {mission}: flying, budget {budget:.0} s"));
        self.steps.reset_elapsed();
        self.steps.set_message(format!(
            "mission {mission}: taking off, budget {budget:.0} s"
        ));
    }

    /// Shows the mission's latest journaled step on the spinner: its image count, pose
    /// (m) and budget left (s). A log without steps shows nothing.
    pub fn step(&self, log: &MissionLog) {
        if let Some(s) = log.steps.last() {
            self.steps.set_message(format!(
                "mission {}: image {} at ({:.0}, {:.0}, {:.0}) m, {:.0} s left",
                log.mission,
                log.steps.len(),
                s.pose.x,
                s.pose.y,
                s.pose.z,
                s.budget_left
            ));
            self.steps.tick();
        }
    }

    /// Shows `text` on the spinner and, without a terminal and unless quiet, prints it
    /// as a line on stderr.
    pub fn message(&self, text: &str) {
        self.steps.set_message(text.to_owned());
        self.steps.tick();
        self.log(text);
    }

    /// A `warning:` line, on the terminal above the bars or as a plain line; printed
    /// even when quiet, as a warning is not progress.
    pub fn warn(&self, text: &str) {
        self.line(format!("warning: {text}"));
    }

    /// `line` above the bars on a terminal, else as a plain line on stderr.
    fn line(&self, line: String) {
        if self.missions.is_hidden() {
            eprintln!("{line}");
        } else {
            let _ = self.multi.println(line);
        }
    }

    /// Without a terminal the bars are hidden: coarse events still go to stderr as lines.
    fn log(&self, line: &str) {
        if !self.quiet && self.missions.is_hidden() {
            eprintln!("{line}");
        }
    }

    /// Advances the mission bar and, unless quiet, prints the mission's result: its
    /// labelled images, the test mIoU, accuracy and ECE in percent (where there is a test
    /// set), and how the retraining ended.
    pub fn finish_mission(
        &self,
        mission: usize,
        labelled: usize,
        retrained: &Retrained,
        report: Option<&SegmentationReport>,
    ) {
        self.missions.inc(1);
        let scores = report.map_or_else(
            || "not evaluated (no test set)".to_owned(),
            |r| {
                format!(
                    "mIoU {:.2} %, accuracy {:.2} %, ECE {:.2} %",
                    100.0 * r.miou,
                    100.0 * r.accuracy,
                    100.0 * r.ece
                )
            },
        );
        let line = format!(
            "mission {mission}: {labelled} labelled images -> {scores} (kept epoch {} of {}, {})",
            retrained.end.best_epoch,
            retrained.end.epochs_run,
            if retrained.end.stopped_on_plateau {
                "stopped on the plateau"
            } else {
                "ran to the epoch cap"
            }
        );
        if !self.quiet {
            self.line(line);
        }
    }

    /// Clears the spinner and completes the mission bar: the run is over.
    pub fn done(&self) {
        self.steps.finish_and_clear();
        self.missions.finish();
    }
}
