//! No wrong verdict at any scale, through the `ergc` binary: time windows at Unix-epoch times
//! (seconds and nanoseconds), in both semantics and under `--follow`
//! (docs/reliability.md#9-verdicts-at-any-scale).

use std::path::{Path, PathBuf};
mod common;

use common::{ergc, status, stderr, stdout};

fn temp_file(name: &str, bytes: &[u8]) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("verdicts");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

/// `ergc monitor --formula F --trace CSV --format json [--semantics S]`: (exit status, satisfied).
fn monitor(formula: &str, csv: &Path, semantics: &str) -> (i32, bool) {
    let o = ergc(&["monitor", "--formula", formula, "--trace", csv.to_str().unwrap(), "--format", "json", "--semantics", semantics]);
    let out: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}{}", stdout(&o), stderr(&o)));
    (status(&o), out["satisfied"].as_bool().unwrap())
}

#[test]
fn a_window_at_epoch_times_is_as_wide_as_at_zero() {
    // F[0, 0.1] (x > 0), the only x > 0 sample 1.5 s after the first: violated (exit 3) whether
    // the clock starts at 0, at Unix seconds or at Unix nanoseconds.
    let cases = [
        ("zero.csv", "t,x\n0,-1\n1,-1\n1.5,1\n", "F[0, 0.1] (x > 0)"),
        ("epoch_s.csv", "t,x\n1700000000,-1\n1700000001,-1\n1700000001.5,1\n", "F[0, 0.1] (x > 0)"),
        ("epoch_ns.csv", "t,x\n1700000000000000000,-1\n1700000001000000000,-1\n1700000001500000000,1\n", "F[0, 100000000] (x > 0)"),
    ];
    for (name, text, formula) in cases {
        let csv = temp_file(name, text.as_bytes());
        for semantics in ["ergc", "rtamt"] {
            assert_eq!(monitor(formula, &csv, semantics), (3, false), "{name}, {semantics}");
        }
        // --follow: the online monitor, the same verdict on the first sample.
        let o = ergc(&["monitor", "--formula", formula, "--follow", "--trace", csv.to_str().unwrap(), "--idle-timeout", "0"]);
        let first: serde_json::Value = serde_json::from_str(stdout(&o).lines().next().unwrap()).unwrap();
        assert_eq!((first["sample"].as_u64(), first["satisfied"].as_bool()), (Some(0), Some(false)), "{name} --follow: {}", stdout(&o));
    }
    // A window written in decimals keeps both ends at epoch times: F[0.3, 0.3] on a 0.1 s grid
    // written out sees the sample 0.3 s later.
    let csv = temp_file("epoch_decimal.csv", b"t,x\n1700000000.0,-1\n1700000000.1,-1\n1700000000.2,-1\n1700000000.3,1\n1700000000.4,-1\n");
    for semantics in ["ergc", "rtamt"] {
        assert_eq!(monitor("F[0.3, 0.3] (x > 0)", &csv, semantics), (0, true), "{semantics}");
        assert_eq!(monitor("F[0.4, 0.4] (x > 0)", &csv, semantics), (3, false), "{semantics}");
    }
}
