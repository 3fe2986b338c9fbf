//! End-to-end tests of the `ipp` binary at tiny scale (seconds): a whole
//! experiment, its reproducibility, a real `kill -9` followed by `--resume`, and
//! the one-line errors for bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
use std::time::{Duration, Instant};

const TINY: &str = include_str!("tiny.yaml");

/// The tiny config with its cache inside `dir` (tests must not share caches).
fn tiny_config(dir: &Path, edit: impl Fn(String) -> String) -> PathBuf {
    let cache = dir.join("cache");
    let text = TINY.replace(
        "cache_dir: cache",
        &format!("cache_dir: {}", cache.display()),
    );
    let path = dir.join("tiny.yaml");
    std::fs::write(&path, edit(text)).unwrap();
    path
}

fn ipp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ipp"))
        .args(args)
        .output()
        .expect("ipp runs")
}

fn run_ok(args: &[&str]) {
    let out = ipp(args);
    assert!(
        out.status.success(),
        "ipp {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn metrics_without_timing(run: &Path) -> String {
    read(&run.join("metrics.json"))
}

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
}

#[test]
fn kill_9_then_resume_loses_and_duplicates_nothing() {
    let tmp = tempfile::tempdir().unwrap();
    // Longer missions than the default tiny run so the kill lands mid-flight.
    let cfg = tiny_config(tmp.path(), |t| {
        t.replace("num_missions: 2", "num_missions: 3")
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
    let state = killed.join("state.json");
    let deadline = Instant::now() + Duration::from_secs(120);
    loop {
        assert!(
            child.try_wait().unwrap().is_none(),
            "the run ended before it could be killed"
        );
        assert!(Instant::now() < deadline, "no progress within 120 s");
        let steps = std::fs::read_to_string(&state)
            .ok()
            .and_then(|s| serde_json::from_str::<serde_json::Value>(&s).ok())
            .map_or(0, |v| {
                v["missions"].as_array().map_or(0, |m| {
                    m.iter()
                        .map(|m| m["steps"].as_array().map_or(0, Vec::len))
                        .sum()
                })
            });
        if steps >= 4 {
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
    }
}

#[test]
fn bad_input_fails_with_one_clear_line() {
    let tmp = tempfile::tempdir().unwrap();
    let check = |args: &[&str], needle: &str| {
        let out = ipp(args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "ipp {args:?} should fail");
        assert!(
            err.contains(needle),
            "ipp {args:?}: '{needle}' not in: {err}"
        );
        assert!(!err.contains("panicked"), "ipp {args:?} panicked: {err}");
    };
    let unknown = tiny_config(tmp.path(), |t| t.replace("seed: 3\n", "seed: 3\nsede: 4\n"));
    check(&["run", "--config", unknown.to_str().unwrap()], "sede");
    let bad_value = tiny_config(tmp.path(), |t| t.replace("budget: 40.0", "budget: -5.0"));
    check(&["run", "--config", bad_value.to_str().unwrap()], "budget");
    let mismatch = tiny_config(tmp.path(), |t| {
        t.replace("map_boundary: [192, 192]", "map_boundary: [100, 192]")
    });
    check(
        &["run", "--config", mismatch.to_str().unwrap()],
        "map_boundary",
    );
    check(
        &["run", "--config", "/nonexistent/x.yaml"],
        "/nonexistent/x.yaml",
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
    assert!(csv.starts_with("seed,labelled_images,best_epoch,miou,accuracy,ece,loss,iou_0,"));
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
    assert_eq!(read(&out.join("ablation.csv")).lines().count(), 1 + 3);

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
    let missing = ipp(&[
        "eval",
        "--checkpoint",
        &p("nope.safetensors"),
        "--dataset",
        &p("data"),
    ]);
    assert!(!missing.status.success());
    assert!(String::from_utf8_lossy(&missing.stderr).contains("nope.safetensors"));
}
