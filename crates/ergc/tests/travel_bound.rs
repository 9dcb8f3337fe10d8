//! The bounds behind E0312's "too far" refusal (docs/method.md#funnel-construction, step 1) are
//! lower bounds, checked against independent computations: `distance_lower_bound` never exceeds
//! the distance between sampled points of the two shapes, and `least_travel_time` never exceeds
//! the time the compiled governor really takes, over random missions with and without obstacles
//! and input bounds; `path_lower_bound` (the planned route round the obstacles) never exceeds a
//! brute-force grid path between the two shapes through the free space.

use ergc::compile::{distance_lower_bound, least_travel_time, path_lower_bound};
use ergc::geometry::Shape;
use ergc::pipeline::load;

mod common;
use common::Gen;

fn shape(gen: &mut Gen) -> Shape {
    let (x, y) = (gen.range(-6.0, 6.0), gen.range(-6.0, 6.0));
    match gen.pick(3) {
        0 => Shape::Ball { center: vec![x, y], radius: gen.range(0.1, 2.0) },
        1 => {
            let (w, h) = (gen.range(0.1, 3.0), gen.range(0.1, 3.0));
            Shape::Box { lo: vec![x, y], hi: vec![x + w, y + h] }
        }
        _ => {
            let (w, h) = (gen.range(0.2, 3.0), gen.range(0.2, 3.0));
            Shape::Polygon { vertices: vec![[x, y], [x + w, y], [x + 0.3 * w, y + h]] }
        }
    }
}

/// Points of the shape: a grid over its bounding box, kept where the signed distance is ≤ 0.
fn points(s: &Shape) -> Vec<[f64; 2]> {
    let (lo, hi) = s.bounds();
    let n = 40;
    let mut out = Vec::new();
    for i in 0..=n {
        for j in 0..=n {
            let p = [lo[0] + (hi[0] - lo[0]) * i as f64 / n as f64, lo[1] + (hi[1] - lo[1]) * j as f64 / n as f64];
            if s.signed_distance(&p) <= 1e-12 {
                out.push(p);
            }
        }
    }
    out
}

#[test]
fn the_distance_bound_is_below_every_sampled_distance() {
    let mut gen = Gen::seeded(312);
    let mut positive = 0;
    for case in 0..300 {
        let (a, b) = (shape(&mut gen), shape(&mut gen));
        let bound = distance_lower_bound(&a, &b);
        let (pa, pb) = (points(&a), points(&b));
        assert!(!pa.is_empty() && !pb.is_empty(), "case {case}");
        let sampled = pa
            .iter()
            .flat_map(|p| pb.iter().map(move |q| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt()))
            .fold(f64::INFINITY, f64::min);
        assert!(bound <= sampled + 1e-9, "case {case}: bound {bound} above the sampled distance {sampled} ({a:?}, {b:?})");
        positive += usize::from(bound > 0.0);
    }
    assert!(positive > 100, "the bound is informative: {positive} of 300 positive");
}

#[test]
fn the_governor_is_never_faster_than_the_travel_bound() {
    let mut gen = Gen::seeded(3120);
    let mut checked = 0;
    for case in 0..24 {
        let kp = -gen.range(1.0, 8.0);
        let kd = -gen.range(1.0, 6.0);
        let bound = if gen.pick(2) == 0 { format!(", u_max = {:.2}", gen.range(0.5, 4.0)) } else { String::new() };
        let rock = if gen.pick(2) == 0 {
            format!("obstacle rock = circle(({:.2}, {:.2}), 0.5)\n", gen.range(3.0, 6.0), gen.range(1.5, 3.0))
        } else {
            String::new()
        };
        let gain = gen.range(0.5, 3.0);
        let u_max = gen.range(1.0, 5.0);
        let text = format!(
            "plant double_integrator {{ kp = {kp:.2}, kd = {kd:.2}, start = (0, 0){bound} }}\n\
             region goal = circle((9, 0), 0.5)\n{rock}\
             spec F[0, 20] in(goal)\ngovernor {{ gain = {gain:.2}, u_max = {u_max:.2} }}\nsimulate {{ dt = 0.02, horizon = 20 }}\n"
        );
        let Ok(loaded) = load(0, &text, &Default::default()) else { continue };
        let p = &loaded.program;
        let trace = ergc::sim::erg::simulate(p);
        let g0 = vec![trace.g[0][0], trace.g[1][0]];
        let from = Shape::Ball { center: g0.clone(), radius: 0.0 };
        for k in 0..trace.t.len() {
            let d = ((trace.g[0][k] - g0[0]).powi(2) + (trace.g[1][k] - g0[1]).powi(2)).sqrt();
            if d > 1e-9 {
                let need = least_travel_time(p, &from, d);
                assert!(
                    need <= trace.t[k] + 1e-9,
                    "case {case}: the governor moved {d} by t = {} s, the bound says {need} s\n{text}",
                    trace.t[k]
                );
                checked += 1;
            }
        }
    }
    assert!(checked > 10_000, "{checked} samples checked");
}

/// The shortest 8-connected grid path (spacing `h`) from a grid point inside `a` to one inside `b`
/// through grid points outside every obstacle, with every step's midpoint outside them too.
fn grid_path(obstacles: &[Shape], a: &Shape, b: &Shape, h: f64) -> f64 {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    let n = (16.0 / h) as i64;
    let at = |i: i64, j: i64| [-8.0 + i as f64 * h, -8.0 + j as f64 * h];
    let free = |p: [f64; 2]| obstacles.iter().all(|o| o.signed_distance(&p) > 0.0);
    let index = |i: i64, j: i64| (i * (n + 1) + j) as usize;
    let mut dist = vec![f64::INFINITY; ((n + 1) * (n + 1)) as usize];
    let mut heap = BinaryHeap::new();
    for i in 0..=n {
        for j in 0..=n {
            let p = at(i, j);
            if a.signed_distance(&p) <= 0.0 && free(p) {
                dist[index(i, j)] = 0.0;
                heap.push(Reverse((0u64, i, j)));
            }
        }
    }
    while let Some(Reverse((d, i, j))) = heap.pop() {
        let d = d as f64 * 1e-9;
        if d > dist[index(i, j)] {
            continue;
        }
        if b.signed_distance(&at(i, j)) <= 0.0 {
            return d;
        }
        for (di, dj) in [(1, 0), (-1, 0), (0, 1), (0, -1), (1, 1), (1, -1), (-1, 1), (-1, -1)] {
            let (k, l) = (i + di, j + dj);
            if k < 0 || l < 0 || k > n || l > n {
                continue;
            }
            let (p, q) = (at(i, j), at(k, l));
            if !free(q) || !free([0.5 * (p[0] + q[0]), 0.5 * (p[1] + q[1])]) {
                continue;
            }
            let nd = d + h * ((di * di + dj * dj) as f64).sqrt();
            if nd < dist[index(k, l)] {
                dist[index(k, l)] = nd;
                heap.push(Reverse(((nd * 1e9) as u64, k, l)));
            }
        }
    }
    f64::INFINITY
}

#[test]
fn the_route_bound_is_below_a_grid_path_through_the_free_space() {
    let mut gen = Gen::seeded(3121);
    let (mut checked, mut routed) = (0, 0);
    for case in 0..20 {
        // A wall or a disc across the way between two discs.
        let wall = if gen.pick(2) == 0 {
            let (x, y0, y1) = (gen.range(-1.0, 1.0), gen.range(-5.0, -1.0), gen.range(1.0, 5.0));
            format!("box(({:.2}, {y0:.2}), ({:.2}, {y1:.2}))", x - 0.2, x + 0.2)
        } else {
            format!("circle(({:.2}, {:.2}), {:.2})", gen.range(-0.5, 0.5), gen.range(-0.5, 0.5), gen.range(0.5, 2.0))
        };
        let (ra, rb) = (gen.range(0.2, 0.8), gen.range(0.2, 0.8));
        let (ya, yb) = (gen.range(-2.0, 2.0), gen.range(-2.0, 2.0));
        let text = format!(
            "plant double_integrator {{ kp = -4, kd = -4, start = (-6, 6), u_max = 2 }}\n\
             obstacle wall = {wall}\nregion a = circle((-4, {ya:.2}), {ra:.2})\nregion b = circle((4, {yb:.2}), {rb:.2})\n\
             spec F[0, 30] in(a) & F[30, 60] in(b)\n"
        );
        let Ok(loaded) = load(0, &text, &Default::default()) else { continue };
        let p = &loaded.program;
        let shapes: Vec<Shape> = loaded.mission.regions.iter().filter(|r| !r.obstacle).map(|r| r.shape.clone()).collect();
        let obstacles: Vec<Shape> = p.obstacles.iter().map(|o| o.shape.clone()).collect();
        let (bound, along) = path_lower_bound(p, &shapes[0], &shapes[1]);
        let h = 0.05;
        let grid = grid_path(&obstacles, &shapes[0], &shapes[1], h);
        // The grid path may cut an obstacle's corner by less than a step: 2h of slack.
        assert!(bound <= grid + 2.0 * h, "case {case}: bound {bound} above the grid path {grid}\n{text}");
        checked += 1;
        routed += usize::from(along);
    }
    assert!(checked >= 15 && routed >= 5, "{checked} cases, {routed} along a route");
}
