//! The quadrotor case study (the paper's Figure 3) end to end: `specs/paper/quadrotor.stl`
//! compiled and flown by the rigid body under Lee's controller on the ERG reference model, its
//! report and its rounded run summary (snapshot), the `ergc simulate` outputs, and E0513.

use ergc::check::CheckOptions;
use ergc::compile::{compile, Program};
use ergc::report::vehicle::{quadrotor_report, VehicleReport};
use ergc::report::{round, Report};
use ergc::sim::quadrotor::{simulate, QuadrotorOptions, QuadrotorParams, QuadrotorRun};
use ergc::sim::trace::EventKind;
use serde::Serialize;

const PATH: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../../specs/paper/quadrotor.stl");

/// The checked mission, its program, the vehicle, the source and the compiler's warning codes.
fn paper() -> (ergc::check::Mission, Program, QuadrotorParams, String, Vec<String>) {
    let text = std::fs::read_to_string(PATH).unwrap();
    let fe = ergc::pipeline::front_end(0, &text, &CheckOptions { name: "quadrotor".into(), overrides: vec![] });
    assert!(fe.diagnostics.is_empty(), "{:?}", fe.diagnostics);
    let mission = fe.mission.expect("the quadrotor mission checks");
    let (program, warnings) = compile(&mission).expect("the quadrotor mission compiles");
    let warnings = warnings.iter().map(|w| ergc::diagnostics::Diagnostic::from(w).code.as_str().to_string()).collect();
    let params = QuadrotorParams::from_plant(&mission.plant.as_ref().unwrap().kind).expect("a quadrotor plant");
    (mission, program, params, text, warnings)
}

fn flown() -> (Program, QuadrotorRun, Report, VehicleReport, Vec<String>) {
    let (mission, program, params, text, warnings) = paper();
    let run = simulate(&program, &params, &QuadrotorOptions::default()).expect("the quadrotor flies");
    let (report, vehicle) = quadrotor_report(&mission, &text, &program, &params, &run, Default::default()).unwrap();
    (program, run, report, vehicle, warnings)
}

/// The run's figures, rounded so that they are stable across machines.
#[derive(Serialize)]
struct Summary {
    compile_warnings: Vec<String>,
    verdict: String,
    samples: usize,
    substeps_per_step: usize,
    min_dsm: f64,
    min_dsm_at: f64,
    t_g: Option<f64>,
    t_a: Option<f64>,
    vehicle_robustness: f64,
    reference_robustness: f64,
    governor_robustness: Option<f64>,
    /// Per obstacle: vehicle over the samples, vehicle over every sub-step, reference model.
    clearance: Vec<(String, f64, f64, f64)>,
    tracking_error_max_mm: f64,
    tilt_max_deg: f64,
    rate_max: f64,
    thrust_range: (f64, f64),
    hover_thrust: f64,
    moment_max: f64,
    moment_axis_max: [f64; 3],
    so3_drift_below_1e_9: bool,
    max_slack: f64,
    events: Vec<String>,
}

#[test]
fn paper_quadrotor_is_safe_satisfied_and_matches_its_summary() {
    let (program, run, report, vehicle, compile_warnings) = flown();
    let trace = &run.trace;
    assert_eq!(trace.len(), program.simulate.steps + 1);
    assert!(!trace.stopped_early);
    // Δ > 0 throughout, and the vehicle's own clearance (centre distance minus arm) ≥ 0 at every
    // sample and at every 1 ms sub-step.
    assert!(trace.dsm.iter().all(|d| *d > 0.0));
    for c in &trace.clearance {
        assert!(c.iter().all(|v| *v >= 0.0));
    }
    assert!(vehicle.clearance.iter().all(|c| c.samples.value >= 0.0 && c.substeps.value >= 0.0 && c.reference.value >= 0.0));
    assert!(trace.find(EventKind::Collision).is_none() && trace.find(EventKind::QpFailed).is_none());
    // R stays on SO(3) over the whole run.
    assert!(vehicle.orthogonality_max.value <= 1e-9 && vehicle.determinant_max.value <= 1e-9);
    assert!(report.verdict.safe && report.verdict.satisfied, "{}", report.text());
    assert!(vehicle.reference.satisfied);
    // The report's between-samples clearance is the vehicle's sub-step minimum.
    let fine = report.continuous_clearance.as_ref().unwrap();
    let sub = vehicle.clearance.iter().map(|c| c.substeps.value).fold(f64::INFINITY, f64::min);
    assert_eq!(fine.min, sub);
    assert_eq!(fine.resolution, 10);

    let dsm = report.dsm.as_ref().unwrap();
    let summary = Summary {
        compile_warnings,
        verdict: report.verdict.summary.clone(),
        samples: report.samples,
        substeps_per_step: vehicle.substeps_per_step,
        min_dsm: round(dsm.min, 4),
        min_dsm_at: round(dsm.at, 2),
        t_g: report.completion.t_g.map(|t| round(t, 2)),
        t_a: report.completion.t_a.map(|t| round(t, 2)),
        vehicle_robustness: round(report.agent.robustness, 3),
        reference_robustness: round(vehicle.reference.robustness, 3),
        governor_robustness: report.governor.as_ref().map(|g| round(g.robustness, 3)),
        clearance: vehicle
            .clearance
            .iter()
            .map(|c| (c.obstacle.clone(), round(c.samples.value, 3), round(c.substeps.value, 3), round(c.reference.value, 3)))
            .collect(),
        tracking_error_max_mm: round(vehicle.tracking_error_max.value * 1e3, 1),
        tilt_max_deg: round(vehicle.tilt_max_deg.value, 2),
        rate_max: round(vehicle.rate_max.value, 3),
        thrust_range: (round(vehicle.thrust_min.value, 2), round(vehicle.thrust_max.value, 2)),
        hover_thrust: round(vehicle.hover_thrust, 3),
        moment_max: round(vehicle.moment_max.value, 3),
        moment_axis_max: vehicle.moment_axis_max.map(|m| round(m.value, 3)),
        so3_drift_below_1e_9: vehicle.orthogonality_max.value <= 1e-9 && vehicle.determinant_max.value <= 1e-9,
        max_slack: round(report.slack.max, 4),
        events: report.events.iter().map(|e| e.code.as_str().to_string()).collect(),
    };
    insta::assert_yaml_snapshot!("paper_quadrotor_summary", summary);
}

#[test]
fn simulate_cli_writes_the_vehicle_outputs() {
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("quadrotor-cli");
    let _ = std::fs::remove_dir_all(&dir);
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_ergc"))
        .args(["simulate", PATH, "--out"])
        .arg(&dir)
        .env("NO_COLOR", "1")
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert_eq!(out.status.code(), Some(0), "{stdout}\n{}", String::from_utf8_lossy(&out.stderr));
    assert!(stdout.contains("safe, satisfied") && stdout.contains("vehicle (rigid body"), "{stdout}");
    for name in ["report.json", "trace.csv", "vehicle.csv", "trajectory.svg", "conjuncts.svg", "dsm.svg", "vehicle.svg"] {
        let bytes = std::fs::read(dir.join(name)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert!(bytes.len() > 200, "{name}");
    }
    let json: serde_json::Value = serde_json::from_slice(&std::fs::read(dir.join("report.json")).unwrap()).unwrap();
    assert_eq!(json["vehicle"]["substeps_per_step"], 10);
    assert!(json["vehicle"]["clearance"].as_array().unwrap().len() == 3);
    let csv = std::fs::read_to_string(dir.join("vehicle.csv")).unwrap();
    assert_eq!(csv.lines().count(), 5002);
    assert!(csv.starts_with("t,x0,x1,x2,"));
    // The three projections (trajectory.svg's views; tests/plots.rs checks their layout) show
    // the reference model beside the vehicle.
    let svg = std::fs::read_to_string(dir.join("trajectory.svg")).unwrap();
    assert!(svg.contains("top (x-y)") && svg.contains("side (x-z)") && svg.contains("front (y-z)"));
    assert!(svg.contains("reference x_d") && svg.contains("vehicle x") && svg.contains("obstacle + arm"));
    assert!(!dir.join("trajectory_3d.svg").exists());
}

#[test]
fn an_unflyable_program_is_e0513() {
    let (_, _, params, _, _) = paper();
    // The planar paper mission's reference model is not the 3-D double integrator.
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../specs/paper/double_integrator.stl")).unwrap();
    let fe = ergc::pipeline::front_end(0, &text, &CheckOptions::default());
    let (planar, _) = compile(&fe.mission.unwrap()).unwrap();
    let e = simulate(&planar, &params, &QuadrotorOptions::default()).expect_err("not flyable");
    assert_eq!(e, ergc::sim::quadrotor::QuadrotorError::ReferenceShape { n: 4, m: 2, p: 2 });
    let d = ergc::diagnostics::messages::quadrotor_error(&e, ergc::span::Span::new(0, 0, 1));
    assert_eq!(d.code, ergc::diagnostics::Code::E0513);
    // A non-physical sub-step or mass is caught before the run.
    let (_, program, params, _, _) = paper();
    let bad = QuadrotorOptions { substep: 0.0, ..QuadrotorOptions::default() };
    assert!(matches!(simulate(&program, &params, &bad), Err(ergc::sim::quadrotor::QuadrotorError::Parameter { name: "substep", .. })));
    let heavy = QuadrotorParams { mass: f64::NAN, ..params };
    assert!(matches!(
        simulate(&program, &heavy, &QuadrotorOptions::default()),
        Err(ergc::sim::quadrotor::QuadrotorError::Parameter { name: "mass", .. })
    ));
}

/// `ergc compare` and `ergc sweep` on the quadrotor mission fly the same rigid body as
/// `ergc simulate`: the ERG row (safe, satisfied, robustness, t_a, min clearance, min Δ, max
/// slack, QP counts) is the same number for number, and compare.json holds simulate's report.
#[test]
fn compare_and_sweep_give_simulate_s_erg_row() {
    let tmp = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("quadrotor-rows");
    let _ = std::fs::remove_dir_all(&tmp);
    let run = |args: &[&str]| {
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_ergc")).args(args).env("NO_COLOR", "1").output().unwrap();
        assert_eq!(out.status.code(), Some(0), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
        out
    };
    let simulated = run(&["simulate", PATH, "--no-write", "--format", "json"]);
    let mut report: serde_json::Value = serde_json::from_slice(&simulated.stdout).unwrap();
    let compare_dir = tmp.join("compare");
    run(&["compare", PATH, "--out", compare_dir.to_str().unwrap()]);
    let compared: serde_json::Value = serde_json::from_slice(&std::fs::read(compare_dir.join("compare.json")).unwrap()).unwrap();
    let sweep_dir = tmp.join("sweep");
    run(&["sweep", PATH, "--param", "mass=4.34", "--controller", "erg", "--out", sweep_dir.to_str().unwrap()]);
    let csv = std::fs::read_to_string(sweep_dir.join("sweep.csv")).unwrap();

    // The row as simulate's report gives it.
    let min_clearance = report["clearance"].as_array().unwrap().iter().map(|c| c["min"].as_f64().unwrap()).fold(f64::INFINITY, f64::min);
    let want = serde_json::json!({
        "safe": report["verdict"]["safe"],
        "satisfied": report["verdict"]["satisfied"],
        "robustness": report["agent"]["robustness"],
        "t_a": report["completion"]["t_a"],
        "min_clearance": min_clearance,
        "min_dsm": report["dsm"]["min"],
        "max_slack": report["slack"]["max"],
    });
    assert_eq!(want["safe"], true, "{want}");
    // compare.json: one run (the HOCBF does not support a quadrotor), the same row and report.
    let runs = compared["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 1);
    let erg = &runs[0];
    for key in ["safe", "satisfied", "robustness", "t_a", "min_clearance", "min_dsm", "max_slack"] {
        assert_eq!(erg[key], want[key], "compare.json `{key}`");
    }
    let mut from_compare = erg["report"].clone();
    from_compare["vehicle"] = erg["vehicle"].clone();
    for r in [&mut report, &mut from_compare] {
        r.as_object_mut().unwrap().remove("timing");
    }
    assert_eq!(from_compare, report, "compare.json holds simulate's report and vehicle section");
    // sweep.csv: the header and one ERG row at the file's own mass.
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let row: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert!(lines.next().is_none(), "{csv}");
    let cell = |name: &str| row[header.iter().position(|h| *h == name).unwrap()];
    assert_eq!((cell("controller"), cell("status")), ("erg", "ok"));
    for key in ["safe", "satisfied"] {
        assert_eq!(cell(key), want[key].to_string(), "sweep.csv `{key}`");
    }
    for key in ["robustness", "t_a", "min_clearance", "min_dsm", "max_slack"] {
        assert_eq!(cell(key).parse::<f64>().unwrap(), want[key].as_f64().unwrap(), "sweep.csv `{key}`");
    }
    assert_eq!(
        (cell("qp_infeasible"), cell("qp_solver_trouble")),
        (erg["qp_infeasible"].to_string().as_str(), erg["qp_solver_trouble"].to_string().as_str())
    );
}
