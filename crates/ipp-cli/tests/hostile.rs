//! The binary against a hostile but realistic user: symbolic links around the run
//! lock, outputs in the way, absurd numbers, a hand-edited journal or a swapped file,
//! files that are not checkpoints, the litter of a killed process, a failed Slurm
//! submission, a world with nothing to learn and output that goes to a file. Each
//! test fails on a binary without the guard it checks.
#![cfg(test)]

mod common;

use common::*;
use std::path::Path;
use std::process::Command;
use std::time::{Duration, Instant};

/// Copies the folder `from` to `to`, recursively (symbolic links are not followed).
fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let target = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_dir(&entry.path(), &target);
        } else {
            std::fs::copy(entry.path(), &target).unwrap();
        }
    }
}

fn signal(child: &std::process::Child, name: &str) {
    let status = Command::new("kill")
        .args([name, &child.id().to_string()])
        .status()
        .unwrap();
    assert!(status.success(), "kill {name}");
}

/// A run reached through a symbolic link is the run itself: its lock holds.
#[test]
fn a_symbolic_link_does_not_get_around_the_run_lock() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tiny_config(tmp.path(), |t| t);
    let (run, link) = (tmp.path().join("r"), tmp.path().join("l"));
    let child = spawn_ipp(&[
        "run",
        "-q",
        "--config",
        s(&cfg),
        "--out",
        s(&run),
        "--threads",
        "1",
    ]);
    let deadline = Instant::now() + Duration::from_secs(120);
    while journaled_steps(&run) == 0 {
        assert!(Instant::now() < deadline, "no step journaled within 120 s");
        std::thread::sleep(Duration::from_millis(20));
    }
    // Paused, it still holds the lock, and the journal exists to resume.
    signal(&child, "-STOP");
    std::os::unix::fs::symlink(&run, &link).unwrap();
    let err = fails_with(
        &["run", "-q", "--resume", s(&link)],
        "in use by another ipp process",
    );
    signal(&child, "-CONT");
    let out = child.wait_with_output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(!tmp.path().join(".l.lock").exists(), "{err}");
}

/// `eval`, `predict`, `pretrain`, `train`, `config import` and `checkpoint import`
/// refuse an output in the way, as `run` does; `--force` replaces only their own.
#[test]
fn no_command_overwrites_a_users_file_without_force() {
    let tmp = tempfile::tempdir().unwrap();
    let p = |name: &str| tmp.path().join(name);
    let folder = p("mine");
    std::fs::create_dir_all(&folder).unwrap();
    std::fs::write(folder.join("metrics.json"), "my numbers").unwrap();
    let file = p("notes.yaml");
    std::fs::write(&file, "my notes").unwrap();
    let (ckpt, data, image) = (s(&file), s(&folder), s(&file));
    for force in [false, true] {
        let says = if force {
            "refusing to delete"
        } else {
            "is not empty"
        };
        let mut eval = vec![
            "eval",
            "--checkpoint",
            ckpt,
            "--dataset",
            data,
            "--out",
            s(&folder),
        ];
        let mut predict = vec![
            "predict",
            "--checkpoint",
            ckpt,
            "--image",
            image,
            "--out",
            s(&folder),
        ];
        let says_file = if force {
            "refusing to replace"
        } else {
            "already exists"
        };
        let mut pretrain = vec!["pretrain", "--out", s(&file)];
        let mut train = vec![
            "train",
            "--dataset",
            data,
            "--from",
            ckpt,
            "--out",
            s(&file),
        ];
        let mut import = vec!["config", "import", s(&folder), "--out", s(&file)];
        let mut checkpoint = vec!["checkpoint", "import", s(&file), "--out", s(&file)];
        for args in [
            &mut eval,
            &mut predict,
            &mut pretrain,
            &mut train,
            &mut import,
            &mut checkpoint,
        ] {
            if force {
                args.push("--force");
            }
        }
        fails_with(&eval, says);
        fails_with(&predict, says);
        for args in [&pretrain, &train, &import, &checkpoint] {
            fails_with(args, says_file);
        }
    }
    assert_eq!(read(&folder.join("metrics.json")), "my numbers");
    assert_eq!(read(&file), "my notes");
}

/// Counts no band can hold and absurd learning rates fail before any work, leaving
/// no temporary folder in the cache.
#[test]
fn absurd_numbers_are_refused_before_any_work() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tiny_config(tmp.path(), |t| {
        t.replace("test_set: 6 }", "test_set: 1000000000000 }")
    });
    let err = fails_with(
        &[
            "run",
            "-q",
            "--config",
            s(&cfg),
            "--out",
            s(&tmp.path().join("a")),
        ],
        "counts.test_set = 1000000000000: its band holds only",
    );
    let cache: Vec<String> = std::fs::read_dir(tmp.path().join("cache"))
        .map(|d| {
            d.map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
                .collect()
        })
        .unwrap_or_default();
    assert!(
        cache
            .iter()
            .all(|n| !n.contains(".tmp") && !n.contains(".partial")),
        "{cache:?} after {err}"
    );
    let cfg = tiny_config(tmp.path(), |t| {
        t.replacen("training: { lr: 0.001", "training: { lr: 1e30", 1)
    });
    fails_with(
        &[
            "run",
            "-q",
            "--config",
            s(&cfg),
            "--out",
            s(&tmp.path().join("b")),
        ],
        "training.lr = 1e30: must lie in (0, 1]",
    );
    assert!(
        !tmp.path().join("b").exists(),
        "refused before the run folder"
    );
}

/// Writes a `side` x `side` RGB PNG of one colour row by row: the test does not hold
/// an image of that size.
fn write_plain_png(path: &Path, side: u32, colour: [u8; 3]) {
    use std::io::Write as _;
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut encoder = png::Encoder::new(file, side, side);
    encoder.set_color(png::ColorType::Rgb);
    encoder.set_depth(png::BitDepth::Eight);
    encoder.set_compression(png::Compression::Fast);
    let mut writer = encoder.write_header().unwrap();
    let mut rows = writer.stream_writer().unwrap();
    let row = colour.repeat(side as usize);
    for _ in 0..side {
        rows.write_all(&row).unwrap();
    }
    rows.finish().unwrap();
}

/// An orthomosaic within `world_range` but larger than the image decoder's default
/// memory limit (14,000 px a side: 588 MB of RGB against 512 MiB) is read, not refused
/// with a bare "Memory limit exceeded".
#[test]
fn a_large_orthomosaic_within_the_world_range_is_read() {
    let tmp = tempfile::tempdir().unwrap();
    tiny_config(tmp.path(), |t| t);
    let side = 14_000;
    write_plain_png(&tmp.path().join("rgb.png"), side, [90, 90, 90]);
    // Potsdam's building colour everywhere.
    write_plain_png(&tmp.path().join("labels.png"), side, [0, 0, 255]);
    let cfg = tmp.path().join("large.yaml");
    std::fs::write(
        &cfg,
        format!(
            "extends: tiny.yaml\npretraining:\n  simulator:\n    name: generic\n    world_range: [{side}, {side}]\n    generic: {{ path_to_orthomosaic: rgb.png, path_to_anno: labels.png }}\n"
        ),
    )
    .unwrap();
    let out = tmp.path().join("data");
    run_ok(&["dataset", "generate", "--config", s(&cfg), "--out", s(&out)]);
    let images = std::fs::read_dir(out.join("training_set/image"))
        .unwrap()
        .count();
    assert_eq!(images, 8, "tiny.yaml's pretraining count");
}

/// A resume checks the journal against itself and the files it names: an edited
/// budget, a forged result, a swapped label and a lost image are each refused with
/// the field or file named; an untouched copy resumes. A killed writer's temporary
/// files are removed by the resume.
#[test]
fn a_hand_edited_journal_or_a_swapped_file_is_refused_on_resume() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tiny_config(tmp.path(), |t| t);
    let whole = tmp.path().join("whole");
    run_ok(&[
        "run",
        "-q",
        "--config",
        s(&cfg),
        "--out",
        s(&whole),
        "--threads",
        "1",
    ]);
    let forged = |name: &str, forge: &dyn Fn(&Path)| {
        let copy = tmp.path().join(name);
        copy_dir(&whole, &copy);
        forge(&copy);
        copy
    };
    let edit_journal = |run: &Path, edit: &dyn Fn(&mut serde_json::Value)| {
        let path = run.join("state.json");
        let mut state: serde_json::Value = serde_json::from_str(&read(&path)).unwrap();
        edit(&mut state);
        std::fs::write(&path, state.to_string()).unwrap();
    };
    let budget = forged("budget", &|run| {
        edit_journal(run, &|state| {
            let steps = state["missions"][1]["steps"].as_array_mut().unwrap();
            let last = steps.last_mut().unwrap();
            last["budget_left"] = (last["budget_left"].as_f64().unwrap() + 300.0).into();
        });
    });
    fails_with(&["run", "-q", "--resume", s(&budget)], "missions[1].steps[");
    let result = forged("result", &|run| {
        edit_journal(run, &|state| {
            state["missions"][0]["result"]["report"]["miou"] = 0.99.into();
        });
    });
    fails_with(
        &["run", "-q", "--resume", s(&result)],
        "its section 'missions[0]' is not what this tool wrote",
    );
    let swapped = forged("swapped", &|run| {
        let anno = run.join("training_set/anno");
        std::fs::copy(anno.join("gt_00001.png"), anno.join("gt_00000.png")).unwrap();
    });
    fails_with(
        &["run", "-q", "--resume", s(&swapped)],
        "gt_00000.png differs from the file this run wrote",
    );
    let lost = forged("lost", &|run| {
        std::fs::remove_file(run.join("training_set/image/rgb_00002.png")).unwrap();
    });
    fails_with(
        &["run", "-q", "--resume", s(&lost)],
        "rgb_00002.png is missing",
    );

    let killed = forged("killed", &|run| {
        std::fs::write(run.join(".state.json.tmp4242"), "half").unwrap();
        std::fs::write(run.join("missions/mission_00/.poses.npy.tmp7"), "half").unwrap();
    });
    run_ok(&["run", "-q", "--resume", s(&killed)]);
    assert!(!killed.join(".state.json.tmp4242").exists());
    assert!(!killed.join("missions/mission_00/.poses.npy.tmp7").exists());
    assert_eq!(
        read(&killed.join("metrics.json")),
        read(&whole.join("metrics.json"))
    );
}

/// A refused output folder gets no lock file beside it.
#[test]
fn a_refused_output_leaves_no_lock_file() {
    let tmp = tempfile::tempdir().unwrap();
    let users = tmp.path().join("thesis");
    std::fs::create_dir_all(&users).unwrap();
    std::fs::write(users.join("thesis.tex"), "years of work").unwrap();
    fails_with(&["run", "-q", "--out", s(&users)], "is not empty");
    fails_with(
        &["run", "-q", "--out", s(&users), "--force"],
        "refusing to delete",
    );
    fails_with(&["run", "-q", "--resume", s(&users)], "config.yaml");
    let names: Vec<_> = std::fs::read_dir(tmp.path())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(names, ["thesis"]);
    fails_with(
        &["run", "-q", "--out", "/", "--force"],
        "refusing to delete /",
    );
    assert!(!Path::new("/..lock").exists() && !Path::new("/.lock").exists());
}

/// Only a real checkpoint that torch's weights-only loader refuses is met with the
/// `--allow-pickle` hint; any other file is named for what it is.
#[test]
fn a_file_that_is_no_checkpoint_gets_no_pickle_hint() {
    let tmp = tempfile::tempdir().unwrap();
    let garbage = tmp.path().join("garbage.ckpt");
    std::fs::write(&garbage, "a shopping list, not a checkpoint").unwrap();
    let out = tmp.path().join("out.safetensors");
    for flag in [None, Some("--allow-pickle")] {
        let mut args = vec!["checkpoint", "import", s(&garbage), "--out", s(&out)];
        args.extend(flag);
        let err = fails_with(&args, "neither a zip archive nor a pickle");
        assert!(!err.contains("--allow-pickle"), "{err}");
    }
    assert!(!out.exists());
}

/// A failed Slurm submission leaves the jobs "not submitted", with the reason.
#[test]
fn a_failed_submission_is_reported_as_not_submitted() {
    let tmp = tempfile::tempdir().unwrap();
    let cfg = tiny_config(tmp.path(), |t| t);
    let out = tmp.path().join("sweep");
    let no_slurm = tmp.path().join("empty-path");
    std::fs::create_dir_all(&no_slurm).unwrap();
    let submit = Command::new(env!("CARGO_BIN_EXE_ipp"))
        .args([
            "sweep",
            "run",
            "-q",
            "--config",
            s(&cfg),
            "--out",
            s(&out),
            "--planners",
            "lawnmower",
            "--seeds",
            "0",
            "--missions",
            "1",
            "--backend",
            "slurm",
        ])
        .env("PATH", &no_slurm)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&submit.stderr);
    assert!(
        !submit.status.success() && err.contains("running sbatch"),
        "{err}"
    );
    let status = ipp(&["sweep", "status", s(&out)]);
    let text = String::from_utf8_lossy(&status.stdout);
    assert!(
        status.status.success(),
        "{}",
        String::from_utf8_lossy(&status.stderr)
    );
    assert!(
        text.contains("not submitted: running sbatch") && !text.contains("pending"),
        "{text}"
    );
    assert!(text.contains("1 jobs: 1 not submitted"), "{text}");
}

/// A world whose labels are all the ignore class runs, and says that it learns
/// nothing; without a terminal the training prints a plain line per epoch.
#[test]
fn nothing_to_learn_is_said_and_epochs_show_without_a_terminal() {
    let tmp = tempfile::tempdir().unwrap();
    tiny_config(tmp.path(), |t| {
        t.replacen("progress: false", "progress: true", 1)
    });
    image::RgbImage::new(480, 480)
        .save(tmp.path().join("labels.png"))
        .unwrap();
    image::RgbImage::new(480, 480)
        .save(tmp.path().join("rgb.png"))
        .unwrap();
    let cfg = tmp.path().join("blank.yaml");
    std::fs::write(
        &cfg,
        "extends: tiny.yaml\nsimulator:\n  name: generic\n  gsd: 0.25\n  world_range: [480, 480]\n  generic: { path_to_orthomosaic: rgb.png, path_to_anno: labels.png }\nplanner: { num_missions: 1 }\n",
    )
    .unwrap();
    let run = ipp(&[
        "run",
        "--config",
        s(&cfg),
        "--out",
        s(&tmp.path().join("r")),
        "--threads",
        "1",
    ]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(run.status.success(), "{err}");
    assert!(
        err.contains("warning: mission 0: its") && err.contains("hold no trainable pixel"),
        "{err}"
    );
    assert!(err.contains("epoch 1/1: loss"), "{err}");
    assert!(err.contains("mission 0: flying"), "{err}");
}
