//! The quadrotor's vehicle over time (`vehicle.svg`); its trajectory is `trajectory.svg`'s three
//! orthogonal views ([`super::run::trajectory_svg`]).

use ergc::compile::Program;
use ergc::sim::quadrotor::VehicleTrace;
use ergc::sim::trace::Trace;
use plotters::prelude::*;

use super::figure::Size;

/// The vehicle over time: tracking error (mm), tilt (deg), thrust (N) and ‖M‖ (N·m), one
/// panel each, at the governor samples; 600 × 760 px for the screen, as wide as `print` says for
/// print (the same height). Returns the SVG text.
pub fn vehicle_svg(program: &Program, trace: &Trace, vehicle: &VehicleTrace, print: Size) -> Result<String, String> {
    let size = (print.width(600), 760);
    let v = vehicle;
    let t = &trace.t;
    let moment: Vec<f64> = (0..v.thrust.len()).map(|k| (0..3).map(|i| v.moment[i][k].powi(2)).sum::<f64>().sqrt()).collect();
    let tracking: Vec<f64> = v.tracking_error.iter().map(|e| e * 1e3).collect();
    let tilt: Vec<f64> = v.tilt.iter().map(|a| a.to_degrees()).collect();
    // Magnitudes from zero; the thrust around hover, on its own range.
    let panels: [(&str, &[f64], bool); 4] = [
        ("|x - x_d| [mm]", &tracking, true),
        ("tilt [deg]", &tilt, true),
        ("thrust f [N]", &v.thrust, false),
        ("|M| [N m]", &moment, true),
    ];
    let t1 = t.last().copied().unwrap_or(1.0).max(1e-9);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let root =
            root.titled(&format!("{}: vehicle", program.name), ("sans-serif", super::figure::TITLE + 4)).map_err(|e| e.to_string())?;
        for (area, (label, values, from_zero)) in root.split_evenly((4, 1)).iter().zip(panels) {
            let finite = values.iter().copied().filter(|x| x.is_finite());
            let (lo, hi) = finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
            let (lo, hi) = if lo.is_finite() { (if from_zero { lo.min(0.0) } else { lo }, hi.max(lo + 1e-9)) } else { (0.0, 1.0) };
            let pad = 0.05 * (hi - lo);
            let mut chart = ChartBuilder::on(area)
                .margin(8)
                .margin_right(super::figure::RIGHT)
                .x_label_area_size(40)
                .y_label_area_size(64)
                .build_cartesian_2d(super::figure::axis(0.0, t1), super::figure::axis(lo - pad, hi + pad))
                .map_err(|e| e.to_string())?;
            let mut mesh = chart.configure_mesh();
            super::figure::style_mesh(&mut mesh);
            if let Some(n) = print.x_ticks(size.0 - 8 - super::figure::RIGHT - 64) {
                mesh.x_labels(n);
            }
            // One y tick label per 24 px of the panel's plotting area at most (ten overlapped).
            let h = area.dim_in_pixel().1.saturating_sub(16 + 40);
            mesh.y_labels((h as usize / 24).clamp(2, 10));
            mesh.x_desc("t [s]").y_desc(label).draw().map_err(|e| e.to_string())?;
            let pts: Vec<(f64, f64)> = t.iter().zip(values.iter()).filter(|(_, v)| v.is_finite()).map(|(a, b)| (*a, *b)).collect();
            chart
                .draw_series(LineSeries::new(super::figure::thin(&chart, pts), super::palette::AGENT.stroke_width(2)))
                .map_err(|e| e.to_string())?;
        }
        root.present().map_err(|e| e.to_string())?;
    }
    // plotters writes the pixel size; a print size replaces it (the viewBox stays).
    let screen = format!(r#"width="{}" height="{}""#, size.0, size.1);
    Ok(svg.replacen(&screen, &print.physical(size.0, size.1), 1))
}
