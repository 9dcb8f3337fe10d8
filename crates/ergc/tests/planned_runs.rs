//! Random scenes with obstacles across the straight line from the start to the goal
//! (docs/method.md#planning), run end to end: whenever the compiled program follows a planned
//! route (or verifies without one) and the compiler raised no slack warning, the ERG run is
//! safe and satisfied by the agent; every run is safe; whenever the compiler refuses the goal as unreachable (E0315), a grid search finds no
//! path either.

use ergc::check::typed::Controller;
use ergc::geometry::Shape;
use ergc::pipeline::{load, simulate};

mod common;
use common::Gen;

/// One scene: the start at the origin, a goal 7–9 m away, 1–3 obstacles centred near the
/// straight line between them, and a generous window.
fn scene(g: &mut Gen) -> (String, Vec<Shape>, [f64; 2]) {
    let goal = [g.range(7.0, 9.0), g.range(-1.5, 1.5)];
    let mut s = "plant double_integrator { kp = -4, kd = -4, start = (0, 0) }\n".to_string();
    let mut shapes = Vec::new();
    for j in 0..1 + g.pick(3) {
        let x = g.range(2.0, goal[0] - 2.0);
        let y = goal[1] * x / goal[0] + g.range(-0.4, 0.4);
        if g.pick(2) == 0 {
            let r = g.range(0.4, 1.2);
            s += &format!("obstacle ob{j} = circle(({x}, {y}), {r})\n");
            shapes.push(Shape::Ball { center: vec![x, y], radius: r });
        } else {
            let (w, h) = (g.range(0.3, 1.2), g.range(0.5, 2.5));
            s += &format!("obstacle ob{j} = box(({}, {}), ({}, {}))\n", x - w, y - h, x + w, y + h);
            shapes.push(Shape::Box { lo: vec![x - w, y - h], hi: vec![x + w, y + h] });
        }
    }
    if g.pick(6) == 0 {
        // A cage round the goal: four walls 0.3 m thick, 1.2 m from its centre.
        let (c, d, w) = (goal, 1.2, 0.3);
        for (k, (lo, hi)) in [
            ([c[0] - d - w, c[1] - d - w], [c[0] + d + w, c[1] - d]),
            ([c[0] - d - w, c[1] + d], [c[0] + d + w, c[1] + d + w]),
            ([c[0] - d - w, c[1] - d], [c[0] - d, c[1] + d]),
            ([c[0] + d, c[1] - d], [c[0] + d + w, c[1] + d]),
        ]
        .into_iter()
        .enumerate()
        {
            s += &format!("obstacle cage{k} = box(({}, {}), ({}, {}))\n", lo[0], lo[1], hi[0], hi[1]);
            shapes.push(Shape::Box { lo: lo.to_vec(), hi: hi.to_vec() });
        }
    }
    s +=
        &format!("region goal = circle(({}, {}), 0.6)\nsimulate {{ dt = 0.01, horizon = 60 }}\nspec F[0, 60] in(goal)\n", goal[0], goal[1]);
    (s, shapes, goal)
}

/// Whether a 4-connected grid of side `h` over the scene joins the start to the goal's centre
/// through cells whose centres keep `h` from every obstacle: such a path is a real one (each
/// step between centres, of length h, keeps at least h/2).
fn grid_path(shapes: &[Shape], goal: [f64; 2], h: f64) -> bool {
    let (lo, hi) = ([-4.0, -8.0], [goal[0] + 4.0, 8.0]);
    let (nx, ny) = (((hi[0] - lo[0]) / h) as usize, ((hi[1] - lo[1]) / h) as usize);
    let cell = |i: usize, j: usize| [lo[0] + i as f64 * h, lo[1] + j as f64 * h];
    let free = |p: [f64; 2]| shapes.iter().all(|s| s.signed_distance(&p) >= h);
    let index = |p: [f64; 2]| (((p[0] - lo[0]) / h).round() as usize, ((p[1] - lo[1]) / h).round() as usize);
    let (start, end) = (index([0.0, 0.0]), index(goal));
    let mut seen = vec![false; nx * ny];
    let mut queue = std::collections::VecDeque::from([start]);
    seen[start.1 * nx + start.0] = true;
    while let Some((i, j)) = queue.pop_front() {
        if (i, j) == end {
            return true;
        }
        for (di, dj) in [(1, 0), (-1, 0), (0, 1), (0, -1)] {
            let (a, b) = (i as i64 + di, j as i64 + dj);
            if a < 0 || b < 0 || a as usize >= nx || b as usize >= ny {
                continue;
            }
            let (a, b) = (a as usize, b as usize);
            if !seen[b * nx + a] && free(cell(a, b)) {
                seen[b * nx + a] = true;
                queue.push_back((a, b));
            }
        }
    }
    false
}

#[test]
fn planned_runs_are_safe_and_satisfied_and_refusals_have_no_path() {
    let mut g = Gen::seeded(27);
    let (mut planned, mut refused, mut straight, mut slack, mut other) = (0, 0, 0, 0, 0);
    for i in 0..36 {
        let (text, shapes, goal) = scene(&mut g);
        let loaded = match load(0, &text, &Default::default()) {
            Ok(l) => l,
            Err(diags) => {
                let codes: Vec<String> = diags.iter().map(|d| d.code.to_string()).collect();
                if codes.iter().any(|c| c == "E0315") {
                    assert!(!grid_path(&shapes, goal, 0.05), "scene {i}: refused, but a grid path exists\n{text}");
                    refused += 1;
                    continue;
                }
                // A start or goal inside an obstacle, and the like: coded, located.
                assert!(diags.iter().all(|d| d.span().is_some()), "scene {i}: {codes:?}\n{text}");
                other += 1;
                continue;
            }
        };
        let plan = loaded.program.plan();
        let routed = plan.waypoints.iter().any(|w| w.route.len() > 2);
        let slack_warned = loaded.warnings.iter().any(|d| d.code.to_string() == "W0311");
        let run = simulate(&loaded, Controller::Erg).unwrap();
        let v = &run.report.verdict;
        // Every run is safe: the obstacle rows, Δ and the safe step do not read the plan.
        assert!(v.safe, "scene {i}: unsafe\n{text}\n{}", run.report.text());
        if routed && !slack_warned {
            assert!(v.satisfied && !v.task_relaxed && run.report.agent.satisfied, "scene {i}\n{text}\n{}", run.report.text());
            planned += 1;
        } else if slack_warned {
            slack += 1;
        } else {
            // Verified in the local passes: satisfied too.
            assert!(v.satisfied && !v.task_relaxed && run.report.agent.satisfied, "scene {i}\n{text}\n{}", run.report.text());
            straight += 1;
        }
    }
    eprintln!("planned and verified {planned}, refused {refused}, verified without a route {straight}, slack warned {slack}, rejected otherwise {other}");
    assert!(planned >= 12, "only {planned} of 36 scenes were planned and verified");
    assert!(refused >= 1, "no caged goal was refused");
}
