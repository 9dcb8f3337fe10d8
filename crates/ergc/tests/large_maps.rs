//! Maps of many obstacles (docs/reliability.md#8-limits, docs/performance.md#obstacles-in-a-spatial-index):
//! past `limits::CLEARANCE_COLUMNS` obstacles a run records the agent's smallest clearance and
//! its obstacle per sample, not a column per obstacle, and every per-step obstacle question goes
//! through the spatial index.

use ergc::check::CheckOptions;
use ergc::compile::{compile, ObstacleBarrier};
use ergc::geometry::Shape;

/// `count` random discs, boxes and convex pentagons (radius 0.05 to 0.3 m, a third of each)
/// uniformly over [−20, 28] × [−20, 23] m: outside the paper mission's arena, and inside it away
/// from the wall's gap, the start, the goals and the segments between them (1.5 m), so that the
/// mission stays the one it is.
fn forest(count: usize) -> Vec<ObstacleBarrier> {
    let mut state = 0x2545_F491_4F6C_DD1Du64;
    let mut next = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    let mut out = Vec::with_capacity(count);
    while out.len() < count {
        let (x, y, r) = (-20.0 + 48.0 * next(), -20.0 + 43.0 * next(), 0.05 + 0.25 * next());
        let away = |cx: f64, cy: f64, by: f64| (x - cx).hypot(y - cy) > r + by;
        let corridor = |(ax, ay): (f64, f64), (bx, by): (f64, f64)| {
            let (dx, dy) = (bx - ax, by - ay);
            let s = (((x - ax) * dx + (y - ay) * dy) / (dx * dx + dy * dy)).clamp(0.0, 1.0);
            (x - ax - s * dx).hypot(y - ay - s * dy) > r + 1.5
        };
        let outside = away(4.0, 1.5, 7.5);
        if !(outside || corridor((0.0, 0.0), (5.5, 2.0)) && corridor((5.5, 2.0), (8.0, -1.5)) && away(3.0, 0.5, 4.5)) {
            continue;
        }
        let shape = match out.len() % 3 {
            0 => Shape::Ball { center: vec![x, y], radius: r },
            1 => Shape::Box { lo: vec![x - r, y - 0.6 * r], hi: vec![x + r, y + 0.6 * r] },
            _ => {
                let phase = std::f64::consts::TAU * next();
                let vertices = (0..5)
                    .map(|i| {
                        let a = phase + std::f64::consts::TAU * i as f64 / 5.0;
                        [x + r * a.cos(), y + r * a.sin()]
                    })
                    .collect();
                Shape::Polygon { vertices }
            }
        };
        out.push(ObstacleBarrier { name: format!("tree{}", out.len()), shape, inflation: 0.0, origin: Default::default() });
    }
    out
}

/// The paper mission's compiled program with 9,992 forest obstacles added (10,000 in all)
/// fits the documented memory limit with room to spare, and simulates its whole 80 s horizon:
/// the trace has no column per obstacle, but at every sample `clearance_min` and
/// `clearance_nearest` are the linear scan's over all 10,000 obstacles (the first smallest),
/// and the report's minimum clearance is their smallest.
///
/// Not compiled from a 10,000-obstacle file: the compiler's planner (`plan::route`, the
/// tangent graph) is superlinear in the obstacles (docs/performance.md#obstacles-in-a-spatial-index).
#[test]
fn ten_thousand_obstacles_simulate_within_the_limits() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../specs/paper/double_integrator.stl");
    let text = std::fs::read_to_string(path).unwrap();
    let fe = ergc::pipeline::front_end(0, &text, &CheckOptions { name: "forest".into(), overrides: vec![] });
    let mission = fe.mission.expect("the paper mission checks");
    let (mut program, _) = compile(&mission).expect("the paper mission compiles");
    program.obstacles.extend(forest(10_000 - program.obstacles.len()));
    let n = program.obstacles.len();
    assert_eq!(n, 10_000);
    let pl = &program.plant;
    let columns = ergc::limits::columns(pl.n, pl.m, pl.p, n, false);
    let signals = 2 * mission.formulas.nodes.len() as u64;
    let steps = program.simulate.steps;
    assert!(ergc::limits::run_bytes(steps, columns, signals) <= ergc::limits::MAX_RUN_BYTES / 8, "{columns} columns");
    assert!(ergc::limits::max_steps(columns, signals) >= 10 * steps as u64);

    let trace = ergc::sim::erg::simulate(&program);
    assert!(!trace.stopped_early);
    assert_eq!(trace.len(), steps + 1);
    assert!(trace.clearance.is_empty(), "no column per obstacle");
    assert_eq!((trace.clearance_min.len(), trace.clearance_nearest.len()), (steps + 1, steps + 1));
    for k in (0..trace.len()).step_by(7) {
        let y: Vec<f64> = trace.y.iter().map(|c| c[k]).collect();
        let (mut best, mut nearest) = (f64::INFINITY, u32::MAX);
        for (j, o) in program.obstacles.iter().enumerate() {
            let d = o.shape.signed_distance(&y) - o.inflation;
            if d < best {
                (best, nearest) = (d, j as u32);
            }
        }
        assert_eq!((trace.clearance_min[k].to_bits(), trace.clearance_nearest[k]), (best.to_bits(), nearest), "sample {k}");
    }
    let report = ergc::report::report(&mission, &text, &program, &trace, "erg", Default::default()).unwrap();
    let smallest = trace.clearance_min.iter().copied().fold(f64::INFINITY, f64::min);
    assert_eq!(report.clearance.len(), 1);
    assert_eq!(report.clearance[0].extremum.min, smallest);
    assert!(report.verdict.safe && report.verdict.satisfied, "{}", report.text());
    // The CSV carries the two columns in place of one per obstacle.
    let columns = ergc::report::columns::trace_columns(&program, &trace);
    let names: Vec<&str> = columns.iter().map(|(n, _)| n.as_str()).collect();
    assert!(names.contains(&"clearance_min") && names.contains(&"clearance_nearest"), "{names:?}");
    assert!(!names.iter().any(|n| n.starts_with("clearance_tree")), "{names:?}");
}
