//! The full control step (barriers, DSM, QP, integration, recording) on the paper mission, and
//! its cost as the number of obstacles grows. `cargo bench --bench simulate`.

use ergc::check::CheckOptions;
use ergc::compile::{compile, Program};

fn main() {
    divan::main();
}

fn program(text: &str) -> Program {
    let fe = ergc::pipeline::front_end(0, text, &CheckOptions { name: "bench".into(), overrides: vec![] });
    compile(&fe.mission.expect("bench mission checks")).expect("bench mission compiles").0
}

fn paper_text() -> String {
    std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../specs/paper/double_integrator.stl")).expect("paper spec")
}

/// The paper mission with `extra` small obstacles added on a grid above the wall (outside the
/// agent's path, so the run is the same mission with more QP rows and distance evaluations).
fn with_obstacles(extra: usize) -> String {
    let mut text = paper_text();
    for i in 0..extra {
        let (col, row) = (i % 40, i / 40);
        text.push_str(&format!("\nobstacle extra{i} = circle(({:.3}, {:.3}), 0.05)", -3.0 + 0.3 * col as f64, 7.0 + 0.3 * row as f64));
    }
    text
}

/// One whole paper run: 8,000 control steps at 100 Hz (80 s).
#[divan::bench]
fn paper_run(bencher: divan::Bencher) {
    let p = program(&paper_text());
    bencher.counter(divan::counter::ItemsCount::new(p.simulate.steps)).bench(|| ergc::sim::erg::simulate(divan::black_box(&p)));
}

/// One whole run of `specs/paper/narrow_passage.stl` at its defaults (gap 0.6, agent bound 3,
/// k_g = 1): 8,000 steps in which the safe step shortens 664 proposals (W0503), so the line
/// search's halvings are exercised, unlike the paper run's.
#[divan::bench]
fn narrow_passage_run(bencher: divan::Bencher) {
    let text =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../specs/paper/narrow_passage.stl")).expect("narrow passage spec");
    let p = program(&text);
    bencher.counter(divan::counter::ItemsCount::new(p.simulate.steps)).bench(|| ergc::sim::erg::simulate(divan::black_box(&p)));
}

/// A paper run with 1, 10, 100 or 1000 obstacles in all (the wall's 8 plus extras).
#[divan::bench(args = [1, 10, 100, 1000])]
fn obstacles(bencher: divan::Bencher, total: usize) {
    let text = if total < 8 {
        // Keep one wall circle: drop the others.
        let t = paper_text();
        t.lines().filter(|l| !l.starts_with("obstacle") || l.starts_with("obstacle wall_up0")).collect::<Vec<_>>().join("\n")
    } else {
        with_obstacles(total - 8)
    };
    let p = program(&text);
    bencher.counter(divan::counter::ItemsCount::new(p.simulate.steps)).bench(|| ergc::sim::erg::simulate(divan::black_box(&p)));
}

/// One control step (`Simulator::step` + `advance`: barriers, DSM, QP, recording, exact
/// integration) of the paper mission at sample `k`: 500 (t = 5 s, approaching the wall), 1300
/// (in the gap, the slack and obstacle rows active), 5000 (between the goals). The simulator
/// is advanced to sample k outside the timing, one input per timed step.
#[divan::bench(args = [500, 1300, 5000], sample_count = 200, sample_size = 1)]
fn one_step(bencher: divan::Bencher, k: usize) {
    let p = program(&paper_text());
    let dt = p.simulate.dt;
    bencher
        .with_inputs(|| {
            let mut sim = ergc::sim::erg::Simulator::new(&p);
            let mut trace = ergc::sim::trace::Trace::with_capacity(&p);
            for i in 0..k {
                sim.step(i as f64 * dt, &mut trace).expect("paper run is finite");
                sim.advance();
            }
            (sim, trace)
        })
        .bench_local_refs(|(sim, trace)| {
            sim.step(k as f64 * dt, trace).expect("paper run is finite");
            sim.advance();
        });
}

/// The safe step's acceptance test alone (docs/method.md#the-safe-step): `dsm_at(x_{k+1}, g_k + δ_k)`
/// with every term, at the states where the paper run's line search evaluates it (a non-zero
/// proposal δ_k = dt·k_g·max(Δ_k, 0)·u_g,k; the last sample chooses no step). The paper run
/// shortens no proposal, so this is one evaluation per such step, the whole λ loop but for its
/// `g_next` update. The states are collected outside the timing; one pass over all of them per
/// iteration.
#[divan::bench]
fn line_search_dsm(bencher: divan::Bencher) {
    let p = program(&paper_text());
    let clock = ergc::sim::Clock::new(p.simulate.dt);
    let mut sim = ergc::sim::erg::Simulator::new(&p);
    let mut trace = ergc::sim::trace::Trace::with_capacity(&p);
    let mut points: Vec<(Vec<f64>, Vec<f64>)> = Vec::new();
    for k in 0..p.simulate.steps {
        let record = sim.step(clock.at(k), &mut trace).expect("paper run is finite");
        assert_eq!(record.lambda, 1.0, "the paper run shortens no proposal");
        if record.dsm > 0.0 && sim.direction().iter().any(|z| *z != 0.0) {
            let (x, g) = sim.next();
            points.push((x.to_vec(), g.to_vec()));
        }
        sim.advance();
    }
    let mut scratch = ergc::sim::erg::DsmScratch::new(&p);
    bencher.counter(divan::counter::ItemsCount::new(points.len())).bench_local(|| {
        let mut worst = f64::INFINITY;
        for (x, g) in &points {
            worst = worst.min(ergc::sim::erg::dsm_at(divan::black_box(&p), x, g, &mut scratch));
        }
        assert!(worst >= 0.0);
        worst
    });
}

/// One `ergc::sim::Controller::step` from a user's loop (docs/method.md#the-controller-in-a-users-loop):
/// the measured state in, the input out (barriers, DSM, QP, safe step; no trace recorded), at
/// the paper mission's samples 500, 1300 and 5000 as in [`one_step`]. The loop up to sample k
/// (the exact model integrated by the caller) runs outside the timing, one input per timed step.
#[divan::bench(args = [500, 1300, 5000], sample_count = 200, sample_size = 1)]
fn controller_step(bencher: divan::Bencher, k: usize) {
    let p = program(&paper_text());
    let dt = p.simulate.dt;
    let pl = &p.plant;
    bencher
        .with_inputs(|| {
            let mut c = ergc::sim::Controller::new(&p);
            let mut x = pl.x0.clone();
            for i in 0..k {
                c.step(i as f64 * dt, &x).expect("paper run is finite");
                let mut next = vec![0.0; pl.n];
                for (r, o) in next.iter_mut().enumerate() {
                    *o = (0..pl.n).map(|j| pl.phi.data[r * pl.n + j] * x[j]).sum::<f64>()
                        + (0..pl.p).map(|j| pl.gamma.data[r * pl.p + j] * c.governor()[j]).sum::<f64>();
                }
                x = next;
            }
            (c, x)
        })
        .bench_local_refs(|(c, x)| {
            divan::black_box(c.step(k as f64 * dt, x).expect("paper run is finite")[0]);
        });
}
