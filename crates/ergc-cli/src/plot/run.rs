//! SVG plots drawn with plotters (SVG backend only: no font or image library is needed).

use plotters::prelude::*;

use ergc::compile::Program;
use ergc::geometry::Shape;
use ergc::sim::trace::Trace;

/// Colours of the scene.
const OBSTACLE: RGBColor = RGBColor(200, 40, 40);
const GOAL: RGBColor = RGBColor(40, 90, 200);
const ARENA: RGBColor = RGBColor(150, 150, 150);

/// One trajectory to draw: its label, colour and (x, y) points.
pub struct Path<'a> {
    /// Legend label.
    pub label: &'a str,
    /// Colour.
    pub color: RGBColor,
    /// x and y columns.
    pub xy: (&'a [f64], &'a [f64]),
    /// Dashed (the governor) or solid (an agent).
    pub dashed: bool,
}

/// The closed outline of a planar shape (a ball as a 96-gon), for drawing.
pub fn outline(shape: &Shape) -> Vec<(f64, f64)> {
    match shape {
        Shape::Ball { center, radius } => (0..=96)
            .map(|k| {
                let a = 2.0 * std::f64::consts::PI * k as f64 / 96.0;
                (center[0] + radius * a.cos(), center[1] + radius * a.sin())
            })
            .collect(),
        Shape::Box { lo, hi } => vec![(lo[0], lo[1]), (hi[0], lo[1]), (hi[0], hi[1]), (lo[0], hi[1]), (lo[0], lo[1])],
        Shape::Polygon { vertices } => {
            let mut v: Vec<(f64, f64)> = vertices.iter().map(|p| (p[0], p[1])).collect();
            v.extend(v.first().copied());
            v
        }
    }
}

/// The scene (regions, obstacles) and paths in the x–y plane, like the paper's Figure 1.
/// Returns the SVG text.
pub fn trajectory_svg(title: &str, regions: &[(String, Shape, bool)], paths: &[Path]) -> Result<String, String> {
    let mut lo = (f64::INFINITY, f64::INFINITY);
    let mut hi = (f64::NEG_INFINITY, f64::NEG_INFINITY);
    let mut grow = |x: f64, y: f64| {
        lo = (lo.0.min(x), lo.1.min(y));
        hi = (hi.0.max(x), hi.1.max(y));
    };
    for (_, s, _) in regions {
        let (l, h) = s.bounds();
        grow(l[0], l[1]);
        grow(h[0], h[1]);
    }
    for p in paths {
        for (x, y) in p.xy.0.iter().zip(p.xy.1) {
            grow(*x, *y);
        }
    }
    if !lo.0.is_finite() {
        lo = (-1.0, -1.0);
        hi = (1.0, 1.0);
    }
    // Equal axis scales: pad the shorter side.
    let (w, h) = (hi.0 - lo.0, hi.1 - lo.1);
    let side = w.max(h) * 1.05 + 1e-9;
    let (cx, cy) = (0.5 * (lo.0 + hi.0), 0.5 * (lo.1 + hi.1));
    let (x0, x1, y0, y1) = (cx - side / 2.0, cx + side / 2.0, cy - side / 2.0, cy + side / 2.0);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (720, 720)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(44)
            .build_cartesian_2d(x0..x1, y0..y1)
            .map_err(|e| e.to_string())?;
        chart.configure_mesh().x_desc("x [m]").y_desc("y [m]").draw().map_err(|e| e.to_string())?;
        for (name, shape, obstacle) in regions {
            let pts = outline(shape);
            let color = if *obstacle {
                OBSTACLE
            } else if name.contains("arena") {
                ARENA
            } else {
                GOAL
            };
            chart
                .draw_series(std::iter::once(Polygon::new(pts.clone(), color.mix(if *obstacle { 0.5 } else { 0.15 }))))
                .map_err(|e| e.to_string())?;
            chart.draw_series(std::iter::once(PathElement::new(pts, color.stroke_width(1)))).map_err(|e| e.to_string())?;
        }
        for p in paths {
            let pts: Vec<(f64, f64)> = p.xy.0.iter().zip(p.xy.1).map(|(x, y)| (*x, *y)).collect();
            let color = p.color;
            if p.dashed {
                chart
                    .draw_series(DashedLineSeries::new(pts, 6, 4, color.stroke_width(2)))
                    .map_err(|e| e.to_string())?
                    .label(p.label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)));
            } else {
                chart
                    .draw_series(LineSeries::new(pts, color.stroke_width(2)))
                    .map_err(|e| e.to_string())?
                    .label(p.label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)));
            }
        }
        chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw().map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// Δ over time with the goal visits marked, like the paper's Figure 2d.
pub fn dsm_svg(title: &str, series: &[(&str, RGBColor, &[f64], &[f64])], marks: &[(f64, f64)]) -> Result<String, String> {
    let mut t1 = 1e-9f64;
    let mut ymin = 0.0f64;
    let mut ymax = 1e-9f64;
    for (_, _, t, v) in series {
        t1 = t1.max(t.last().copied().unwrap_or(0.0));
        for x in v.iter().filter(|x| x.is_finite()) {
            ymin = ymin.min(*x);
            ymax = ymax.max(*x);
        }
    }
    let pad = 0.05 * (ymax - ymin);
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (800, 400)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let mut chart = ChartBuilder::on(&root)
            .caption(title, ("sans-serif", 20))
            .margin(12)
            .x_label_area_size(36)
            .y_label_area_size(52)
            .build_cartesian_2d(0.0..t1, (ymin - pad)..(ymax + pad))
            .map_err(|e| e.to_string())?;
        chart.configure_mesh().x_desc("t [s]").y_desc("Δ").draw().map_err(|e| e.to_string())?;
        for (label, color, t, v) in series {
            let color = *color;
            let pts: Vec<(f64, f64)> = t.iter().zip(v.iter()).filter(|(_, v)| v.is_finite()).map(|(t, v)| (*t, *v)).collect();
            chart
                .draw_series(LineSeries::new(pts, color.stroke_width(2)))
                .map_err(|e| e.to_string())?
                .label(*label)
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)));
        }
        chart
            .draw_series(marks.iter().map(|(t, v)| {
                Polygon::new(
                    vec![(t - t1 * 0.006, *v), (*t, v + (ymax - ymin) * 0.03), (t + t1 * 0.006, *v), (*t, v - (ymax - ymin) * 0.03)],
                    RED.filled(),
                )
            }))
            .map_err(|e| e.to_string())?;
        chart
            .draw_series(std::iter::once(PathElement::new(vec![(0.0, 0.0), (t1, 0.0)], BLACK.stroke_width(1))))
            .map_err(|e| e.to_string())?;
        if series.len() > 1 {
            chart.configure_series_labels().background_style(WHITE.mix(0.8)).border_style(BLACK).draw().map_err(|e| e.to_string())?;
        }
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// The two plots of an ERG run: `trajectory.svg` and `dsm.svg`.
pub fn run_plots(mission: &ergc::check::Mission, program: &Program, trace: &Trace, visits: &[f64]) -> Result<(String, String), String> {
    let regions: Vec<(String, Shape, bool)> = mission.regions.iter().map(|r| (r.name.clone(), r.shape.clone(), r.obstacle)).collect();
    let mut paths = vec![];
    if trace.g.len() >= 2 {
        paths.push(Path { label: "governor g", color: RGBColor(230, 130, 0), xy: (&trace.g[0], &trace.g[1]), dashed: true });
    }
    if trace.y.len() >= 2 {
        paths.push(Path { label: "agent y", color: RGBColor(20, 20, 20), xy: (&trace.y[0], &trace.y[1]), dashed: false });
    }
    let traj = trajectory_svg(&format!("{}: trajectories", program.name), &regions, &paths)?;
    let marks: Vec<(f64, f64)> = visits
        .iter()
        .filter_map(|t| {
            let k = trace.t.iter().position(|x| (x - t).abs() < 1e-9)?;
            Some((*t, *trace.dsm.get(k)?))
        })
        .collect();
    let dsm = dsm_svg(&format!("{}: dynamic safety margin", program.name), &[("Δ", RGBColor(30, 100, 200), &trace.t, &trace.dsm)], &marks)?;
    Ok((traj, dsm))
}
