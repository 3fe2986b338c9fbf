//! The semi-supervised study's table tools on hand-made run folders with known answers:
//! `tools/ssl_study_table.py` (the study's tables from `metrics.csv` files) and
//! `tools/ssl_pseudo_labels.py` (what the pseudo labels and their map hold).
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

/// The venv's Python run with `args`.
fn python(args: &[&OsStr]) -> Output {
    let python = ipp_seg::venv_python();
    Command::new(&python)
        .args(args)
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", python.display()))
}

/// The output of `tools/<tool>` for `args`.
fn tool(tool: &str, args: &[&OsStr]) -> Output {
    let script = ipp_seg::tools_dir().join(tool);
    python(&[&[script.as_os_str()], args].concat())
}

fn study_table(args: &[&OsStr]) -> Output {
    tool("ssl_study_table.py", args)
}

/// Asserts that a tool succeeded and printed each of `rows`; returns its output.
fn printed_rows(out: Output, rows: &[&str]) -> String {
    let stdout = String::from_utf8(out.stdout).unwrap();
    assert!(
        out.status.success(),
        "{stdout}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for row in rows {
        assert!(stdout.contains(row), "missing {row:?} in\n{stdout}");
    }
    stdout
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
    // Means over the finished seeds, each arm's share of full labels' 75 %.
    let stdout = printed_rows(
        out,
        &[
            "| full | fixed-horizon | 0,1 | 75.00 ± 7.07 | 100.0% | 60 | 552,960 | 0 | 0 |",
            "| sparse | fixed-horizon | 0 | 60.00 ± 0.00 | 80.0% | 60 | 3,480 | 0 | 0 |",
            "| pseudo | fixed-horizon | 0 | 67.50 ± 0.00 | 90.0% | 60 | 3,480 | 100 | 5,800 |",
            "| pseudo | fixed-horizon | 67.5 ± 0.0 | 67.5 ± 0.0 | 67.5 ± 0.0 | 67.5 ± 0.0 | 67.5 ± 0.0 | 67.5 ± 0.0 |",
        ],
    );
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

/// A 20 x 20 mission town (impervious above, building below), a validation town a quarter
/// car, and a run with one labelled 2 x 2 image and one pseudo-labelled stream image, whose
/// first map calls every cell a building, most certain where it is wrong, and whose second
/// map is right everywhere.
const PSEUDO_RUN: &str = r#"
import os, sys, json
import numpy as np
from PIL import Image
root = sys.argv[1]
palette = [[0, 0, 0], [255, 255, 255], [0, 0, 255], [0, 255, 255], [0, 255, 0], [255, 255, 0], [255, 0, 0]]
def world(name, seed, labels):
    d = os.path.join(root, "cache", name); os.makedirs(d)
    Image.fromarray(np.array(palette, np.uint8)[labels]).save(os.path.join(d, "labels.png"))
    entries = [{"name": f"c{k}", "colour": c} for k, c in enumerate(palette)]
    json.dump({"name": "generic", "gsd": 0.2, "world_range": [20, 20],
               "generic": {"path_to_anno": "labels.png", "palette": entries},
               "synthetic": {"seed": seed, "style": "potsdam"}}, open(os.path.join(d, "world.yaml"), "w"))
town = np.ones((20, 20), np.int64); town[10:] = 2
validation = np.ones((20, 20), np.int64); validation[15:] = 5
world("world-a", 9, town); world("world-b", 101, validation)
sim = lambda seed: {"gsd": 0.2, "world_range": [20, 20], "synthetic": {"seed": seed, "style": "potsdam"}}
run = os.path.join(root, "run"); os.makedirs(os.path.join(run, "training_set", "anno"))
os.makedirs(os.path.join(run, "training_set", "anno_mask"))
json.dump({"cache_dir": os.path.join(root, "cache"), "simulator": sim(9),
           "evaluation": {"simulator": sim(101)}}, open(os.path.join(run, "config.yaml"), "w"))
Image.fromarray(np.array([[1, 1], [2, 3]], np.uint8)).save(os.path.join(run, "training_set", "anno", "gt_00000.png"))
np.save(os.path.join(run, "training_set", "anno_mask", "gt_mask_00000.npy"), np.array([[True, False], [False, True]]))
m = os.path.join(run, "missions", "mission_00"); os.makedirs(os.path.join(m, "pseudo_labels"))
Image.fromarray(np.array([[0, 2], [2, 2]], np.uint8)).save(os.path.join(m, "pseudo_labels", "stream_00_0000.png"))
mean = np.zeros((7, 20, 20), np.float32); mean[2] = 0.9
np.save(os.path.join(m, "semantic_mean.npy"), mean)
uncertainty = np.full((20, 20), 0.9, np.float32); uncertainty[:10] = 0.1
np.save(os.path.join(m, "uncertainty.npy"), uncertainty)
np.save(os.path.join(m, "hits.npy"), np.ones((20, 20), np.uint32))
m = os.path.join(run, "missions", "mission_01"); os.makedirs(m)
mean = np.zeros((7, 20, 20), np.float32); mean[1, :10] = 0.9; mean[2, 10:] = 0.9
np.save(os.path.join(m, "semantic_mean.npy"), mean)
np.save(os.path.join(m, "uncertainty.npy"), np.full((20, 20), 0.5, np.float32))
np.save(os.path.join(m, "hits.npy"), np.ones((20, 20), np.uint32))
"#;

#[test]
fn pseudo_label_tool_scores_the_map_where_it_is_most_certain() {
    let tmp = tempfile::tempdir().unwrap();
    printed_rows(
        python(&["-c".as_ref(), PSEUDO_RUN.as_ref(), tmp.path().as_os_str()]),
        &[],
    );
    let out = tool(
        "ssl_pseudo_labels.py",
        &[tmp.path().join("run").as_os_str()],
    );
    printed_rows(
        out,
        &[
            // The labelled image's classes 1, 1, 2, 3; its mask keeps one 1 and the 3.
            "| ground truth of the labelled images | 50.0 | 25.0 | 25.0 | 0.0 | 0.0 | 0.0 | 4 |",
            "| human sparse labels | 50.0 | 0.0 | 50.0 | 0.0 | 0.0 | 0.0 | 2 |",
            "| pseudo labels after mission_00 | 0.0 | 100.0 | 0.0 | 0.0 | 0.0 | 0.0 | 3 |",
            // Every cell called a building: right below, wrong above, where it is most certain.
            "| mission_00, observed | 400 | 50.0 | 0.0 / - | 100.0 / 50 |",
            "| mission_00, 5 % least uncertain | 200 | 0.0 | 0.0 / - | 100.0 / 0 |",
            "| mission_01, observed | 400 | 100.0 | 50.0 / 100 | 50.0 / 100 |",
            // Quotas of 75 % impervious and 25 % car: the first map has neither class, the
            // second fills the impervious quota (15 of 20 cells) and has no car.
            "| mission_00 | - | 0.0 / - | 0.0 / - |",
            "| mission_01 | 100.0 | 75.0 / 100 | 0.0 / - | 0.0 / - | 0.0 / - | 0.0 / - | 0.0 / - |",
        ],
    );
}

#[test]
fn pseudo_label_tool_names_a_run_without_its_world() {
    let tmp = tempfile::tempdir().unwrap();
    let run = tmp.path().join("run");
    std::fs::create_dir_all(&run).unwrap();
    let config = format!(
        "cache_dir: {}\nsimulator: {{gsd: 0.2, world_range: [20, 20], synthetic: {{seed: 9}}}}\n",
        tmp.path().join("cache").display()
    );
    std::fs::write(run.join("config.yaml"), config).unwrap();
    let out = tool("ssl_pseudo_labels.py", &[run.as_os_str()]);
    assert_eq!(out.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("no world in"), "{stderr}");
}
