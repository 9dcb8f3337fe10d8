//! `ergc simulate --trace-every N` and `--trace-dt S` thin trace.csv (and vehicle.csv) and
//! nothing else: the rows kept are the full trace's own rows (first, every N-th or the first at
//! or after each multiple of S, and the last), and report.json, the text report and the page's
//! verdict are those of the full run, computed from every sample.

mod common;

use std::path::{Path, PathBuf};

use common::{ergc, status, stderr, stdout};
use serde_json::Value;

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("trace_thinning").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Runs `ergc simulate SPEC EXTRA… --out DIR` (exit 0) and returns (trace.csv's lines, report.json
/// without its wall-clock timing, standard output).
fn run(spec: &str, extra: &[&str], dir: &Path) -> (Vec<String>, Value, String) {
    let mut args = vec!["simulate", spec, "--out", dir.to_str().unwrap(), "--force"];
    args.extend(extra);
    let o = ergc(&args);
    assert_eq!(status(&o), 0, "ergc {args:?}: {}", stderr(&o));
    let lines = std::fs::read_to_string(dir.join("trace.csv")).unwrap().lines().map(str::to_string).collect();
    let mut report: Value = serde_json::from_slice(&std::fs::read(dir.join("report.json")).unwrap()).unwrap();
    report.as_object_mut().unwrap().remove("timing");
    // The text report, without the wall-clock line if any.
    let text = stdout(&o).lines().filter(|l| !l.contains(" ms")).collect::<Vec<_>>().join("\n");
    (lines, report, text)
}

#[test]
fn trace_every_keeps_every_n_th_row_and_the_report_of_every_sample() {
    let spec = "specs/paper/double_integrator.stl";
    let (full, report, text) = run(spec, &[], &scratch("full"));
    let (thin, thin_report, thin_text) = run(spec, &["--trace-every", "7"], &scratch("every"));
    let n = full.len() - 1;
    assert_eq!(report["samples"].as_u64(), Some(n as u64));
    // Header, then rows 0, 7, 14, … and the last.
    let mut want: Vec<&String> = vec![&full[0]];
    want.extend((0..n).step_by(7).map(|k| &full[k + 1]));
    if (n - 1) % 7 != 0 {
        want.push(&full[n]);
    }
    assert_eq!(thin.iter().collect::<Vec<_>>(), want, "trace.csv keeps the full trace's rows 0, 7, 14, … and the last");
    assert!(thin.len() < full.len() / 6);
    assert_eq!(thin_report, report, "report.json is computed from every sample");
    assert_eq!(thin_text, text);
    // The page says what trace.csv holds.
    let page = std::fs::read_to_string(scratch_path("every").join("report.html")).unwrap();
    assert!(page.contains(&format!("\"trace_rows\":{}", thin.len() - 1)), "the page's data counts trace.csv's rows");
}

fn scratch_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join("trace_thinning").join(name)
}

#[test]
fn trace_dt_keeps_the_first_row_at_or_after_each_multiple() {
    let spec = "specs/paper/double_integrator.stl";
    let (full, report, _) = run(spec, &[], &scratch("full_dt"));
    let (thin, thin_report, _) = run(spec, &["--trace-dt", "0.25"], &scratch("dt"));
    let t = |line: &str| line.split(',').next().unwrap().parse::<f64>().unwrap();
    let times: Vec<f64> = thin[1..].iter().map(|l| t(l)).collect();
    // dt = 0.01: every 25th sample, 0, 0.25, 0.5, … 80.
    assert_eq!(times.len(), 321, "{:?}", &times[..5]);
    for (m, tm) in times.iter().enumerate() {
        assert!((tm - 0.25 * m as f64).abs() < 1e-9, "row {m} at t = {tm}");
    }
    for line in &thin[1..] {
        assert!(full.contains(line), "a thinned row is a row of the full trace: {line}");
    }
    assert_eq!(thin_report, report);
}

#[test]
fn bad_thinning_arguments_are_refused() {
    let dir = scratch("bad");
    for (args, says) in [
        (vec!["--trace-every", "0"], "0 is not in 1.."),
        (vec!["--trace-dt", "0"], "a time step in seconds, finite and > 0"),
        (vec!["--trace-dt", "nan"], "a time step in seconds, finite and > 0"),
        (vec!["--trace-every", "2", "--trace-dt", "0.5"], "cannot be used with"),
    ] {
        let mut all = vec!["simulate", "specs/paper/double_integrator.stl", "--out", dir.to_str().unwrap(), "--force"];
        all.extend(&args);
        let o = ergc(&all);
        assert_eq!(status(&o), 2, "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
        assert!(!dir.join("trace.csv").exists());
    }
}
