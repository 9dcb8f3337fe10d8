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

/// `ergc monitor --formula F --trace CSV --format json`: (exit status, robustness, satisfied).
fn robustness(formula: &str, csv: &Path) -> (i32, f64, bool) {
    let o = ergc(&["monitor", "--formula", formula, "--trace", csv.to_str().unwrap(), "--format", "json"]);
    let out: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}{}", stdout(&o), stderr(&o)));
    (status(&o), out["robustness"].as_f64().unwrap(), out["satisfied"].as_bool().unwrap())
}

#[test]
fn affine_predicates_are_exact_beyond_the_range_of_f64() {
    // Every cell 1e308: left to right, abs(a) + abs(b) overflows to +inf (satisfied) and
    // a + b − c − c is inf − inf = NaN; the exact value of both is 0, and `> 0` fails there.
    let csv = temp_file("huge.csv", b"t,a,b,c\n0,1e308,1e308,1e308\n1,1e308,-1e308,1e308\n");
    assert_eq!(robustness("abs(a) + abs(b) - abs(c) - abs(c) > 0", &csv), (3, 0.0, false));
    assert_eq!(robustness("abs(a) + abs(b) - abs(c) - abs(c) >= 0", &csv), (0, 0.0, true));
    assert_eq!(robustness("a + b - c - c > 0", &csv), (3, 0.0, false));
    assert_eq!(robustness("a + b - c - c < 0", &csv), (3, 0.0, false));
    // Cancellation: 1e16 + 1 − 1e16 is 1 (left to right: 0, violated).
    let csv = temp_file("cancel.csv", b"t,a,b,c\n0,1e16,1,1e16\n");
    assert_eq!(robustness("a + b - c > 0", &csv), (0, 1.0, true));
    // Beyond reach: products of 1e600 that cancel, with a term too small to survive the scale
    // that holds them: E0609 at the predicate, offline and in --follow, never a number.
    let csv = temp_file("out_of_reach.csv", b"t,a,b\n0,1e300,1e300\n");
    let formula = "1e300 * a - 1e300 * b > -1e-300";
    let o = ergc(&["monitor", "--formula", formula, "--trace", csv.to_str().unwrap(), "--message-format", "short"]);
    assert_eq!(status(&o), 1);
    assert!(stderr(&o).contains("error[E0609]") && !stderr(&o).contains("NotANumber"), "{}", stderr(&o));
    let o = ergc(&["monitor", "--formula", formula, "--trace", csv.to_str().unwrap(), "--follow", "--idle-timeout", "0"]);
    assert_eq!(status(&o), 1);
    assert!(stderr(&o).contains("E0609") && stderr(&o).contains("line 2") && !stderr(&o).contains("NaN"), "{}", stderr(&o));
}

#[test]
fn a_start_a_centimetre_inside_a_huge_wall_is_e0404() {
    let o = ergc(&["--message-format", "short", "check", "specs/errors/E0404-huge-wall.stl"]);
    assert_eq!(status(&o), 1);
    assert!(stderr(&o).contains("E0404"), "{}", stderr(&o));
}

#[test]
fn rtamt_iff_and_xor_report_rtamt_s_number_with_the_boolean_verdict() {
    // a = 2, b = 0.5: both hold. rtamt's numbers are −|2 − 0.5| and |2 − 0.5|; the verdicts are
    // those of the equivalence (holds) and the exclusive or (fails), as docs/semantics.md says.
    let csv = temp_file("iff.csv", b"t,a,b\n0,2,0.5\n");
    let run = |formula: &str| {
        let o = ergc(&["monitor", "--formula", formula, "--trace", csv.to_str().unwrap(), "--format", "json", "--semantics", "rtamt"]);
        let out: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        (status(&o), out["robustness"].as_f64().unwrap(), out["satisfied"].as_bool().unwrap())
    };
    assert_eq!(run("a > 0 iff b > 0"), (0, -1.5, true));
    assert_eq!(run("a > 0 xor b > 0"), (3, 1.5, false));
    assert_eq!(run("!(a > 0 iff b > 0)"), (3, 1.5, false));
    // --follow: the online monitor, the same verdict.
    let o = ergc(&[
        "monitor",
        "--formula",
        "a > 0 iff b > 0",
        "--follow",
        "--semantics",
        "rtamt",
        "--trace",
        csv.to_str().unwrap(),
        "--idle-timeout",
        "0",
    ]);
    assert_eq!(status(&o), 0, "{}", stdout(&o));
    let line: serde_json::Value = serde_json::from_str(stdout(&o).lines().next().unwrap()).unwrap();
    assert_eq!((line["robustness"].as_f64(), line["satisfied"].as_bool()), (Some(-1.5), Some(true)));
}

/// Runs `ergc ARGS…` and kills it after `limit`: `None` if it had not ended by then.
fn ergc_within(args: &[&str], limit: std::time::Duration) -> Option<std::process::Output> {
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_ergc"))
        .args(args)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .env("NO_COLOR", "1")
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let start = std::time::Instant::now();
    while start.elapsed() < limit {
        if child.try_wait().unwrap().is_some() {
            return Some(child.wait_with_output().unwrap());
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    let _ = child.kill();
    let _ = child.wait();
    None
}

#[test]
fn plots_of_a_scene_wider_than_f64_can_span_are_drawn_clipped() {
    // Shapes at ±1e308 and a box ±9e307: the plots' axis span overflowed to ∞ and the tick
    // search never ended (`check` and `--no-write` were instant). Now the axes are clamped.
    let spec = temp_file(
        "wide_scene.stl",
        b"plant double_integrator { kp = -6, kd = -4, start = (0, 0) }\n\
          simulate { dt = 0.05, horizon = 10 }\n\
          region goal = circle((3, 0), 0.5)\n\
          obstacle slab = box((-9e307, 1e307), (9e307, 9e307))\n\
          obstacle edge = circle((-1e308, -1e308), 1)\n\
          spec F[2, 8] in(goal)\n",
    );
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("verdicts").join("wide_scene_out");
    let _ = std::fs::remove_dir_all(&out);
    let o = ergc_within(&["simulate", spec.to_str().unwrap(), "--out", out.to_str().unwrap()], std::time::Duration::from_secs(60))
        .expect("simulate --out on a ±1e308 scene ends within 60 s");
    assert_eq!(status(&o), 0, "{}{}", stdout(&o), stderr(&o));
    for file in ["trajectory.svg", "dsm.svg", "conjuncts.svg", "report.html"] {
        assert!(out.join(file).is_file(), "{file}");
    }
}

#[test]
fn trace_dash_reads_standard_input_without_follow() {
    use std::io::Write;
    let run = |csv: &[u8]| {
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_ergc"))
            .args(["monitor", "--formula", "F[0, 1] (x > 0)", "--trace", "-", "--format", "json", "--message-format", "short"])
            .env("NO_COLOR", "1")
            .stdin(std::process::Stdio::piped())
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        child.stdin.take().unwrap().write_all(csv).unwrap();
        child.wait_with_output().unwrap()
    };
    let o = run(b"t,x\n0,-1\n0.5,2\n2,-1\n");
    assert_eq!(status(&o), 0, "{}", stderr(&o));
    let out: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(out["robustness"].as_f64(), Some(2.0));
    // A bad cell is a diagnostic in `<stdin>`, with its line.
    let o = run(b"t,x\n0,-1\n0.5,oops\n");
    assert_eq!(status(&o), 1);
    assert!(stderr(&o).contains("<stdin>:3:") && stderr(&o).contains("E0606"), "{}", stderr(&o));
}

/// `ergc monitor --formula F --follow` reading `input` on standard input.
fn follow_stdin(formula: &str, input: &[u8]) -> std::process::Output {
    use std::io::Write;
    let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_ergc"))
        .args(["monitor", "--formula", formula, "--follow", "--message-format", "short"])
        .env("NO_COLOR", "1")
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut stdin = child.stdin.take().unwrap();
    // The monitor may stop reading early (a refused line): a closed pipe is expected then.
    let _ = stdin.write_all(input);
    drop(stdin);
    child.wait_with_output().unwrap()
}

#[test]
fn follow_keeps_bounded_memory_or_refuses_with_a_code() {
    // An unbounded future operator holds every sample until the end: refused (E0610) at the
    // operator; bounded ones are monitored.
    let csv = b"t,a\n0,1\n1,2\n";
    for formula in ["G (a > -1.5)", "F[1, inf] (a > 0)", "(a > 0) U (a > 1)", "G[0, 1] F (a > 0)"] {
        let o = follow_stdin(formula, csv);
        assert_eq!(status(&o), 1, "{formula}");
        assert!(stderr(&o).contains("E0610"), "{formula}: {}", stderr(&o));
    }
    assert_eq!(status(&follow_stdin("G[0, 1] (a > -1.5)", csv)), 0);
    // A line past the 1 MiB cap: E0611 once that much was read, and the message is short.
    let mut long = b"t,a\n0,1\n1,".to_vec();
    long.resize(long.len() + (3 << 20), b'7');
    long.extend_from_slice(b"\n2,1\n");
    let o = follow_stdin("a > 0", &long);
    assert_eq!(status(&o), 1);
    assert!(stderr(&o).contains("E0611") && stderr(&o).contains("line 3") && o.stderr.len() < 4096, "{}", stderr(&o));
    // Bytes that are not text: E0104, as for a file.
    let o = follow_stdin("a > 0", b"t,a\n0,1\n\xff\xfe\x00junk\n");
    assert_eq!(status(&o), 1);
    assert!(stderr(&o).contains("E0104"), "{}", stderr(&o));
    // A long bad cell is named by its head and length, not repeated whole.
    let mut cell = b"t,a\n0,".to_vec();
    cell.resize(cell.len() + 5000, b'x');
    cell.push(b'\n');
    let o = follow_stdin("a > 0", &cell);
    assert_eq!(status(&o), 1);
    assert!(stderr(&o).contains("E0606") && stderr(&o).contains("(5000 bytes)") && o.stderr.len() < 8000, "{} bytes", o.stderr.len());
}

#[test]
fn a_time_that_does_not_increase_is_printed_exactly() {
    let csv = temp_file("back.csv", b"t,x\n1000000.7500000003,1\n1000000.75,1\n");
    let o = ergc(&["monitor", "--formula", "x > 0", "--trace", csv.to_str().unwrap(), "--message-format", "short"]);
    assert_eq!(status(&o), 1);
    assert!(stderr(&o).contains("E0608") && stderr(&o).contains("1000000.7500000003"), "{}", stderr(&o));
}

#[test]
fn strong_previous_and_next_are_false_where_there_is_no_neighbour() {
    // rtamt's s_prev/s_next: φ at the neighbouring sample, −∞ where there is none (prev/next
    // give +∞ there), in both semantics.
    let csv = temp_file("strong.csv", b"t,x\n0,1\n1,2\n2,-1\n");
    let path = csv.to_str().unwrap();
    for semantics in ["ergc", "rtamt"] {
        let at_start = |formula: &str| {
            let o = ergc(&["monitor", "--formula", formula, "--trace", path, "--format", "json", "--semantics", semantics]);
            let out: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap_or_else(|e| panic!("{e}: {}", stderr(&o)));
            (status(&o), out["robustness"].clone(), out["satisfied"].as_bool().unwrap())
        };
        assert_eq!(at_start("s_prev (x > 0)"), (3, serde_json::json!("-inf"), false), "{semantics}");
        assert_eq!(at_start("prev (x > 0)"), (0, serde_json::json!("inf"), true), "{semantics}");
        assert_eq!(at_start("s_next (x > 0)"), (0, serde_json::json!(2.0), true), "{semantics}");
        // Every sample, online: s_next is x at k + 1, and −∞ at the last sample.
        let o =
            ergc(&["monitor", "--formula", "s_next (x > 0)", "--follow", "--trace", path, "--idle-timeout", "0", "--semantics", semantics]);
        let lines: Vec<serde_json::Value> = stdout(&o).lines().map(|l| serde_json::from_str(l).unwrap()).collect();
        let rho: Vec<serde_json::Value> = lines.iter().map(|l| l["robustness"].clone()).collect();
        assert_eq!(rho, [serde_json::json!(2.0), serde_json::json!(-1.0), serde_json::json!("-inf")], "{semantics}");
        let o =
            ergc(&["monitor", "--formula", "s_prev (x > 0)", "--follow", "--trace", path, "--idle-timeout", "0", "--semantics", semantics]);
        let rho: Vec<serde_json::Value> =
            stdout(&o).lines().map(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["robustness"].clone()).collect();
        assert_eq!(rho, [serde_json::json!("-inf"), serde_json::json!(1.0), serde_json::json!(2.0)], "{semantics}");
    }
}

#[test]
fn a_followed_line_s_diagnostic_shows_its_own_line_number() {
    let csv = temp_file("follow_line4.csv", b"t,x\n0,1\n1,2\n2,abc\n3,4\n");
    let o = ergc(&["monitor", "--formula", "G[0, 1] (x > 0)", "--trace", csv.to_str().unwrap(), "--follow", "--idle-timeout", "0"]);
    assert_eq!(status(&o), 1);
    let text = stderr(&o);
    // The label and the excerpt say line 4, as for the same file monitored whole.
    assert!(text.contains("follow_line4.csv:4:3") && text.contains("4 │ 2,abc"), "{text}");
    let whole = ergc(&["monitor", "--formula", "G[0, 1] (x > 0)", "--trace", csv.to_str().unwrap()]);
    assert!(stderr(&whole).contains("follow_line4.csv:4:3") && stderr(&whole).contains("4 │ 2,abc"), "{}", stderr(&whole));
}

/// A followed file truncated, rewritten or replaced under the monitor is E0612, after the
/// verdicts of what was read; it never skips the new rows silently.
#[test]
fn a_followed_file_truncated_or_replaced_is_e0612() {
    use std::io::Write;
    for replace in [false, true] {
        let path = temp_file(&format!("follow_rewritten_{replace}.csv"), b"t,x\n0,1\n1,2\n2,3\n");
        let mut child = std::process::Command::new(env!("CARGO_BIN_EXE_ergc"))
            .args(["monitor", "--formula", "G[0, 1] (x > 0)", "--trace", path.to_str().unwrap(), "--follow", "--idle-timeout", "20"])
            .env("NO_COLOR", "1")
            .stdout(std::process::Stdio::piped())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        // Once the monitor has printed a verdict it has read the first trace (its reader holds
        // all of it); then rewrite it shorter, or put another file in its place.
        let mut out = std::io::BufReader::new(child.stdout.take().unwrap());
        let mut first = String::new();
        std::io::BufRead::read_line(&mut out, &mut first).unwrap();
        assert!(first.contains("sample"), "{first}");
        if replace {
            let fresh = path.with_extension("new");
            std::fs::write(&fresh, b"t,x\n0,5\n1,6\n2,7\n3,8\n").unwrap();
            std::fs::rename(&fresh, &path).unwrap();
        } else {
            let mut f = std::fs::File::create(&path).unwrap();
            f.write_all(b"t,x\n0,5\n").unwrap();
        }
        let started = std::time::Instant::now();
        let o = child.wait_with_output().unwrap();
        assert!(started.elapsed() < std::time::Duration::from_secs(15), "it stopped at the rewrite, not at the idle timeout");
        let mut rest = String::new();
        std::io::Read::read_to_string(&mut out, &mut rest).unwrap();
        assert_eq!(o.status.code(), Some(1), "{}", String::from_utf8_lossy(&o.stderr));
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("E0612"), "{err}");
        assert!(err.contains(if replace { "another file" } else { "truncated" }), "{err}");
        // Nothing of the new file was read as the old trace's continuation.
        assert!(!rest.contains("\"sample\":3"), "{rest}");
    }
}
