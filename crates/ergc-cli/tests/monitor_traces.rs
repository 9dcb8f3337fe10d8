//! `ergc monitor` on the traces users have: `simulate`'s own trace.csv with the mission it ran
//! (whose signals `x, y` are the header's `y0, y1`, docs/semantics.md#input-traces), the same
//! trace on standard input (`--trace -`), and a monitor-only mission declaring `signal x, y`
//! over that trace. Each verdict is the one `simulate` reported.

mod common;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};

use common::{ergc, status, stderr, stdout};
use serde_json::Value;

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("monitor_traces").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `ergc ARGS…` with `input` on standard input.
fn ergc_stdin(args: &[&str], input: &[u8]) -> std::process::Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_ergc"))
        .args(args)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .env("NO_COLOR", "1")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let mut pipe = child.stdin.take().unwrap();
    let bytes = input.to_vec();
    let writer = std::thread::spawn(move || {
        let _ = pipe.write_all(&bytes);
    });
    let out = child.wait_with_output().unwrap();
    writer.join().unwrap();
    out
}

const MISSION: &str = "plant double_integrator {\n    dim = 2\n    kp = -6\n    kd = -4\n    start = (0, 0)\n}\n\n\
simulate { dt = 0.01, horizon = 20 }\n\n\
region goal = circle((4, 1), 0.5)\n\
obstacle rock = circle((2, 0.3), 0.4)\n\n\
spec F[5, 15] in(goal) & G[0, 20] y <= 2.5 & G[0, 20] x - y >= -1.5\n";

#[test]
fn monitor_reads_simulates_trace_csv_from_a_file_and_from_standard_input() {
    let dir = scratch("own_trace");
    let spec = dir.join("half_planes.stl");
    std::fs::write(&spec, MISSION).unwrap();
    let spec = spec.to_str().unwrap();
    let o = ergc(&["simulate", spec, "--out", dir.to_str().unwrap(), "--force"]);
    assert_eq!(status(&o), 0, "{}", stderr(&o));
    let report: Value = serde_json::from_slice(&std::fs::read(dir.join("report.json")).unwrap()).unwrap();
    let trace = dir.join("trace.csv");
    let header = std::fs::read_to_string(&trace).unwrap().lines().next().unwrap().to_string();
    assert!(header.starts_with("t,y0,y1,"), "{header}");
    let file = ergc(&["monitor", spec, "--trace", trace.to_str().unwrap(), "--format", "json"]);
    assert_eq!(status(&file), 0, "{}", stderr(&file));
    let bytes = std::fs::read(&trace).unwrap();
    let piped = ergc_stdin(&["monitor", spec, "--trace", "-", "--format", "json"], &bytes);
    assert_eq!(status(&piped), 0, "--trace - reads standard input: {}", stderr(&piped));
    let (a, b): (Value, Value) = (serde_json::from_str(&stdout(&file)).unwrap(), serde_json::from_str(&stdout(&piped)).unwrap());
    assert_eq!(a["robustness"], b["robustness"]);
    assert_eq!(a["satisfied"], json_bool(true));
    // The robustness simulate reported on the same samples (rounded to 6 digits in the text
    // output; exact in JSON).
    let want = report["agent"]["robustness"].as_f64().unwrap();
    let got = a["robustness"].as_f64().unwrap();
    assert!((got - want).abs() <= 1e-12 * want.abs().max(1.0), "monitor {got}, simulate {want}");
    // Standard input is the default of nothing else: an empty pipe is a clear error, not E0105.
    let empty = ergc_stdin(&["monitor", spec, "--trace", "-"], b"");
    assert_ne!(status(&empty), 0);
    assert!(!stderr(&empty).contains("E0105"), "{}", stderr(&empty));
}

fn json_bool(b: bool) -> Value {
    Value::Bool(b)
}

#[test]
fn a_monitor_only_mission_over_x_y_reads_the_header_y0_y1() {
    let dir = scratch("signals");
    let spec = dir.join("half_planes.stl");
    std::fs::write(&spec, MISSION).unwrap();
    let o = ergc(&["simulate", spec.to_str().unwrap(), "--out", dir.to_str().unwrap(), "--force"]);
    assert_eq!(status(&o), 0, "{}", stderr(&o));
    let watch = dir.join("watch.stl");
    std::fs::write(
        &watch,
        "signal x, y\n\nregion goal = circle((4, 1), 0.5)\n\nspec F[5, 15] in(goal) & G[0, 20] y <= 2.5 & G[0, 20] x - y >= -1.5\n",
    )
    .unwrap();
    let trace = dir.join("trace.csv");
    let plant = ergc(&["monitor", spec.to_str().unwrap(), "--trace", trace.to_str().unwrap(), "--format", "json"]);
    let only = ergc(&["monitor", watch.to_str().unwrap(), "--trace", trace.to_str().unwrap(), "--format", "json"]);
    assert_eq!(status(&only), 0, "signal x, y reads y0, y1: {}", stderr(&only));
    let (a, b): (Value, Value) = (serde_json::from_str(&stdout(&plant)).unwrap(), serde_json::from_str(&stdout(&only)).unwrap());
    assert_eq!(a["robustness"], b["robustness"]);
}
