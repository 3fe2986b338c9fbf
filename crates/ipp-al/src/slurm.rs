//! The Slurm backend of a [`Sweep`]: three batch scripts written into the sweep
//! folder's `slurm/` and submitted in a chain. `prepare.sbatch` builds the shared
//! cache; `runs.sbatch` is a job array with one task per run job, started once the
//! preparation succeeded (`afterok`); `collect.sbatch` compares whatever finished,
//! once every task has ended (`afterany`).
//!
//! Array tasks are requeueable and get SIGTERM `signal_before` seconds before
//! their time limit: the script forwards it to the run, which stops after its next
//! journaled step with [`EXIT_STOPPED`]; the script then requeues its task, which
//! resumes the run where it stopped. Options are checked here, before anything is
//! written or submitted.

use crate::AlError;
use crate::sweep::{EXIT_STOPPED, Sweep};
use std::fmt::Write as _;
use std::path::Path;

/// Resources and placement of the sweep's jobs (the sbatch options of the same names).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SlurmOptions {
    /// Partitions to run in, comma-separated; `None`: the cluster's default.
    pub partition: Option<String>,
    /// Time limit of one job, in any of Slurm's formats (`MM`, `HH:MM:SS`, `D-HH`, ...).
    pub time: String,
    /// CPUs of each run and preparation job, at least 1 (the collect job takes 1).
    pub cpus_per_task: usize,
    /// Memory per node (`--mem`): a number with an optional K, M, G or T suffix.
    pub mem: Option<String>,
    /// Generic resources of the run and preparation jobs, e.g. `gpu:1`.
    pub gres: Option<String>,
    /// The account the jobs are charged to; `None`: the user's default.
    pub account: Option<String>,
    /// Seconds before the time limit at which a task is asked to stop.
    pub signal_before: u64,
    /// Further sbatch options, one per line, e.g. `--qos=long`.
    pub extra: Vec<String>,
}

/// The three scripts, as written to `slurm/{prepare,runs,collect}.sbatch`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SlurmScripts {
    /// Builds the shared cache (worlds, datasets, pretrained network) once.
    pub prepare: String,
    /// The job array, one task per sweep job (task index = job index); requeues a
    /// task whose job stopped on SIGTERM.
    pub runs: String,
    /// Compares the finished runs and lists the unfinished ones in `missing.txt`.
    pub collect: String,
}

fn invalid(option: &str, value: &str, why: &str) -> AlError {
    AlError::Sweep(format!("--{option} {value:?}: {why}"))
}

/// Seconds of a Slurm time limit: `M`, `M:S`, `H:M:S`, `D-H`, `D-H:M`, `D-H:M:S`.
pub fn parse_time_limit(text: &str) -> Result<u64, AlError> {
    let bad = || {
        invalid(
            "time",
            text,
            "not a Slurm time limit (minutes, MM:SS, HH:MM:SS, D-HH, D-HH:MM or D-HH:MM:SS)",
        )
    };
    let number = |s: &str| -> Result<u64, AlError> {
        if s.is_empty() || !s.bytes().all(|b| b.is_ascii_digit()) {
            return Err(bad());
        }
        s.parse().map_err(|_| bad())
    };
    let (days, clock) = match text.split_once('-') {
        Some((d, rest)) => (Some(number(d)?), rest),
        None => (None, text),
    };
    let parts = clock
        .split(':')
        .map(number)
        .collect::<Result<Vec<_>, _>>()?;
    let seconds = match (days, parts.as_slice()) {
        (None, [m]) => m * 60,
        (None, [m, s]) => m * 60 + s,
        (None, [h, m, s]) | (Some(_), [h, m, s]) => h * 3600 + m * 60 + s,
        (Some(_), [h]) => h * 3600,
        (Some(_), [h, m]) => h * 3600 + m * 60,
        _ => return Err(bad()),
    };
    Ok(days.unwrap_or(0) * 86_400 + seconds)
}

/// The generic resources ask for a GPU (`gpu`, `gpu:2`, `gpu:a100:1`, in a list).
#[must_use]
pub fn requests_gpu(gres: &str) -> bool {
    gres.split(',').any(|g| g.split(':').next() == Some("gpu"))
}

fn is_name(s: &str) -> bool {
    !s.is_empty()
        && s.bytes()
            .all(|b| b.is_ascii_alphanumeric() || b"_-.".contains(&b))
}

impl SlurmOptions {
    /// Checks every option; the first bad one is an error naming it.
    pub fn validate(&self) -> Result<(), AlError> {
        if let Some(p) = &self.partition
            && !p.split(',').all(is_name)
        {
            return Err(invalid(
                "partition",
                p,
                "expected partition names (letters, digits, _ - .) separated by commas",
            ));
        }
        let limit = parse_time_limit(&self.time)?;
        if limit == 0 {
            return Err(invalid(
                "time",
                &self.time,
                "the time limit must be positive",
            ));
        }
        if self.signal_before >= limit {
            return Err(AlError::Sweep(format!(
                "--signal-before {} s is not shorter than the time limit {} ({limit} s)",
                self.signal_before, self.time
            )));
        }
        if self.cpus_per_task == 0 {
            return Err(invalid("cpus-per-task", "0", "must be at least 1"));
        }
        if let Some(mem) = &self.mem {
            let digits = mem.trim_end_matches(['K', 'M', 'G', 'T']);
            let suffixes = mem.len() - digits.len();
            if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) || suffixes > 1 {
                return Err(invalid(
                    "mem",
                    mem,
                    "expected a number with an optional K, M, G or T suffix",
                ));
            }
        }
        if let Some(gres) = &self.gres
            && !gres.split(',').all(|g| g.split(':').all(is_name))
        {
            return Err(invalid(
                "gres",
                gres,
                "expected NAME[:TYPE][:COUNT] entries separated by commas, e.g. gpu:1",
            ));
        }
        if let Some(a) = &self.account
            && !is_name(a)
        {
            return Err(invalid("account", a, "expected an account name"));
        }
        if let Some(line) = self
            .extra
            .iter()
            .find(|l| !l.starts_with('-') || l.contains('\n'))
        {
            return Err(invalid(
                "sbatch-option",
                line,
                "expected one sbatch option such as --qos=long",
            ));
        }
        Ok(())
    }

    /// `#SBATCH` lines every job shares, with the run resources when `resources`.
    fn directives(&self, out: &mut String, resources: bool) {
        let mut line = |option: &str| {
            // Writing to a String cannot fail.
            let _ = writeln!(out, "#SBATCH {option}");
        };
        if let Some(p) = &self.partition {
            line(&format!("--partition={p}"));
        }
        if let Some(a) = &self.account {
            line(&format!("--account={a}"));
        }
        line(&format!("--time={}", self.time));
        if resources {
            line(&format!("--cpus-per-task={}", self.cpus_per_task));
            if let Some(m) = &self.mem {
                line(&format!("--mem={m}"));
            }
            if let Some(g) = &self.gres {
                line(&format!("--gres={g}"));
            }
        } else {
            line("--cpus-per-task=1");
        }
        for extra in &self.extra {
            line(extra);
        }
    }
}

/// The array task's body: runs one job, passes SIGTERM on, requeues a stopped run.
const ARRAY_BODY: &str = r#"
# One job per task: a run or a study cell. Slurm sends TERM to this shell {before} s
# before the time limit (and on preemption): it is passed on to the job, which exits
# with status {stopped} (a run after its next journaled step); the task is then
# requeued, and resumes the run (a study cell trains its network again).
{exe} sweep job {dir} "$SLURM_ARRAY_TASK_ID" &
run=$!
trap 'kill -TERM "$run" 2>/dev/null' TERM
while true; do
    wait "$run"
    status=$?
    kill -0 "$run" 2>/dev/null || break
done
if [ "$status" -eq {stopped} ]; then
    scontrol requeue "${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}"
fi
exit "$status"
"#;

/// Single-quotes `s` for the shell.
fn quote(s: &str) -> String {
    format!("'{}'", s.replace('\'', r"'\''"))
}

/// The batch scripts of `sweep` in the folder `root` (absolute), running the
/// `ipp` binary at `ipp` (absolute, on a filesystem every node sees).
pub fn scripts(
    sweep: &Sweep,
    root: &Path,
    ipp: &Path,
    options: &SlurmOptions,
) -> Result<SlurmScripts, AlError> {
    options.validate()?;
    let root_text = root.display().to_string();
    let (dir, exe) = (quote(&root_text), quote(&ipp.display().to_string()));
    let logs = |name: &str| quote(&format!("{root_text}/logs/{name}"));
    let header = |name: &str, log: &str, resources: bool| {
        let mut s = format!(
            "#!/bin/bash\n#SBATCH --job-name=ipp-{name}\n#SBATCH --output={}\n",
            logs(log)
        );
        options.directives(&mut s, resources);
        s
    };

    let mut prepare = header("prepare", "prepare-%j.log", true);
    let _ = write!(
        prepare,
        "\n# Builds the shared cache (worlds, datasets, pretrained network) once.\nexec {exe} sweep prepare {dir}\n"
    );

    let tasks = sweep.jobs().len();
    let mut runs = header("runs", "run-%A_%a.log", true);
    let _ = writeln!(
        runs,
        "#SBATCH --array=0-{}\n#SBATCH --requeue\n#SBATCH --signal=B:TERM@{}",
        tasks - 1,
        options.signal_before
    );
    runs.push_str(
        &ARRAY_BODY
            .replace("{before}", &options.signal_before.to_string())
            .replace("{stopped}", &EXIT_STOPPED.to_string())
            .replace("{exe}", &exe)
            .replace("{dir}", &dir),
    );

    let mut collect = header("collect", "collect-%j.log", false);
    let _ = write!(
        collect,
        "\n# Compares the finished runs and lists the unfinished ones in missing.txt.\nexec {exe} sweep collect {dir}\n"
    );
    Ok(SlurmScripts {
        prepare,
        runs,
        collect,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn options() -> SlurmOptions {
        SlurmOptions {
            partition: Some("gpu,gpu-long".into()),
            time: "1-12:00:00".into(),
            cpus_per_task: 8,
            mem: Some("32G".into()),
            gres: Some("gpu:a100:1".into()),
            account: Some("uav_lab".into()),
            signal_before: 600,
            extra: vec!["--qos=long".into()],
        }
    }

    #[test]
    fn time_limits_in_every_slurm_format() {
        for (text, seconds) in [
            ("30", 1800),
            ("30:15", 1815),
            ("2:00:05", 7205),
            ("1-2", 93_600),
            ("1-2:30", 95_400),
            ("1-02:30:10", 95_410),
        ] {
            assert_eq!(parse_time_limit(text).unwrap(), seconds, "{text}");
        }
        for bad in ["", "1h", "1:2:3:4", "-5", "1-", "a-1", "1--2"] {
            let err = parse_time_limit(bad).unwrap_err().to_string();
            assert!(
                err.contains("--time") && err.contains("not a Slurm time"),
                "{bad}: {err}"
            );
        }
    }

    #[test]
    fn bad_options_are_errors_naming_the_option() {
        let err = |edit: fn(&mut SlurmOptions)| {
            let mut o = options();
            edit(&mut o);
            o.validate().unwrap_err().to_string()
        };
        assert!(err(|o| o.partition = Some("gpu long".into())).contains("--partition"));
        assert!(err(|o| o.partition = Some("gpu,".into())).contains("--partition"));
        assert!(err(|o| o.cpus_per_task = 0).contains("--cpus-per-task"));
        assert!(err(|o| o.time = "soon".into()).contains("--time"));
        assert!(err(|o| o.time = "0".into()).contains("must be positive"));
        assert!(err(|o| o.time = "10".into()).contains("--signal-before 600 s"));
        assert!(err(|o| o.mem = Some("32GB".into())).contains("--mem"));
        assert!(err(|o| o.gres = Some("gpu:1 ".into())).contains("--gres"));
        assert!(err(|o| o.account = Some(String::new())).contains("--account"));
        assert!(err(|o| o.extra = vec!["qos=long".into()]).contains("--sbatch-option"));
        options().validate().unwrap();
    }

    #[test]
    fn gpu_requests_are_recognised() {
        assert!(requests_gpu("gpu") && requests_gpu("gpu:2") && requests_gpu("tmp:1,gpu:a100:1"));
        assert!(!requests_gpu("tmp:10") && !requests_gpu("gpux:1"));
    }

    #[test]
    fn scripts_chain_the_jobs_with_the_requested_resources() {
        let sweep = Sweep::new(&["lawnmower".into(), "image".into()], &[0, 1, 2], 3).unwrap();
        let s = scripts(
            &sweep,
            Path::new("/shared/sweep it"),
            Path::new("/opt/ipp/bin/ipp"),
            &options(),
        )
        .unwrap();
        let resources = "#SBATCH --partition=gpu,gpu-long\n#SBATCH --account=uav_lab\n#SBATCH --time=1-12:00:00\n#SBATCH --cpus-per-task=8\n#SBATCH --mem=32G\n#SBATCH --gres=gpu:a100:1\n#SBATCH --qos=long\n";
        assert_eq!(
            s.prepare,
            format!(
                "#!/bin/bash\n#SBATCH --job-name=ipp-prepare\n#SBATCH --output='/shared/sweep it/logs/prepare-%j.log'\n{resources}\n# Builds the shared cache (worlds, datasets, pretrained network) once.\nexec '/opt/ipp/bin/ipp' sweep prepare '/shared/sweep it'\n"
            )
        );
        assert!(
            s.runs.starts_with(&format!(
                "#!/bin/bash\n#SBATCH --job-name=ipp-runs\n#SBATCH --output='/shared/sweep it/logs/run-%A_%a.log'\n{resources}#SBATCH --array=0-5\n#SBATCH --requeue\n#SBATCH --signal=B:TERM@600\n"
            )),
            "{}",
            s.runs
        );
        for line in [
            "'/opt/ipp/bin/ipp' sweep job '/shared/sweep it' \"$SLURM_ARRAY_TASK_ID\" &\n",
            "trap 'kill -TERM \"$run\" 2>/dev/null' TERM\n",
            "if [ \"$status\" -eq 75 ]; then\n    scontrol requeue \"${SLURM_ARRAY_JOB_ID}_${SLURM_ARRAY_TASK_ID}\"\n",
        ] {
            assert!(s.runs.contains(line), "{line}\n{}", s.runs);
        }
        // The collect job only reads: one CPU and no GPU.
        assert!(
            s.collect
                .contains("#SBATCH --cpus-per-task=1\n#SBATCH --qos=long\n")
        );
        assert!(!s.collect.contains("--gres") && !s.collect.contains("--mem"));
        assert!(
            s.collect
                .ends_with("exec '/opt/ipp/bin/ipp' sweep collect '/shared/sweep it'\n")
        );
    }
}
