//! The quadrotor's extra report: the vehicle's own clearance to every obstacle, its
//! tracking error to the reference model, tilt, thrust and moment ranges, SO(3) drift, and the
//! spec on the reference model; plots of the trajectory in three orthogonal projections and of
//! the vehicle's tracking error, tilt, thrust and moment over time.

use serde::Serialize;

use crate::check::typed::Mission;
use crate::compile::Program;
use crate::monitor;
use crate::report::{report_with_fine_clearance, spec_result, FineClearance, Report, SpecResult, Timing};
use crate::sim::quadrotor::{Peak, QuadrotorParams, QuadrotorRun};

/// The schema version of the `vehicle` section of `report.json`.
pub const VEHICLE_SCHEMA: u32 = 1;

/// A value with its time, written as a JSON number even when not finite.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct At {
    /// The value.
    #[serde(serialize_with = "crate::number::json::f64")]
    pub value: f64,
    /// Its time, s.
    #[serde(serialize_with = "crate::number::json::f64")]
    pub at: f64,
}

impl From<Peak> for At {
    fn from(p: Peak) -> At {
        At { value: p.value, at: p.at }
    }
}

/// The vehicle's clearance to one obstacle: centre distance minus arm.
#[derive(Clone, Debug, Serialize)]
pub struct VehicleClearance {
    /// The obstacle.
    pub obstacle: String,
    /// Minimum over the governor samples.
    pub samples: At,
    /// Minimum over every vehicle sub-step.
    pub substeps: At,
    /// Minimum of the reference model's clearance (what the ERG guarantees), over the samples.
    pub reference: At,
}

/// The `vehicle` section of a quadrotor run's report.
#[derive(Clone, Debug, Serialize)]
pub struct VehicleReport {
    /// [`VEHICLE_SCHEMA`].
    pub schema: u32,
    /// Frames, units and gain conventions, in words.
    pub conventions: String,
    /// The vehicle parameters.
    pub parameters: QuadrotorParams,
    /// Vehicle sub-step, s, and sub-steps per governor step.
    #[serde(serialize_with = "crate::number::json::f64")]
    pub substep: f64,
    /// Sub-steps per governor step.
    pub substeps_per_step: usize,
    /// Per obstacle.
    pub clearance: Vec<VehicleClearance>,
    /// The spec on the reference model's output x_d (the report's `agent` is the vehicle).
    pub reference: SpecResult,
    /// Largest ‖x − x_d‖, m.
    pub tracking_error_max: At,
    /// Largest ‖e_R‖.
    pub attitude_error_max: At,
    /// Largest tilt, degrees.
    pub tilt_max_deg: At,
    /// Largest ‖Ω‖, rad/s.
    pub rate_max: At,
    /// Thrust range, N.
    pub thrust_min: At,
    /// Largest thrust, N.
    pub thrust_max: At,
    /// Hover thrust m g, N (for scale).
    #[serde(serialize_with = "crate::number::json::f64")]
    pub hover_thrust: f64,
    /// Largest ‖M‖, N·m.
    pub moment_max: At,
    /// Largest |M_i| per body axis, N·m.
    pub moment_axis_max: [At; 3],
    /// Largest ‖RᵀR − I‖_F over the run.
    pub orthogonality_max: At,
    /// Largest |det R − 1| over the run.
    pub determinant_max: At,
    /// Samples at which the reference model's clearance was negative.
    pub reference_collisions: usize,
}

/// The conventions stated in every vehicle report.
pub const CONVENTIONS: &str = "Vehicle simulated in Lee's frame (e3 down): x' = v, m v' = m g e3 - f R e3, R' = R hat(Omega), \
J Omega' + Omega x J Omega = M; reported positions are in the mission frame (z up), x_mission = diag(1,-1,-1) x_Lee. \
SI units (m, s, kg, N, N m, rad; g = 9.81). kx, kv are force gains in N/m and N s/m (Lee 2010: 16 m and 5.6 m); \
kR, kOmega in N m/rad and N m s/rad. Thrust and moment are unsaturated. RKMK4 at the sub-step with f, M held over it; \
Omega_d and Omega_d' in closed form from the reference model's jerk and snap (right derivatives at governor steps).";

/// Builds the vehicle section of a quadrotor run.
pub fn vehicle_report(
    mission: &Mission,
    source: &str,
    program: &Program,
    params: &QuadrotorParams,
    run: &QuadrotorRun,
) -> Result<VehicleReport, monitor::EvalError> {
    let v = &run.vehicle;
    let x = &v.extremes;
    let times = &run.trace.t;
    let n = times.len().min(v.reference.first().map_or(0, Vec::len));
    let reference_columns: Vec<Vec<f64>> = v.reference.iter().map(|c| c[..n].to_vec()).collect();
    let reference = spec_result(mission, source, &times[..n], &reference_columns)?;
    let sample_min = |c: &[f64]| {
        let mut best = At { value: f64::INFINITY, at: 0.0 };
        for (value, t) in c.iter().zip(times) {
            if *value < best.value {
                best = At { value: *value, at: *t };
            }
        }
        best
    };
    let clearance = program
        .obstacles
        .iter()
        .enumerate()
        .map(|(j, o)| VehicleClearance {
            obstacle: o.name.clone(),
            samples: sample_min(&run.trace.clearance[j]),
            substeps: x.clearance_min[j].into(),
            reference: sample_min(&v.reference_clearance[j]),
        })
        .collect();
    Ok(VehicleReport {
        schema: VEHICLE_SCHEMA,
        conventions: CONVENTIONS.into(),
        parameters: params.clone(),
        substep: v.substep,
        substeps_per_step: v.substeps_per_step,
        clearance,
        reference,
        tracking_error_max: x.tracking_error_max.into(),
        attitude_error_max: x.attitude_error_max.into(),
        tilt_max_deg: At { value: x.tilt_max.value.to_degrees(), at: x.tilt_max.at },
        rate_max: x.rate_max.into(),
        thrust_min: x.thrust_min.into(),
        thrust_max: x.thrust_max.into(),
        hover_thrust: params.mass * params.gravity,
        moment_max: x.moment_max.into(),
        moment_axis_max: x.moment_axis_max.map(At::from),
        orthogonality_max: x.orthogonality_max.into(),
        determinant_max: x.determinant_max.into(),
        reference_collisions: v.reference_collisions,
    })
}

/// The report of a quadrotor run and its vehicle section. The report's `agent`, `clearance` and
/// collision events are the rigid body's; its `continuous_clearance` is the vehicle's minimum over
/// every sub-step (resolution = sub-steps per governor step), not a re-integration of the
/// reference model, so a vehicle that dips below zero between samples makes the run unsafe.
pub fn quadrotor_report(
    mission: &Mission,
    source: &str,
    program: &Program,
    params: &QuadrotorParams,
    run: &QuadrotorRun,
    timing: Timing,
) -> Result<(Report, VehicleReport), monitor::EvalError> {
    let x = &run.vehicle.extremes;
    let fine = program.obstacles.iter().zip(&x.clearance_min).min_by(|a, b| a.1.value.total_cmp(&b.1.value)).map(|(o, p)| FineClearance {
        min: p.value,
        at: p.at,
        obstacle: o.name.clone(),
        resolution: run.vehicle.substeps_per_step,
    });
    let mut report = report_with_fine_clearance(mission, source, program, &run.trace, "erg", timing, fine)?;
    if report.verdict.satisfaction == "verified" {
        if let Some((e, c, t)) = tube_exceeded(run) {
            report.verdict.satisfaction = "observed".into();
            report.verdict.observed_because = Some(format!(
                "observed only: the vehicle's tracking error ({} m at {} s) exceeded the reference model's clearance there ({} m); \
                 Δ and the task barriers cover the reference model only (docs/method.md#claims)",
                crate::number::fixed(e, 4),
                crate::number::fixed(t, 2),
                crate::number::fixed(c, 4)
            ));
        }
    }
    Ok((report, vehicle_report(mission, source, program, params, run)?))
}

/// The first sample where the vehicle's tracking error ‖x − x_d‖ exceeds the reference model's
/// clearance `min_j sd_j(x_d) − inflation` (error, clearance, time): up to there the rigid body
/// lies within the tube the reference model's Δ keeps clear, by the triangle inequality
/// (docs/method.md#claims). None when it never does.
fn tube_exceeded(run: &QuadrotorRun) -> Option<(f64, f64, f64)> {
    let v = &run.vehicle;
    let n = run.trace.t.len().min(v.tracking_error.len());
    (0..n).find_map(|k| {
        let clearance = v.reference_clearance.iter().filter_map(|c| c.get(k).copied()).fold(f64::INFINITY, f64::min);
        let e = v.tracking_error[k];
        // NaN counts as exceeded.
        (e.is_nan() || e > clearance).then_some((e, clearance, run.trace.t[k]))
    })
}

/// `report.json` of a quadrotor run: the ordinary report with a `vehicle` section added.
#[derive(Serialize)]
pub struct QuadrotorReport<'a> {
    /// The ordinary report, whose `agent`, `clearance` and collision events are the vehicle's.
    #[serde(flatten)]
    pub report: &'a Report,
    /// The vehicle section.
    pub vehicle: &'a VehicleReport,
}

impl VehicleReport {
    /// Lines appended to the text summary of `ergc simulate` (numbers by [`crate::number`]).
    pub fn text(&self) -> String {
        use crate::number::{fixed as f, scientific};
        use std::fmt::Write;
        let mut s = String::new();
        let _ = writeln!(
            s,
            "  vehicle (rigid body, {} sub-steps of {} ms per governor step):",
            self.substeps_per_step,
            f(self.substep * 1e3, 1)
        );
        let _ = writeln!(
            s,
            "    reference model x_d: {} (robustness {})",
            if self.reference.satisfied { "satisfied" } else { "violated" },
            f(self.reference.robustness, 3)
        );
        for c in &self.clearance {
            let _ = writeln!(
                s,
                "    clearance to `{}`: vehicle {} m at {} s (sub-steps {}), reference {} m",
                c.obstacle,
                f(c.samples.value, 3),
                f(c.samples.at, 2),
                f(c.substeps.value, 3),
                f(c.reference.value, 3)
            );
        }
        let _ = writeln!(
            s,
            "    max tracking error |x - x_d| = {} m at {} s, max |e_R| = {}",
            f(self.tracking_error_max.value, 4),
            f(self.tracking_error_max.at, 2),
            scientific(self.attitude_error_max.value, 2)
        );
        let _ = writeln!(
            s,
            "    max tilt = {} deg at {} s, max |Omega| = {} rad/s",
            f(self.tilt_max_deg.value, 2),
            f(self.tilt_max_deg.at, 2),
            f(self.rate_max.value, 3)
        );
        let _ = writeln!(
            s,
            "    thrust in [{}, {}] N (hover {} N)",
            f(self.thrust_min.value, 3),
            f(self.thrust_max.value, 3),
            f(self.hover_thrust, 3)
        );
        let _ = writeln!(
            s,
            "    max |M| = {} N m at {} s (per axis {}, {}, {})",
            f(self.moment_max.value, 4),
            f(self.moment_max.at, 2),
            f(self.moment_axis_max[0].value, 4),
            f(self.moment_axis_max[1].value, 4),
            f(self.moment_axis_max[2].value, 4)
        );
        let _ = writeln!(
            s,
            "    SO(3): max |R^T R - I| = {}, max |det R - 1| = {}",
            scientific(self.orthogonality_max.value, 1),
            scientific(self.determinant_max.value, 1)
        );
        s
    }
}
