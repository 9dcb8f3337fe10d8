//! `governor { lyapunov = optimized }` (docs/method.md#optimized-lyapunov-matrix) on the
//! narrow passage of `specs/paper/narrow_passage.stl`:
//!
//! - the optimized program is safe at every sample and between samples (Δ ≥ 0, clearance ≥ 0)
//!   at agent bound 3 and gaps 0.6 and 1.0, and its brakes are no larger than identity's, whose
//!   P is its design's reference;
//! - `specs/examples/narrow_passage_optimized.stl` is the paper scene with that one line more;
//! - `ergc tune` refuses an optimized mission (E0428);
//! - `table` (ignored) prints the identity-against-optimized table of
//!   docs/results-hocbf.md#optimized-lyapunov-matrix:
//!   `cargo test --release -p ergc --test lyapunov -- --ignored --nocapture table`.

use ergc::check::typed::{Controller, Lyapunov};
use ergc::pipeline::{load, simulate, LoadOptions, Loaded};
use ergc::sim::trace::EventKind;

fn paper_scene() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../specs/paper/narrow_passage.stl")).unwrap()
}

fn optimized_scene() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../specs/examples/narrow_passage_optimized.stl")).unwrap()
}

fn loaded(text: &str, gap: f64, umax: f64) -> Loaded {
    let options = LoadOptions {
        name: "lyapunov".into(),
        overrides: vec![("gap".into(), gap), ("umax".into(), umax)],
        controller: Some(Controller::Erg),
        ..LoadOptions::default()
    };
    load(0, text, &options).unwrap_or_else(|d| panic!("gap {gap}, umax {umax}: does not load: {d:?}"))
}

/// The lines of a spec that are not comments, without trailing comments and blank lines.
fn code_lines(text: &str) -> Vec<String> {
    text.lines().map(|l| l.split("//").next().unwrap_or("").trim_end().to_string()).filter(|l| !l.trim().is_empty()).collect()
}

#[test]
fn the_example_is_the_paper_scene_with_the_optimized_lyapunov_matrix() {
    let paper = code_lines(&paper_scene());
    let optimized: Vec<String> = code_lines(&optimized_scene());
    let extra: Vec<&String> = optimized.iter().filter(|l| l.trim().starts_with("lyapunov")).collect();
    assert_eq!(extra.len(), 1, "{extra:?}");
    assert_eq!(extra[0].split_whitespace().collect::<Vec<_>>(), ["lyapunov", "=", "optimized"]);
    let rest: Vec<String> = optimized.into_iter().filter(|l| !l.trim().starts_with("lyapunov")).collect();
    assert_eq!(rest, paper);
}

#[test]
fn optimized_narrow_passage_is_safe_and_brakes_less_than_identity() {
    for gap in [0.6, 1.0] {
        let what = format!("narrow_passage gap {gap} umax 3");
        let identity = loaded(&paper_scene(), gap, 3.0);
        let optimized = loaded(&optimized_scene(), gap, 3.0);
        let (pi, po) = (&identity.program.plant, &optimized.program.plant);
        assert_eq!(pi.lyapunov, Lyapunov::Identity);
        assert_eq!(po.lyapunov, Lyapunov::Optimized);
        assert!(pi.lyapunov_design.is_none());
        let design = po.lyapunov_design.as_ref().expect("an optimized program records its design");
        // The design started from identity's P, and its reference brakes are identity's.
        assert_eq!(design.reference_p.data, pi.p_matrix.data);
        assert_eq!(design.reference_input_kappa, pi.input_kappa);
        assert!((design.reference_kappa - pi.kappa).abs() < 1e-15);
        // No brake is larger; the input brake is far smaller (69.5 → 1.85 for these gains).
        assert!(design.input_brake.optimized <= design.input_brake.reference, "{design:?}");
        assert!(design.obstacle_brake.optimized <= design.obstacle_brake.reference, "{design:?}");
        assert!(design.input_brake.optimized < 0.05 * design.input_brake.reference, "{design:?}");
        // ... and the obstacle brake is not below the Cauchy–Schwarz floor no P can beat.
        assert!(design.obstacle_brake.optimized >= design.obstacle_floor * (1.0 - 1e-9), "{design:?}");
        // The stored P is a strict Lyapunov matrix of the closed loop.
        assert!(design.lyapunov_max_eigenvalue < 0.0);

        let run = simulate(&optimized, Controller::Erg).unwrap_or_else(|e| panic!("{what}: {e}"));
        let trace = &run.trace;
        assert!(!trace.stopped_early, "{what}: stopped early");
        let min = trace.dsm.iter().copied().fold(f64::INFINITY, f64::min);
        assert!(min >= 0.0, "{what}: Δ = {min} < 0 at a sample");
        assert!(trace.find(EventKind::DsmNegative).is_none(), "{what}");
        let fine = ergc::report::fine_dsm(&optimized.program, trace).expect("a governed run with a bounded Δ");
        assert!(fine.min >= 0.0, "{what}: Δ = {} < 0 between samples at {} s", fine.min, fine.at);
        let report = &run.report;
        assert!(report.verdict.safe, "{what}: {}", report.text());
        let c = report.continuous_clearance.as_ref().expect("obstacles");
        assert!(c.min >= 0.0, "{what}: clearance {} between samples", c.min);
        // Δ is evaluated with the compiled P: recompute it at a mid-run sample.
        let k = trace.t.len() / 2;
        let x: Vec<f64> = trace.x.iter().map(|col| col[k]).collect();
        let g: Vec<f64> = trace.g.iter().map(|col| col[k]).collect();
        let n = po.n;
        let xbar: Vec<f64> = (0..n).map(|i| (0..po.p).map(|j| po.mx.data[i * po.p + j] * g[j]).sum()).collect();
        let e: Vec<f64> = (0..n).map(|i| x[i] - xbar[i]).collect();
        let v: f64 = (0..n).map(|i| (0..n).map(|j| e[i] * po.p_matrix.data[i * n + j] * e[j]).sum::<f64>()).sum();
        assert!((v - trace.v[k]).abs() <= 1e-9 * (1.0 + v), "{what}: V {v} vs the trace's {}", trace.v[k]);
    }
}

#[test]
fn tune_refuses_the_optimized_lyapunov_matrix() {
    let mission = loaded(&optimized_scene(), 0.6, 3.0).mission;
    let err = ergc::tune::Parameters::of(&mission).expect_err("E0428");
    let d = err.diagnostic(&mission);
    assert_eq!(d.code.as_str(), "E0428");
    assert!(d.help.as_deref().is_some_and(|h| h.contains("lyapunov = identity")), "{d:?}");
    // The identity scene is tunable.
    assert!(ergc::tune::Parameters::of(&loaded(&paper_scene(), 0.6, 3.0).mission).is_ok());
}

/// One row of the table: goal-1 time, t_a, success, slack (max and samples), min Δ.
fn row(l: &Loaded) -> String {
    let run = simulate(l, Controller::Erg).expect("runs");
    let r = &run.report;
    let goal1 = r.agent.conjuncts.first().and_then(|c| c.first_time);
    let time = |t: Option<f64>| t.map_or("never".to_string(), |t| format!("{t:.2}"));
    let success = r.verdict.safe && r.verdict.satisfied;
    let slack = if r.slack.samples == 0 { "0".to_string() } else { format!("{:.2} ({})", r.slack.max, r.slack.samples) };
    let dsm = r.dsm.as_ref().map_or("-".to_string(), |d| format!("{:.3}", d.min));
    format!("{} | {} | {} | {slack} | {dsm}", time(goal1), time(r.completion.t_a), if success { "**yes**" } else { "no" })
}

#[test]
#[ignore]
fn table() {
    let (paper, optimized) = (paper_scene(), optimized_scene());
    for umax in [10.0, 3.0, 1.0] {
        let l = loaded(&optimized, 0.6, umax);
        let d = l.program.plant.lyapunov_design.as_ref().unwrap();
        println!(
            "\n### u_max = {umax}: input brake {:.2} → {:.3}, obstacle brake {:.4} → {:.4} (floor {:.4})\n",
            d.input_brake.reference, d.input_brake.optimized, d.obstacle_brake.reference, d.obstacle_brake.optimized, d.obstacle_floor
        );
        println!("| gap | identity: goal 1 | t_a | success | slack max (samples) | min Δ | optimized: goal 1 | t_a | success | slack max (samples) | min Δ |");
        println!("|---|---|---|---|---|---|---|---|---|---|---|");
        for gap in [0.4, 0.6, 0.8, 1.0, 1.2, 1.4, 1.6, 1.8, 2.0] {
            println!("| {gap} | {} | {} |", row(&loaded(&paper, gap, umax)), row(&loaded(&optimized, gap, umax)));
        }
    }
}
