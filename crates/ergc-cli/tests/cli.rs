//! The `ergc` binary: exit statuses (0 ok, 1 input errors, 2 usage), `--message-format json`,
//! `ergc explain`, unreadable inputs (E0105), and hostile input through the real entry point.

use std::path::{Path, PathBuf};
mod common;

use common::{ergc, status};

fn temp_file(name: &str, bytes: &[u8]) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    path
}

#[test]
fn check_exit_statuses() {
    let ok = ergc(&["check", "specs/paper/double_integrator.stl"]);
    assert_eq!(status(&ok), 0, "{}", String::from_utf8_lossy(&ok.stderr));
    assert!(String::from_utf8_lossy(&ok.stdout).contains("ok"));
    // Warnings do not fail a check.
    assert_eq!(status(&ergc(&["check", "specs/errors/W0201-unused-region.stl"])), 0);
    assert_eq!(status(&ergc(&["check", "specs/errors/E0301-either-goal.stl"])), 1);
    // Several files: the worst wins.
    assert_eq!(status(&ergc(&["check", "specs/paper/double_integrator.stl", "specs/errors/E0306-reversed-window.stl"])), 1);
}

#[test]
fn usage_errors_exit_2() {
    assert_eq!(status(&ergc(&["check"])), 2);
    assert_eq!(status(&ergc(&["frobnicate"])), 2);
    assert_eq!(status(&ergc(&["--message-format", "xml", "check", "specs/paper/double_integrator.stl"])), 2);
    assert_eq!(status(&ergc(&["check", "--param", "gap", "specs/paper/double_integrator.stl"])), 2);
}

#[test]
fn unusable_input_is_e0105() {
    let missing = ergc(&["--message-format", "short", "check", "specs/no/such/file.stl"]);
    assert_eq!(status(&missing), 1);
    assert!(String::from_utf8_lossy(&missing.stderr).contains("error[E0105]"));
    let dir = ergc(&["--message-format", "short", "check", "specs"]);
    assert_eq!(status(&dir), 1);
    assert!(String::from_utf8_lossy(&dir.stderr).contains("E0105"));
}

#[test]
fn override_naming_no_param_is_e0216() {
    let o = ergc(&["--message-format", "short", "check", "specs/paper/double_integrator.stl", "--param", "gpa=0.4"]);
    assert_eq!(status(&o), 1);
    assert!(String::from_utf8_lossy(&o.stderr).contains("E0216"));
    assert_eq!(status(&ergc(&["check", "specs/paper/double_integrator.stl", "--param", "gap=0.8"])), 0);
}

#[test]
fn json_diagnostics_are_one_object_per_line() {
    let o = ergc(&["--message-format", "json", "check", "specs/errors/E0201-misspelled-region.stl"]);
    assert_eq!(status(&o), 1);
    let stderr = String::from_utf8(o.stderr).unwrap();
    let lines: Vec<&str> = stderr.lines().collect();
    assert_eq!(lines.len(), 2, "{stderr}");
    for line in &lines {
        let v: serde_json::Value = serde_json::from_str(line).unwrap_or_else(|e| panic!("{e}: {line}"));
        for key in ["schema", "code", "severity", "message", "file", "start", "end", "labels", "notes"] {
            assert!(v.get(key).is_some(), "no `{key}` in {line}");
        }
        assert_eq!(v["schema"], 1);
        assert!(v["start"]["line"].as_u64().unwrap() >= 1 && v["start"]["column"].as_u64().unwrap() >= 1);
        assert!(v["end"]["line"].is_u64() && v["end"]["column"].is_u64());
        assert!(v["labels"].as_array().unwrap().iter().any(|l| l["primary"] == true));
    }
    let error: serde_json::Value = serde_json::from_str(lines[1]).unwrap();
    assert_eq!(error["code"], "E0201");
    assert_eq!(error["severity"], "error");
    assert_eq!(error["file"], "specs/errors/E0201-misspelled-region.stl");
    assert_eq!(error["start"]["line"], 13);
    assert_eq!(error["start"]["column"], 18);
    // Clean input prints no diagnostics at all in JSON mode (stdout stays machine-readable).
    // (The paper mission is not clean: `check` runs the compiler's checks, and it gets W0311.)
    let clean = ergc(&["--message-format", "json", "check", "specs/examples/box_arena.stl"]);
    assert_eq!(status(&clean), 0);
    assert!(clean.stderr.is_empty() && clean.stdout.is_empty());
}

#[test]
fn hostile_files_through_the_binary() {
    let n = 100_000;
    let deep = temp_file("deep.stl", format!("signal x\nspec G[0, 1] {}x > 0{}", "(".repeat(n), ")".repeat(n)).as_bytes());
    let nots = temp_file("nots.stl", format!("signal x\nspec {}x > 0", "!".repeat(n)).as_bytes());
    let nul = temp_file("nul.stl", b"signal x\nspec G[0, 1] x > 0\0");
    let latin1 = temp_file("latin1.stl", b"// f\xfcr\nsignal x\nspec G[0, 1] x > 0\n");
    let empty = temp_file("empty.stl", b"");
    for (path, code) in [(&deep, "E0103"), (&nots, "E0103"), (&nul, "E0104"), (&latin1, "E0104"), (&empty, "E0204")] {
        let o = ergc(&["--message-format", "short", "check", path.to_str().unwrap()]);
        assert_eq!(status(&o), 1, "{}", path.display());
        assert!(String::from_utf8_lossy(&o.stderr).contains(code), "{}: {}", path.display(), String::from_utf8_lossy(&o.stderr));
    }
    let bom = temp_file("bom.stl", "\u{FEFF}signal x\r\nspec G[0, 1] x > 0\r\n".as_bytes());
    assert_eq!(status(&ergc(&["check", bom.to_str().unwrap()])), 0);
}

#[test]
fn explain_prints_the_doc() {
    let o = ergc(&["explain", "E0301"]);
    assert_eq!(status(&o), 0);
    let doc = String::from_utf8(o.stdout).unwrap();
    assert!(doc.starts_with("# E0301"), "{doc}");
    assert!(doc.contains("disjunction"));
    // Codes are case-insensitive.
    assert_eq!(String::from_utf8(ergc(&["explain", "e0301"]).stdout).unwrap(), doc);
}

#[test]
fn explain_unknown_code_is_a_usage_error() {
    for code in ["E9999", "W0000", "banana", ""] {
        let o = ergc(&["explain", code]);
        assert_eq!(status(&o), 2, "{code:?}");
        assert!(o.stdout.is_empty());
    }
}

#[test]
fn every_code_explains() {
    for code in ergc::diagnostics::Code::ALL {
        let o = ergc(&["explain", code.as_str()]);
        assert_eq!(status(&o), 0, "{code}");
        assert!(String::from_utf8(o.stdout).unwrap().starts_with(&format!("# {code}")), "{code}");
    }
}

#[test]
fn monitor_exit_status_is_the_verdict() {
    let ok = ergc(&["monitor", "specs/examples/monitor_only.stl", "--trace", "specs/traces/monitor_only.csv"]);
    assert_eq!(status(&ok), 0, "{}", String::from_utf8_lossy(&ok.stderr));
    let bad = ergc(&["monitor", "specs/examples/monitor_speed_limit.stl", "--trace", "specs/traces/patrol_log.csv", "--format", "json"]);
    assert_eq!(status(&bad), 3);
    let out: serde_json::Value = serde_json::from_slice(&bad.stdout).unwrap();
    assert_eq!(out["satisfied"], false);
    assert!((out["robustness"].as_f64().unwrap() + 0.0999).abs() < 1e-9);
    // A missing signal column is bad input, not a verdict.
    let csv = temp_file("no_speed.csv", b"t,x,y\n0,1,2\n");
    let missing = ergc(&["monitor", "specs/examples/monitor_speed_limit.stl", "--trace", csv.to_str().unwrap()]);
    assert_eq!(status(&missing), 1);
    assert!(String::from_utf8_lossy(&missing.stderr).contains("E0603"));
    // A bad cell after a clean first megabyte (the chunked reader's first buffer) is E0606
    // labelled at its line and column in the trace file, as the whole-file parser reports it.
    let mut text = b"t,x,y,speed\n".to_vec();
    let mut k = 0;
    while text.len() < (1 << 20) + 100 {
        text.extend_from_slice(format!("{k},0,0,0.5\n").as_bytes());
        k += 1;
    }
    text.extend_from_slice(format!("{k},0,0,fast\n").as_bytes());
    let csv = temp_file("late_bad_cell.csv", &text);
    let late = ergc(&["monitor", "specs/examples/monitor_speed_limit.stl", "--trace", csv.to_str().unwrap(), "--message-format", "short"]);
    assert_eq!(status(&late), 1);
    let stderr = String::from_utf8_lossy(&late.stderr);
    assert!(stderr.contains(&format!("late_bad_cell.csv:{}:{}: error[E0606]", k + 2, k.to_string().len() + 6)), "{stderr}");
}

#[test]
fn monitor_a_formula_without_a_file_in_either_semantics() {
    // p = (a > 0), q = (b > 0) on a 1 s grid: docs/semantics.md#the-rtamt-semantics, example 1.
    let csv = temp_file("until.csv", b"time,a,b\n0,1,-1\n1,-1,2\n2,2,0.5\n3,0,1\n4,3,-2\n");
    let csv = csv.to_str().unwrap();
    let value = |semantics: &str| {
        let o = ergc(&["monitor", "--formula", "(a > 0) until[1:2] (b > 0)", "--trace", csv, "--format", "json", "--semantics", semantics]);
        let out: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        (status(&o), out["robustness"].as_f64().unwrap())
    };
    assert_eq!(value("ergc"), (3, -1.0));
    assert_eq!(value("rtamt"), (0, 1.0));
    // A name that is not a column is E0201 in the formula, a bad cell in --follow is E0606 with
    // the line it is on; both exit 1.
    let unknown = ergc(&["monitor", "--formula", "G[0:2] (c > 0)", "--trace", csv]);
    assert_eq!(status(&unknown), 1);
    assert!(String::from_utf8_lossy(&unknown.stderr).contains("E0201"));
    let bad = temp_file("bad_cell.csv", b"time,a,b\n0,1,-1\n1,x,2\n");
    let follow = ergc(&["monitor", "--formula", "a > 0", "--follow", "--trace", bad.to_str().unwrap(), "--idle-timeout", "0"]);
    assert_eq!(status(&follow), 1);
    let stderr = String::from_utf8_lossy(&follow.stderr);
    assert!(stderr.contains("E0606") && stderr.contains("bad_cell.csv:3:3") && stderr.contains("3 │ 1,x,2"), "{stderr}");
    // The verdict of the first line was final before the bad line came, and was printed.
    assert_eq!(String::from_utf8_lossy(&follow.stdout).lines().count(), 1);
    // Neither a file nor --formula: a usage error.
    assert_eq!(status(&ergc(&["monitor", "--trace", csv])), 2);
}

#[test]
fn simulate_no_write_prints_the_verdict() {
    let o = ergc(&["simulate", "specs/examples/linear_gain.stl", "--no-write"]);
    assert_eq!(status(&o), 0, "{}", String::from_utf8_lossy(&o.stderr));
    assert!(String::from_utf8_lossy(&o.stdout).contains("safe, satisfied"));
}

/// `ergc debug ast FILE | head`: when the reader closes the pipe, the command ends quietly with
/// status 141 (128 + SIGPIPE), never a panic or a backtrace (every command prints through the same
/// `cli::print`, which clippy's print lints enforce).
#[test]
fn closed_output_ends_quietly() {
    use std::io::Read;
    use std::process::{Command, Stdio};
    // Output far larger than a pipe's buffer, so the writer must meet the closed pipe.
    let conjuncts: Vec<String> = (0..4000).map(|i| format!("F[0, {}] in(goal)", i + 1)).collect();
    let spec = format!(
        "plant double_integrator {{ kp = -1, kd = -2, start = (0, 0) }}\nregion goal = circle((0, 0), 1)\nspec {}\n",
        conjuncts.join(" & ")
    );
    let file = temp_file("closed_output.stl", spec.as_bytes());
    let file = file.to_str().unwrap();
    for (i, args) in [vec!["debug", "ast", file], vec!["debug", "typed", file]].into_iter().enumerate() {
        // stderr to a file: a pipe nobody reads while we read stdout could fill and block ergc.
        let err_path = temp_file(&format!("closed_output_{i}.err"), b"");
        let mut child = Command::new(env!("CARGO_BIN_EXE_ergc"))
            .args(&args)
            .env("NO_COLOR", "1")
            .stdout(Stdio::piped())
            .stderr(std::fs::File::create(&err_path).unwrap())
            .spawn()
            .expect("run ergc");
        let mut first = [0u8; 16];
        child.stdout.as_mut().unwrap().read_exact(&mut first).expect("some output");
        drop(child.stdout.take()); // the reader goes away, as `head` does
        let status = child.wait().unwrap();
        let err = std::fs::read_to_string(&err_path).unwrap();
        assert_eq!(status.code(), Some(141), "{args:?}: {err}");
        assert!(!err.contains("panicked") && !err.contains("Broken pipe"), "{args:?}: {err}");
    }
}

/// `ergc compile --emit text` says which P the program uses and, for `lyapunov = optimized`,
/// the brakes with both matrices; `--emit json` carries the same record; `ergc tune` refuses an
/// optimized mission with E0428 and exit status 1, writing no output.
#[test]
fn compile_shows_the_lyapunov_matrix_and_tune_refuses_the_optimized_one() {
    let identity = ergc(&["compile", "specs/paper/narrow_passage.stl", "--emit", "text"]);
    assert_eq!(status(&identity), 0);
    let text = String::from_utf8_lossy(&identity.stdout);
    assert!(text.contains("P: lyapunov = identity, from (A+BK)^T P + P(A+BK) = -I"), "{text}");
    assert!(text.contains("K_i P^-1 K_i^T = [121.6000, 121.6000]"), "{text}");
    let optimized = ergc(&["compile", "specs/examples/narrow_passage_optimized.stl", "--emit", "text"]);
    assert_eq!(status(&optimized), 0);
    let text = String::from_utf8_lossy(&optimized.stdout);
    assert!(text.contains("P: lyapunov = optimized"), "{text}");
    assert!(text.contains("obstacle 0.4926 -> 0.4449 (floor 0.4444), input 69.5259 -> 1.8454"), "{text}");
    let json = ergc(&["compile", "specs/examples/narrow_passage_optimized.stl", "--emit", "json"]);
    let v: serde_json::Value = serde_json::from_slice(&json.stdout).expect("the program is JSON");
    assert_eq!(v["plant"]["lyapunov"], "optimized");
    let design = &v["plant"]["lyapunov_design"];
    assert!(design["input_brake"]["optimized"].as_f64().unwrap() < design["input_brake"]["reference"].as_f64().unwrap());
    assert!(design["lyapunov_max_eigenvalue"].as_f64().unwrap() < 0.0);
    let out = Path::new(env!("CARGO_TARGET_TMPDIR")).join("cli/tune-optimized");
    let _ = std::fs::remove_dir_all(&out);
    let tune = ergc(&["--message-format", "short", "tune", "specs/examples/narrow_passage_optimized.stl", "--out", out.to_str().unwrap()]);
    assert_eq!(status(&tune), 1);
    assert!(String::from_utf8_lossy(&tune.stderr).contains("E0428"), "{}", String::from_utf8_lossy(&tune.stderr));
    // Nothing is written (the output directory's lock aside, which `--out` takes before loading).
    let written: Vec<String> = std::fs::read_dir(&out)
        .map(|d| d.filter_map(|e| e.ok()).map(|e| e.file_name().to_string_lossy().into_owned()).filter(|n| n != ".ergc-lock").collect())
        .unwrap_or_default();
    assert!(written.is_empty(), "{written:?}");
}

#[test]
fn simulate_perturb_counts_copies_and_refuses_what_it_cannot_check() {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("perturb");
    let _ = std::fs::remove_dir_all(&dir);
    let out = dir.to_str().unwrap();
    let o = ergc(&["simulate", "specs/paper/double_integrator.stl", "--perturb", "4", "--seed", "9", "--out", out]);
    let text = common::stdout(&o);
    assert!(text.contains("4 perturbed copies (seed 9)") && text.contains("safe:"), "{text}");
    let csv = std::fs::read_to_string(dir.join("perturb.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5, "{csv}");
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("perturb.json")).unwrap()).unwrap();
    assert_eq!(json["copies"].as_array().map(Vec::len), Some(4));
    // Exit 0 only when every copy is safe and satisfied.
    let all = json["copies"].as_array().unwrap().iter().all(|c| c["summary"]["safe"] == true && c["summary"]["satisfied"] == true);
    assert_eq!(status(&o) == 0, all);
    // Written files are not overwritten without --force.
    assert_eq!(status(&ergc(&["simulate", "specs/paper/double_integrator.stl", "--perturb", "4", "--out", out])), 1);
    // The perturbation flags need --perturb; a bad magnitude is a coded error.
    assert_eq!(status(&ergc(&["simulate", "specs/paper/double_integrator.stl", "--seed", "3", "--no-write"])), 2);
    // A quadrotor's copies perturb its rigid body.
    let q = ergc(&["simulate", "specs/paper/quadrotor.stl", "--perturb", "2", "--no-write"]);
    assert!(common::stdout(&q).contains("the vehicle's mass and each principal inertia"), "{}", common::stderr(&q));
    assert!(!common::stderr(&q).contains("E0415"), "{}", common::stderr(&q));
    let bad = ergc(&["simulate", "specs/paper/double_integrator.stl", "--perturb", "2", "--perturb-input=-1", "--no-write"]);
    assert_eq!(status(&bad), 2);
    assert!(common::stderr(&bad).contains("E0415"));
}
