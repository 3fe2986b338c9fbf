//! What the binary's end-to-end tests share: the tiny configuration, running `ipp`,
//! and the checks of a clean failure and of two equal runs. Each test file uses
//! a part of it.
#![cfg(test)]
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

pub const TINY: &str = include_str!("../tiny.yaml");

/// The tiny config with its cache inside `dir` (tests must not share caches).
pub fn tiny_config(dir: &Path, edit: impl Fn(String) -> String) -> PathBuf {
    let cache = dir.join("cache");
    let text = TINY.replace(
        "cache_dir: cache",
        &format!("cache_dir: {}", cache.display()),
    );
    let path = dir.join("tiny.yaml");
    std::fs::write(&path, edit(text)).unwrap();
    path
}

pub fn ipp(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ipp"))
        .args(args)
        .output()
        .expect("ipp runs")
}

pub fn run_ok(args: &[&str]) {
    let out = ipp(args);
    assert!(
        out.status.success(),
        "ipp {args:?} failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

pub fn read(path: &Path) -> String {
    std::fs::read_to_string(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

/// Two run folders hold the same metrics and the same number of collected images: an
/// interrupted or separately scheduled run lost and duplicated nothing.
pub fn assert_same_run(a: &Path, b: &Path) {
    assert_eq!(metrics_without_timing(a), metrics_without_timing(b));
    let count = |d: &Path| {
        std::fs::read_dir(d.join("training_set/image"))
            .unwrap()
            .count()
    };
    assert_eq!(count(a), count(b), "no image lost or duplicated");
    // The checkpoints are the same files byte for byte (their metadata included).
    let models = |d: &Path| {
        let mut files: Vec<_> = std::fs::read_dir(d.join("models"))
            .unwrap()
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "safetensors"))
            .collect();
        files.sort();
        files
    };
    let (ma, mb) = (models(a), models(b));
    assert_eq!(ma.len(), mb.len());
    assert!(!ma.is_empty());
    for (x, y) in ma.iter().zip(&mb) {
        assert_eq!(x.file_name(), y.file_name());
        assert!(
            std::fs::read(x).unwrap() == std::fs::read(y).unwrap(),
            "{} differs from {}",
            x.display(),
            y.display()
        );
    }
}

pub fn metrics_without_timing(run: &Path) -> String {
    read(&run.join("metrics.json"))
}

/// Runs `ipp args` expecting a clean failure: `needle` in stderr, no panic, and no
/// cause printed twice in a row (`a: b: b`).
pub fn fails_with(args: &[&str], needle: &str) -> String {
    let out = ipp(args);
    let err = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "ipp {args:?} should fail");
    assert!(
        err.contains(needle),
        "ipp {args:?}: '{needle}' not in: {err}"
    );
    assert!(!err.contains("panicked"), "ipp {args:?} panicked: {err}");
    let parts: Vec<&str> = err.trim().split(": ").collect();
    assert!(
        parts.windows(2).all(|w| w[0] != w[1]),
        "ipp {args:?} repeats a cause: {err}"
    );
    err
}

/// Paths as the `&str` arguments `ipp` takes.
pub fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// The `ipp` process of `args`, started (stdout and stderr piped).
pub fn spawn_ipp(args: &[&str]) -> std::process::Child {
    Command::new(env!("CARGO_BIN_EXE_ipp"))
        .args(args)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .expect("ipp starts")
}

/// Images journaled so far in the run folder `run` (0 before its first commit).
pub fn journaled_steps(run: &Path) -> usize {
    std::fs::read_to_string(run.join("state.json"))
        .ok()
        .and_then(|s| serde_json::from_str::<serde_json::Value>(&s).ok())
        .map_or(0, |v| {
            v["missions"].as_array().map_or(0, |m| {
                m.iter()
                    .map(|m| m["steps"].as_array().map_or(0, Vec::len))
                    .sum()
            })
        })
}
