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
