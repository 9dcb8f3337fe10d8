//! The funnel construction's promise, over random reach/stay missions in random scenes (ChaCha8,
//! seed 16): every mission the compiler accepts without a W0311 ("relies on slack") runs with
//! zero slack, and is safe. Missions: a double integrator with random gains, one to three
//! circular goals with disjoint windows (reach tasks, some revisiting the start), an optional
//! stay-inside box arena, zero to two circular obstacles away from the start and the goals
//! (docs/method.md#funnel-construction).

use ergc::check::typed::Controller;
use ergc::diagnostics::{Code, Severity};
use ergc::pipeline::{load, simulate, LoadOptions};

mod common;
use common::Gen;

fn mission(g: &mut Gen) -> String {
    let kp = -g.range(2.0, 8.0);
    let kd = -g.range(2.0, 6.0);
    let mut s = format!("plant double_integrator {{ kp = {kp:.3}, kd = {kd:.3}, start = (0, 0) }}\n");
    let goals = 1 + g.pick(3);
    let mut centres: Vec<(f64, f64, f64)> = vec![(0.0, 0.0, 0.5)];
    let mut spec = Vec::new();
    let mut t = 0.0;
    for i in 0..goals {
        let (x, y, r) = if i > 0 && g.pick(3) == 0 { (0.0, 0.0, 0.5) } else { (g.range(-5.0, 5.0), g.range(-5.0, 5.0), g.range(0.4, 1.0)) };
        centres.push((x, y, r));
        s += &format!("region goal{i} = circle(({x:.3}, {y:.3}), {r:.3})\n");
        let a = t + g.range(1.0, 10.0);
        let b = a + g.range(5.0, 20.0);
        spec.push(format!("F[{a:.2}, {b:.2}] in(goal{i})"));
        t = b;
    }
    if g.pick(2) == 0 {
        let m = g.range(0.3, 1.5);
        s += &format!("region arena = box(({:.3}, {:.3}), ({:.3}, {:.3}))\n", -6.0 - m, -6.0 - m, 6.0 + m, 6.0 + m);
        spec.push(format!("G[0, {t:.2}] in(arena)"));
    }
    let obstacles = g.pick(3);
    let mut placed = 0;
    for _ in 0..20 {
        if placed == obstacles {
            break;
        }
        let (x, y, r) = (g.range(-5.0, 5.0), g.range(-5.0, 5.0), g.range(0.3, 0.8));
        if centres.iter().all(|(cx, cy, cr)| ((x - cx).powi(2) + (y - cy).powi(2)).sqrt() > r + cr + 0.5) {
            s += &format!("obstacle rock{placed} = circle(({x:.3}, {y:.3}), {r:.3})\n");
            placed += 1;
        }
    }
    s += &format!("spec {}\n", spec.join(" & "));
    s
}

#[test]
fn accepted_without_a_slack_warning_means_zero_slack() {
    let mut g = Gen::seeded(16);
    let (mut accepted, mut warned, mut rejected) = (0, 0, 0);
    for i in 0..60 {
        let text = mission(&mut g);
        let loaded = match load(0, &text, &LoadOptions::default()) {
            Ok(l) => l,
            Err(diagnostics) => {
                assert!(diagnostics.iter().any(|d| d.severity == Severity::Error), "mission {i}: rejected without an error\n{text}");
                rejected += 1;
                continue;
            }
        };
        if loaded.warnings.iter().any(|d| d.code == Code::W0311) {
            assert!(
                loaded.program.tasks.iter().any(|t| t.feasibility.as_ref().is_some_and(|f| !f.verified)),
                "mission {i}: W0311 without a task relying on slack"
            );
            warned += 1;
            continue;
        }
        accepted += 1;
        let run = simulate(&loaded, Controller::Erg).unwrap_or_else(|e| panic!("mission {i}: {e}\n{text}"));
        let slack = run.trace.slack.iter().filter(|s| **s > 1e-9).count();
        assert_eq!(slack, 0, "mission {i}: accepted without W0311 but used slack at {slack} samples\n{text}");
        assert!(run.summary.safe, "mission {i}: accepted without W0311 but not safe\n{text}");
    }
    eprintln!("accepted {accepted}, warned {warned}, rejected {rejected}");
    assert!(accepted >= 10, "too few missions accepted without W0311 ({accepted}) for the property to say anything");
}
