//! Choices, reach-and-stay and patrols (docs/method.md#choices): the bundled examples compile to
//! the alternative the compiler says it chose, the program's JSON carries the resolution, and
//! the ERG run satisfies the spec *as written* by the monitor (the report's verdict is the
//! monitor's on the original formula), safely and without slack.

use ergc::check::typed::Controller;
use ergc::compile::rewrite::RewriteKind;
use ergc::pipeline::{load, simulate};

fn run(path: &str) -> (ergc::compile::Program, ergc::report::Report) {
    let text = std::fs::read_to_string(format!("{}/../../{path}", env!("CARGO_MANIFEST_DIR"))).unwrap();
    let loaded = load(0, &text, &Default::default()).unwrap_or_else(|d| panic!("{path}: {d:?}"));
    let run = simulate(&loaded, Controller::Erg).unwrap_or_else(|e| panic!("{path}: {e}"));
    (loaded.program, run.report)
}

fn check(path: &str, kinds: &[RewriteKind], tasks: &[&str]) {
    let (program, report) = run(path);
    let r = program.resolution.as_ref().unwrap_or_else(|| panic!("{path}: no resolution"));
    let chosen: Vec<&String> = r.rewrites.iter().flat_map(|w| &w.tasks).collect();
    for t in tasks {
        assert!(chosen.iter().any(|c| c == t), "{path}: `{t}` not among {chosen:?}");
    }
    for k in kinds {
        assert!(r.rewrites.iter().any(|w| w.kinds.contains(k)), "{path}: no {k:?} rewrite");
    }
    assert!(r.alternatives[r.chosen].outcome.starts_with("verified"), "{path}: {:?}", r.alternatives[r.chosen]);
    let json = serde_json::to_value(&program).unwrap();
    assert_eq!(json["resolution"]["chosen"], r.chosen);
    assert!(json["resolution"]["rewrites"][0]["reason"].as_str().is_some_and(|s| !s.is_empty()));
    let v = &report.verdict;
    assert!(v.safe && v.satisfied && !v.task_relaxed, "{path}: {}", report.text());
    assert!(report.agent.satisfied, "{path}: the monitor on the spec as written");
}

#[test]
fn either_dock_takes_the_dock_the_route_reaches_first() {
    check("specs/examples/either_dock.stl", &[RewriteKind::Choice], &["F[0, 25] in(dock_b)"]);
}

#[test]
fn one_target_of_each_group_takes_the_shortest_route() {
    check("specs/examples/one_of_each_group.stl", &[RewriteKind::Choice], &["F[0, 15] in(a2)", "F[15, 30] in(b1)", "F[30, 45] in(c2)"]);
}

#[test]
fn reach_and_stay_becomes_a_timed_dwell() {
    let (program, _) = run("specs/examples/reach_and_stay.stl");
    let w = &program.resolution.as_ref().unwrap().rewrites[0];
    assert_eq!(w.kinds, vec![RewriteKind::Dwell]);
    // G[t*, t* + 5] with t* in [0, 15].
    let g = &program.tasks[0];
    assert!(g.window.0 >= 0.0 && g.window.0 <= 15.0 && (g.window.1 - g.window.0 - 5.0).abs() < 1e-9, "{:?}", g.window);
    check("specs/examples/reach_and_stay.stl", &[RewriteKind::Dwell], &[]);
}

#[test]
fn a_g_f_patrol_becomes_spaced_reach_windows() {
    let (program, _) = run("specs/examples/patrol_gf.stl");
    assert_eq!(program.tasks.len(), 10);
    let windows: Vec<(f64, f64)> = program.tasks.iter().map(|t| t.window).collect();
    for (k, w) in windows.iter().enumerate() {
        assert_eq!(*w, (20.0 + 20.0 * k as f64, 40.0 + 20.0 * k as f64));
    }
    check("specs/examples/patrol_gf.stl", &[RewriteKind::Patrol], &["F[200, 220] in(north)"]);
}

#[test]
fn a_spec_without_choices_has_no_resolution() {
    let (program, _) = run("specs/examples/dwell.stl");
    assert!(program.resolution.is_none());
    assert!(serde_json::to_value(&program).unwrap().get("resolution").is_none());
}
