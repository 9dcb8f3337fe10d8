//! Reproducible runs and safe files, through the `ergc` binary:
//! - the same mission gives byte-identical `trace.csv` and `report.json`, apart from the one
//!   `timing` object of wall-clock figures;
//! - outputs go only under `--out`, an existing output is never overwritten without `--force`,
//!   symlinks are refused (E0106), and unusable inputs get E0105.

use std::path::{Path, PathBuf};
mod common;

use common::{ergc, status, stderr};
use std::process::{Command, Output};

const MISSION: &str = "specs/examples/integrator_chain.stl";

/// A fresh empty directory for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("reliability").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn simulate_into(dir: &Path, extra: &[&str]) -> Output {
    let mut args = vec!["--message-format", "short", "simulate", MISSION, "--out", dir.to_str().unwrap()];
    args.extend_from_slice(extra);
    ergc(&args)
}

/// `report.json` with its `timing` object removed, as text.
fn without_timing(report: &[u8]) -> String {
    let mut v: serde_json::Value = serde_json::from_slice(report).expect("report.json is JSON");
    let timing = v.as_object_mut().unwrap().remove("timing").expect("report.json has a timing object");
    let keys: Vec<&String> = timing.as_object().unwrap().keys().collect();
    assert_eq!(keys, ["compile_ms", "report_ms", "simulate_ms", "steps_per_second"], "timing holds only wall-clock figures");
    serde_json::to_string_pretty(&v).unwrap()
}

#[test]
fn two_runs_are_byte_identical_apart_from_timing() {
    let (a, b) = (scratch("det-a"), scratch("det-b"));
    for d in [&a, &b] {
        let o = simulate_into(d, &[]);
        assert!(matches!(status(&o), 0 | 3), "{}", stderr(&o));
    }
    let read = |d: &Path, f: &str| std::fs::read(d.join(f)).unwrap();
    assert_eq!(read(&a, "trace.csv"), read(&b, "trace.csv"), "trace.csv differs between two runs");
    assert_eq!(without_timing(&read(&a, "report.json")), without_timing(&read(&b, "report.json")));
    // Raw bytes too: only the lines of the timing object may differ.
    let lines = |d: &Path| String::from_utf8(read(d, "report.json")).unwrap().lines().map(str::to_string).collect::<Vec<_>>();
    let (la, lb) = (lines(&a), lines(&b));
    assert_eq!(la.len(), lb.len());
    let timing_keys = ["\"compile_ms\"", "\"simulate_ms\"", "\"report_ms\"", "\"steps_per_second\""];
    for (x, y) in la.iter().zip(&lb) {
        if x != y {
            assert!(timing_keys.iter().any(|k| x.trim_start().starts_with(k)), "report.json differs outside timing: {x} / {y}");
        }
    }
    for f in ["trajectory.svg", "dsm.svg", "conjuncts.svg"] {
        assert_eq!(read(&a, f), read(&b, f), "{f} differs between two runs");
    }
}

#[test]
fn existing_outputs_are_kept_without_force_and_replaced_with_it() {
    let dir = scratch("force");
    let first = simulate_into(&dir, &[]);
    assert!(matches!(status(&first), 0 | 3), "{}", stderr(&first));
    let trace = dir.join("trace.csv");
    std::fs::write(&trace, b"user data\n").unwrap();
    let again = simulate_into(&dir, &[]);
    assert_eq!(status(&again), 1);
    assert!(stderr(&again).contains("error[E0106]"), "{}", stderr(&again));
    assert!(stderr(&again).contains("--force"), "{}", stderr(&again));
    assert_eq!(std::fs::read(&trace).unwrap(), b"user data\n", "overwritten without --force");
    let forced = simulate_into(&dir, &["--force"]);
    assert!(matches!(status(&forced), 0 | 3), "{}", stderr(&forced));
    assert!(std::fs::read(&trace).unwrap().starts_with(b"t,"), "--force did not replace the file");
    // The temporary files of the rename are gone, and nothing else was written.
    let mut names: Vec<String> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    names.sort();
    // (`.ergc-lock`, the directory's lock file, is removed when the run ends; cli/output.rs.)
    assert_eq!(names, ["conjuncts.svg", "dsm.svg", "report.html", "report.json", "trace.csv", "trajectory.svg"]);
}

#[cfg(unix)]
#[test]
fn symlinks_are_refused_even_with_force() {
    use std::os::unix::fs::symlink;
    let root = scratch("symlink");
    let victim = root.join("victim.txt");
    std::fs::write(&victim, b"keep me\n").unwrap();
    // An output file that is a link out of --out.
    let out = root.join("out");
    std::fs::create_dir_all(&out).unwrap();
    symlink(&victim, out.join("report.json")).unwrap();
    let o = simulate_into(&out, &["--force"]);
    assert_eq!(status(&o), 1);
    assert!(stderr(&o).contains("E0106") && stderr(&o).contains("symlink"), "{}", stderr(&o));
    assert_eq!(std::fs::read(&victim).unwrap(), b"keep me\n");
    assert!(!out.join("trace.csv").exists(), "a refused run wrote a file");
    // --out itself a link.
    let elsewhere = scratch("symlink-target");
    let link = root.join("link");
    symlink(&elsewhere, &link).unwrap();
    let o = simulate_into(&link, &[]);
    assert_eq!(status(&o), 1);
    assert!(stderr(&o).contains("E0106"), "{}", stderr(&o));
    assert_eq!(std::fs::read_dir(&elsewhere).unwrap().count(), 0, "wrote through the symlinked --out");
}

#[test]
fn out_that_is_a_file_is_refused() {
    let root = scratch("out-file");
    let file = root.join("not-a-dir");
    std::fs::write(&file, b"x").unwrap();
    let o = simulate_into(&file, &[]);
    assert_eq!(status(&o), 1);
    assert!(stderr(&o).contains("E0106"), "{}", stderr(&o));
    assert_eq!(std::fs::read(&file).unwrap(), b"x");
}

#[test]
fn no_write_writes_nothing() {
    let root = scratch("no-write");
    let out = root.join("out");
    let o = simulate_into(&out, &["--no-write"]);
    assert!(matches!(status(&o), 0 | 3), "{}", stderr(&o));
    assert!(!out.exists());
}

#[test]
fn oversized_and_special_inputs_are_e0105() {
    let root = scratch("inputs");
    // A sparse file one byte over the 64 MiB limit (no disk space used).
    let big = root.join("big.stl");
    std::fs::File::create(&big).unwrap().set_len(64 * 1024 * 1024 + 1).unwrap();
    let o = ergc(&["--message-format", "short", "check", big.to_str().unwrap()]);
    assert_eq!(status(&o), 1);
    assert!(stderr(&o).contains("E0105") && stderr(&o).contains("64 MiB"), "{}", stderr(&o));
    // Exactly at the limit is read (and then rejected as a mission, not as a file).
    let at = root.join("at.stl");
    std::fs::File::create(&at).unwrap().set_len(64 * 1024 * 1024).unwrap();
    let o = ergc(&["--message-format", "short", "check", at.to_str().unwrap()]);
    assert_eq!(status(&o), 1);
    assert!(!stderr(&o).contains("E0105"), "{}", stderr(&o));
    // A named pipe is not a regular file: refused before it is opened (opening would block).
    #[cfg(unix)]
    {
        let fifo = root.join("pipe.stl");
        if Command::new("mkfifo").arg(&fifo).status().is_ok_and(|s| s.success()) {
            let o = ergc(&["--message-format", "short", "check", fifo.to_str().unwrap()]);
            assert_eq!(status(&o), 1);
            assert!(stderr(&o).contains("E0105") && stderr(&o).contains("not a regular file"), "{}", stderr(&o));
        }
        let o = ergc(&["--message-format", "short", "check", "/dev/null"]);
        assert!(stderr(&o).contains("E0105"), "{}", stderr(&o));
    }
}
