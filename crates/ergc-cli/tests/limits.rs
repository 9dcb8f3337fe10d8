//! The limits of docs/reliability.md#8-limits, through the `ergc` binary: a run, a sweep or a
//! gradient check past a limit is refused before it starts with a coded diagnostic and a
//! non-zero exit — never an abort ("memory allocation of … bytes failed", exit 134).

use std::path::{Path, PathBuf};
mod common;

use common::{ergc, status, stderr, stdout};

/// A fresh empty directory for one test.
fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("limits").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// `text` written to `dir/name`, as an absolute path string.
fn mission(dir: &Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path.to_str().unwrap().to_string()
}

const PLANT: &str = "plant double_integrator { kp = -6, kd = -4, start = (0, 0) }\nregion goal = circle((3, 0), 0.5)\n";

/// Exit status, and the codes of the `short` diagnostics on stderr (`file:l:c: error[E…]: …`).
fn codes(o: &std::process::Output) -> (i32, String) {
    (status(o), stderr(o))
}

#[test]
fn an_implied_horizon_gets_the_step_limit() {
    // No simulate block: F[5, 1e9] implies 10¹¹ steps at dt = 0.01 (was: compiled to
    // `steps: 100000000000`, and simulate aborted).
    let dir = scratch("implied");
    let file = mission(&dir, "m.stl", &format!("{PLANT}spec F[5, 1e9] in(goal)\n"));
    let out = dir.join("out");
    for args in [vec!["check", &file], vec!["simulate", &file, "--out", out.to_str().unwrap()]] {
        let cmd = args[0];
        let o = ergc(&[&["--message-format", "short"][..], &args].concat());
        let (code, err) = codes(&o);
        assert_eq!(code, 1, "{cmd}: {err}");
        assert!(err.contains("error[E0408]") && err.contains("10⁸ steps"), "{cmd}: {err}");
    }
    assert!(!dir.join("out").exists());
}

#[test]
fn a_run_past_the_memory_budget_is_refused_before_running() {
    // dt = 1e-6, horizon = 100 is exactly 10⁸ steps: within the step limit, but the trace and
    // trace.csv would need ~120 GB.
    let dir = scratch("memory");
    let file = mission(&dir, "m.stl", &format!("{PLANT}simulate {{ dt = 1e-6, horizon = 100 }}\nspec F[5, 10] in(goal)\n"));
    // `check` runs the compiler's checks too (one front door), so it refuses the run as well.
    let (code, err) = codes(&ergc(&["--message-format", "short", "check", &file]));
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("error[E0414]"), "{err}");
    let started = std::time::Instant::now();
    let o = ergc(&["simulate", &file, "--out", dir.join("out").to_str().unwrap()]);
    let (code, err) = codes(&o);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("error[E0414]") && err.contains("MiB") && err.contains("so at most"), "{err}");
    assert!(started.elapsed().as_secs() < 30, "refused before running");
    assert!(!dir.join("out").exists());
}

#[test]
fn a_step_longer_than_the_horizon_is_refused() {
    // dt = 100, horizon = 20 simulated 0 steps and reported "safe, satisfied".
    let dir = scratch("dt");
    let file = mission(&dir, "m.stl", &format!("{PLANT}simulate {{ dt = 100, horizon = 20 }}\nspec F[5, 10] in(goal)\n"));
    let o = ergc(&["--message-format", "short", "simulate", &file, "--no-write"]);
    let (code, err) = codes(&o);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("error[E0408]") && err.contains("at least one step"), "{err}");
    assert!(!stdout(&o).contains("safe"), "{}", stdout(&o));
}

#[test]
fn tune_horizon_goes_through_the_size_check() {
    let dir = scratch("tune");
    let file = mission(
        &dir,
        "m.stl",
        &format!("{PLANT}simulate {{ dt = 0.05, horizon = 12 }}\ntune {{ params = (kp, kd) }}\nspec F[5, 10] in(goal)\n"),
    );
    let o = ergc(&["--message-format", "short", "tune", &file, "--check-gradient", "--horizon", "1e12"]);
    let (code, err) = codes(&o);
    assert!(code != 0 && code != 134, "{code}: {err}");
    assert!(err.contains("error[E0414]"), "{err}");
}

#[test]
fn sweep_grids_are_checked_before_they_are_built() {
    let dir = scratch("sweep");
    let file = mission(
        &dir,
        "m.stl",
        &format!("param a = 1\nparam b = 1\n{PLANT}simulate {{ dt = 0.05, horizon = 12 }}\nspec F[5, 10] in(goal)\n"),
    );
    let out = dir.join("out");
    let run = |extra: &[&str]| {
        let mut args = vec!["--message-format", "short", "sweep", &file, "--out", out.to_str().unwrap()];
        args.extend_from_slice(extra);
        let o = ergc(&args);
        (status(&o), stderr(&o))
    };
    // 10¹⁰ grid points, two controllers each (was: an attempt to allocate 240 GB).
    let (code, err) = run(&["--param", "a=0:1:100000", "--param", "b=0:1:100000"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("error[E0415]") && err.contains("20000000000 runs"), "{err}");
    // The same name twice: every run used the last values while the CSV showed the first.
    let (code, err) = run(&["--param", "a=0.2,0.9", "--param", "a=0.3,0.3"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("error[E0415]") && err.contains("`a` is swept twice"), "{err}");
    // An unknown name: E0216, as for simulate --param.
    let (code, err) = run(&["--param", "nope=1,2"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("error[E0216]"), "{err}");
    // Threads: refused at once (was: 11 s, then an uncoded "cannot start threads").
    let (code, err) = run(&["--param", "a=1,2", "--jobs", "100000"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("error[E0415]"), "{err}");
    assert!(!out.exists(), "nothing written");
}

#[cfg(unix)]
#[test]
fn fmt_leaves_a_read_only_file_alone() {
    use std::os::unix::fs::PermissionsExt;
    let dir = scratch("fmt-ro");
    let file = mission(&dir, "m.stl", &format!("{PLANT}spec   F[5,10]   in(goal)\n"));
    std::fs::set_permissions(&file, std::fs::Permissions::from_mode(0o444)).unwrap();
    let o = ergc(&["--message-format", "short", "fmt", &file]);
    assert_eq!(status(&o), 1, "{}", stderr(&o));
    assert!(stderr(&o).contains("error[E0105]") && stderr(&o).contains("read-only"), "{}", stderr(&o));
    assert!(std::fs::read_to_string(&file).unwrap().contains("spec   F[5,10]"), "rewritten");
    assert_eq!(std::fs::metadata(&file).unwrap().permissions().mode() & 0o777, 0o444);
    let left: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(left.len(), 1, "{left:?}");
}

#[test]
fn out_is_resolved_once_and_checked_before_the_run() {
    let dir = scratch("out");
    let file = mission(&dir, "m.stl", &format!("{PLANT}simulate {{ dt = 0.05, horizon = 12 }}\nspec F[5, 10] in(goal)\n"));
    // `..` would leave the directory given.
    let o = ergc(&["--message-format", "short", "simulate", &file, "--out", "x/../../y"]);
    assert_eq!(status(&o), 1, "{}", stderr(&o));
    assert!(stderr(&o).contains("error[E0106]") && stderr(&o).contains("`..`"), "{}", stderr(&o));
    #[cfg(unix)]
    {
        let elsewhere = scratch("out-elsewhere");
        std::os::unix::fs::symlink(&elsewhere, dir.join("link")).unwrap();
        for out in ["link/", "link/sub"] {
            let target = dir.join(out);
            let o = ergc(&["--message-format", "short", "simulate", &file, "--out", target.to_str().unwrap()]);
            assert_eq!(status(&o), 1, "{out}: {}", stderr(&o));
            assert!(stderr(&o).contains("error[E0106]") && stderr(&o).contains("symlink"), "{out}: {}", stderr(&o));
        }
        assert_eq!(std::fs::read_dir(&elsewhere).unwrap().count(), 0, "wrote through the symlink");
    }
    // A sweep whose outputs exist is refused before it runs: no summary table on stdout.
    let out = dir.join("sweep-out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("sweep.csv"), "mine\n").unwrap();
    let file = mission(&dir, "p.stl", &format!("param a = 1\n{PLANT}simulate {{ dt = 0.05, horizon = 12 }}\nspec F[5, 10] in(goal)\n"));
    let o = ergc(&["--message-format", "short", "sweep", &file, "--param", "a=1,2", "--out", out.to_str().unwrap()]);
    assert_eq!(status(&o), 1, "{}", stderr(&o));
    assert!(stderr(&o).contains("error[E0106]") && stdout(&o).is_empty(), "{}\n{}", stderr(&o), stdout(&o));
    assert_eq!(std::fs::read_to_string(out.join("sweep.csv")).unwrap(), "mine\n");
    // So are compare and tune (and tune's `--write FILE`): nothing computed, nothing printed on
    // stdout, the user's files untouched.
    let out = dir.join("compare-out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("compare.json"), "mine\n").unwrap();
    let o = ergc(&["--message-format", "short", "compare", &file, "--out", out.to_str().unwrap()]);
    assert_eq!(status(&o), 1, "{}", stderr(&o));
    assert!(stderr(&o).contains("error[E0106]") && stdout(&o).is_empty(), "{}\n{}", stderr(&o), stdout(&o));
    assert_eq!(std::fs::read_to_string(out.join("compare.json")).unwrap(), "mine\n");
    let out = dir.join("tune-out");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("loss.svg"), "mine\n").unwrap();
    let o = ergc(&["--message-format", "short", "tune", &file, "--iterations", "1", "--out", out.to_str().unwrap()]);
    assert_eq!(status(&o), 1, "{}", stderr(&o));
    assert!(stderr(&o).contains("error[E0106]") && stdout(&o).is_empty(), "{}\n{}", stderr(&o), stdout(&o));
    assert_eq!(std::fs::read_to_string(out.join("loss.svg")).unwrap(), "mine\n");
    let kept = dir.join("kept.stl");
    std::fs::write(&kept, "mine\n").unwrap();
    let o = ergc(&["--message-format", "short", "tune", &file, "--iterations", "1", "--no-write", "--write", kept.to_str().unwrap()]);
    assert_eq!(status(&o), 1, "{}", stderr(&o));
    assert!(stderr(&o).contains("error[E0106]") && stdout(&o).is_empty(), "{}\n{}", stderr(&o), stdout(&o));
    assert_eq!(std::fs::read_to_string(&kept).unwrap(), "mine\n");
}

#[test]
fn a_grid_to_the_ends_of_f64_runs_its_own_values() {
    // `--param a=-1.7e308:1.7e308:3` is the grid −1.7e308, 0, 1.7e308: no point is NaN or ±inf
    // in sweep.csv or in the summary table (whose rounding once overflowed to ±inf).
    let dir = scratch("huge-grid");
    let file = mission(
        &dir,
        "p.stl",
        &format!("param a = 1\n{PLANT}simulate {{ dt = 0.05, horizon = 12 }}\nregion far = circle((3, a), 0.5)\nspec F[5, 10] in(goal)\n"),
    );
    let out = dir.join("out");
    let o = ergc(&[
        "--message-format",
        "short",
        "sweep",
        &file,
        "--param",
        "a=-1.7e308:1.7e308:3",
        "--controller",
        "erg",
        "--out",
        out.to_str().unwrap(),
    ]);
    assert!(matches!(status(&o), 0 | 3), "{}", stderr(&o));
    let csv = std::fs::read_to_string(out.join("sweep.csv")).unwrap();
    let firsts: Vec<&str> = csv.lines().skip(1).map(|l| l.split(',').next().unwrap()).collect();
    assert_eq!(firsts, ["-1.7e308", "0", "1.7e308"], "{csv}");
    let table = stdout(&o);
    let column: Vec<&str> = table.lines().skip(2).map(|l| l.split_whitespace().next().unwrap_or("")).collect();
    assert_eq!(column, ["-1.7e308", "0", "1.7e308"], "{table}");
    // The plot is drawn, its axis in units of 1e308.
    assert!(std::fs::read_to_string(out.join("sweep.svg")).unwrap().contains("a (×1e308)"));
}

#[test]
fn two_runs_into_one_directory_never_both_succeed_without_force() {
    let dir = scratch("race");
    let file = mission(&dir, "m.stl", &format!("{PLANT}simulate {{ dt = 0.01, horizon = 12 }}\nspec F[5, 10] in(goal)\n"));
    for round in 0..6 {
        let out = dir.join(format!("out{round}"));
        let spawn = || {
            std::process::Command::new(env!("CARGO_BIN_EXE_ergc"))
                .args(["--message-format", "short", "simulate", &file, "--out", out.to_str().unwrap()])
                .env("NO_COLOR", "1")
                .output()
        };
        let (a, b) = std::thread::scope(|s| {
            let a = s.spawn(spawn);
            let b = s.spawn(spawn);
            (a.join().unwrap().unwrap(), b.join().unwrap().unwrap())
        });
        let ok = |o: &std::process::Output| matches!(o.status.code(), Some(0 | 3));
        assert!(!(ok(&a) && ok(&b)), "round {round}: both runs reported success");
        assert!(ok(&a) || ok(&b), "round {round}: neither run succeeded\n{}\n{}", stderr(&a), stderr(&b));
        let loser = if ok(&a) { &b } else { &a };
        assert!(stderr(loser).contains("error[E0106]"), "{}", stderr(loser));
        let temps =
            std::fs::read_dir(&out).unwrap().filter(|e| e.as_ref().unwrap().file_name().to_string_lossy().contains(".tmp-")).count();
        assert_eq!(temps, 0);
    }
}

/// The largest run the memory budget allows, under a 2 GiB address-space limit (`ulimit -v`
/// in the child's shell): it completes, and one step more is refused before running with
/// E0414 — never an abort. The size is read from the refusal itself ("at most N steps").
#[cfg(target_os = "linux")]
#[test]
fn the_largest_legal_run_fits_under_a_memory_cap() {
    let dir = scratch("cap");
    let dt = 0.002;
    let write =
        |horizon: f64| mission(&dir, "m.stl", &format!("{PLANT}simulate {{ dt = {dt}, horizon = {horizon} }}\nspec F[5, 10] in(goal)\n"));
    let capped = |file: &str, out: &Path| {
        let script = format!("ulimit -v {}; exec \"$0\" simulate \"$1\" --out \"$2\"", 2u64 << 20);
        std::process::Command::new("sh")
            .args(["-c", &script, env!("CARGO_BIN_EXE_ergc"), file, out.to_str().unwrap()])
            .env("NO_COLOR", "1")
            .output()
            .expect("run ergc under ulimit")
    };
    let o = capped(&write(1e5), &dir.join("refused"));
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(1), "{err}");
    let most: u64 = err
        .split("so at most ")
        .nth(1)
        .and_then(|r| r.split(' ').next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no step count in the refusal: {err}"));
    assert!(most > 100_000, "{most}");
    // One step over: refused before running, under the cap.
    let o = capped(&write((most + 1) as f64 * dt), &dir.join("over"));
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("error[E0414]"), "{}", stderr(&o));
    // Exactly the budget: runs to the end and writes every file.
    let started = std::time::Instant::now();
    let out = dir.join("largest");
    let o = capped(&write(most as f64 * dt), &out);
    let code = o.status.code();
    assert!(matches!(code, Some(0 | 3)), "exit {code:?} (134 = abort): {}", stderr(&o));
    let rows = std::fs::read_to_string(out.join("trace.csv")).unwrap().lines().count() as u64;
    assert_eq!(rows, most + 2, "header + steps + 1 samples");
    eprintln!("largest legal run: {most} steps at dt = {dt} in {:.1} s under a 2 GiB cap", started.elapsed().as_secs_f64());
    let _ = std::fs::remove_dir_all(&dir);
}

/// A SIGTERM while a run's files are being written (docs/reliability.md#6-files): after every
/// temporary was written and before the first rename, the signal removes them all and no
/// target appears; during the renames it waits for the last one, so the set is complete.
/// Either way no `.tmp-` file is left. (`ERGC_TEST_SIGNAL_AT` makes the command send itself
/// the signal at that point.)
#[cfg(unix)]
#[test]
fn a_sigterm_while_writing_leaves_all_files_or_none_and_no_temporaries() {
    use std::os::unix::process::ExitStatusExt as _;
    let dir = scratch("sigterm");
    let file = mission(&dir, "m.stl", &format!("{PLANT}simulate {{ dt = 0.01, horizon = 12 }}\nspec F[5, 10] in(goal)\n"));
    let files = |out: &Path| -> Vec<String> {
        let mut v: Vec<String> = std::fs::read_dir(out)
            .map(|d| d.map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).filter(|n| n != ".ergc-lock").collect())
            .unwrap_or_default();
        v.sort();
        v
    };
    let complete = {
        let out = dir.join("complete");
        let o = ergc(&["simulate", &file, "--out", out.to_str().unwrap()]);
        assert_eq!(status(&o), 0, "{}", stderr(&o));
        files(&out)
    };
    assert!(complete.len() >= 3 && complete.iter().all(|n| !n.contains(".tmp-")), "{complete:?}");
    for (point, expect_all) in [("temporaries", false), ("renaming", true)] {
        let out = dir.join(point);
        let o = std::process::Command::new(env!("CARGO_BIN_EXE_ergc"))
            .args(["simulate", &file, "--out", out.to_str().unwrap()])
            .env("NO_COLOR", "1")
            .env("ERGC_TEST_SIGNAL_AT", point)
            .output()
            .unwrap();
        let left = files(&out);
        assert!(left.iter().all(|n| !n.contains(".tmp-")), "{point}: temporaries left: {left:?}");
        if expect_all {
            assert_eq!(left, complete, "{point}: a signal during the renames left a partial set");
        } else {
            assert_eq!(o.status.signal(), Some(15), "{point}: not ended by the signal: {:?} {}", o.status, stderr(&o));
            assert!(left.is_empty(), "{point}: files of a killed run: {left:?}");
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_tiny_step_is_printed_as_it_was_written() {
    // dt = 1e-20 is 5·10¹⁸ steps of a 0.05 s horizon: E0408 names that dt, not `dt = 0` (the
    // six-decimal display rounded it away).
    let dir = scratch("tiny_dt");
    let file = mission(&dir, "m.stl", &format!("{PLANT}spec F[0, 0.05] in(goal)\nsimulate {{ dt = 1e-20, horizon = 0.05 }}\n"));
    let o = ergc(&["--message-format", "short", "check", &file]);
    let (code, err) = codes(&o);
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("error[E0408]") && err.contains("dt = 1e-20") && err.contains("5e18 steps"), "{err}");
}
