//! End-to-end checks of compile + simulate + report on the paper mission.

use ergc::check::CheckOptions;
use ergc::compile::{compile, Program};
use ergc::sim::erg::simulate;
use ergc::sim::trace::{EventKind, Trace};

fn paper() -> (ergc::check::Mission, Program, String) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../specs/paper/double_integrator.stl");
    let text = std::fs::read_to_string(path).unwrap();
    let fe = ergc::pipeline::front_end(0, &text, &CheckOptions { name: "double_integrator".into(), overrides: vec![] });
    let mission = fe.mission.expect("the paper mission checks");
    let (program, _warnings) = compile(&mission).expect("the paper mission compiles");
    (mission, program, text)
}

fn run() -> (ergc::check::Mission, Program, Trace, String) {
    let (m, p, text) = paper();
    let t = simulate(&p);
    (m, p, t, text)
}

#[test]
fn paper_mission_is_safe_and_satisfied() {
    let (mission, program, trace, text) = run();
    assert_eq!(trace.len(), program.simulate.steps + 1);
    assert!(!trace.stopped_early);
    // Δ ≥ 0 and agent clearance ≥ 0 at every sample.
    assert!(trace.dsm.iter().all(|d| *d >= 0.0), "min Δ {}", trace.dsm.iter().cloned().fold(f64::INFINITY, f64::min));
    for c in &trace.clearance {
        assert!(c.iter().all(|v| *v >= 0.0));
    }
    assert!(trace.find(EventKind::QpFailed).is_none());
    assert!(trace.find(EventKind::Collision).is_none());
    let report = ergc::report::report(&mission, &text, &program, &trace, "erg", Default::default()).unwrap();
    assert!(report.verdict.safe && report.verdict.satisfied, "{}", report.text());
    let t_a = report.completion.t_a.unwrap();
    assert!((30.0..=80.0).contains(&t_a));
}

/// A clearance or Δ that is not a finite number is unknown, never large: the same safe run with
/// one clearance sample made +∞ (an overflowed distance) or NaN is reported unsafe with E0504,
/// and the text never says "safe".
#[test]
fn a_non_finite_margin_is_never_safe() {
    let (mission, program, trace, text) = run();
    for (column, bad) in [(0, f64::INFINITY), (0, f64::NAN), (usize::MAX, f64::INFINITY)] {
        let mut t = trace.clone();
        match t.clearance.get_mut(column) {
            Some(c) => c[100] = bad,
            None => t.dsm[100] = bad,
        }
        let report = ergc::report::report(&mission, &text, &program, &t, "erg", Default::default()).unwrap();
        assert!(!report.verdict.safe, "{}", report.text());
        assert!(report.events.iter().any(|e| e.code == ergc::diagnostics::Code::E0504), "{}", report.text());
        assert!(report.text().contains("UNSAFE"), "{}", report.text());
    }
}

/// ‖Cx − g‖² ≤ κ V along the whole run (docs/method.md#erratum-1-kappa), so Δ ≥ 0 implies the agent
/// is no farther from g than d_s.
#[test]
fn tracking_error_is_bounded_by_kappa_v() {
    let (_, program, trace, _) = run();
    for k in 0..trace.len() {
        let e2: f64 = (0..program.plant.p).map(|i| (trace.y[i][k] - trace.g[i][k]).powi(2)).sum();
        assert!(e2 <= program.plant.kappa * trace.v[k] * (1.0 + 1e-9) + 1e-15, "sample {k}");
        if trace.dsm[k] >= 0.0 {
            assert!(e2.sqrt() <= trace.governor_clearance[k] + 1e-9);
        }
    }
}

/// The exact discretisation (augmented matrix exponential, g held over each step) equals a fine
/// RK4 integration of ẋ = Ax + B(K(x − x̄_g) + ū_g) with the recorded g, to 1e-9.
#[test]
fn exact_discretisation_matches_fine_rk4() {
    let (_, program, trace, _) = run();
    let pl = &program.plant;
    let (n, p) = (pl.n, pl.p);
    let a = pl.a.to_dmatrix();
    let b = pl.b.to_dmatrix();
    let k = pl.k.to_dmatrix();
    let mx = pl.mx.to_dmatrix();
    let mu = pl.mu.to_dmatrix();
    let mut x = nalgebra::DVector::from_column_slice(&pl.x0);
    let dt = program.simulate.dt;
    let sub = 200;
    let h = dt / sub as f64;
    for step in 0..2000.min(trace.len() - 1) {
        let g = nalgebra::DVector::from_iterator(p, (0..p).map(|i| trace.g[i][step]));
        let f = |x: &nalgebra::DVector<f64>| &a * x + &b * (&k * (x - &mx * &g) + &mu * &g);
        for _ in 0..sub {
            let k1 = f(&x);
            let k2 = f(&(&x + &k1 * (h / 2.0)));
            let k3 = f(&(&x + &k2 * (h / 2.0)));
            let k4 = f(&(&x + &k3 * h));
            x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        }
        for i in 0..n {
            let exact = trace.x[i][step + 1];
            assert!((x[i] - exact).abs() <= 1e-9 * (1.0 + exact.abs()), "step {step}, x{i}: rk4 {} exact {exact}", x[i]);
        }
    }
}

/// The same mission gives byte-identical trace.csv and report.json apart from `timing`.
#[test]
fn runs_are_deterministic() {
    let (mission, program, text) = paper();
    let outputs: Vec<(String, String)> = (0..2)
        .map(|_| {
            let trace = simulate(&program);
            let report = ergc::report::report(&mission, &text, &program, &trace, "erg", Default::default()).unwrap();
            (ergc::report::csv::trace_csv(&program, &trace), serde_json::to_string(&report).unwrap())
        })
        .collect();
    assert_eq!(outputs[0], outputs[1]);
}

/// Clarabel and the exact solver drive the same closed loop.
#[test]
fn clarabel_and_exact_solvers_agree_on_the_paper_run() {
    let (_, mut program, _) = paper();
    program.simulate.steps = 500;
    let exact = simulate(&program);
    program.governor.solver = ergc::check::typed::Solver::Clarabel;
    let clarabel = simulate(&program);
    assert!(clarabel.find(EventKind::QpFailed).is_none(), "{:?}", clarabel.events);
    for k in 0..exact.len() {
        for i in 0..2 {
            assert!((exact.g[i][k] - clarabel.g[i][k]).abs() < 1e-5, "sample {k}: {} vs {}", exact.g[i][k], clarabel.g[i][k]);
        }
    }
}

/// A quadrotor whose attitude loop is too weak for its reference model tumbles; its body rate
/// diverges, and the run fails (E0508) instead of flying on to a "safe" verdict kilometres away.
#[test]
fn a_diverging_vehicle_fails_the_run() {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../specs/paper/quadrotor.stl")).unwrap();
    let weak = text
        .replace("kR      = 8.81", "kR      = 0.3")
        .replace("kOmega  = 2.54", "kOmega  = 0.1")
        .replace("kp      = -6 ", "kp      = -12 ");
    assert_ne!(weak, text);
    let loaded = ergc::pipeline::load(0, &weak, &Default::default()).expect("compiles");
    let run = ergc::pipeline::simulate(&loaded, ergc::check::typed::Controller::Erg).expect("runs");
    assert!(!run.report.verdict.safe && run.report.verdict.satisfaction == "failed", "{}", run.report.text());
    assert!(run.report.events.iter().any(|e| e.code.as_str() == "E0508"), "{}", run.report.text());
}
