//! 200 seeded random missions (ChaCha8, seed 2026): obstacle layouts, goals, windows and gains.
//! Every mission either fails to compile with a coded diagnostic, or runs; every run's safety
//! violations are recomputed here independently from the trace and must all have been
//! reported as events — no silent violation.

use ergc::check::CheckOptions;
use ergc::compile::compile;
use ergc::diagnostics::Diagnostic;
use ergc::sim::trace::EventKind;

mod common;
use common::Gen;

/// One random mission as source text.
fn mission(g: &mut Gen) -> String {
    let kp = -g.range(1.0, 10.0);
    let kd = -g.range(1.0, 8.0);
    let mut s = format!("plant double_integrator {{ dim = 2, kp = {kp}, kd = {kd}, start = (0, 0) }}\n");
    s += &format!("governor {{ alpha = {}, u_max = {}, gain = {} }}\n", g.range(0.5, 4.0), g.range(1.0, 4.0), g.range(0.5, 3.0));
    let goals = 1 + g.pick(2);
    let mut spec = Vec::new();
    let mut t = 0.0;
    for i in 0..goals {
        let (x, y) = (g.range(2.0, 8.0), g.range(-4.0, 4.0));
        s += &format!("region goal{i} = circle(({x}, {y}), {})\n", g.range(0.3, 1.0));
        let a = t + g.range(2.0, 15.0);
        let b = a + g.range(5.0, 30.0);
        spec.push(format!("F[{a}, {b}] in(goal{i})"));
        t = b;
    }
    s += "region arena = circle((4, 0), 10)\n";
    spec.push(format!("G[0, {t}] in(arena)"));
    for j in 0..1 + g.pick(10) {
        let (x, y) = (g.range(1.0, 8.0), g.range(-4.0, 4.0));
        if g.pick(2) == 0 {
            s += &format!("obstacle ob{j} = circle(({x}, {y}), {})\n", g.range(0.2, 1.0));
        } else {
            let (w, h) = (g.range(0.2, 1.5), g.range(0.2, 1.5));
            s += &format!("obstacle ob{j} = box(({x}, {y}), ({}, {}))\n", x + w, y + h);
        }
    }
    s += &format!("simulate {{ dt = 0.01, horizon = {t} }}\nspec {}\n", spec.join(" & "));
    s
}

#[test]
fn random_missions_have_no_silent_violations() {
    let mut g = Gen::seeded(2026);
    let (mut rejected, mut safe_runs, mut flagged_runs) = (0, 0, 0);
    for i in 0..200 {
        let text = mission(&mut g);
        let fe = ergc::pipeline::front_end(0, &text, &CheckOptions { name: format!("random{i}"), overrides: vec![] });
        let Some(m) = fe.mission else {
            // Rejected input must carry coded, located diagnostics (a start inside an obstacle…).
            assert!(fe.diagnostics.iter().all(|d| d.span().is_some()), "mission {i}:\n{text}");
            rejected += 1;
            continue;
        };
        let program = match compile(&m) {
            Ok((p, _)) => p,
            Err(errors) => {
                let ds: Vec<Diagnostic> = errors.iter().map(Diagnostic::from).collect();
                assert!(ds.iter().all(|d| d.span().is_some()), "mission {i}: {ds:?}");
                rejected += 1;
                continue;
            }
        };
        let trace = ergc::sim::erg::simulate(&program);
        // Recompute clearance from y with the shapes, and Δ's sign from x, g, P, κ.
        let p = &program.plant;
        let pm = p.p_matrix.to_dmatrix();
        let mx = p.mx.to_dmatrix();
        let mut collisions = 0;
        let mut negative_dsm = 0;
        for k in 0..trace.len() {
            let y = [trace.y[0][k], trace.y[1][k]];
            if program.obstacles.iter().any(|o| o.shape.signed_distance(&y) - o.inflation < 0.0) {
                collisions += 1;
            }
            let x = nalgebra::DVector::from_iterator(p.n, (0..p.n).map(|j| trace.x[j][k]));
            let gv = nalgebra::DVector::from_vec(vec![trace.g[0][k], trace.g[1][k]]);
            let e = &x - &mx * &gv;
            let v = (e.transpose() * &pm * &e)[(0, 0)];
            let ds = program.obstacles.iter().map(|o| o.shape.signed_distance(&[gv[0], gv[1]]) - o.inflation).fold(f64::INFINITY, f64::min);
            if ds.max(0.0).powi(2) - p.kappa * v < -1e-9 * (1.0 + v) {
                negative_dsm += 1;
            }
        }
        let reported = |kind| trace.find(kind).map_or(0, |e| e.count);
        assert!(reported(EventKind::Collision) >= collisions, "mission {i}: {collisions} collisions, reported {:?}\n{text}", trace.events);
        assert!(reported(EventKind::DsmNegative) >= negative_dsm, "mission {i}: {negative_dsm} negative Δ, reported {:?}", trace.events);
        let unsafe_run = collisions > 0 || negative_dsm > 0 || trace.find(EventKind::QpFailed).is_some() || trace.stopped_early;
        if unsafe_run {
            flagged_runs += 1;
        } else {
            safe_runs += 1;
        }
    }
    eprintln!(
        "random missions: {rejected} rejected with diagnostics, {safe_runs} safe at every sample, {flagged_runs} with reported violations"
    );
    assert_eq!(rejected + safe_runs + flagged_runs, 200);
}
