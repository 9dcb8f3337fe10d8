//! The quadrotor's extra report (issue 7): the vehicle's own clearance to every obstacle, its
//! tracking error to the reference model, tilt, thrust and moment ranges, SO(3) drift, and the
//! spec on the reference model; plots of the trajectory in three orthogonal projections and of
//! the vehicle's tracking error, tilt, thrust and moment over time.

use plotters::prelude::*;
use serde::Serialize;

use crate::check::typed::Mission;
use crate::compile::Program;
use crate::geometry::Shape;
use crate::monitor;
use crate::report::plot::outline;
use crate::report::{json_f64, report_with_fine_clearance, spec_result, FineClearance, Report, SpecResult, Timing};
use crate::sim::quadrotor::{Peak, QuadrotorParams, QuadrotorRun};

/// The schema version of the `vehicle` section of `report.json`.
pub const VEHICLE_SCHEMA: u32 = 1;

/// A value with its time, written as a JSON number even when not finite.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct At {
    /// The value.
    #[serde(serialize_with = "json_f64")]
    pub value: f64,
    /// Its time, s.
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
    let report = report_with_fine_clearance(mission, source, program, &run.trace, "erg", timing, fine)?;
    Ok((report, vehicle_report(mission, source, program, params, run)?))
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
    /// Lines appended to the text summary of `ergc simulate`.
    pub fn text(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let _ =
            writeln!(s, "  vehicle (rigid body, {} sub-steps of {:.1} ms per governor step):", self.substeps_per_step, self.substep * 1e3);
        let _ = writeln!(
            s,
            "    reference model x_d: {} (robustness {:.3})",
            if self.reference.satisfied { "satisfied" } else { "violated" },
            self.reference.robustness
        );
        for c in &self.clearance {
            let _ = writeln!(
                s,
                "    clearance to `{}`: vehicle {:.3} m at {:.2} s (sub-steps {:.3}), reference {:.3} m",
                c.obstacle, c.samples.value, c.samples.at, c.substeps.value, c.reference.value
            );
        }
        let _ = writeln!(
            s,
            "    max tracking error |x - x_d| = {:.4} m at {:.2} s, max |e_R| = {:.2e}",
            self.tracking_error_max.value, self.tracking_error_max.at, self.attitude_error_max.value
        );
        let _ = writeln!(
            s,
            "    max tilt = {:.2} deg at {:.2} s, max |Omega| = {:.3} rad/s",
            self.tilt_max_deg.value, self.tilt_max_deg.at, self.rate_max.value
        );
        let _ =
            writeln!(s, "    thrust in [{:.3}, {:.3}] N (hover {:.3} N)", self.thrust_min.value, self.thrust_max.value, self.hover_thrust);
        let _ = writeln!(
            s,
            "    max |M| = {:.4} N m at {:.2} s (per axis {:.4}, {:.4}, {:.4})",
            self.moment_max.value,
            self.moment_max.at,
            self.moment_axis_max[0].value,
            self.moment_axis_max[1].value,
            self.moment_axis_max[2].value
        );
        let _ = writeln!(
            s,
            "    SO(3): max |R^T R - I| = {:.1e}, max |det R - 1| = {:.1e}",
            self.orthogonality_max.value, self.determinant_max.value
        );
        s
    }
}

/// The projection of a 3-D shape onto axes (i, j), as a 2-D shape.
fn project(shape: &Shape, i: usize, j: usize) -> Option<Shape> {
    match shape {
        Shape::Ball { center, radius } if center.len() == 3 => Some(Shape::Ball { center: vec![center[i], center[j]], radius: *radius }),
        Shape::Box { lo, hi } if lo.len() == 3 => Some(Shape::Box { lo: vec![lo[i], lo[j]], hi: vec![hi[i], hi[j]] }),
        _ => None,
    }
}

/// Grows a 2-D shape by `r` for drawing (a ball's radius, a box's sides; corners stay square).
fn grown(shape: &Shape, r: f64) -> Shape {
    match shape {
        Shape::Ball { center, radius } => Shape::Ball { center: center.clone(), radius: radius + r },
        Shape::Box { lo, hi } => Shape::Box { lo: lo.iter().map(|v| v - r).collect(), hi: hi.iter().map(|v| v + r).collect() },
        other => other.clone(),
    }
}

/// The trajectory of a quadrotor run in three orthogonal projections (top x–y, side x–z, front
/// y–z; z up), with obstacles (solid) and their arm inflation (outline), goals, the governor,
/// the reference model and the vehicle. Returns the SVG text.
pub fn projections_svg(mission: &Mission, program: &Program, run: &QuadrotorRun) -> Result<String, String> {
    let trace = &run.trace;
    let reference = &run.vehicle.reference;
    if trace.y.len() != 3 || trace.g.len() != 3 || reference.len() != 3 {
        return Err("a quadrotor trace has three position columns".into());
    }
    let arm = program.obstacles.first().map_or(0.0, |o| o.inflation);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (1500, 560)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let root = root.titled(&format!("{}: trajectory (z up)", program.name), ("sans-serif", 22)).map_err(|e| e.to_string())?;
        let panels = root.split_evenly((1, 3));
        let axes = [
            (0usize, 1usize, "x [m]", "y [m]", "top (x-y)"),
            (0, 2, "x [m]", "z [m]", "side (x-z)"),
            (1, 2, "y [m]", "z [m]", "front (y-z)"),
        ];
        for (panel, (i, j, xl, yl, caption)) in panels.iter().zip(axes) {
            let mut lo = (f64::INFINITY, f64::INFINITY);
            let mut hi = (f64::NEG_INFINITY, f64::NEG_INFINITY);
            let mut grow = |a: f64, b: f64| {
                if a.is_finite() && b.is_finite() {
                    lo = (lo.0.min(a), lo.1.min(b));
                    hi = (hi.0.max(a), hi.1.max(b));
                }
            };
            let regions: Vec<(String, Shape, bool)> =
                mission.regions.iter().filter_map(|r| Some((r.name.clone(), project(&r.shape, i, j)?, r.obstacle))).collect();
            for (_, s, _) in &regions {
                let (l, h) = s.bounds();
                grow(l[0], l[1]);
                grow(h[0], h[1]);
            }
            for cols in [&trace.y, &trace.g] {
                for (a, b) in cols[i].iter().zip(&cols[j]) {
                    grow(*a, *b);
                }
            }
            if !lo.0.is_finite() {
                lo = (-1.0, -1.0);
                hi = (1.0, 1.0);
            }
            let side = (hi.0 - lo.0).max(hi.1 - lo.1) * 1.08 + 1e-9;
            let (cx, cy) = (0.5 * (lo.0 + hi.0), 0.5 * (lo.1 + hi.1));
            let mut chart = ChartBuilder::on(panel)
                .caption(caption, ("sans-serif", 16))
                .margin(10)
                .x_label_area_size(34)
                .y_label_area_size(44)
                .build_cartesian_2d((cx - side / 2.0)..(cx + side / 2.0), (cy - side / 2.0)..(cy + side / 2.0))
                .map_err(|e| e.to_string())?;
            chart.configure_mesh().x_desc(xl).y_desc(yl).draw().map_err(|e| e.to_string())?;
            for (_, shape, obstacle) in &regions {
                let pts = outline(shape);
                let color = if *obstacle { RGBColor(200, 40, 40) } else { RGBColor(40, 90, 200) };
                chart
                    .draw_series(std::iter::once(Polygon::new(pts.clone(), color.mix(if *obstacle { 0.45 } else { 0.15 }))))
                    .map_err(|e| e.to_string())?;
                chart.draw_series(std::iter::once(PathElement::new(pts, color.stroke_width(1)))).map_err(|e| e.to_string())?;
                if *obstacle && arm > 0.0 {
                    let pts = outline(&grown(shape, arm));
                    chart.draw_series(DashedLineSeries::new(pts, 4, 4, color.stroke_width(1))).map_err(|e| e.to_string())?;
                }
            }
            let series: [(&str, RGBColor, &Vec<Vec<f64>>, bool); 3] = [
                ("governor g", RGBColor(230, 130, 0), &trace.g, true),
                ("reference x_d", RGBColor(40, 160, 60), reference, false),
                ("vehicle x", RGBColor(20, 20, 20), &trace.y, false),
            ];
            for (label, color, cols, dashed) in series {
                let pts: Vec<(f64, f64)> = cols[i].iter().zip(&cols[j]).map(|(a, b)| (*a, *b)).collect();
                let width = if label.starts_with("vehicle") { 2 } else { 1 };
                let drawn = if dashed {
                    chart.draw_series(DashedLineSeries::new(pts, 6, 4, color.stroke_width(width))).map_err(|e| e.to_string())?
                } else {
                    chart.draw_series(LineSeries::new(pts, color.stroke_width(width))).map_err(|e| e.to_string())?
                };
                drawn.label(label).legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)));
            }
            chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw().map_err(|e| e.to_string())?;
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// The vehicle over time: tracking error (mm), tilt (deg), thrust (N) and ‖M‖ (N·m), one
/// panel each, at the governor samples. Returns the SVG text.
pub fn vehicle_svg(program: &Program, run: &QuadrotorRun) -> Result<String, String> {
    let v = &run.vehicle;
    let t = &run.trace.t;
    let moment: Vec<f64> = (0..v.thrust.len()).map(|k| (0..3).map(|i| v.moment[i][k].powi(2)).sum::<f64>().sqrt()).collect();
    let tracking: Vec<f64> = v.tracking_error.iter().map(|e| e * 1e3).collect();
    let tilt: Vec<f64> = v.tilt.iter().map(|a| a.to_degrees()).collect();
    let panels: [(&str, &[f64]); 4] =
        [("tracking error |x - x_d| [mm]", &tracking), ("tilt [deg]", &tilt), ("thrust f [N]", &v.thrust), ("moment |M| [N m]", &moment)];
    let t1 = t.last().copied().unwrap_or(1.0).max(1e-9);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 900)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let root = root.titled(&format!("{}: vehicle", program.name), ("sans-serif", 22)).map_err(|e| e.to_string())?;
        for (area, (label, values)) in root.split_evenly((4, 1)).iter().zip(panels) {
            let finite = values.iter().copied().filter(|x| x.is_finite());
            let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
            let (lo, hi) = if lo.is_finite() { (lo.min(0.0), hi.max(lo + 1e-9)) } else { (0.0, 1.0) };
            let pad = 0.05 * (hi - lo);
            let mut chart = ChartBuilder::on(area)
                .margin(8)
                .x_label_area_size(30)
                .y_label_area_size(60)
                .build_cartesian_2d(0.0..t1, (lo - pad)..(hi + pad))
                .map_err(|e| e.to_string())?;
            chart.configure_mesh().x_desc("t [s]").y_desc(label).draw().map_err(|e| e.to_string())?;
            let pts: Vec<(f64, f64)> = t.iter().zip(values.iter()).filter(|(_, v)| v.is_finite()).map(|(a, b)| (*a, *b)).collect();
            chart.draw_series(LineSeries::new(pts, RGBColor(30, 100, 200).stroke_width(1))).map_err(|e| e.to_string())?;
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// `vehicle.csv`: one row per governor sample — t, the vehicle's position (mission frame) and
/// velocity, the reference model's position, thrust, body moment, tilt (rad), tracking error
/// and ‖e_R‖. Non-finite numbers are written as `inf`, `-inf`, `nan`.
pub fn vehicle_csv(run: &QuadrotorRun) -> String {
    use std::fmt::Write;
    let v = &run.vehicle;
    let tr = &run.trace;
    let mut out = String::from("t,x0,x1,x2,v0,v1,v2,xd0,xd1,xd2,thrust,m0,m1,m2,tilt,tracking_error,attitude_error\n");
    let n = v.thrust.len().min(tr.len());
    for k in 0..n {
        let _ = write!(out, "{}", tr.t[k]);
        let row = (0..3)
            .map(|i| tr.y[i][k])
            .chain((0..3).map(|i| v.velocity[i][k]))
            .chain((0..3).map(|i| v.reference[i][k]))
            .chain(std::iter::once(v.thrust[k]))
            .chain((0..3).map(|i| v.moment[i][k]))
            .chain([v.tilt[k], v.tracking_error[k], v.attitude_error[k]]);
        for x in row {
            if x.is_finite() {
                let _ = write!(out, ",{x}");
            } else if x.is_nan() {
                out.push_str(",nan");
            } else if x > 0.0 {
                out.push_str(",inf");
            } else {
                out.push_str(",-inf");
            }
        }
        out.push('\n');
    }
    out
}
