//! Tuning benchmarks (divan): `cargo bench --bench tune`.
//!
//! On the paper mission (`specs/paper/double_integrator.stl`, 8,001 samples):
//! * `plain_simulation`: one run of `ergc::sim::erg::simulate`;
//! * `sensitivity_gradient`: one run with the forward sensitivities of (kp, kd) (the same
//!   closed loop plus the derivative propagation), including the plant derivatives;
//! * `central_differences`: the 2·|θ| + 1 = 5 simulations a central-difference gradient needs;
//! * `tune_20_iterations`: the whole `ergc tune` loop (compile, sensitivity run and monitor per
//!   iteration, the stability test of every step), without output.

use divan::{black_box, Bencher};
use ergc::check::CheckOptions;
use ergc::pipeline::front_end;
use ergc::tune::{self, plant, Parameters, TuneOptions};

fn main() {
    divan::main();
}

fn mission() -> ergc::check::Mission {
    let src = include_str!("../../../specs/paper/double_integrator.stl");
    let fe = front_end(0, src, &CheckOptions { name: "double_integrator".into(), overrides: vec![] });
    fe.mission.expect("the paper mission checks")
}

#[divan::bench(sample_count = 20)]
fn plain_simulation(b: Bencher) {
    let m = mission();
    let params = Parameters::of(&m).expect("tunable");
    let prog = tune::program_at(&params, &m, &params.values).expect("compiles");
    b.bench(|| black_box(ergc::sim::erg::simulate(black_box(&prog))));
}

#[divan::bench(sample_count = 20)]
fn sensitivity_gradient(b: Bencher) {
    let m = mission();
    let params = Parameters::of(&m).expect("tunable");
    let prog = tune::program_at(&params, &m, &params.values).expect("compiles");
    b.bench(|| {
        let derivs = plant::plant_derivatives(black_box(&prog), &params.directions).expect("derivatives");
        black_box(tune::simulate_with_sensitivities(&prog, &derivs).gradient(None))
    });
}

#[divan::bench(sample_count = 10)]
fn central_differences(b: Bencher) {
    let m = mission();
    let params = Parameters::of(&m).expect("tunable");
    let progs: Vec<_> = (0..5)
        .map(|i| {
            let mut v = params.values.clone();
            if i > 0 {
                v[(i - 1) / 2] += if i % 2 == 0 { -1e-6 } else { 1e-6 };
            }
            tune::program_at(&params, &m, &v).expect("compiles")
        })
        .collect();
    b.bench(|| {
        for p in &progs {
            black_box(tune::trace_loss(p, &ergc::sim::erg::simulate(p), None));
        }
    });
}

#[divan::bench(sample_count = 5)]
fn tune_20_iterations(b: Bencher) {
    let m = mission();
    b.bench(|| {
        black_box(
            tune::tune(
                &m,
                &TuneOptions { iterations: 20, step: 0.05, from_unsafe: false, force_gradient: false, line_search: true },
                |_| {},
            )
            .expect("tunes"),
        )
    });
}
