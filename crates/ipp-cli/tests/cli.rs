//! End-to-end tests of the `ipp` binary at tiny scale (seconds): a whole
//! experiment, its reproducibility, a real `kill -9` followed by `--resume`, and
//! the one-line errors for bad input.
#![cfg(test)]

mod common;

use common::*;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

#[test]
fn tiny_experiment_writes_every_output_and_repeats_exactly() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tiny_config(tmp.path(), |t| t);
    let cfg = cfg.to_str().unwrap();
    let (a, b) = (tmp.path().join("a"), tmp.path().join("b"));
    run_ok(&[
        "run",
        "-q",
        "--config",
        cfg,
        "--out",
        a.to_str().unwrap(),
        "--threads",
        "1",
    ]);
    run_ok(&[
        "run",
        "-q",
        "--config",
        cfg,
        "--out",
        b.to_str().unwrap(),
        "--threads",
        "1",
    ]);

    for f in [
        "config.yaml",
        "state.json",
        "metrics.json",
        "metrics.csv",
        "learning_curve.png",
        "summary.md",
        "models/mission_01.safetensors",
        "training_set/image/rgb_00000.png",
        "training_set/anno/gt_00000.png",
    ] {
        assert!(a.join(f).is_file(), "missing {f}");
    }
    for f in [
        "semantic.png",
        "uncertainty.png",
        "semantic_mean.npy",
        "uncertainty.npy",
        "hits.npy",
        "path.png",
        "poses.npy",
        "poses.csv",
    ] {
        assert!(
            a.join("missions/mission_00").join(f).is_file(),
            "missing mission file {f}"
        );
    }
    let csv = read(&a.join("metrics.csv"));
    assert_eq!(
        csv.lines().count(),
        1 + 1 + 2,
        "header, pretrained, two missions:\n{csv}"
    );
    // The run keeps its own copy of the network it started from.
    let cached: Vec<_> = std::fs::read_dir(tmp.path().join("cache"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| {
            p.file_name()
                .unwrap()
                .to_string_lossy()
                .starts_with("pretrained-")
        })
        .collect();
    assert_eq!(cached.len(), 1, "{cached:?}");
    assert_eq!(
        std::fs::read(a.join("models/pretrained.safetensors")).unwrap(),
        std::fs::read(cached[0].join("model.safetensors")).unwrap()
    );
    let state: serde_json::Value = serde_json::from_str(&read(&a.join("state.json"))).unwrap();
    let steps = state["missions"][0]["steps"].as_array().unwrap().len();
    assert!(steps >= 2, "a mission takes several images");
    let images = std::fs::read_dir(a.join("training_set/image"))
        .unwrap()
        .count();
    let logged: usize = (0..2)
        .map(|m| state["missions"][m]["steps"].as_array().unwrap().len())
        .sum();
    assert_eq!(images, logged, "every logged step has its image, no more");

    assert_eq!(
        metrics_without_timing(&a),
        metrics_without_timing(&b),
        "same seed, same result"
    );
    assert_eq!(
        read(&a.join("missions/mission_01/poses.csv")),
        read(&b.join("missions/mission_01/poses.csv"))
    );

    // The wall time of each piece of work, and the estimate built from it.
    let timings = read(&a.join("timings.csv"));
    let phases: Vec<_> = timings
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap())
        .collect();
    assert_eq!(
        phases,
        [
            "evaluation",
            "flight",
            "retraining_steps",
            "retraining_validation",
            "evaluation",
            "flight",
            "retraining_steps",
            "retraining_validation",
            "evaluation"
        ],
        "{timings}"
    );
    let out = ipp(&[
        "experiment",
        "wall-time",
        "--timed",
        s(&a),
        "--config",
        cfg,
        "--json",
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let w: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let part = |k: &str| w[k].as_f64().unwrap();
    assert!(part("flights_s") > 0.0 && part("retraining_s") > 0.0, "{w}");
    let sum =
        part("pretraining_s") + part("flights_s") + part("retraining_s") + part("evaluations_s");
    assert!((part("total_s") - sum).abs() < 1e-6 * sum, "{w}");

    // --force replaces a run folder this tool made, whatever was added to it.
    std::fs::write(a.join("notes.txt"), "scratch").unwrap();
    run_ok(&[
        "run",
        "-q",
        "--config",
        cfg,
        "--out",
        s(&a),
        "--threads",
        "1",
        "--missions",
        "1",
        "--force",
    ]);
    assert!(!a.join("notes.txt").exists(), "the old run is gone");
    assert_eq!(read(&a.join("metrics.csv")).lines().count(), 1 + 1 + 1);
}

/// libtorch's CPU kernels round differently at different thread counts, so a run
/// records the count it used, and pretrained networks built at different counts are
/// different cache entries: a 2-thread run never reuses a 1-thread pretraining.
#[test]
fn network_thread_count_is_recorded_and_keys_the_pretraining_cache() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tiny_config(tmp.path(), |t| {
        t.replace("num_missions: 2", "num_missions: 1")
    });
    let run = |name: &str, threads: Option<&str>| {
        let out = tmp.path().join(name);
        let mut args = vec!["run", "-q", "--config", s(&cfg), "--out", s(&out)];
        if let Some(n) = threads {
            args.extend(["--threads", n]);
        }
        run_ok(&args);
        out
    };
    let pretrained_entries = || {
        std::fs::read_dir(tmp.path().join("cache"))
            .unwrap()
            .filter(|e| {
                let name = e.as_ref().unwrap().file_name();
                name.to_string_lossy().starts_with("pretrained-")
            })
            .count()
    };
    let one = run("one", Some("1"));
    assert_eq!(pretrained_entries(), 1);
    let two = run("two", Some("2"));
    assert_eq!(
        pretrained_entries(),
        2,
        "2 threads pretrain their own network"
    );
    let two_again = run("two-again", Some("2"));
    assert_eq!(pretrained_entries(), 2, "the 2-thread entry is reused");
    assert!(read(&one.join("config.yaml")).contains("num_threads: 1"));
    assert!(read(&two.join("config.yaml")).contains("num_threads: 2"));
    assert_eq!(
        metrics_without_timing(&two),
        metrics_without_timing(&two_again),
        "same thread count, same result"
    );
    // Without --threads the count libtorch chose is written down, never left unset.
    let default = run("default", None);
    let yaml = read(&default.join("config.yaml"));
    assert!(
        !yaml.contains("num_threads: null") && yaml.contains("num_threads: "),
        "{yaml}"
    );
}

#[test]
fn force_never_deletes_a_folder_this_tool_did_not_make() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tiny_config(tmp.path(), |t| t);
    let thesis = tmp.path().join("thesis");
    std::fs::create_dir_all(thesis.join("data")).unwrap();
    std::fs::write(thesis.join("thesis.tex"), "years of work").unwrap();
    std::fs::write(thesis.join("data/measurements.csv"), "1,2,3").unwrap();
    let survives = || {
        assert_eq!(read(&thesis.join("thesis.tex")), "years of work");
        assert_eq!(read(&thesis.join("data/measurements.csv")), "1,2,3");
    };
    let err = fails_with(
        &["run", "--config", s(&cfg), "--out", s(&thesis), "--force"],
        "refusing to delete",
    );
    assert!(
        err.contains(s(&thesis)) && err.contains(".ipp-output"),
        "{err}"
    );
    survives();
    fails_with(
        &[
            "dataset",
            "generate",
            "--config",
            s(&cfg),
            "--out",
            s(&thesis),
            "--force",
        ],
        "refusing to delete",
    );
    survives();
    // A dataset folder the tool wrote is replaced by --force.
    let data = tmp.path().join("data");
    let generate = [
        "dataset",
        "generate",
        "--config",
        s(&cfg),
        "--out",
        s(&data),
    ];
    run_ok(&generate);
    std::fs::write(data.join("stale.txt"), "x").unwrap();
    run_ok(&[&generate[..], &["--force"]].concat());
    assert!(!data.join("stale.txt").exists() && data.join("split.yaml").is_file());
}

#[test]
fn kill_9_then_resume_loses_and_duplicates_nothing() {
    kill_9_then_resume(|t| t.to_owned());
}

/// The tiny config `t` with the T-RO informed map prior and the sensor stream (0.3 Hz)
/// on, and the further planner keys `planner` (YAML lines).
fn with_prior_and_stream(t: &str, planner: &str) -> String {
    t.replacen("angle: [45, 45] }", "angle: [45, 45], frequency: 0.3 }", 1)
        .replace(
            "  class_number: 7\n",
            "  class_number: 7\n  map_continuous_sensor_stream: true\n",
        )
        .replace(
            "  max_iter: 4\n",
            &format!("  max_iter: 4\n  informed_map_prior: true\n{planner}"),
        )
}

/// The same with the T-RO informed map prior and the continuous sensor stream on: the
/// stream images and the prior's replay survive the kill as well.
#[test]
fn kill_9_then_resume_with_the_prior_and_the_stream() {
    let killed = kill_9_then_resume(|t| with_prior_and_stream(t, ""));
    let stream = killed.path().join("killed/missions/mission_00/stream");
    assert!(std::fs::read_dir(stream).unwrap().count() > 0);
    assert!(
        killed
            .path()
            .join("killed/missions/mission_01/semantic_prior.png")
            .is_file()
    );
}

/// Novelty acquisition (T-RO `objective_fn: representation`) with the prior and the
/// stream: the bank is rebuilt on the resume, and the representation maps are written.
#[test]
fn kill_9_then_resume_with_novelty_acquisition() {
    let killed = kill_9_then_resume(|t| {
        with_prior_and_stream(
            t,
            "  objective_fn: representation\n  score_fn: { params: { knn_number: 5 } }\n",
        )
    });
    let mission = |m: usize, file: &str| {
        killed
            .path()
            .join(format!("killed/missions/mission_{m:02}/{file}"))
    };
    let read = |path: &Path| -> ndarray::Array2<f32> { ndarray_npy::read_npy(path).unwrap() };
    // Mission 0 has an empty bank: every score 0. Later missions score against the
    // labelled images, and their prior maps already hold novelty.
    assert!(
        read(&mission(0, "representation.npy"))
            .iter()
            .all(|&v| v == 0.0)
    );
    for m in [1, 2] {
        assert!(mission(m, "representation.png").is_file());
        let prior = read(&mission(m, "representation_prior.npy"));
        assert!(prior.iter().any(|&v| v > 0.0), "mission {m}");
        assert!(
            prior.iter().all(|&v| (0.0..=2.0).contains(&v)),
            "cosine distances"
        );
    }
}

/// Runs the tiny experiment (edited by `edit`, with longer missions) whole and again
/// killed with SIGKILL mid-flight and resumed: the same metrics, images and poses (and
/// stream images). Returns the folder holding `whole` and `killed`.
fn kill_9_then_resume(edit: impl Fn(&str) -> String) -> tempfile::TempDir {
    let tmp = tempfile::tempdir().unwrap();
    // Longer missions than the default tiny run so the kill lands mid-flight.
    let cfg = tiny_config(tmp.path(), |t| {
        edit(&t)
            .replace("num_missions: 2", "num_missions: 3")
            .replace("budget: 40.0", "budget: 120.0")
    });
    let cfg = cfg.to_str().unwrap();
    let (whole, killed) = (tmp.path().join("whole"), tmp.path().join("killed"));
    run_ok(&[
        "run",
        "-q",
        "--config",
        cfg,
        "--out",
        whole.to_str().unwrap(),
        "--threads",
        "1",
    ]);

    let mut child = Command::new(env!("CARGO_BIN_EXE_ipp"))
        .args([
            "run",
            "-q",
            "--config",
            cfg,
            "--out",
            killed.to_str().unwrap(),
            "--threads",
            "1",
        ])
        .spawn()
        .unwrap();
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before it could be killed"
        );
        assert!(Instant::now() < deadline, "no progress within 120 s");
        if journaled_steps(&killed) >= 4 {
            break;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    child.kill().unwrap(); // SIGKILL
    child.wait().unwrap();
    assert!(
        !killed.join("metrics.csv").is_file()
            || read(&killed.join("metrics.csv")).lines().count() < 5
    );

    run_ok(&[
        "run",
        "-q",
        "--resume",
        killed.to_str().unwrap(),
        "--threads",
        "1",
    ]);
    assert_eq!(
        metrics_without_timing(&whole),
        metrics_without_timing(&killed)
    );
    let count = |d: &Path| {
        std::fs::read_dir(d.join("training_set/image"))
            .unwrap()
            .count()
    };
    assert_eq!(count(&whole), count(&killed), "no image lost or duplicated");
    for m in 0..3 {
        let poses = format!("missions/mission_{m:02}/poses.csv");
        assert_eq!(read(&whole.join(&poses)), read(&killed.join(&poses)));
        let stream = |d: &Path| {
            std::fs::read_dir(d.join(format!("missions/mission_{m:02}/stream")))
                .map_or(0, Iterator::count)
        };
        assert_eq!(
            stream(&whole),
            stream(&killed),
            "mission {m}: stream images"
        );
    }
    tmp
}

#[test]
fn bad_input_fails_with_one_clear_line() {
    let tmp = tempfile::tempdir().unwrap();
    let check = |args: &[&str], needle: &str| {
        fails_with(args, needle);
    };
    let unknown = tiny_config(tmp.path(), |t| t.replace("seed: 3\n", "seed: 3\nsede: 4\n"));
    check(&["run", "--config", unknown.to_str().unwrap()], "sede");
    let bad_value = tiny_config(tmp.path(), |t| t.replace("budget: 40.0", "budget: -5.0"));
    check(
        &["run", "--config", bad_value.to_str().unwrap()],
        "config error: active_learning.budget = -5.0: must be positive and finite",
    );
    // A training key is named as one, with its section.
    let bad_lr = tmp.path().join("bad-lr.yaml");
    std::fs::write(
        &bad_lr,
        format!(
            "extends: {}\ntraining: {{lr: -1}}\n",
            tiny_config(tmp.path(), |t| t.to_owned()).display()
        ),
    )
    .unwrap();
    check(
        &["run", "--config", s(&bad_lr)],
        "config error: training.lr = -1.0: must lie in (0, 1]",
    );
    let mismatch = tiny_config(tmp.path(), |t| {
        t.replace("map_boundary: [192, 192]", "map_boundary: [100, 192]")
    });
    check(
        &["run", "--config", mismatch.to_str().unwrap()],
        "map_boundary",
    );
    let err = fails_with(
        &["run", "--config", "/nonexistent/x.yaml"],
        "/nonexistent/x.yaml",
    );
    assert_eq!(
        err.matches("No such file or directory").count(),
        1,
        "each cause once: {err}"
    );
    check(
        &[
            "run",
            "--resume",
            tmp.path().join("nothing").to_str().unwrap(),
        ],
        "nothing",
    );
    check(
        &[
            "run",
            "--planner",
            "teleport",
            "--out",
            tmp.path().join("p").to_str().unwrap(),
        ],
        "teleport",
    );

    let cfg = tiny_config(tmp.path(), |t| t);
    let out = tmp.path().join("run");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("precious.txt"), "collected data").unwrap();
    check(
        &[
            "run",
            "--config",
            cfg.to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
        ],
        "--resume",
    );
    assert!(out.join("precious.txt").is_file(), "nothing clobbered");
}

#[test]
fn compare_runs_planners_by_seeds_and_plots_them() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tiny_config(tmp.path(), |t| t);
    let out = tmp.path().join("cmp");
    let args = [
        "compare",
        "-q",
        "--config",
        cfg.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--planners",
        "lawnmower,fixed-horizon",
        "--seeds",
        "0,1",
        "--missions",
        "1",
        "--threads",
        "1",
    ];
    run_ok(&args);
    for f in ["compare.png", "compare.md", "compare.json", "compare.csv"] {
        assert!(out.join(f).is_file(), "missing {f}");
    }
    for run in [
        "lawnmower/seed_0",
        "lawnmower/seed_1",
        "fixed-horizon/seed_0",
        "fixed-horizon/seed_1",
    ] {
        assert!(
            out.join(run).join("metrics.csv").is_file(),
            "missing run {run}"
        );
    }
    let md = read(&out.join("compare.md"));
    assert!(
        md.contains("| lawnmower | 2 |") && md.contains("| fixed-horizon | 2 |"),
        "{md}"
    );
    assert!(
        md.contains("| planner | seeds | AUC - lawnmower AUC [points] | wins |"),
        "paired table: {md}"
    );
    let csv = read(&out.join("compare.csv"));
    assert_eq!(
        csv.lines().count(),
        1 + 2 * 2,
        "one row per planner x seed:\n{csv}"
    );
    let json: serde_json::Value = serde_json::from_str(&read(&out.join("compare.json"))).unwrap();
    let paired = &json["planners"][1]["paired_vs_lawnmower"];
    assert_eq!(paired["seeds"].as_array().unwrap().len(), 2, "{json}");
    // A second call continues (here: finds everything done) instead of refusing.
    run_ok(&args);

    // The noise floor: a run's collected images retrained with two seeds.
    let noise = tmp.path().join("noise");
    let collected = out.join("lawnmower/seed_0");
    let noise_args = [
        "experiment",
        "retrain-noise",
        "-q",
        "--config",
        cfg.to_str().unwrap(),
        "--dataset",
        collected.to_str().unwrap(),
        "--seeds",
        "0,1",
        "--out",
        noise.to_str().unwrap(),
        "--threads",
        "1",
    ];
    run_ok(&noise_args);
    let csv = read(&noise.join("retrain_noise.csv"));
    assert_eq!(csv.lines().count(), 1 + 2, "{csv}");
    assert!(csv.starts_with(
        "seed,labelled_images,best_epoch,epochs_run,stopped_on_plateau,miou,accuracy,ece,loss,iou_0,"
    ));
    let json: serde_json::Value =
        serde_json::from_str(&read(&noise.join("retrain_noise.json"))).unwrap();
    assert_eq!(json["rows"].as_array().unwrap().len(), 2);
    for metric in ["miou", "accuracy", "loss"] {
        let std = json[metric][1].as_f64();
        assert!(std.is_some_and(f64::is_finite), "{metric}: {json}");
    }
    assert_eq!(json["per_class_iou"].as_array().unwrap().len(), 7);
    let md = read(&noise.join("retrain_noise.md"));
    assert!(
        md.contains("| test mIoU [%] |") && md.contains("| IoU building [%] |"),
        "{md}"
    );
    // Each seed's row is kept: a rerun reads them back (a planted value shows it).
    let partial: Vec<_> = std::fs::read_dir(noise.join("partial"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(partial.len(), 2, "{partial:?}");
    let seed1 = partial
        .iter()
        .find(|p| p.to_str().unwrap().contains("retrain-noise-seed1-"))
        .unwrap();
    let mut rows: serde_json::Value = serde_json::from_str(&read(seed1)).unwrap();
    rows[0]["miou"] = serde_json::json!(0.5);
    std::fs::write(seed1, rows.to_string()).unwrap();
    run_ok(&noise_args);
    let json: serde_json::Value =
        serde_json::from_str(&read(&noise.join("retrain_noise.json"))).unwrap();
    assert_eq!(json["rows"][1]["miou"], 0.5);
}

#[test]
fn network_studies_write_their_tables() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tiny_config(tmp.path(), |t| t);
    let cfg = cfg.to_str().unwrap();
    let out = tmp.path().join("ablation");
    let o = out.to_str().unwrap();
    let ablation_args = [
        "experiment",
        "ablation",
        "-q",
        "--config",
        cfg,
        "--out",
        o,
        "--images",
        "8,4,6",
        "--variants",
        "standard,all",
        "--probs",
        "0.5",
        "--samples",
        "2",
        "--threads",
        "1",
    ];
    run_ok(&ablation_args);
    let md = read(&out.join("ablation.md"));
    assert!(md.contains("| standard (non-Bayesian) | 0.5 | 1 |"), "{md}");
    assert!(md.contains("| all | 0.5 | 2 |"), "{md}");
    let csv = read(&out.join("ablation.csv"));
    assert_eq!(csv.lines().count(), 1 + 3);
    // Every row holds the test loss and how its network's training ended.
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let column = |name: &str| header.iter().position(|c| *c == name).unwrap();
    for row in csv.lines().skip(1) {
        let cells: Vec<&str> = row.split(',').collect();
        let loss: f64 = cells[column("loss")].parse().unwrap();
        assert!(loss.is_finite() && loss > 0.0, "{csv}");
        let run: usize = cells[column("epochs_run")].parse().unwrap();
        let best: usize = cells[column("best_epoch")].parse().unwrap();
        assert!(best <= run && run >= 1, "{csv}");
        cells[column("stopped_on_plateau")].parse::<bool>().unwrap();
    }
    assert!(md.contains(" / "), "best epoch / epochs run: {md}");

    // Every trained network's rows are kept: a rerun reuses them (shown by a
    // planted mIoU) instead of training again.
    let partial: Vec<_> = std::fs::read_dir(out.join("partial"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(partial.len(), 2, "{partial:?}");
    let all = partial
        .iter()
        .find(|p| {
            p.file_name()
                .unwrap()
                .to_str()
                .unwrap()
                .starts_with("ablation-all-p0.5-")
        })
        .unwrap();
    let mut rows: serde_json::Value = serde_json::from_str(&read(all)).unwrap();
    rows[0]["miou"] = serde_json::json!(0.123456);
    std::fs::write(all, rows.to_string()).unwrap();
    run_ok(&ablation_args);
    let md = read(&out.join("ablation.md"));
    assert!(
        md.contains("| all | 0.5 | 2 |") && md.contains("| 12.35 |"),
        "{md}"
    );

    let out = tmp.path().join("samples");
    let o = out.to_str().unwrap();
    run_ok(&[
        "experiment",
        "mc-samples",
        "-q",
        "--config",
        cfg,
        "--out",
        o,
        "--images",
        "8,4,6",
        "--seeds",
        "0,1",
        "--samples",
        "1,2",
        "--threads",
        "1",
    ]);
    assert!(out.join("mc_samples.png").is_file());
    let md = read(&out.join("mc_samples.md"));
    for row in ["| bayesian-all | 1 |", "| non-bayesian | 2 |"] {
        assert_eq!(md.matches(row).count(), 1, "one row per model and T: {md}");
    }
    let csv = read(&out.join("mc_samples.csv"));
    assert_eq!(csv.lines().count(), 1 + 2 * 2 * 2);
    assert!(
        csv.starts_with("model,seed,samples,miou,ece,loss,ms_per_image,best_epoch,epochs_run,stopped_on_plateau\n"),
        "{csv}"
    );
    // The non-Bayesian baseline is the "all" network's deterministic pass, so it equals
    // that network at T = 1 (model,seed,samples,miou,...).
    for seed in ["0", "1"] {
        let miou = |model: &str, t: &str| {
            csv.lines()
                .map(|l| l.split(',').collect::<Vec<_>>())
                .find(|c| c[0] == model && c[1] == seed && c[2] == t)
                .map(|c| c[3].to_owned())
                .unwrap_or_else(|| panic!("no {model} row for seed {seed}, T = {t}:\n{csv}"))
        };
        assert_eq!(
            miou("non-bayesian", "2"),
            miou("bayesian-all", "1"),
            "{csv}"
        );
    }

    let bad = ipp(&[
        "experiment",
        "ablation",
        "--config",
        cfg,
        "--out",
        o,
        "--probs",
        "1.5",
    ]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("--probs"));
}

#[test]
fn world_dataset_pretrain_train_eval_predict_commands() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tiny_config(tmp.path(), |t| t);
    let cfg = cfg.to_str().unwrap();
    let p = |name: &str| tmp.path().join(name).to_str().unwrap().to_owned();

    run_ok(&[
        "world",
        "generate",
        "--config",
        cfg,
        "--out",
        &p("world"),
        "--style",
        "source",
        "--preview",
        &p("preview.png"),
    ]);
    for f in [
        "world/rgb.png",
        "world/labels.png",
        "world/world.yaml",
        "preview.png",
    ] {
        assert!(tmp.path().join(f).is_file(), "missing {f}");
    }
    let data = p("data");
    let generate = [
        "dataset",
        "generate",
        "--config",
        cfg,
        "--out",
        &data,
        "--which",
        "pretraining",
    ];
    run_ok(&generate);
    assert!(tmp.path().join("data/split.yaml").is_file());
    assert!(
        tmp.path()
            .join("data/training_set/image/rgb_00000.png")
            .is_file()
    );
    let again = ipp(&generate);
    assert!(
        !again.status.success(),
        "a non-empty dataset folder is refused without --force"
    );

    run_ok(&["pretrain", "--config", cfg, "--out", &p("pre.safetensors")]);
    run_ok(&[
        "train",
        "--config",
        cfg,
        "--dataset",
        &p("data"),
        "--from",
        &p("pre.safetensors"),
        "--out",
        &p("ft.safetensors"),
    ]);
    run_ok(&[
        "eval",
        "--config",
        cfg,
        "--checkpoint",
        &p("ft.safetensors"),
        "--dataset",
        &p("data"),
        "--split",
        "validation_set",
        "--samples",
        "2",
        "--out",
        &p("eval"),
    ]);
    let metrics: serde_json::Value =
        serde_json::from_str(&read(&tmp.path().join("eval/metrics.json"))).unwrap();
    assert!(
        metrics["miou"]
            .as_f64()
            .is_some_and(|m| (0.0..=1.0).contains(&m))
    );
    assert!(tmp.path().join("eval/confusion.png").is_file());
    run_ok(&[
        "predict",
        "--config",
        cfg,
        "--checkpoint",
        &p("ft.safetensors"),
        "--image",
        &p("data/validation_set/image/rgb_00000.png"),
        "--samples",
        "2",
        "--out",
        &p("pred"),
    ]);
    for f in ["segmentation.png", "uncertainty.png", "uncertainty.npy"] {
        assert!(tmp.path().join("pred").join(f).is_file(), "missing {f}");
    }
    // The same checkpoint in bf16 autocast: a valid prediction of the same size.
    let predict_in = |precision: &str, out: &str| {
        vec![
            "predict".to_owned(),
            "--config".to_owned(),
            cfg.to_owned(),
            "--checkpoint".to_owned(),
            p("ft.safetensors"),
            "--image".to_owned(),
            p("data/validation_set/image/rgb_00000.png"),
            "--precision".to_owned(),
            precision.to_owned(),
            "--out".to_owned(),
            p(out),
        ]
    };
    let args = predict_in("bf16", "pred-bf16");
    run_ok(&args.iter().map(String::as_str).collect::<Vec<_>>());
    let (a, b) = (
        image::open(tmp.path().join("pred/segmentation.png")).unwrap(),
        image::open(tmp.path().join("pred-bf16/segmentation.png")).unwrap(),
    );
    assert_eq!((a.width(), a.height()), (b.width(), b.height()));
    let args = predict_in("fp8", "pred-fp8");
    fails_with(
        &args.iter().map(String::as_str).collect::<Vec<_>>(),
        "expected f32, bf16 or auto",
    );
    let missing = ipp(&[
        "eval",
        "--checkpoint",
        &p("nope.safetensors"),
        "--dataset",
        &p("data"),
    ]);
    assert!(!missing.status.success());
    assert!(String::from_utf8_lossy(&missing.stderr).contains("nope.safetensors"));

    // Weights with a NaN (the file's last f32, which the header leaves in place) are refused
    // by predict as by eval, and predict writes nothing.
    let mut bytes = std::fs::read(tmp.path().join("ft.safetensors")).unwrap();
    let n = bytes.len();
    bytes[n - 4..].copy_from_slice(&f32::NAN.to_le_bytes());
    std::fs::write(tmp.path().join("nan.safetensors"), bytes).unwrap();
    let mut args = predict_in("f32", "pred-nan");
    args[4] = p("nan.safetensors");
    fails_with(
        &args.iter().map(String::as_str).collect::<Vec<_>>(),
        "the weights are broken",
    );
    assert!(!tmp.path().join("pred-nan/uncertainty.npy").exists());
    fails_with(
        &[
            "eval",
            "--config",
            cfg,
            "--checkpoint",
            &p("nan.safetensors"),
            "--dataset",
            &p("data"),
            "--out",
            &p("eval-nan"),
        ],
        "the weights are broken",
    );

    // The palette comes from --config: seven classes in colours Potsdam does not use.
    let colours: Vec<[u8; 3]> = (0..7u8).map(|k| [10 + k, 20 + k, 30 + k]).collect();
    let entries: Vec<String> = colours
        .iter()
        .enumerate()
        .map(|(k, c)| format!("{{name: c{k}, colour: [{}, {}, {}]}}", c[0], c[1], c[2]))
        .collect();
    let generic = |entries: &[String]| {
        format!(
            "extends: tiny.yaml\nsimulator:\n  name: generic\n  generic:\n    path_to_orthomosaic: none.png\n    path_to_anno: none.png\n    palette: [{}]\n",
            entries.join(", ")
        )
    };
    std::fs::write(tmp.path().join("own.yaml"), generic(&entries)).unwrap();
    run_ok(&[
        "predict",
        "--config",
        &p("own.yaml"),
        "--checkpoint",
        &p("ft.safetensors"),
        "--image",
        &p("data/validation_set/image/rgb_00000.png"),
        "--samples",
        "1",
        "--out",
        &p("own"),
    ]);
    let seg = image::open(tmp.path().join("own/segmentation.png"))
        .unwrap()
        .to_rgb8();
    assert!(
        seg.pixels().all(|px| colours.contains(&px.0)),
        "segmentation.png is painted in the config's palette"
    );
    // ... and so does the class count, checked against the checkpoint's.
    let three = generic(&entries[..3]) + "mapper: {class_number: 3}\nnetwork: {num_classes: 3}\n";
    std::fs::write(tmp.path().join("three.yaml"), three).unwrap();
    fails_with(
        &[
            "eval",
            "--config",
            &p("three.yaml"),
            "--checkpoint",
            &p("ft.safetensors"),
            "--dataset",
            &p("data"),
        ],
        "has 7 classes but the palette",
    );
}

/// A thread count far above the machine's CPUs is refused before any thread starts (100,000
/// spawned threads up to the system limit, then aborted inside rayon), in the config and in
/// the bench.
#[test]
fn absurd_thread_counts_are_refused_with_the_bound() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tiny_config(tmp.path(), |t| t);
    let out = tmp.path().join("out");
    let err = fails_with(
        &[
            "run",
            "--config",
            s(&cfg),
            "--out",
            s(&out),
            "--threads",
            "100000",
        ],
        "'--threads <THREADS>': must be at most",
    );
    assert!(err.contains("logical CPUs"), "{err}");
    assert!(!out.exists(), "nothing is written for a refused option");
    // The same bound holds for the configuration key.
    let yaml = tiny_config(tmp.path(), |t| {
        t.replace("network:\n", "network:\n  num_threads: 100000\n")
    });
    fails_with(
        &["run", "--config", s(&yaml), "--out", s(&out)],
        "network.num_threads = 100000: must be at most",
    );
    assert!(!out.exists(), "nothing is written for a refused config");
    fails_with(&["bench", "net", "--threads", "100000"], "must be at most");
    fails_with(
        &["bench", "growth", "--threads", "100000"],
        "must be at most",
    );
}

#[test]
fn zero_threads_or_samples_are_config_errors_in_every_command() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tiny_config(tmp.path(), |t| t);
    let (cfg, out) = (s(&cfg), tmp.path().join("out"));
    let out = s(&out);
    for args in [
        &["run", "--config", cfg, "--out", out, "--threads", "0"][..],
        &[
            "compare",
            "--config",
            cfg,
            "--out",
            out,
            "--planners",
            "lawnmower",
            "--seeds",
            "0",
            "--threads",
            "0",
        ],
        &[
            "experiment",
            "ablation",
            "--config",
            cfg,
            "--out",
            out,
            "--threads",
            "0",
        ],
        &[
            "experiment",
            "mc-samples",
            "--config",
            cfg,
            "--out",
            out,
            "--threads",
            "0",
        ],
    ] {
        fails_with(args, "'--threads <THREADS>': must be at least 1");
    }
    let zero = tiny_config(tmp.path(), |t| {
        t.replace("network:\n", "network:\n  num_threads: 0\n")
    });
    fails_with(
        &["run", "--config", s(&zero), "--out", out],
        "network.num_threads",
    );
    fails_with(&["bench", "net", "--threads", "0"], "must be at least 1");
    let samples = "config error: network.num_mc_epistemic = 0: must be at least 1";
    fails_with(
        &[
            "eval",
            "--config",
            cfg,
            "--checkpoint",
            "x",
            "--dataset",
            "d",
            "--samples",
            "0",
        ],
        samples,
    );
    fails_with(
        &[
            "predict",
            "--config",
            cfg,
            "--checkpoint",
            "x",
            "--image",
            "i",
            "--out",
            out,
            "--samples",
            "0",
        ],
        samples,
    );
    // A per-planner misfit stops `compare` before any run: image strips of 17 px
    // do not fit the tiny config's 32 px images.
    let wide = tiny_config(tmp.path(), |t| {
        t.replace("max_iter: 4", "max_iter: 4\n  edge_width: 17")
    });
    fails_with(
        &[
            "compare",
            "--config",
            s(&wide),
            "--out",
            out,
            "--planners",
            "lawnmower,image",
            "--seeds",
            "0",
        ],
        "planner.edge_width = 17",
    );
    assert!(!tmp.path().join("out/lawnmower").exists(), "no run started");
}

/// Writes a 480 x 480 generic world (black RGB, left half building, right half
/// road) with `stray` off-palette label pixels and a config that extends the tiny
/// one with just the keys that select it.
fn stray_label_config(dir: &Path, stray: u32) -> PathBuf {
    tiny_config(dir, |t| t);
    let labels = image::RgbImage::from_fn(480, 480, |x, y| {
        let i = y * 480 + x;
        image::Rgb(if i < stray {
            [200, 100, 50]
        } else if x < 240 {
            [0, 0, 255]
        } else {
            [255, 255, 255]
        })
    });
    labels.save(dir.join("labels.png")).unwrap();
    image::RgbImage::new(480, 480)
        .save(dir.join("rgb.png"))
        .unwrap();
    let path = dir.join("real.yaml");
    std::fs::write(
        &path,
        "extends: tiny.yaml\nsimulator:\n  name: generic\n  gsd: 0.25\n  world_range: [480, 480]\n  generic: { path_to_orthomosaic: rgb.png, path_to_anno: labels.png }\nplanner: { num_missions: 1 }\n",
    )
    .unwrap();
    path
}

#[test]
fn real_labels_with_a_few_stray_colours_run_and_too_many_are_refused() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = stray_label_config(tmp.path(), 4);
    let out = tmp.path().join("run");
    let run = ipp(&[
        "run",
        "-q",
        "--config",
        s(&cfg),
        "--out",
        s(&out),
        "--threads",
        "1",
    ]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{err}");
    assert!(
        err.contains("warning: mission world: 4 label pixels"),
        "the stray pixels are reported: {err}"
    );
    // The config that extends tiny.yaml ran with tiny's keys and its own.
    let used = read(&out.join("config.yaml"));
    for line in [
        "name: generic",
        "num_missions: 1",
        "budget: 40.0",
        "width_multiplier: 0.125",
    ] {
        assert!(used.contains(line), "'{line}' not in:\n{used}");
    }
    assert_eq!(read(&out.join("metrics.csv")).lines().count(), 1 + 1 + 1);

    let cfg = stray_label_config(tmp.path(), 480 * 48);
    let err = fails_with(
        &[
            "run",
            "--config",
            s(&cfg),
            "--out",
            s(&tmp.path().join("refused")),
        ],
        "labels.png",
    );
    for needle in ["(10.00 %)", "simulator.max_off_palette_fraction"] {
        assert!(err.contains(needle), "'{needle}' not in: {err}");
    }
    // The threshold is a share: validated in [0, 1].
    let lenient = tmp.path().join("lenient.yaml");
    std::fs::write(
        &lenient,
        "extends: real.yaml\nsimulator: { max_off_palette_fraction: 1.5 }\n",
    )
    .unwrap();
    fails_with(
        &[
            "run",
            "--config",
            s(&lenient),
            "--out",
            s(&tmp.path().join("x")),
        ],
        "config error: simulator.max_off_palette_fraction = 1.5: must lie in [0, 1]",
    );
}

/// `ipp bench novelty --quick` measures both paths in seconds; bad index options are a
/// config error naming the key, and an unknown quantization names the option.
#[test]
fn bench_novelty_quick_reports_both_paths() {
    let run = ipp(&[
        "bench",
        "novelty",
        "--quick",
        "--reps",
        "1",
        "--expansion-search",
        "24,64",
        "--json",
    ]);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(report["bank_vectors"], 3200);
    assert_eq!(report["queries"], 400);
    assert!(report["exact_s"].as_f64().unwrap() > 0.0);
    let searches = report["approximate"]["searches"].as_array().unwrap();
    assert_eq!(searches.len(), 2, "one row per breadth");
    for (search, ef) in searches.iter().zip([24, 64]) {
        assert_eq!(search["expansion_search"], ef);
        let recall = search["recall"].as_f64().unwrap();
        assert!(recall > 0.0 && recall <= 1.0, "{recall}");
    }
    fails_with(
        &["bench", "novelty", "--quick", "--connectivity", "1"],
        "planner.score_fn.index.approximate.connectivity",
    );
    fails_with(
        &["bench", "novelty", "--quick", "--quantization", "f64"],
        "--quantization f64",
    );
}

/// `ipp bench plan --out` writes each planner's flight like a run's mission folder, and
/// guards the folder like `ipp run --out`.
#[test]
fn bench_plan_writes_each_planners_flight() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("flights");
    let dir = out.to_str().unwrap();
    let bench = [
        "bench",
        "plan",
        "--scale",
        "demo",
        "--planners",
        "lawnmower,fixed-horizon",
    ];
    let args = [&bench[..], &["--json", "--out", dir]].concat();
    let run = ipp(&args);
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    for planner in report["planners"].as_array().unwrap() {
        let name = planner["planner"].as_str().unwrap();
        let images = planner["images"].as_u64().unwrap() as usize;
        let folder = out.join(name);
        let csv = read(&folder.join("poses.csv"));
        let mut lines = csv.lines();
        assert_eq!(lines.next(), Some("step,x,y,z,budget_left,pair"), "{name}");
        let rows: Vec<Vec<f64>> = lines
            .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
            .collect();
        assert_eq!(rows.len(), images, "{name}");
        assert!(rows.iter().all(|r| r.len() == 6 && r[4] >= 0.0), "{name}");
        let poses: ndarray::Array2<f64> = ndarray_npy::read_npy(folder.join("poses.npy")).unwrap();
        assert_eq!(poses.dim(), (images, 3), "{name}");
        let hits: ndarray::Array2<u32> = ndarray_npy::read_npy(folder.join("hits.npy")).unwrap();
        assert_eq!(hits.dim(), (400, 400), "{name}");
        assert!(hits.iter().any(|&h| h > 0), "{name}: no cell observed");
        for png in ["semantic.png", "uncertainty.png", "hits.png", "path.png"] {
            image::open(folder.join(png)).unwrap_or_else(|e| panic!("{name}/{png}: {e}"));
        }
    }
    let again = [&bench[..], &["--out", dir]].concat();
    fails_with(&again, "not empty");
    run_ok(&[&again[..], &["--force"]].concat());
    let users = tmp.path().join("mine");
    std::fs::create_dir_all(&users).unwrap();
    std::fs::write(users.join("notes.txt"), "keep").unwrap();
    let users_dir = users.to_str().unwrap();
    fails_with(
        &[&bench[..], &["--out", users_dir, "--force"]].concat(),
        "refusing to delete",
    );
    assert_eq!(read(&users.join("notes.txt")), "keep");
}

/// Sends SIGTERM to `child` once the run in `run` has journaled `steps` steps, and
/// returns its stderr after checking it exited with the stop status 75.
fn sigterm_after_steps(child: std::process::Child, run: &Path, steps: usize) -> String {
    let deadline = Instant::now() + Duration::from_secs(120);
    while journaled_steps(run) < steps {
        assert!(Instant::now() < deadline, "no progress within 120 s");
        std::thread::sleep(Duration::from_millis(2));
    }
    let term = Command::new("kill")
        .args(["-TERM", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(term.success());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert_eq!(out.status.code(), Some(75), "{err}");
    err
}

#[test]
fn sigterm_stops_a_run_at_a_journaled_step_and_the_resume_ends_identically() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tiny_config(tmp.path(), |t| t.replace("budget: 40.0", "budget: 120.0"));
    let (whole, stopped) = (tmp.path().join("whole"), tmp.path().join("stopped"));
    let run = |out: &Path| {
        [
            "run",
            "-q",
            "--config",
            s(&cfg),
            "--out",
            s(out),
            "--threads",
            "1",
        ]
        .map(str::to_owned)
    };
    run_ok(&run(&whole).each_ref().map(String::as_str));

    let child = spawn_ipp(&run(&stopped).each_ref().map(String::as_str));
    let err = sigterm_after_steps(child, &stopped, 3);
    assert!(err.contains("stopped") && err.contains("resume"), "{err}");
    assert!(!stopped.join("missions/mission_01/poses.csv").exists());

    // A journal of another configuration is refused; one that an earlier version
    // wrote (the same configuration before `sensor.frequency` existed) resumes.
    let journal = stopped.join("state.json");
    // As a journal of a version before the seal, which a resume does not check.
    let journal_config = |yaml: &str| {
        let mut state: serde_json::Value = serde_json::from_str(&read(&journal)).unwrap();
        state["config_yaml"] = yaml.into();
        state.as_object_mut().unwrap().remove("seal");
        std::fs::write(&journal, state.to_string()).unwrap();
    };
    let current = read(&stopped.join("config.yaml"));
    journal_config(&current.replace("budget: 120.0", "budget: 100.0"));
    fails_with(
        &["run", "-q", "--resume", s(&stopped)],
        "started with active_learning.budget = 100.0, where this resume has 120.0",
    );
    // An option that changes the configuration is named with both values.
    journal_config(&current);
    fails_with(
        &["run", "-q", "--resume", s(&stopped), "--threads", "2"],
        "network.num_threads = 1, where this resume has 2",
    );
    let older: Vec<&str> = current
        .lines()
        .filter(|l| !l.trim_start().starts_with("frequency:"))
        .collect();
    assert!(older.len() < current.lines().count());
    let older = older.join("\n") + "\n";
    journal_config(&older);
    std::fs::write(stopped.join("config.yaml"), &older).unwrap();
    run_ok(&["run", "-q", "--resume", s(&stopped), "--threads", "1"]);
    assert_same_run(&whole, &stopped);
    assert_eq!(read(&stopped.join("config.yaml")), current);
}

/// `ipp sweep run` of the tiny config for 2 planners x 2 seeds, one mission.
fn sweep_args<'a>(cfg: &'a Path, out: &'a Path, backend: &[&'a str]) -> Vec<&'a str> {
    let mut args = vec![
        "sweep",
        "run",
        "-q",
        "--config",
        s(cfg),
        "--out",
        s(out),
        "--planners",
        "lawnmower,fixed-horizon",
        "--seeds",
        "0,1",
        "--missions",
        "1",
        "--threads",
        "1",
    ];
    args.extend_from_slice(backend);
    args
}

/// The sweep's comparison and every run's metrics.
fn sweep_results(out: &Path) -> Vec<String> {
    let mut results = vec![
        read(&out.join("compare.csv")),
        read(&out.join("compare.md")),
    ];
    for run in [
        "lawnmower/seed_0",
        "lawnmower/seed_1",
        "fixed-horizon/seed_0",
        "fixed-horizon/seed_1",
    ] {
        results.push(metrics_without_timing(&out.join(run)));
    }
    results
}

#[test]
fn a_local_sweep_of_separate_jobs_equals_compare_and_collect_names_what_is_missing() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tiny_config(tmp.path(), |t| t);
    let (cmp, sweep) = (tmp.path().join("cmp"), tmp.path().join("sweep"));
    run_ok(&[
        "compare",
        "-q",
        "--config",
        s(&cfg),
        "--out",
        s(&cmp),
        "--planners",
        "lawnmower,fixed-horizon",
        "--seeds",
        "0,1",
        "--missions",
        "1",
        "--threads",
        "1",
    ]);
    run_ok(&sweep_args(
        &cfg,
        &sweep,
        &["--backend", "local", "--jobs", "2"],
    ));
    assert_eq!(sweep_results(&sweep), sweep_results(&cmp));
    assert!(sweep.join("logs/run/fixed-horizon/seed_1.log").is_file());
    // A comparison folder collects too, even one without the job list `ipp compare` writes.
    std::fs::remove_file(cmp.join("sweep.json")).unwrap();
    // (Without it, planners come in alphabetical order.)
    let rows = |csv: String| {
        let mut rows: Vec<String> = csv.lines().map(str::to_owned).collect();
        rows.sort();
        rows
    };
    let compared = rows(read(&cmp.join("compare.csv")));
    run_ok(&["sweep", "collect", s(&cmp)]);
    assert_eq!(rows(read(&cmp.join("compare.csv"))), compared);
    assert!(!sweep.join("missing.txt").exists());

    let status = ipp(&["sweep", "status", s(&sweep)]);
    let text = String::from_utf8_lossy(&status.stdout);
    assert!(
        text.contains("run/lawnmower/seed_1\tdone") && text.contains("4 jobs: 4 done"),
        "{text}"
    );
    // A finished job exits at once, without touching its run.
    let started = Instant::now();
    let job = ipp(&["sweep", "job", s(&sweep), "run/lawnmower/seed_0"]);
    assert!(
        job.status.success() && String::from_utf8_lossy(&job.stdout).contains("finished already")
    );
    assert!(started.elapsed() < Duration::from_secs(5));

    // Collect compares what finished and names what did not.
    std::fs::remove_dir_all(sweep.join("fixed-horizon/seed_1")).unwrap();
    let out = ipp(&["sweep", "collect", s(&sweep)]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("not finished: run/fixed-horizon/seed_1 (pending)"),
        "{err}"
    );
    assert_eq!(
        read(&sweep.join("missing.txt")),
        "run/fixed-horizon/seed_1\tpending\n"
    );
    assert!(read(&sweep.join("compare.csv")).contains("fixed-horizon"));
    // The AUC over a range of labels asked for.
    let auc = ipp(&["sweep", "collect", s(&sweep), "--auc-labels", "3"]);
    assert!(
        auc.status.success(),
        "{}",
        String::from_utf8_lossy(&auc.stderr)
    );
    assert!(read(&sweep.join("compare.md")).contains("L = 3 labelled images, as asked for"));
    // On labelled pixels, which every run of this version records.
    run_ok(&["sweep", "collect", s(&sweep), "--axis", "pixels"]);
    let csv = read(&sweep.join("compare.csv"));
    assert!(
        csv.starts_with("planner,seed,final_labelled_pixels,final_miou,auc,auc_from,"),
        "{csv}"
    );
    let md = read(&sweep.join("compare.md"));
    assert!(
        md.contains("| final labelled pixels |") && md.contains("| pixels to reach target |"),
        "{md}"
    );
    fails_with(
        &["sweep", "collect", s(&sweep), "--axis", "bytes"],
        "expected images or pixels",
    );
    fails_with(
        &["sweep", "collect", s(&sweep), "--auc-labels", "0"],
        "must be a positive number of labelled images",
    );
    // The same sweep's configuration as an earlier version wrote it (before
    // `sensor.frequency` existed) is accepted and takes the current text.
    let base = sweep.join("config.yaml");
    let current = read(&base);
    let older: Vec<&str> = current
        .lines()
        .filter(|l| !l.trim_start().starts_with("frequency:"))
        .collect();
    std::fs::write(&base, older.join("\n") + "\n").unwrap();
    run_ok(&sweep_args(&cfg, &sweep, &[]));
    assert_eq!(read(&base), current);
    // A second sweep with another configuration into the same folder is refused.
    let other = tiny_config(tmp.path(), |t| t.replace("budget: 40.0", "budget: 50.0"));
    fails_with(
        &sweep_args(&other, &sweep, &[]),
        "holds another configuration",
    );
}

/// SIGTERM to a local sweep reaches its running jobs: they stop at a journaled step
/// (exit status 75, not a failure), no further job starts, the sweep exits with 75,
/// and the same command finishes every job.
#[test]
fn sigterm_stops_a_local_sweep_with_its_jobs_and_the_same_command_continues() {
    let tmp = tempfile::tempdir().unwrap();
    // Missions long enough that a job signalled after its second step still has steps left
    // to stop at (with 120 s a job could finish its run before the signal reached it).
    let cfg = tiny_config(tmp.path(), |t| t.replace("budget: 40.0", "budget: 400.0"));
    let sweep = tmp.path().join("sweep");
    let args = sweep_args(&cfg, &sweep, &["--jobs", "2"]);
    let err = sigterm_after_steps(spawn_ipp(&args), &sweep.join("lawnmower/seed_0"), 2);
    assert!(err.contains("jobs not finished"), "{err}");
    assert_eq!(
        read(&sweep.join("jobs/run/lawnmower/seed_0.exit")).trim(),
        "75"
    );
    let status = String::from_utf8_lossy(&ipp(&["sweep", "status", s(&sweep)]).stdout).into_owned();
    assert!(
        !status.contains("failed") && !status.contains("4 done"),
        "{status}"
    );

    run_ok(&args);
    let status = String::from_utf8_lossy(&ipp(&["sweep", "status", s(&sweep)]).stdout).into_owned();
    assert!(status.contains("4 jobs: 4 done"), "{status}");
}

#[test]
fn slurm_dry_run_prints_the_scripts_and_bad_options_fail_before_anything_is_written() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tiny_config(tmp.path(), |t| t);
    let out = tmp.path().join("sweep");
    let slurm = [
        "--backend",
        "slurm",
        "--dry-run",
        "--partition",
        "batch",
        "--time",
        "2:00:00",
        "--cpus-per-task",
        "2",
        "--mem",
        "4G",
        "--account",
        "lab",
        "--signal-before",
        "60",
        "--sbatch-option=--qos=long",
    ];
    let dry = ipp(&sweep_args(&cfg, &out, &slurm));
    let text = String::from_utf8_lossy(&dry.stdout);
    assert!(
        dry.status.success(),
        "{}",
        String::from_utf8_lossy(&dry.stderr)
    );
    for line in [
        "#SBATCH --job-name=ipp-prepare\n",
        "#SBATCH --partition=batch\n#SBATCH --account=lab\n#SBATCH --time=2:00:00\n#SBATCH --cpus-per-task=2\n#SBATCH --mem=4G\n#SBATCH --qos=long\n",
        "#SBATCH --array=0-3\n#SBATCH --requeue\n#SBATCH --signal=B:TERM@60\n",
        " sweep job '",
        "--dependency=afterok:<prepare>",
        "--dependency=afterany:<runs>",
    ] {
        assert!(text.contains(line), "{line:?} not in:\n{text}");
    }
    assert!(!out.exists(), "a dry run writes nothing");

    let bad = |extra: &[&str], needle: &str| {
        let mut args = sweep_args(&cfg, &out, &["--backend", "slurm"]);
        args.extend_from_slice(extra);
        fails_with(&args, needle);
        assert!(!out.exists(), "{extra:?}: nothing written");
    };
    bad(&["--cpus-per-task", "0"], "--cpus-per-task");
    bad(&["--time", "2h"], "not a Slurm time limit");
    bad(&["--partition", "gpu queue"], "--partition");
    bad(
        &["--time", "1", "--signal-before", "120"],
        "not shorter than the time limit",
    );
    fails_with(
        &sweep_args(&cfg, &out, &["--dry-run"]),
        "needs --backend slurm",
    );
    assert!(!out.exists());
    let cpu = tiny_config(tmp.path(), |t| {
        t.replace("  width_multiplier", "  device: cpu\n  width_multiplier")
    });
    let mut args = sweep_args(&cpu, &out, &["--backend", "slurm", "--gres", "gpu:1"]);
    args.push("--dry-run");
    fails_with(&args, "asks for a GPU, but network.device is cpu");
}

/// Whether a Slurm controller answers (`scripts/slurm-local.sh start` sets one up).
/// Under `CI` a missing Slurm is a failure: `.ci/run` starts one.
fn slurm_available() -> bool {
    let answers = Command::new("sinfo")
        .arg("--noheader")
        .output()
        .is_ok_and(|o| o.status.success());
    if !answers {
        let reason = "no Slurm answers (`sinfo` fails; start one with scripts/slurm-local.sh start and export SLURM_CONF)";
        assert!(std::env::var_os("CI").is_none(), "CI is set but {reason}");
        eprintln!("skipping the Slurm test (set CI to make this fail): {reason}");
    }
    answers
}

/// The job ids `ipp sweep run --backend slurm` recorded for `out`.
fn submitted(out: &Path) -> serde_json::Value {
    serde_json::from_str(&read(&out.join("slurm/submitted.json"))).unwrap()
}

/// Waits until Slurm no longer lists the sweep's collect job and its outputs exist.
fn wait_for_slurm_sweep(out: &Path) {
    let collect = submitted(out)["collect"].as_str().unwrap().to_owned();
    let deadline = Instant::now() + Duration::from_secs(300);
    loop {
        let queue = ipp_queue(&collect);
        if queue.trim().is_empty() && out.join("compare.csv").is_file() {
            return;
        }
        assert!(
            Instant::now() < deadline,
            "the Slurm sweep did not end within 300 s: {queue}; logs in {}",
            out.join("logs").display()
        );
        std::thread::sleep(Duration::from_millis(500));
    }
}

/// `squeue`'s line for `job` (empty once Slurm has forgotten it or it ended).
fn ipp_queue(job: &str) -> String {
    let out = Command::new("squeue")
        .args(["--noheader", "--jobs", job])
        .output()
        .unwrap();
    String::from_utf8_lossy(&out.stdout).into_owned()
}

#[test]
fn a_sweep_on_slurm_equals_the_same_sweep_run_locally() {
    if !slurm_available() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tiny_config(tmp.path(), |t| t);
    let (slurm, local) = (tmp.path().join("slurm"), tmp.path().join("local"));
    run_ok(&sweep_args(
        &cfg,
        &slurm,
        &[
            "--backend",
            "slurm",
            "--time",
            "10",
            "--signal-before",
            "30",
        ],
    ));
    // The local sweep prepares the same cache while the Slurm jobs do.
    run_ok(&sweep_args(
        &cfg,
        &local,
        &["--backend", "local", "--jobs", "2"],
    ));
    wait_for_slurm_sweep(&slurm);
    assert_eq!(sweep_results(&slurm), sweep_results(&local));
    assert!(!slurm.join("missing.txt").exists());
    for script in ["prepare", "runs", "collect"] {
        assert!(slurm.join(format!("slurm/{script}.sbatch")).is_file());
    }
}

#[test]
fn a_slurm_task_stopped_and_requeued_ends_with_the_uninterrupted_metrics() {
    if !slurm_available() {
        return;
    }
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tiny_config(tmp.path(), |t| t.replace("budget: 40.0", "budget: 120.0"));
    let args = |out: &Path, backend: &[&str]| {
        let mut args = sweep_args(&cfg, out, backend);
        args.iter_mut().for_each(|a| {
            if *a == "lawnmower,fixed-horizon" {
                *a = "fixed-horizon";
            } else if *a == "0,1" {
                *a = "0";
            }
        });
        args.iter().map(|a| (*a).to_owned()).collect::<Vec<_>>()
    };
    let (slurm, local) = (tmp.path().join("slurm"), tmp.path().join("local"));
    let slurm_args = args(
        &slurm,
        &[
            "--backend",
            "slurm",
            "--time",
            "10",
            "--signal-before",
            "30",
        ],
    );
    run_ok(&slurm_args.iter().map(String::as_str).collect::<Vec<_>>());
    let run = slurm.join("fixed-horizon/seed_0");
    let deadline = Instant::now() + Duration::from_secs(180);
    while journaled_steps(&run) < 3 {
        assert!(
            Instant::now() < deadline,
            "the array task made no progress within 180 s"
        );
        std::thread::sleep(Duration::from_millis(5));
    }
    // What Slurm does before a time limit: TERM to the batch shell, which passes it
    // on; the run stops at a journaled step and the script requeues the task.
    let task = format!("{}_0", submitted(&slurm)["runs"].as_str().unwrap());
    let term = Command::new("scancel")
        .args(["--batch", "--signal=TERM", &task])
        .status()
        .unwrap();
    assert!(term.success());
    // Slurm holds a requeued job for two minutes before it may start again; the test
    // lets it start at once.
    let deadline = Instant::now() + Duration::from_secs(60);
    loop {
        let show = Command::new("scontrol")
            .args(["show", "job", &task])
            .output()
            .unwrap();
        if String::from_utf8_lossy(&show.stdout).contains("Reason=BeginTime") {
            let start = ["update", &format!("JobId={task}"), "StartTime=now"];
            assert!(
                Command::new("scontrol")
                    .args(start)
                    .status()
                    .unwrap()
                    .success()
            );
            break;
        }
        assert!(
            Instant::now() < deadline,
            "the task was not requeued within 60 s"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    wait_for_slurm_sweep(&slurm);
    let job = Command::new("scontrol")
        .args(["show", "job", &task])
        .output()
        .unwrap();
    let job = String::from_utf8_lossy(&job.stdout);
    assert!(
        job.contains("Restarts=1"),
        "the task was not requeued once: {job}"
    );

    let local_args = args(&local, &["--backend", "local"]);
    run_ok(&local_args.iter().map(String::as_str).collect::<Vec<_>>());
    let local_run = local.join("fixed-horizon/seed_0");
    assert_same_run(&run, &local_run);
}

#[test]
fn two_processes_preparing_one_cache_build_each_entry_once() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tiny_config(tmp.path(), |t| {
        t.replace("num_missions: 2", "num_missions: 1")
    });
    let outs = [tmp.path().join("a"), tmp.path().join("b")];
    let children: Vec<_> = outs
        .iter()
        .map(|out| {
            spawn_ipp(&[
                "run",
                "-q",
                "--config",
                s(&cfg),
                "--out",
                s(out),
                "--threads",
                "1",
            ])
        })
        .collect();
    for child in children {
        let out = child.wait_with_output().unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
    assert_eq!(
        metrics_without_timing(&outs[0]),
        metrics_without_timing(&outs[1])
    );
    // One entry of each kind (three worlds, two datasets, one network), each with its
    // lock, and no temporary folder left behind.
    let mut names: Vec<String> = std::fs::read_dir(tmp.path().join("cache"))
        .unwrap()
        .map(|e| e.unwrap().file_name().into_string().unwrap())
        .collect();
    names.sort();
    let kinds: Vec<&str> = names
        .iter()
        .filter(|n| !n.starts_with('.'))
        .map(|n| n.split('-').next().unwrap())
        .collect();
    assert_eq!(
        kinds,
        [
            "dataset",
            "dataset",
            "pretrained",
            "world",
            "world",
            "world"
        ],
        "{names:?}"
    );
    assert_eq!(
        names.iter().filter(|n| n.ends_with(".lock")).count(),
        6,
        "{names:?}"
    );
}

#[test]
fn study_cells_as_sweep_jobs_give_the_tables_of_the_studies() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tiny_config(tmp.path(), |t| t);
    let (sweep, alone) = (tmp.path().join("sweep"), tmp.path().join("alone"));
    let study = |name: &str, options: &[&str]| {
        let out = alone.join(name);
        let mut args = vec![
            "experiment",
            name,
            "-q",
            "--config",
            s(&cfg),
            "--out",
            s(&out),
        ];
        args.extend_from_slice(options);
        args.extend(["--images", "8,4,6", "--threads", "1"]);
        run_ok(&args);
    };
    study(
        "ablation",
        &[
            "--variants",
            "standard,all",
            "--probs",
            "0.5",
            "--samples",
            "2",
        ],
    );
    study("mc-samples", &["--seeds", "0", "--samples", "1,2"]);
    run_ok(&[
        "sweep",
        "run",
        "-q",
        "--config",
        s(&cfg),
        "--out",
        s(&sweep),
        "--planners",
        "lawnmower",
        "--seeds",
        "0",
        "--missions",
        "1",
        "--threads",
        "1",
        "--jobs",
        "2",
        "--studies",
        "ablation,mc-samples",
        "--images",
        "8,4,6",
        "--variants",
        "standard,all",
        "--probs",
        "0.5",
        "--ablation-samples",
        "2",
        "--mc-seeds",
        "0",
        "--mc-samples",
        "1,2",
    ]);
    let status = ipp(&["sweep", "status", s(&sweep)]);
    let text = String::from_utf8_lossy(&status.stdout);
    for line in [
        "ablation/all/p_0.5\tdone",
        "mc-samples/seed_0\tdone",
        "4 jobs: 4 done",
    ] {
        assert!(text.contains(line), "{line:?} not in {text}");
    }
    assert_eq!(
        read(&sweep.join("ablation/ablation.csv")),
        read(&alone.join("ablation/ablation.csv"))
    );
    // Every column but the time per image.
    let without_time = |csv: String| -> Vec<String> {
        let time = csv
            .lines()
            .next()
            .and_then(|h| h.split(',').position(|c| c == "ms_per_image"))
            .expect("an ms_per_image column");
        csv.lines()
            .map(|l| {
                l.split(',')
                    .enumerate()
                    .filter(|&(i, _)| i != time)
                    .map(|(_, c)| c)
                    .collect::<Vec<_>>()
                    .join(",")
            })
            .collect()
    };
    assert_eq!(
        without_time(read(&sweep.join("mc-samples/mc_samples.csv"))),
        without_time(read(&alone.join("mc-samples/mc_samples.csv")))
    );
    assert!(sweep.join("compare.csv").is_file());

    // A cell whose exit file says done but whose rows for this configuration are not kept
    // (as after an upgrade that changed the rows' key) is pending, and its job trains it.
    let kept: Vec<PathBuf> = std::fs::read_dir(sweep.join("mc-samples/partial"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    assert_eq!(kept.len(), 1, "{kept:?}");
    std::fs::remove_file(&kept[0]).unwrap();
    let status = ipp(&["sweep", "status", s(&sweep)]);
    let text = String::from_utf8_lossy(&status.stdout);
    assert!(text.contains("mc-samples/seed_0\tpending"), "{text}");
    run_ok(&["sweep", "job", "-q", s(&sweep), "mc-samples/seed_0"]);
    assert!(kept[0].is_file());
}

/// A T-RO `config/config.yaml` in short: the keys of the Potsdam file that exercise
/// each kind of outcome (mapped, ignored, not implemented yet).
const TRO_CONFIG: &str = r#"mapper: {map_name: potsdam, map_boundary: [6000, 6000], ground_resolution: [0.15, 0.15], class_number: 7, map_continuous_sensor_stream: false}
simulator:
  name: potsdam
  task: classification
  potsdam:
    path_to_orthomosaic: data/RGB
    path_to_anno: data/Labels
    ortho_tile_list: [["2_10", "2_11", "2_12"], ["3_10", "3_11", "3_12"], ["4_10", "4_11", "4_12"]]
    resize_flag: true
    resize_factor: 3
    gsd: 0.15
    world_range: [6000, 6000]
    sensor: {resolution: [400, 400], angle: [45, 45], frequency: 0.2}
  rit18: {gsd: 0.047, world_range: [3257, 7091], sensor: {resolution: [480, 360], angle: [47.2, 35.4], frequency: 0.2}}
network: {path_to_checkpoint: erfnet_cityscapes.ckpt}
notifications: {telegram: {is_used: false, verbose: false}}
planner:
  objective_fn: uncertainty
  uav_specifications: {max_v: 2.0, max_a: 2.0}
  informed_map_prior: true
  num_missions: 10
  budget: 1800.0
  altitude: 30.0
  starting_position: top_left
  type: coverage
  coverage: {step_sizes: [30, 50, 70]}
  frontier: {step_size: 100}
"#;

#[test]
fn config_import_writes_a_valid_config_and_lists_every_key_it_cannot_map() {
    let tmp = tempfile::tempdir().unwrap();
    let reference = tmp.path().join("config.yaml");
    std::fs::write(&reference, TRO_CONFIG).unwrap();
    let out = tmp.path().join("ours.yaml");
    let result = Command::new(env!("CARGO_BIN_EXE_ipp"))
        .args(["config", "import", s(&reference), "--out", s(&out)])
        .current_dir(tmp.path())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&result.stderr);
    assert!(result.status.success(), "{stderr}");
    assert!(String::from_utf8_lossy(&result.stdout).contains(&format!("wrote {}", out.display())));
    for line in [
        "T-RO (dmar-bonn/ipp-al-framework) layout",
        "ignored: notifications (",
        "ignored: simulator.rit18 (group of an unselected simulator)",
        "ignored: planner.frontier (group of an unselected planner type)",
        "ipp checkpoint import",
    ] {
        assert!(stderr.contains(line), "'{line}' not in:\n{stderr}");
    }
    assert!(!stderr.contains("informed_map_prior") && !stderr.contains("frequency"));
    let cfg = ipp_al_erfnet::ExperimentConfig::from_file(&out).unwrap();
    assert!(cfg.planner.informed_map_prior && !cfg.mapper.map_continuous_sensor_stream);
    assert_eq!(cfg.planner.kind, ipp_plan::PlannerKind::Lawnmower);
    assert_eq!(cfg.planner.step_sizes, [30.0, 50.0, 70.0]);
    assert_eq!(cfg.simulator.potsdam.resize, [2000, 2000]);
    assert_eq!(
        cfg.simulator.potsdam.path_to_anno,
        tmp.path().canonicalize().unwrap().join("data/Labels"),
        "relative to the working directory, written absolute"
    );
    assert_eq!(
        cfg.network.path_to_checkpoint.unwrap().file_name().unwrap(),
        "erfnet_cityscapes.safetensors"
    );

    // Without --out the YAML goes to standard output.
    let printed = ipp(&["config", "import", s(&reference)]);
    assert!(printed.status.success());
    assert!(String::from_utf8_lossy(&printed.stdout).contains("type: lawnmower"));

    let bad = tmp.path().join("bad.yaml");
    std::fs::write(
        &bad,
        TRO_CONFIG.replace("planner:\n", "planner:\n  foo: 1\n") + "extra: {x: 1}\n",
    )
    .unwrap();
    let bad_out = tmp.path().join("bad-ours.yaml");
    let err = fails_with(
        &["config", "import", s(&bad), "--out", s(&bad_out)],
        "2 key(s) cannot be mapped",
    );
    assert!(
        err.contains("planner.foo") && err.contains("extra.x"),
        "{err}"
    );
    assert!(!bad_out.exists(), "nothing written");
    fails_with(
        &["config", "import", s(&reference), "--out", s(&reference)],
        "is the input file",
    );
}

#[test]
fn checkpoint_import_of_a_missing_file_fails_with_one_line() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("net.safetensors");
    fails_with(
        &[
            "checkpoint",
            "import",
            "/nonexistent/net.ckpt",
            "--out",
            s(&out),
        ],
        "converting /nonexistent/net.ckpt: no such file",
    );
    fails_with(
        &[
            "checkpoint",
            "import",
            "/nonexistent/net.ckpt",
            "--out",
            s(&out),
            "--dropout-prob",
            "1.5",
        ],
        "dropout_prob",
    );
    assert!(!out.exists());
}

#[test]
fn an_ensemble_runs_the_loop_and_evaluates_from_its_member_files() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tiny_config(tmp.path(), |t| {
        t.replace(
            "  mc_batch_size: 2\n",
            "  mc_batch_size: 2\n  ensemble_model: true\n  num_models: 2\n",
        )
    });
    let cfg = cfg.to_str().unwrap();
    let p = |name: &str| tmp.path().join(name).to_str().unwrap().to_owned();
    run_ok(&[
        "run",
        "-q",
        "--config",
        cfg,
        "--out",
        &p("run"),
        "--threads",
        "1",
    ]);
    for f in [
        "models/mission_01.safetensors",
        "models/mission_01.member1.safetensors",
    ] {
        assert!(tmp.path().join("run").join(f).is_file(), "missing {f}");
    }
    assert!(read(&tmp.path().join("run/summary.md")).contains("ensemble of 2 networks"));
    let metrics: serde_json::Value =
        serde_json::from_str(&read(&tmp.path().join("run/metrics.json"))).unwrap();
    assert_eq!(
        metrics.as_array().map(Vec::len),
        Some(3),
        "pretrained + 2 missions"
    );

    let data = p("data");
    run_ok(&[
        "dataset",
        "generate",
        "--config",
        cfg,
        "--out",
        &data,
        "--which",
        "pretraining",
    ]);
    let model = p("run/models/mission_01.safetensors");
    let eval = [
        "eval",
        "--config",
        cfg,
        "--checkpoint",
        &model,
        "--dataset",
        &data,
        "--split",
        "validation_set",
    ];
    let out = ipp(&eval);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(String::from_utf8_lossy(&out.stdout).contains("2 ensemble members"));
    // A member file missing is a clear error, not a single-network fallback.
    std::fs::remove_file(tmp.path().join("run/models/mission_01.member1.safetensors")).unwrap();
    fails_with(&eval, "mission_01.member1.safetensors");
}

/// With a person as the annotator `ipp run` hands each mission's images over and exits
/// with its own status; labels put where the hand-over says let `--resume` go on to the
/// next mission, and a wrong label is refused naming its file.
#[test]
fn a_person_labels_the_missions_between_resumes() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tiny_config(tmp.path(), |t| {
        t + "annotations:\n  annotator: person\n  format: png\n"
    });
    let out = tmp.path().join("run");
    let run = |args: &[&str]| {
        let o = ipp(args);
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    let (code, err) = run(&["run", "-q", "--config", s(&cfg), "--out", s(&out)]);
    assert_eq!(code, Some(3), "{err}");
    assert!(
        err.contains("waiting for labels: mission 0:") && err.contains("ipp run --resume"),
        "{err}"
    );
    let label_all = |mission: usize, side: u32| {
        let dir = out.join(format!("missions/mission_{mission:02}"));
        let labels = dir.join("labels");
        std::fs::create_dir_all(&labels).unwrap();
        for entry in std::fs::read_dir(dir.join("to_label/images")).unwrap() {
            let name = entry.unwrap().file_name();
            // Potsdam's building colour everywhere.
            image::RgbImage::from_pixel(side, side, image::Rgb([0, 0, 255]))
                .save(labels.join(&name))
                .unwrap();
        }
    };
    label_all(0, 16);
    let size = fails_with(&["run", "-q", "--resume", s(&out)], "16 x 16 px");
    assert!(
        size.contains("labels") && size.contains("rgb_0000"),
        "{size}"
    );
    label_all(0, 32);
    let (code, err) = run(&["run", "-q", "--resume", s(&out)]);
    assert_eq!(code, Some(3), "{err}");
    assert!(err.contains("mission 1:"), "{err}");
    label_all(1, 32);
    let (code, err) = run(&["run", "-q", "--resume", s(&out)]);
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(read(&out.join("metrics.csv")).lines().count(), 1 + 1 + 2);
}

/// A survey without held-out data: nothing of the evaluation world is rendered, each
/// retraining runs its epochs unscored, the outputs say so, and the commands whose
/// results are test scores refuse the configuration before any work.
#[test]
fn a_run_without_an_evaluation_world_trains_unscored() {
    let tmp = tempfile::tempdir().unwrap();
    // The evaluation world named is one that cannot be loaded: it is never read.
    let cfg = tiny_config(tmp.path(), |t| {
        t.replace(
            "evaluation:\n  simulator:\n    name: synthetic",
            "evaluation:\n  enabled: false\n  simulator:\n    generic: { path_to_orthomosaic: missing.tif }\n    name: generic",
        )
    });
    let out = tmp.path().join("run");
    let o = ipp(&["run", "--config", s(&cfg), "--out", s(&out)]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("no evaluation world"), "{err}");
    let printed = String::from_utf8_lossy(&o.stdout);
    assert!(
        printed.contains("| mission 1 |") && printed.contains("not evaluated"),
        "{printed}"
    );
    assert_eq!(read(&out.join("metrics.csv")).lines().count(), 1);
    assert!(!out.join("learning_curve.png").exists());
    assert!(read(&out.join("summary.md")).contains("No test set"));
    assert!(out.join("models/mission_01.safetensors").is_file());
    let datasets = std::fs::read_dir(tmp.path().join("cache"))
        .unwrap()
        .filter(|e| {
            e.as_ref()
                .unwrap()
                .file_name()
                .to_string_lossy()
                .starts_with("dataset-")
        })
        .count();
    assert_eq!(datasets, 1, "only the pretraining's dataset is rendered");
    for args in [
        vec![
            "compare",
            "--config",
            s(&cfg),
            "--planners",
            "random",
            "--seeds",
            "0",
        ],
        vec![
            "experiment",
            "retrain-noise",
            "--config",
            s(&cfg),
            "--dataset",
            s(&out),
            "--seeds",
            "0",
        ],
    ] {
        let mut args = args;
        let to = tmp.path().join("refused");
        args.extend(["--out", s(&to)]);
        fails_with(&args, "evaluation.enabled = false");
        assert!(!to.exists(), "{args:?} wrote {}", to.display());
    }
}

/// Sparse human labels with the network: each image's mask holds the pixels asked for,
/// and the journal counts the labelled pixels trained on.
#[test]
fn sparse_labels_run_with_the_network() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tiny_config(tmp.path(), |t| {
        t + "annotations:\n  human: {sparse_annotations: true, pixels_per_image: 10}\n"
    });
    let out = tmp.path().join("run");
    run_ok(&["run", "-q", "--config", s(&cfg), "--out", s(&out)]);
    let masks: Vec<_> = std::fs::read_dir(out.join("training_set/anno_mask"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .collect();
    let images = std::fs::read_dir(out.join("training_set/image"))
        .unwrap()
        .count();
    assert_eq!(masks.len(), images);
    for path in &masks {
        let mask: ndarray::Array2<bool> = ndarray_npy::read_npy(path).unwrap();
        assert_eq!(
            (mask.dim(), mask.iter().filter(|&&m| m).count()),
            ((32, 32), 10)
        );
    }
    let rows: Vec<Vec<String>> = read(&out.join("metrics.csv"))
        .lines()
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect();
    assert_eq!(rows[0][2], "labelled_pixels");
    let last: u64 = rows.last().unwrap()[2].parse().unwrap();
    assert!(
        last > 0 && last <= 10 * images as u64,
        "{last} of {images} images"
    );
}

/// Sparse human labels and pseudo labels of the waypoint images with the network: every
/// retraining trains on pseudo labels rebuilt from its mission's map, in mixed batches,
/// and the records count them.
#[test]
fn pseudo_labels_run_with_the_network() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tiny_config(tmp.path(), |t| {
        t.replace(
            "batch_size: 4, max_epoch: 1",
            "batch_size: 4, pseudo_batch_size: 1, pseudo_label_smoothing: 0.1, pseudo_uncertainty_smoothing: true, max_epoch: 1",
        ) + "annotations:\n  human: {sparse_annotations: true, pixels_per_image: 10}\n  pseudo: {use_pseudo_labels: true, image_source: waypoint, min_pixels_per_image: 20, max_pixels_per_image: 40}\n"
    });
    let out = tmp.path().join("run");
    run_ok(&["run", "-q", "--config", s(&cfg), "--out", s(&out)]);
    let rows: Vec<Vec<String>> = read(&out.join("metrics.csv"))
        .lines()
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect();
    let column = |name: &str| rows[0].iter().position(|c| c == name).unwrap();
    let (images, pixels) = (column("pseudo_images"), column("pseudo_pixels"));
    assert_eq!(
        rows[1][images], "0",
        "the pretrained network: {:?}",
        rows[1]
    );
    for (mission, row) in rows[2..].iter().enumerate() {
        let labels =
            std::fs::read_dir(out.join(format!("missions/mission_{mission:02}/pseudo_labels")))
                .unwrap()
                .filter(|e| e.as_ref().unwrap().path().extension() == Some("png".as_ref()))
                .count();
        let n: usize = row[images].parse().unwrap();
        let p: usize = row[pixels].parse().unwrap();
        let labelled: usize = row[1].parse().unwrap();
        // Every waypoint image so far, 20 pseudo pixels each after mission 0 and 40 after
        // mission 1, where the map saw a non-ignore class.
        assert!(n > 0 && n == labels && n <= labelled, "{row:?}");
        assert!(p <= n * [20, 40][mission] && p > 0, "{row:?}");
    }
}

/// A survey as a person runs it, with files the test makes: each mission's plan is
/// written before its flight (exit 4), the "flight" is the mission world rendered at the
/// plan's WGS-84 waypoints into `flight/` (mission 0: PNGs and a `poses.csv`; mission 1:
/// JPEGs with EXIF GPS tags, as a drone writes them), the images wait for labels (exit 3),
/// the labels are the world's, and the run ends after two missions (exit 0) with the
/// simulated run's maps: the same for the lossless flight, nearly for the JPEG one.
#[test]
fn a_survey_plans_replays_flights_and_takes_labels_between_resumes() {
    use ipp_core::{CameraConfig, GeoReference, Palette, Pose, Sensor};
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tiny_config(tmp.path(), |t| {
        t.replace("type: fixed-horizon", "type: lawnmower")
            + "geo: {origin: [50.7, 7.1, 60.0], heading_deg: 15.0}\nflights: {source: replay}\nannotations: {annotator: person}\n"
    });
    let out = tmp.path().join("survey");
    let status = |args: &[&str]| {
        let o = ipp(args);
        (
            o.status.code(),
            String::from_utf8_lossy(&o.stderr).into_owned(),
        )
    };
    // The mission world as the run renders it, to "fly" over.
    let world_dir = tmp.path().join("world");
    run_ok(&[
        "world",
        "generate",
        "--config",
        s(&cfg),
        "--out",
        s(&world_dir),
    ]);
    let rgb = image::open(world_dir.join("rgb.png")).unwrap().to_rgb8();
    let colours = image::open(world_dir.join("labels.png")).unwrap().to_rgb8();
    let (labels, _) = Palette::potsdam().decode(&colours);
    let world = ipp_world::World::new(rgb, labels, 0.625, Palette::potsdam()).unwrap();
    let sensor = CameraConfig {
        resolution: [32, 32],
        angle: [45.0, 45.0],
        ..CameraConfig::default()
    };
    let mut camera = ipp_world::SimulatedCamera::new(std::sync::Arc::new(world), &sensor).unwrap();
    let geo = GeoReference {
        origin: [50.7, 7.1, 60.0],
        heading_deg: 15.0,
    };

    // Each step below is a command and the exit status it must end with.
    let (mut code, mut err) = status(&["run", "-q", "--config", s(&cfg), "--out", s(&out)]);
    let mut first_pair = 0;
    let mut flights = Vec::new();
    for mission in 0..2 {
        assert_eq!(code_of(&code, &err), 4, "mission {mission}: {err}");
        let dir = out.join(format!("missions/mission_{mission:02}"));
        let plan: serde_json::Value = serde_json::from_str(&read(&dir.join("plan.plan"))).unwrap();
        let home = plan["mission"]["plannedHomePosition"][2].as_f64().unwrap();
        std::fs::create_dir_all(dir.join("flight")).unwrap();
        let mut table = String::from("image,lat,lon,alt\n");
        let mut poses = Vec::new();
        let items = plan["mission"]["items"].as_array().unwrap();
        for (i, item) in items
            .iter()
            .filter(|item| item["command"] == 16)
            .enumerate()
        {
            let p = |k: usize| item["params"][k].as_f64().unwrap();
            let (lat, lon, alt) = (p(4), p(5), home + p(6));
            let pose: Pose = geo.to_world(lat, lon, alt);
            let image = camera.capture(&pose).unwrap().image;
            if mission == 0 {
                let name = format!("IMG_{i:03}.png");
                image.save(dir.join("flight").join(&name)).unwrap();
                table += &format!("{name},{lat},{lon},{alt}\n");
            } else {
                let name = dir.join(format!("flight/DJI_{i:04}.JPG"));
                ipp_world::write_geotagged_jpeg(&name, &image, [lat, lon, alt]).unwrap();
            }
            poses.push(pose);
        }
        if mission == 0 {
            std::fs::write(dir.join("flight/poses.csv"), table).unwrap();
        }
        let (flown, flown_err) = status(&["run", "-q", "--resume", s(&out)]);
        assert_eq!(
            code_of(&flown, &flown_err),
            3,
            "mission {mission}: {flown_err}"
        );
        std::fs::create_dir_all(dir.join("labels")).unwrap();
        for (i, pose) in poses.iter().enumerate() {
            let classes = camera.label(pose).unwrap().unwrap();
            Palette::potsdam()
                .encode(&classes)
                .unwrap()
                .save(dir.join(format!("labels/rgb_{:05}.png", first_pair + i)))
                .unwrap();
        }
        first_pair += poses.len();
        flights.push(poses);
        // The labels are taken: the next mission's plan (4), or after the last the end (0).
        (code, err) = status(&["run", "-q", "--resume", s(&out)]);
    }
    assert_eq!(code, Some(0), "{err}");
    assert_eq!(read(&out.join("metrics.csv")).lines().count(), 1 + 1 + 2);
    assert!(out.join("missions/mission_01/flight.plan").is_file());
    // Mission 1's poses came from the JPEGs' GPS tags: where the images were taken, to
    // the centimetres the tags hold.
    let journal: serde_json::Value = serde_json::from_str(&read(&out.join("state.json"))).unwrap();
    let steps = journal["missions"][1]["steps"].as_array().unwrap();
    assert_eq!(steps.len(), flights[1].len());
    for (step, taken) in steps.iter().zip(&flights[1]) {
        let at = |k: &str| step["pose"][k].as_f64().unwrap();
        let journaled = Pose::new(at("x"), at("y"), at("z"));
        assert!(
            journaled.distance(taken) < 0.05,
            "{journaled} against {taken}"
        );
    }

    // The same missions simulated, the oracle labelling.
    let simulated_cfg = tiny_config(tmp.path(), |t| {
        t.replace("type: fixed-horizon", "type: lawnmower")
    });
    let simulated = tmp.path().join("simulated");
    run_ok(&[
        "run",
        "-q",
        "--config",
        s(&simulated_cfg),
        "--out",
        s(&simulated),
    ]);
    for (mission, least) in [(0, 1.0), (1, 0.9)] {
        let map = |run: &Path| {
            image::open(run.join(format!("missions/mission_{mission:02}/semantic.png")))
                .unwrap()
                .to_rgb8()
        };
        let (a, b) = (map(&out), map(&simulated));
        let same = a.pixels().zip(b.pixels()).filter(|(x, y)| x == y).count();
        let share = same as f64 / f64::from(a.width() * a.height());
        eprintln!("mission {mission}: {share:.4} of the map agrees");
        assert!(
            share >= least,
            "mission {mission}: {share} of the map agrees"
        );
    }
}

/// An exit status that must be there, with the command's stderr for the message.
fn code_of(code: &Option<i32>, err: &str) -> i32 {
    code.unwrap_or_else(|| panic!("killed by a signal: {err}"))
}
