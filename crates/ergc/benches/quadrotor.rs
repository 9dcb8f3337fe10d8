//! The full quadrotor loop on `specs/paper/quadrotor.stl`: per 100 Hz governor step, the ERG step
//! on the reference model (barriers, DSM, QP) and 10 sub-steps of 1 ms of the rigid body (Lee's
//! controller with Ω_d, Ω̇_d in closed form, one RKMK4 step, clearance to every obstacle).
//! `cargo bench --bench quadrotor`; items are governor steps, so items/s is steps per second.
//! The pieces are timed alone for comparison: the ERG loop on the same program without the
//! vehicle, and one vehicle sub-step (controller + RKMK4).

use ergc::check::CheckOptions;
use ergc::compile::{compile, Program};
use ergc::sim::quadrotor::{geometric_control, simulate, Desired, QuadrotorOptions, QuadrotorParams, RigidBody};
use nalgebra::{Matrix3, Vector3};

fn main() {
    divan::main();
}

fn paper() -> (Program, QuadrotorParams) {
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../specs/paper/quadrotor.stl")).expect("paper spec");
    let fe = ergc::pipeline::front_end(0, &text, &CheckOptions { name: "bench".into(), overrides: vec![] });
    let mission = fe.mission.expect("quadrotor mission checks");
    let params = QuadrotorParams::from_plant(&mission.plant.as_ref().unwrap().kind).unwrap();
    (compile(&mission).expect("quadrotor mission compiles").0, params)
}

/// One whole run: 5,000 governor steps (50 s), 50,000 vehicle sub-steps.
#[divan::bench(sample_count = 10)]
fn quadrotor_run(bencher: divan::Bencher) {
    let (p, params) = paper();
    let options = QuadrotorOptions::default();
    bencher
        .counter(divan::counter::ItemsCount::new(p.simulate.steps))
        .bench(|| simulate(divan::black_box(&p), divan::black_box(&params), &options).unwrap());
}

/// The ERG loop alone on the same program (the reference model as the agent).
#[divan::bench(sample_count = 10)]
fn reference_model_only(bencher: divan::Bencher) {
    let (p, _) = paper();
    bencher.counter(divan::counter::ItemsCount::new(p.simulate.steps)).bench(|| ergc::sim::erg::simulate(divan::black_box(&p)));
}

/// One vehicle sub-step: Lee's controller on a moving reference, then one RKMK4 step of 1 ms.
#[divan::bench]
fn vehicle_substep(bencher: divan::Bencher) {
    let (_, params) = paper();
    let body = RigidBody {
        x: Vector3::new(0.1, -0.05, -1.02),
        v: Vector3::new(0.4, 0.1, -0.05),
        r: Matrix3::identity(),
        omega: Vector3::new(0.02, -0.01, 0.0),
    };
    let d = Desired {
        x: Vector3::new(0.12, -0.04, -1.0),
        v: Vector3::new(0.45, 0.1, 0.0),
        a: Vector3::new(0.3, -0.1, 0.05),
        jerk: Vector3::new(-0.2, 0.1, 0.0),
        snap: Vector3::new(0.1, 0.0, -0.1),
    };
    let b1d = params.b1d();
    bencher.bench(|| {
        let mut b = divan::black_box(&body).clone();
        let c = geometric_control(&params, &b, divan::black_box(&d), &b1d).unwrap();
        b.step(&params, c.thrust, &c.moment, 1e-3);
        b
    });
}
