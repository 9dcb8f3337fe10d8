//! Task barriers at the agent's level (docs/method.md#agent-level-task-barriers): the dwell,
//! hold-then-move and until-corridor specs run verified (no slack) with positive agent-level
//! bounds; over random dwell and until missions, every mission compiled without a slack warning
//! is satisfied by the agent itself, and the agent's own predicate values are at least the
//! bound the report states (the proposition `h(y) ≥ h(g) − L τ_ε`, checked sample by sample).

use ergc::check::typed::Controller;
use ergc::compile::TaskKind;
use ergc::diagnostics::{Code, Severity};
use ergc::pipeline::{load, simulate, LoadOptions, Loaded, Run};

mod common;
use common::Gen;

/// Checks the proposition on every sample of `run` and returns the number of samples checked:
/// `h_i(y_k) ≥ h_i(g_k) − L_i τ_ε(V_k)` for every task, and every report bound ≤ the agent's own
/// extreme of `h_i(y)` where it is due.
fn check_bounds(loaded: &Loaded, run: &Run, what: &str) -> usize {
    let p = &loaded.program;
    let tr = &run.trace;
    let mut checked = 0;
    for (i, task) in p.tasks.iter().enumerate() {
        let mut own: Option<f64> = None;
        for k in 0..tr.t.len() {
            let y: Vec<f64> = tr.y.iter().map(|c| c[k]).collect();
            let g: Vec<f64> = tr.g.iter().map(|c| c[k]).collect();
            let hy = task.h.eval_value(&y);
            let bound = task.agent_bound(&g, p.plant.kappa, tr.v[k]);
            assert!(hy >= bound - 1e-9, "{what}: task {i} at t = {}: h(y) = {hy} below the bound {bound}", tr.t[k]);
            checked += 1;
            if ergc::time::within(tr.t[k], task.window.0, task.window.1) {
                own = Some(match (own, task.kind) {
                    (None, _) => hy,
                    (Some(a), TaskKind::Always) => a.min(hy),
                    (Some(a), TaskKind::Eventually) => a.max(hy),
                });
            }
        }
        let stated = run.report.agent_bounds[i].bound;
        if let (Some(stated), Some(own), None) = (stated, own, task.released_by) {
            assert!(own >= stated - 1e-9, "{what}: task {i}: the agent's own value {own} is below the stated bound {stated}");
        }
    }
    checked
}

fn run_spec(path: &str) -> (Loaded, Run) {
    let text = std::fs::read_to_string(format!("{}/../../{path}", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let loaded = load(0, &text, &LoadOptions::default()).unwrap_or_else(|d| panic!("{path}: {d:?}"));
    assert!(loaded.warnings.iter().all(|d| d.code != Code::W0311), "{path}: relies on slack");
    let run = simulate(&loaded, Controller::Erg).unwrap();
    (loaded, run)
}

#[test]
fn dwell_hold_then_move_and_until_are_met_by_the_agent() {
    for path in ["specs/examples/dwell.stl", "specs/examples/hold_then_move.stl", "specs/examples/until_corridor.stl"] {
        let (loaded, run) = run_spec(path);
        assert_eq!(run.report.verdict.satisfaction, "verified", "{path}: {}", run.report.text());
        assert!(run.report.agent.satisfied, "{path}");
        assert_eq!(run.trace.slack.iter().filter(|s| **s > 1e-9).count(), 0, "{path}");
        for b in &run.report.agent_bounds {
            assert!(b.bound.is_some_and(|v| v > 0.0), "{path}: {b:?}");
        }
        check_bounds(&loaded, &run, path);
    }
}

/// Without the tube (the paper's governor-level barrier) the dwell's agent arrives late: the
/// compiler's own fix is what makes the difference (a test that the mission is not trivial).
#[test]
fn the_dwell_fails_at_the_governors_level() {
    let (loaded, _) = run_spec("specs/examples/dwell.stl");
    let mut program = loaded.program.clone();
    for t in &mut program.tasks {
        t.tube = 0.0;
        // The governor-level barrier of the paper, with the funnel rising to its window start.
        t.funnel.t_star = t.window.0;
    }
    let trace = ergc::sim::erg::simulate(&program);
    let k = trace.t.partition_point(|t| *t < 10.0);
    let y: Vec<f64> = trace.y.iter().map(|c| c[k]).collect();
    assert!(program.tasks[0].h.eval_value(&y) < 0.0, "the agent is already in the goal at 10 s without the tube");
}

fn random_mission(g: &mut Gen) -> String {
    let kp = -g.range(2.0, 8.0);
    let kd = -g.range(2.0, 6.0);
    let mut s = format!("plant double_integrator {{ kp = {kp:.3}, kd = {kd:.3}, start = (0, 0) }}\n");
    let (x, y, r) = (g.range(2.0, 6.0) * if g.pick(2) == 0 { 1.0 } else { -1.0 }, g.range(-4.0, 4.0), g.range(0.4, 1.0));
    let a = g.range(4.0, 15.0);
    let b = a + g.range(2.0, 10.0);
    match g.pick(3) {
        0 => {
            s += &format!("region goal = circle(({x:.3}, {y:.3}), {r:.3})\nspec G[{a:.2}, {b:.2}] in(goal)\n");
        }
        1 => {
            let (x2, y2) = (g.range(-6.0, 6.0), g.range(-6.0, 6.0));
            let c = b + g.range(5.0, 10.0);
            let d = c + g.range(3.0, 10.0);
            s += &format!(
                "region mark = circle(({x:.3}, {y:.3}), {r:.3})\nregion exit = circle(({x2:.3}, {y2:.3}), 0.6)\n\
                 spec G[{a:.2}, {b:.2}] in(mark) & F[{c:.2}, {d:.2}] in(exit)\n"
            );
        }
        _ => {
            let len = g.range(5.0, 12.0);
            let half = g.range(0.8, 2.0);
            let end = g.range(20.0, 50.0);
            s += &format!(
                "region corridor = box((-1, {:.3}), ({:.3}, {half:.3}))\nregion exit = circle(({:.3}, 0), 0.5)\n\
                 spec in(corridor) U[0, {end:.2}] in(exit)\n",
                -half,
                len + 1.0,
                len - 0.5
            );
        }
    }
    s
}

#[test]
fn accepted_without_a_slack_warning_means_met_by_the_agent() {
    let mut g = Gen::seeded(26);
    let (mut accepted, mut warned, mut rejected) = (0, 0, 0);
    for i in 0..36 {
        let text = random_mission(&mut g);
        let loaded = match load(0, &text, &LoadOptions::default()) {
            Ok(l) => l,
            Err(diagnostics) => {
                assert!(diagnostics.iter().any(|d| d.severity == Severity::Error), "mission {i}: rejected without an error\n{text}");
                rejected += 1;
                continue;
            }
        };
        let run = simulate(&loaded, Controller::Erg).unwrap_or_else(|e| panic!("mission {i}: {e}\n{text}"));
        // The lemma holds on every run, slack or not.
        check_bounds(&loaded, &run, &format!("mission {i}\n{text}"));
        if loaded.warnings.iter().any(|d| d.code == Code::W0311) {
            warned += 1;
            continue;
        }
        accepted += 1;
        assert!(run.summary.safe, "mission {i}: not safe\n{text}");
        assert!(run.report.agent.satisfied, "mission {i}: compiled without W0311 but the agent violates it\n{}\n{text}", run.report.text());
        assert_eq!(run.report.verdict.satisfaction, "verified", "mission {i}\n{text}");
        for b in &run.report.agent_bounds {
            assert!(b.bound.is_some_and(|v| v > 0.0), "mission {i}: agent-level bound {b:?}\n{text}");
        }
    }
    eprintln!("accepted {accepted}, warned {warned}, rejected {rejected}");
    assert!(accepted >= 12, "too few missions accepted without W0311 ({accepted}) for the property to say anything");
}
