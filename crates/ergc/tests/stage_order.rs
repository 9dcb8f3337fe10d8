//! The order of the reach stages in the planned pass (docs/method.md#planning): the door-and-key
//! mission fetches the key before it crosses the door although its goal task comes first in
//! window order, the agent's own trace keeps out of the door until it has been to the key, and a
//! mission whose windows allow one order keeps it.

use ergc::check::typed::Controller;
use ergc::pipeline::{load, simulate};

fn load_text(text: &str) -> ergc::pipeline::Loaded {
    load(0, text, &Default::default()).unwrap_or_else(|d| panic!("{d:?}"))
}

fn spec(path: &str) -> String {
    std::fs::read_to_string(format!("{}/../../{path}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f64>().sqrt()
}

#[test]
fn the_key_is_fetched_before_the_door_is_crossed() {
    let loaded = load_text(&spec("specs/examples/door_and_key.stl"));
    let plan = loaded.program.plan();
    let points: Vec<&[f64]> = plan.waypoints.iter().map(|w| w.point.as_slice()).collect();
    assert_eq!(points.len(), 2, "{points:?}");
    assert!(distance(points[0], &[2.0, 4.0]) < 0.5, "first waypoint {:?} is not the key", points[0]);
    assert!(distance(points[1], &[8.0, 0.0]) < 0.6, "second waypoint {:?} is not the goal", points[1]);
    let run = simulate(&loaded, Controller::Erg).unwrap();
    let v = &run.report.verdict;
    assert!(v.safe && v.satisfied && !v.task_relaxed, "{}", run.report.text());
    // Independently of the monitor: on the agent's trace, no sample is in the door (the box
    // [3.9, 4.6] × [−1, 1]) before the first sample in the key (|y − (2, 4)| ≤ 0.5), and the
    // goal is reached after the key.
    let t = &run.trace;
    let y = |k: usize| [t.y[0][k], t.y[1][k]];
    let in_door = |p: [f64; 2]| (3.9..=4.6).contains(&p[0]) && (-1.0..=1.0).contains(&p[1]);
    let key = (0..t.t.len()).find(|&k| distance(&y(k), &[2.0, 4.0]) <= 0.5).expect("the key is reached");
    assert!((0..key).all(|k| !in_door(y(k))), "the agent entered the door before the key");
    let goal = (0..t.t.len()).find(|&k| distance(&y(k), &[8.0, 0.0]) <= 0.6).expect("the goal is reached");
    assert!(goal > key);
}

#[test]
fn one_allowed_order_is_kept() {
    // The windows allow `a` then `b` only (`b` opens after `a` closes); `b` is nearer the start.
    let text = "plant double_integrator { kp = -4, kd = -4, start = (0, 0) }\n\
                obstacle rock = circle((3, 0), 0.5)\n\
                region a = circle((6, 0), 0.5)\n\
                region b = circle((1, 2), 0.5)\n\
                spec F[0, 20] in(a) & F[25, 45] in(b)\n";
    let loaded = load_text(text);
    let plan = loaded.program.plan();
    let first = &plan.waypoints[0].point;
    assert!(distance(first, &[6.0, 0.0]) < 0.5, "first waypoint {first:?} is not `a`");
}
