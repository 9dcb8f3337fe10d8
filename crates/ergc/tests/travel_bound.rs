//! The bounds behind E0312's "too far" refusal (docs/method.md#funnel-construction, step 1) are
//! lower bounds, checked against independent computations: `distance_lower_bound` never exceeds
//! the distance between sampled points of the two shapes, and `least_travel_time` never exceeds
//! the time the compiled governor really takes, over random missions with and without obstacles
//! and input bounds.

use ergc::compile::{distance_lower_bound, least_travel_time};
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
