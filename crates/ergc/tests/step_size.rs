//! The discrete-time step check (W0501, `sim::erg::step_ratio`): measured on the paper mission
//! over a grid of steps `dt` and governor gains `k_g`. The check is a sufficient condition for
//! `Δ_k ≥ 0 ⇒ Δ_{k+1} ≥ 0`, so a run in which it never fires must keep Δ ≥ 0 at every sample;
//! and the paper's own setting must pass it.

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
fn the_paper_setting_passes_the_step_check() {
    let trace = run(0.01, None);
    assert!(trace.find(EventKind::StepTooLarge).is_none(), "{:?}", trace.find(EventKind::StepTooLarge));
}

#[test]
fn no_lost_margin_without_the_warning() {
    let mut warned = 0;
    let mut lost = 0;
    for dt in [0.01, 0.05, 0.1, 0.2, 0.4] {
        for gain in [None, Some(10.0), Some(50.0)] {
            let trace = run(dt, gain);
            assert!(trace.dsm.first().is_some_and(|d| *d >= 0.0));
            let w = trace.find(EventKind::StepTooLarge);
            let e = trace.find(EventKind::DsmNegative);
            let min_dsm = trace.dsm.iter().copied().fold(f64::INFINITY, f64::min);
            eprintln!(
                "| {dt} | {} | {} | {} | {:.4} | {} |",
                gain.map_or("default (1)".to_string(), |k| k.to_string()),
                w.map_or("0".to_string(), |w| format!("{} (first {:.2} s)", w.count, w.first_time)),
                w.map_or("≤ 1".to_string(), |w| format!("{:.3}", w.worst)),
                min_dsm,
                e.map_or("0".to_string(), |e| format!("{} (first {:.2} s)", e.count, e.first_time)),
            );
            warned += usize::from(w.is_some());
            lost += usize::from(e.is_some());
            if let Some(e) = e {
                // The margin can only be lost after a step the check did not prove safe.
                let w = w.unwrap_or_else(|| panic!("dt {dt}, gain {gain:?}: Δ < 0 at {} s without W0501", e.first_time));
                assert!(
                    w.first_time < e.first_time,
                    "dt {dt}, gain {gain:?}: W0501 first at {} s, Δ < 0 at {} s",
                    w.first_time,
                    e.first_time
                );
            }
        }
    }
    // Not vacuous: the grid reaches steps the check rejects.
    assert!(warned > 0, "the check never fired (lost margin in {lost} runs)");
}
