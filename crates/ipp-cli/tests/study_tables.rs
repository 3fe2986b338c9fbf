//! `tools/ssl_study_table.py`, which turns the run folders of `scripts/ssl-study.sh` into the
//! semi-supervised study's tables, on hand-made `metrics.csv` files with known answers.
#![cfg(test)]

use std::ffi::OsStr;
use std::path::Path;
use std::process::{Command, Output};

const HEADER: &str = "mission,labelled_images,labelled_pixels,accuracy,miou,ece,macro_f1,loss,\
pseudo_images,pseudo_pixels,iou_0,iou_1,iou_2,iou_3,iou_4,iou_5,iou_6";

/// A run folder whose `metrics.csv` holds the pretrained row and `missions` missions, the
/// last scoring `miou` with every class IoU equal to it.
fn run(root: &Path, arm: &str, seed: u32, missions: usize, miou: f64, pixels: u64, pseudo: u64) {
    let dir = root
        .join(arm)
        .join("fixed-horizon")
        .join(format!("seed_{seed}"));
    std::fs::create_dir_all(&dir).unwrap();
    let mut csv = format!("{HEADER}\npretrained,0,0,0.2,0.08,0.5,0.1,2.9,0,0,0,0,0,0,0,0,0\n");
    for m in 0..missions {
        let images = 30 * (m + 1);
        csv += &format!(
            "{m},{images},{pixels},0.9,{miou},0.05,0.8,0.3,{},{pseudo},0,{miou},{miou},{miou},{miou},{miou},{miou}\n",
            if pseudo > 0 { 100 } else { 0 }
        );
    }
    std::fs::write(dir.join("metrics.csv"), csv).unwrap();
}

/// The tool's output for `args`, run by the venv's Python.
fn study_table(args: &[&OsStr]) -> Output {
    let python = ipp_seg::venv_python();
    Command::new(&python)
        .arg(ipp_seg::tools_dir().join("ssl_study_table.py"))
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", python.display()))
}

#[test]
fn study_table_compares_every_arm_with_full_labels_and_names_unfinished_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let root = tmp.path();
    run(root, "full", 0, 2, 0.70, 9216 * 60, 0);
    run(root, "full", 1, 2, 0.80, 9216 * 60, 0);
    run(root, "sparse", 0, 2, 0.60, 3480, 0);
    run(root, "pseudo", 0, 2, 0.675, 3480, 5800);
    run(root, "pseudo", 1, 1, 0.10, 1740, 2900); // one mission of two: unfinished
    let out = study_table(&[root.as_os_str(), "--missions".as_ref(), "2".as_ref()]);
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // Means over the finished seeds, each arm's share of full labels' 75 %.
    for row in [
        "| full | fixed-horizon | 0,1 | 75.00 ± 7.07 | 100.0% | 60 | 552,960 | 0 | 0 |",
        "| sparse | fixed-horizon | 0 | 60.00 ± 0.00 | 80.0% | 60 | 3,480 | 0 | 0 |",
        "| pseudo | fixed-horizon | 0 | 67.50 ± 0.00 | 90.0% | 60 | 3,480 | 100 | 5,800 |",
        "| pseudo | fixed-horizon | 67.5 ± 0.0 | 67.5 ± 0.0 | 67.5 ± 0.0 | 67.5 ± 0.0 | 67.5 ± 0.0 | 67.5 ± 0.0 |",
    ] {
        assert!(stdout.contains(row), "missing {row:?} in\n{stdout}");
    }
    assert!(stdout.contains("unfinished: "), "{stdout}");
    assert!(stdout.contains("pseudo/fixed-horizon/seed_1"), "{stdout}");
    assert!(
        !stdout.contains("ssl-frontier"),
        "no runs, no rows: {stdout}"
    );
}

#[test]
fn study_table_refuses_a_missing_folder() {
    let out = study_table(&["/nonexistent/study".as_ref()]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(
        stderr.contains("error: /nonexistent/study is not a folder"),
        "{stderr}"
    );
}
