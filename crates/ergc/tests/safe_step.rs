//! The safe governor step (docs/method.md#the-safe-step): with the line search on the exactly
//! predicted state, Δ ≥ 0 at every sample and between samples.
//!
//! - `specs/paper/narrow_passage.stl` at agent input bounds 10, 3, 1 and gaps 0.4, 0.6, 1.0, 1.4:
//!   safe at every sample and between samples (Δ ≥ 0, clearance ≥ 0, no unsafe event).
//! - A property test over random LTI plants (random A, B, C with an LQR gain), governor gains,
//!   steps, input bounds and obstacle scenes: Δ ≥ 0 at every sample and every sub-sample; and
//!   the same with `lyapunov = optimized`, which must compile wherever identity does.

use ergc::check::CheckOptions;
use ergc::compile::{compile, Program};
use ergc::sim::erg::simulate;
use ergc::sim::trace::{EventKind, Trace};
use proptest::prelude::*;

fn front(text: &str, overrides: Vec<(String, f64)>) -> Option<(ergc::check::Mission, Program)> {
    let fe = ergc::pipeline::front_end(0, text, &CheckOptions { name: "safe_step".into(), overrides });
    let mission = fe.mission?;
    let (program, _) = compile(&mission).ok()?;
    Some((mission, program))
}

/// Every sample's Δ and the re-integrated Δ between samples are ≥ 0; returns (min at samples,
/// min between samples).
fn assert_safe_margin(program: &Program, trace: &Trace, what: &str) -> (f64, f64) {
    let min = trace.dsm.iter().copied().fold(f64::INFINITY, f64::min);
    assert!(min >= 0.0, "{what}: Δ = {min} < 0 at a sample");
    assert!(trace.find(EventKind::DsmNegative).is_none(), "{what}: {:?}", trace.find(EventKind::DsmNegative));
    let fine = ergc::report::fine_dsm(program, trace).expect("a governed run with a bounded Δ");
    assert!(fine.min >= 0.0, "{what}: Δ = {} < 0 between samples at {} s", fine.min, fine.at);
    (min, fine.min)
}

#[test]
fn narrow_passage_is_safe_at_every_sample_and_between_samples() {
    let spec = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../specs/paper/narrow_passage.stl")).unwrap();
    // The input terms of the default family (docs/method.md#dynamic-safety-margin) and of the
    // DSM's P alone (`input_margin = ellipsoid`).
    let ellipsoid = spec.replacen("governor {", "governor {\n    input_margin = ellipsoid", 1);
    assert_ne!(ellipsoid, spec);
    let mut shortened_somewhere = false;
    for (margin, text) in [("family", &spec), ("ellipsoid", &ellipsoid)] {
        for umax in [10.0, 3.0, 1.0] {
            for gap in [0.4, 0.6, 1.0, 1.4] {
                let what = format!("narrow_passage gap {gap} umax {umax} input_margin {margin}");
                let (mission, program) =
                    front(text, vec![("gap".into(), gap), ("umax".into(), umax)]).unwrap_or_else(|| panic!("{what}: compiles"));
                let trace = simulate(&program);
                assert!(!trace.stopped_early, "{what}: stopped early");
                let (min, fine) = assert_safe_margin(&program, &trace, &what);
                let report = ergc::report::report(&mission, text, &program, &trace, "erg", Default::default()).unwrap();
                assert!(report.verdict.safe, "{what}: {}", report.text());
                let c = report.continuous_clearance.as_ref().expect("obstacles");
                assert!(c.min >= 0.0, "{what}: clearance {} between samples", c.min);
                let short = trace.find(EventKind::StepShortened);
                shortened_somewhere |= short.is_some();
                eprintln!(
                    "| {umax} | {gap} | {:.4} | {fine:.4} | {:.3} | {} | {} |",
                    min,
                    c.min,
                    short.map_or("0".into(), |s| format!("{} (min λ {})", s.count, s.worst)),
                    report.verdict.summary
                );
            }
        }
    }
    // Not vacuous: the line search does shorten steps in this family (bound 3).
    assert!(shortened_somewhere);
}

/// A random planar LTI plant (n = 4, m = 2, p = 2, LQR gain), a governor, obstacles and a goal.
#[derive(Clone, Debug)]
struct Scene {
    a: Vec<f64>,
    b: Vec<f64>,
    c_mix: f64,
    u_max: Option<f64>,
    gain: f64,
    dt: f64,
    obstacles: Vec<(f64, f64, f64)>,
    goal: (f64, f64),
}

/// Scenes whose start (y = 0) is outside every obstacle (Δ₀ ≥ 0 is the induction's base case);
/// at least one obstacle is left.
fn scene() -> impl Strategy<Value = Scene> {
    (
        prop::collection::vec(-1.5..1.5f64, 16),
        prop::collection::vec(-2.0..2.0f64, 8),
        -0.5..0.5f64,
        prop::option::of(0.3..10.0f64),
        0.2..20.0f64,
        prop::sample::select(vec![0.01, 0.05, 0.1, 0.2]),
        prop::collection::vec((0.5..6.0f64, -3.0..3.0f64, 0.2..1.2f64), 1..5),
        (2.0..7.0f64, -3.0..3.0f64),
    )
        .prop_map(|(a, b, c_mix, u_max, gain, dt, obstacles, goal)| {
            let obstacles = obstacles.into_iter().filter(|(x, y, r)| (x * x + y * y).sqrt() > r + 0.05).collect();
            Scene { a, b, c_mix, u_max, gain, dt, obstacles, goal }
        })
        .prop_filter("an obstacle outside the start", |s| !s.obstacles.is_empty())
}

impl Scene {
    /// The mission text, with `governor { lyapunov = optimized }` when `optimized`.
    fn mission(&self, optimized: bool) -> String {
        let row = |r: &[f64]| format!("[{}]", r.iter().map(|v| format!("{v:.4}")).collect::<Vec<_>>().join(", "));
        let mat = |m: &[f64], cols: usize| format!("[{}]", m.chunks(cols).map(row).collect::<Vec<_>>().join(", "));
        let c = [1.0, 0.0, self.c_mix, 0.0, 0.0, 1.0, 0.0, self.c_mix];
        let mut s = format!(
            "plant linear {{\n  A = {}\n  B = {}\n  C = {}\n  lqr {{ Q = [[1,0,0,0],[0,1,0,0],[0,0,1,0],[0,0,0,1]]  R = [[1,0],[0,1]] }}\n  start = (0, 0, 0, 0)\n{}}}\n",
            mat(&self.a, 4),
            mat(&self.b, 2),
            mat(&c, 4),
            self.u_max.map_or(String::new(), |u| format!("  u_max = {u:.4}\n"))
        );
        let lyapunov = if optimized { ", lyapunov = optimized" } else { "" };
        s += &format!("governor {{ alpha = 1, u_max = 3, gain = {:.4}{lyapunov} }}\n", self.gain);
        s += &format!("simulate {{ dt = {}, horizon = 12 }}\n", self.dt);
        s += &format!("region goal = circle(({:.4}, {:.4}), 0.5)\n", self.goal.0, self.goal.1);
        for (j, (x, y, r)) in self.obstacles.iter().enumerate() {
            s += &format!("obstacle ob{j} = circle(({x:.4}, {y:.4}), {r:.4})\n");
        }
        s += "spec F[2, 12] in(goal)\n";
        s
    }
}

/// Δ ≥ 0 at every sample and between samples of `trace`.
fn margin_held(program: &Program, trace: &Trace, text: &str) -> Result<(), TestCaseError> {
    prop_assert!(trace.dsm[0] >= 0.0, "Δ₀ = {}\n{text}", trace.dsm[0]);
    let min = trace.dsm.iter().copied().fold(f64::INFINITY, f64::min);
    prop_assert!(min >= 0.0, "Δ = {min} at a sample\n{text}");
    let fine = ergc::report::fine_dsm(program, trace).expect("obstacles bound Δ");
    prop_assert!(fine.min >= 0.0, "Δ = {} between samples at {} s\n{text}", fine.min, fine.at);
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 96, ..ProptestConfig::default() })]

    /// With the safe step Δ ≥ 0 at every sample and sub-sample, on every plant the front end
    /// accepts (controllable, stabilisable by LQR, able to hold its output at rest).
    #[test]
    fn the_safe_step_keeps_the_margin_on_random_plants(scene in scene()) {
        let text = scene.mission(false);
        let Some((_, program)) = front(&text, vec![]) else {
            // Rejected plants (uncontrollable, no LQR solution, no equilibrium) are not runs.
            return Ok(());
        };
        let trace = simulate(&program);
        prop_assume!(trace.len() > 1);
        margin_held(&program, &trace, &text)?;
    }

    /// The same with `governor { lyapunov = optimized }` (docs/method.md#optimized-lyapunov-matrix):
    /// every plant that compiles with the identity P also compiles with the optimized one (the
    /// design and its certificate do not fail on n = 4), its P is a strict Lyapunov matrix with
    /// no brake above identity's, and Δ ≥ 0 at every sample and sub-sample.
    #[test]
    fn the_safe_step_keeps_the_margin_with_the_optimized_lyapunov_matrix(scene in scene()) {
        let identity = scene.mission(false);
        let Some((_, reference)) = front(&identity, vec![]) else {
            return Ok(());
        };
        let text = scene.mission(true);
        let fe = ergc::pipeline::front_end(0, &text, &CheckOptions { name: "safe_step".into(), overrides: vec![] });
        let mission = fe.mission.expect("the identity mission checks, so this one does");
        let program = match compile(&mission) {
            Ok((program, _)) => program,
            Err(e) => return Err(TestCaseError::fail(format!("identity compiles, optimized does not: {e:?}\n{text}"))),
        };
        let design = program.plant.lyapunov_design.as_ref().expect("a design record");
        prop_assert!(design.lyapunov_max_eigenvalue < 0.0);
        prop_assert_eq!(&design.reference_p.data, &reference.plant.p_matrix.data);
        let slack = 2e-3;
        prop_assert!(design.obstacle_brake.optimized <= design.obstacle_brake.reference * (1.0 + slack) + 1e-9, "{design:?}");
        prop_assert!(design.input_brake.optimized <= design.input_brake.reference * (1.0 + slack) + 1e-9, "{design:?}");
        let trace = simulate(&program);
        prop_assume!(trace.len() > 1);
        margin_held(&program, &trace, &text)?;
    }
}
