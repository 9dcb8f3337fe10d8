//! The safe governor step (docs/method.md#the-safe-step) measured on the paper mission over a
//! grid of steps `dt` and governor gains `k_g`: with the line search on the predicted state Δ ≥ 0
//! at every sample, however large the step, and the shortened steps (W0503) are reported.

use ergc::check::CheckOptions;
use ergc::compile::compile;
use ergc::sim::erg::simulate;
use ergc::sim::trace::{EventKind, Trace};

fn run(dt: f64, gain: Option<f64>) -> Trace {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../specs/paper/double_integrator.stl");
    let mut text = std::fs::read_to_string(path)
        .unwrap()
        .replace("simulate { dt = 0.01, horizon = 80 }", &format!("simulate {{ dt = {dt}, horizon = 80 }}"));
    if let Some(k) = gain {
        text = text.replace("    slack_weight = 1e3\n", &format!("    slack_weight = 1e3\n    gain = {k}\n"));
    }
    let fe = ergc::pipeline::front_end(0, &text, &CheckOptions { name: "step".into(), overrides: vec![] });
    let mission = fe.mission.unwrap_or_else(|| panic!("dt {dt}, gain {gain:?}: {:?}", fe.diagnostics));
    let (program, _) = compile(&mission).expect("compiles");
    simulate(&program)
}

#[test]
fn the_line_search_keeps_the_margin_over_steps_and_gains() {
    let mut shortened = 0;
    for dt in [0.01, 0.05, 0.1, 0.2, 0.4] {
        for gain in [None, Some(10.0), Some(50.0)] {
            let trace = run(dt, gain);
            let w = trace.find(EventKind::StepShortened);
            let min_dsm = trace.dsm.iter().copied().fold(f64::INFINITY, f64::min);
            eprintln!(
                "| {dt} | {} | {} | {} | {:.4} |",
                gain.map_or("default (1)".to_string(), |k| k.to_string()),
                w.map_or("0".to_string(), |w| format!("{} (first {:.2} s)", w.count, w.first_time)),
                w.map_or("1".to_string(), |w| format!("{}", w.worst)),
                min_dsm,
            );
            assert!(min_dsm >= 0.0, "dt {dt}, gain {gain:?}: Δ = {min_dsm}");
            assert!(trace.find(EventKind::DsmNegative).is_none());
            shortened += usize::from(w.is_some());
        }
    }
    // Not vacuous: the grid reaches steps the line search has to shorten.
    assert!(shortened > 0);
}
