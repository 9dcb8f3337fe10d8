//! `ergc tune`: the gradient check, the tuning outputs (tune.csv and the four SVG panels of the
//! paper's Figure 2) under the same `--out`/`--force` rules as `simulate`, and its diagnostics.

use std::path::{Path, PathBuf};
mod common;

use common::{ergc, status};

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn scratch(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("tune").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.parent().unwrap()).unwrap();
    dir
}

/// The relative error printed by `--check-gradient`.
fn relative_error(stdout: &str) -> f64 {
    let tail = stdout.split("relative error = ").nth(1).expect("a relative error line");
    tail.split_whitespace().next().unwrap().parse().unwrap()
}

#[test]
fn check_gradient_on_the_paper_mission_first_10_s() {
    let o = ergc(&["tune", "specs/paper/double_integrator.stl", "--check-gradient", "--horizon", "10"]);
    assert_eq!(status(&o), 0, "{}", text(&o.stderr));
    let out = text(&o.stdout);
    assert!(out.contains("kp") && out.contains("kd"), "{out}");
    assert!(relative_error(&out) <= 1e-4, "{out}");
}

#[test]
fn check_gradient_on_the_integrator_chain_example() {
    let o = ergc(&["tune", "specs/examples/integrator_chain.stl", "--check-gradient"]);
    assert_eq!(status(&o), 0, "{}", text(&o.stderr));
    let out = text(&o.stdout);
    assert!(out.contains("gains[2]"), "{out}");
    assert!(relative_error(&out) <= 1e-4, "{out}");
}

#[test]
fn tune_writes_the_table_csv_and_four_plots_and_respects_force() {
    let dir = scratch("chain");
    let d = dir.to_str().unwrap();
    let o = ergc(&["tune", "specs/examples/integrator_chain.stl", "--iterations", "3", "--out", d]);
    assert_eq!(status(&o), 0, "{}", text(&o.stderr));
    let out = text(&o.stdout);
    assert!(out.contains("loss") && out.contains("satisfied"), "{out}");
    let csv = std::fs::read_to_string(dir.join("tune.csv")).unwrap();
    let mut lines = csv.lines();
    assert_eq!(lines.next().unwrap(), "iteration,gains[0],gains[1],gains[2],loss,dsm_mean,t_g,t_a,gap,dsm_min,satisfied,safe,halvings");
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), 4, "{csv}");
    // The loss column decreases over these three steps (a claim measured on this example).
    let loss: Vec<f64> = rows.iter().map(|r| r.split(',').nth(4).unwrap().parse().unwrap()).collect();
    assert!(loss[3] < loss[0], "{loss:?}");
    for svg in ["loss.svg", "dsm_mean.svg", "completion.svg", "dsm_first_last.svg"] {
        let s = std::fs::read_to_string(dir.join(svg)).unwrap();
        assert!(s.starts_with("<svg") && s.contains("</svg>"), "{svg}");
    }
    // A second run without --force must not overwrite, and must say so.
    std::fs::write(dir.join("tune.csv"), "mine").unwrap();
    let again = ergc(&["tune", "specs/examples/integrator_chain.stl", "--iterations", "1", "--out", d]);
    assert_ne!(status(&again), 0);
    assert!(text(&again.stderr).contains("--force"), "{}", text(&again.stderr));
    assert_eq!(std::fs::read_to_string(dir.join("tune.csv")).unwrap(), "mine");
    let forced = ergc(&["tune", "specs/examples/integrator_chain.stl", "--iterations", "1", "--out", d, "--force"]);
    assert_eq!(status(&forced), 0, "{}", text(&forced.stderr));
    assert_eq!(std::fs::read_to_string(dir.join("tune.csv")).unwrap().lines().count(), 3);
}

#[test]
fn bad_options_and_parameters_get_codes() {
    let o = ergc(&["tune", "specs/examples/integrator_chain.stl", "--step", "0", "--no-write"]);
    assert_eq!(status(&o), 2);
    assert!(text(&o.stderr).contains("E0424"), "{}", text(&o.stderr));
    let o = ergc(&["tune", "specs/examples/integrator_chain.stl", "--check-gradient", "--fd-step", "0"]);
    assert_eq!(status(&o), 2);
    assert!(text(&o.stderr).contains("E0424"), "{}", text(&o.stderr));

    let dir = scratch("bad");
    std::fs::create_dir_all(&dir).unwrap();
    let src = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../specs/examples/integrator_chain.stl")).unwrap();
    let file = dir.join("unknown.stl");
    std::fs::write(&file, src.replace("simulate {", "tune { params = (gains, kp) }\nsimulate {")).unwrap();
    let o = ergc(&["tune", file.to_str().unwrap(), "--no-write"]);
    assert_eq!(status(&o), 1);
    let err = text(&o.stderr);
    assert!(err.contains("E0209") && err.contains("gains") && err.contains("unknown.stl"), "{err}");

    let o = ergc(&["tune", "specs/examples/linear_lqr.stl", "--no-write"]);
    assert_eq!(status(&o), 1);
    assert!(text(&o.stderr).contains("E0420"), "{}", text(&o.stderr));
}

/// A quadrotor's reference-model gains (kp, kd) are tuned on the ERG loop of its reference model;
/// the sensitivities are exact there too (measured 8.3e-9 over the first 10 s).
#[test]
fn check_gradient_on_the_quadrotor_reference_loop() {
    let o = ergc(&["tune", "specs/paper/quadrotor.stl", "--check-gradient", "--horizon", "10"]);
    assert_eq!(status(&o), 0, "{}", text(&o.stderr));
    let out = text(&o.stdout);
    assert!(out.contains("kp") && out.contains("kd"), "{out}");
    assert!(relative_error(&out) <= 1e-4, "{out}");
}

/// The reference result of docs/results-tune.md: 20 iterations on the paper mission. The loss
/// falls at every iteration, from 3.8567 to 0.8317 at the best iterate (20); the mean Δ and min Δ
/// rise; t_a stays at the start of goal2's window (30 s) — the part that does not go the paper's
/// way is asserted too.
#[test]
fn paper_mission_twenty_iterations_as_documented() {
    use ergc::check::CheckOptions;
    use ergc::tune::{tune, TuneOptions};
    let src = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../specs/paper/double_integrator.stl")).unwrap();
    let fe = ergc::pipeline::front_end(0, &src, &CheckOptions { name: "double_integrator".into(), overrides: vec![] });
    let m = fe.mission.expect("the paper mission checks");
    let r = tune(&m, &TuneOptions { iterations: 20, step: 0.05, from_unsafe: false, force_gradient: false, line_search: true }, |_| {})
        .unwrap();
    assert_eq!(r.iterations.len(), 21);
    assert_eq!(r.stopped, None);
    let loss: Vec<f64> = r.iterations.iter().map(|i| i.loss).collect();
    let rose: Vec<usize> = (1..loss.len()).filter(|&k| loss[k] > loss[k - 1]).collect();
    assert!(rose.is_empty(), "{rose:?} {loss:?}");
    let round = |v: f64| (v * 1e4).round() / 1e4;
    assert_eq!(r.best, 20);
    assert_eq!((round(loss[0]), round(loss[20])), (3.8567, 0.8317));
    let (first, best) = (&r.iterations[0], &r.iterations[20]);
    assert_eq!((round(best.theta[0]), round(best.theta[1])), (-10.8643, -1.9458));
    assert!(best.dsm_mean > first.dsm_mean && best.dsm_min > first.dsm_min);
    assert!(r.iterations.iter().all(|i| i.t_a == Some(30.0) && i.satisfied && i.safe && i.halvings == 0));
}

/// `tune --write FILE` writes the mission with the best iterate's gains (the `best:` line), the
/// file checks and reads back those gains, its comments are kept, and an existing file is
/// replaced only with --force.
#[test]
fn tune_write_gives_a_mission_with_the_best_gains() {
    let dir = scratch("write");
    std::fs::create_dir_all(&dir).unwrap();
    let target = dir.join("tuned.stl");
    let t = target.to_str().unwrap();
    let o = ergc(&["tune", "specs/examples/integrator_chain.stl", "--iterations", "3", "--no-write", "--write", t]);
    assert_eq!(status(&o), 0, "{}", text(&o.stderr));
    let out = text(&o.stdout);
    let best = out.lines().find(|l| l.starts_with("best: iteration ")).expect("a best line");
    // The table marks the same iterate.
    let it: usize = best["best: iteration ".len()..].split_whitespace().next().unwrap().parse().unwrap();
    assert!(out.lines().any(|l| l.trim_start().starts_with(&format!("{it}*"))), "{out}");
    let written = std::fs::read_to_string(&target).unwrap();
    assert!(written.contains("// A jerk-controlled point in the plane"), "{written}");
    // Only the file asked for is left in its folder (no lock file, no temporary).
    let left: Vec<String> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    assert_eq!(left, ["tuned.stl"]);
    // The gains in the file are the best line's (to its 4 decimals).
    let gains_line = written.lines().find(|l| l.trim_start().starts_with("gains")).unwrap();
    let inside = gains_line.split('(').nth(1).unwrap().split(')').next().unwrap();
    let file_gains: Vec<f64> = inside.split(',').map(|v| v.trim().parse().unwrap()).collect();
    for (i, g) in file_gains.iter().enumerate() {
        let printed: f64 = best.split(&format!("gains[{i}] = ")).nth(1).unwrap().split(',').next().unwrap().trim().parse().unwrap();
        assert!((g - printed).abs() <= 5e-5, "{g} vs {printed}: {best}");
    }
    let check = ergc(&["check", t]);
    assert_eq!(status(&check), 0, "{}", text(&check.stderr));
    // Not over an existing file without --force.
    let again = ergc(&["tune", "specs/examples/integrator_chain.stl", "--iterations", "1", "--no-write", "--write", t]);
    assert_ne!(status(&again), 0);
    assert!(text(&again.stderr).contains("E0106"), "{}", text(&again.stderr));
    assert_eq!(std::fs::read_to_string(&target).unwrap(), written);
}

/// A run the gains do not move smoothly (one that leans on slack and chatters): the gradient check at the start
/// refuses to tune (E0429, naming a gain and both numbers); `--force-gradient` tunes with W0429.
#[test]
fn a_gradient_that_does_not_match_the_loss_is_refused_unless_forced() {
    let o = common::ergc(&["tune", "specs/examples/double_integrator_min_norm.stl", "--no-write", "--iterations", "1"]);
    assert_eq!(common::status(&o), 1);
    let err = common::stderr(&o);
    assert!(err.contains("error[E0429]") && err.contains("by the sensitivities") && err.contains("by central differences"), "{err}");
    let o = common::ergc(&["tune", "specs/examples/double_integrator_min_norm.stl", "--no-write", "--iterations", "1", "--force-gradient"]);
    assert_eq!(common::status(&o), 0, "{}", common::stderr(&o));
    assert!(common::stderr(&o).contains("warning[W0429]"), "{}", common::stderr(&o));
    // A smooth run passes the check and tunes without either.
    let o = common::ergc(&["tune", "specs/paper/double_integrator.stl", "--no-write", "--iterations", "1"]);
    assert_eq!(common::status(&o), 0);
    assert!(!common::stderr(&o).contains("0429"));
}

/// W0423 and W0424 say what the table alone does not: the paper mission's loss still falls at
/// iteration 3 (and more iterations, the help's edit, lower it), and after 20 iterations the
/// tuned gains need about twice the input (checked against the traces' own |u|).
#[test]
fn a_loss_still_falling_and_an_input_that_grew_are_said() {
    use ergc::check::CheckOptions;
    use ergc::tune::{tune, TuneOptions};
    let src = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../specs/paper/double_integrator.stl")).unwrap();
    let fe = ergc::pipeline::front_end(0, &src, &CheckOptions { name: "double_integrator".into(), overrides: vec![] });
    let m = fe.mission.expect("the paper mission checks");
    let run = |iterations| {
        tune(&m, &TuneOptions { iterations, step: 0.05, from_unsafe: false, force_gradient: false, line_search: true }, |_| {}).unwrap()
    };
    let codes = |r: &ergc::tune::TuneResult| r.warnings().iter().map(|d| d.code.to_string()).collect::<Vec<_>>();
    let three = run(3);
    assert!(codes(&three).contains(&"W0423".to_string()), "{:?}", codes(&three));
    let six = run(6);
    assert!(six.best_iterate().loss < three.best_iterate().loss, "more iterations lower the loss, as W0423's help says");
    let twenty = run(20);
    let peak = |t: &ergc::sim::trace::Trace| t.u.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
    let ratio = peak(&twenty.best_run.0) / peak(&twenty.first.0);
    let w = twenty.warnings().into_iter().find(|d| d.code.to_string() == "W0424").expect("W0424");
    assert!(ratio >= ergc::tune::INPUT_GROWTH && w.message.contains(&format!("{ratio:.2}×")), "{ratio} {}", w.message);
    // Not said when the input did not grow: three iterations barely change it.
    let small = peak(&three.best_run.0) / peak(&three.first.0);
    assert_eq!(codes(&three).contains(&"W0424".to_string()), small >= ergc::tune::INPUT_GROWTH);
}

/// `ergc tune` on a bounded mission whose gains the checker chooses (`kp = auto, kd = auto`,
/// docs/method.md#automatic-gains): it tunes from the chosen gains, and `--write` gives a file
/// with numbers for both that checks.
#[test]
fn tune_starts_from_auto_gains_and_writes_numbers() {
    let dir = scratch("auto");
    std::fs::create_dir_all(&dir).unwrap();
    let spec = dir.join("auto.stl");
    std::fs::write(
        &spec,
        "plant double_integrator { kp = auto, kd = auto, start = (0, 0), u_max = 1 }\nsimulate { dt = 0.02, horizon = 30 }\nregion goal = circle((4, 0), 0.5)\nspec F[0, 25] in(goal)\n",
    )
    .unwrap();
    let compiled = ergc(&["compile", spec.to_str().unwrap(), "--emit", "text"]);
    assert_eq!(status(&compiled), 0, "{}", text(&compiled.stderr));
    let listing = text(&compiled.stdout);
    assert!(listing.contains("K from auto") && listing.contains("gains auto"), "{listing}");
    let target = dir.join("tuned.stl");
    let o = ergc(&[
        "tune",
        spec.to_str().unwrap(),
        "--iterations",
        "2",
        "--no-write",
        "--write",
        target.to_str().unwrap(),
        "--out",
        dir.join("out").to_str().unwrap(),
    ]);
    assert_eq!(status(&o), 0, "{}", text(&o.stderr));
    let written = std::fs::read_to_string(&target).unwrap();
    assert!(!written.contains("auto"), "{written}");
    let check = ergc(&["check", target.to_str().unwrap()]);
    assert_eq!(status(&check), 0, "{}", text(&check.stderr));
}

/// The missions under specs/paper and specs/examples that `ergc tune` refuses at its gradient
/// check (E0429), each for a reason docs/method.md#tuning gives: a run that leans on slack and
/// chatters (double_integrator_min_norm), one that diverges (hocbf_runaway_chain), one that
/// follows the guide through the rail's stages (linear_rail), an event on a sample boundary when
/// goal 2's window opens (narrow_passage), and a start where κ is a repeated eigenvalue the
/// gains split (linear_gain, a kink). A change to this list is a change to what
/// tune accepts, and is made here on purpose.
const REFUSED_AT_THE_GRADIENT_CHECK: [&str; 5] = [
    "specs/examples/double_integrator_min_norm.stl",
    "specs/examples/hocbf_runaway_chain.stl",
    "specs/examples/linear_gain.stl",
    "specs/examples/linear_rail.stl",
    "specs/paper/narrow_passage.stl",
];

/// Every spec under specs/paper and specs/examples (found on disk, so a new one is covered):
/// either `ergc tune` accepts it and `--check-gradient` agrees to ≤ 1e-4 relative at relative
/// steps 1e-6 and 1e-7, or tune refuses it with a code: E0429 at the gradient check (and the
/// check then really disagrees, or finds a kink), or a mission it cannot tune at all (E0412 no
/// plant, E0420 an LQR gain, E0428 an optimized P).
#[test]
fn check_gradient_on_every_spec_tune_accepts() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut specs: Vec<String> = Vec::new();
    for dir in ["specs/paper", "specs/examples"] {
        for entry in std::fs::read_dir(root.join(dir)).unwrap() {
            let name = entry.unwrap().file_name().to_string_lossy().into_owned();
            if name.ends_with(".stl") {
                specs.push(format!("{dir}/{name}"));
            }
        }
    }
    specs.sort();
    let (mut accepted, mut refused, mut table) = (0, Vec::new(), String::new());
    for spec in &specs {
        let o = ergc(&["tune", spec, "--no-write", "--iterations", "1"]);
        if status(&o) == 0 {
            accepted += 1;
            for step in ["1e-6", "1e-7"] {
                let c = ergc(&["tune", spec, "--check-gradient", "--fd-step", step]);
                assert_eq!(status(&c), 0, "{spec}: {}", text(&c.stderr));
                let out = text(&c.stdout);
                let e = relative_error(&out);
                table.push_str(&format!("{spec} {step}: {e:e}\n"));
                assert!(e <= 1e-4 && !out.contains("kink"), "{spec} at relative step {step}: {out}");
            }
            continue;
        }
        let err = text(&o.stderr);
        if err.contains("error[E0429]") {
            refused.push(spec.clone());
            let c = ergc(&["tune", spec, "--check-gradient"]);
            let out = text(&c.stdout);
            assert!(relative_error(&out) > 1e-4 || out.contains("kink"), "{spec} is refused, but its check agrees: {out}");
        } else {
            assert!(
                ["error[E0412]", "error[E0420]", "error[E0428]"].iter().any(|c| err.contains(c)),
                "{spec}: refused without a known code: {err}"
            );
        }
    }
    assert_eq!(refused, REFUSED_AT_THE_GRADIENT_CHECK, "{table}");
    assert!(accepted >= 20, "{accepted} accepted\n{table}");
    eprintln!("{table}");
}
