//! The quadrotor's plots: the trajectory in three orthogonal projections and the vehicle over time.

use ergc::check::typed::Mission;
use ergc::compile::Program;
use ergc::geometry::Shape;
use ergc::sim::quadrotor::VehicleTrace;
use ergc::sim::trace::Trace;
use plotters::prelude::*;

use super::run::outline;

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
pub fn projections_svg(mission: &Mission, program: &Program, trace: &Trace, vehicle: &VehicleTrace) -> Result<String, String> {
    let reference = &vehicle.reference;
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
pub fn vehicle_svg(program: &Program, trace: &Trace, vehicle: &VehicleTrace) -> Result<String, String> {
    let v = vehicle;
    let t = &trace.t;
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
