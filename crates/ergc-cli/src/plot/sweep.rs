//! The plot of a sweep: success and robustness against the first swept param.

use ergc::pipeline::sweep::Row;

/// Success (best over α for the HOCBF) and best robustness against the first parameter, one
/// series per controller and combination of the other parameters.
pub fn sweep_svg(title: &str, params: &[String], best: &[&Row]) -> Result<String, String> {
    use plotters::prelude::*;
    type Series = (String, RGBColor, Vec<(f64, f64, bool)>);
    let mut series: Vec<Series> = Vec::new();
    let palette = [
        RGBColor(20, 20, 20),
        RGBColor(30, 110, 220),
        RGBColor(220, 60, 40),
        RGBColor(40, 160, 70),
        RGBColor(150, 60, 190),
        RGBColor(230, 130, 0),
        RGBColor(0, 150, 160),
        RGBColor(120, 120, 120),
    ];
    for r in best {
        let Some(o) = &r.summary else { continue };
        let others: Vec<String> =
            params.iter().zip(&r.job.values).skip(1).map(|(p, v)| format!("{}={}", p, ergc::number::round(*v, 4))).collect();
        let label = if others.is_empty() {
            r.job.controller.name().to_string()
        } else {
            format!("{} {}", r.job.controller.name(), others.join(" "))
        };
        let x = r.job.values.first().copied().unwrap_or(0.0);
        match series.iter_mut().find(|s| s.0 == label) {
            Some(s) => s.2.push((x, o.robustness, o.success())),
            None => {
                let c = palette[series.len() % palette.len()];
                series.push((label, c, vec![(x, o.robustness, o.success())]));
            }
        }
    }
    let xs = series.iter().flat_map(|s| s.2.iter().map(|p| p.0));
    let (mut x0, mut x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    if !x0.is_finite() {
        (x0, x1) = (0.0, 1.0);
    }
    // Axes in units of a power of ten when the values are huge: plotters' tick search loops on
    // a span that overflows (`--param a=-1.7e308:1.7e308:3`).
    let sx = axis_scale(x0, x1);
    (x0, x1) = (x0 / sx, x1 / sx);
    let rs = series.iter().flat_map(|s| s.2.iter().map(|p| p.1)).filter(|v| v.is_finite());
    let (rlo, rhi) = rs.fold((0.0f64, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
    let sy = axis_scale(rlo, rhi);
    for s in &mut series {
        for p in &mut s.2 {
            (p.0, p.1) = (p.0 / sx, p.1 / sy);
        }
    }
    if x1 <= x0 {
        x1 = x0 + 1.0;
    }
    let pad = 0.03 * (x1 - x0);
    let (mut r0, mut r1) = (rlo / sy, rhi / sy);
    if r1 <= r0 {
        r1 = r0 + 1.0;
    }
    let rpad = 0.05 * (r1 - r0);
    (r0, r1) = (r0 - rpad, r1 + rpad);
    let n = series.len().max(1) as f64;
    let unit = |s: f64| if s == 1.0 { String::new() } else { format!(" (×{})", ergc::number::Plain(s)) };
    let xname = format!("{}{}", params.first().map_or("point", String::as_str), unit(sx));
    let yname = format!("robustness{}", unit(sy));
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (900, 720)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let (top, bottom) = root.split_vertically(330);
        let mut chart = ChartBuilder::on(&top)
            .caption(format!("{title}: success (safe and satisfied; HOCBF at its best alpha)"), ("sans-serif", 18))
            .margin(10)
            .x_label_area_size(30)
            .y_label_area_size(50)
            .build_cartesian_2d((x0 - pad)..(x1 + pad), -0.2f64..(1.0 + 0.1 * n + 0.1))
            .map_err(|e| e.to_string())?;
        chart.configure_mesh().x_desc(xname.as_str()).y_desc("success").y_labels(3).draw().map_err(|e| e.to_string())?;
        for (k, (label, color, pts)) in series.iter().enumerate() {
            let color = *color;
            let off = 0.1 * k as f64;
            let line: Vec<(f64, f64)> = pts.iter().map(|(x, _, s)| (*x, if *s { 1.0 + off } else { off })).collect();
            chart
                .draw_series(LineSeries::new(line.clone(), color.stroke_width(2)))
                .map_err(|e| e.to_string())?
                .label(label.as_str())
                .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 18, y)], color.stroke_width(2)));
            chart.draw_series(line.iter().map(|p| Circle::new(*p, 4, color.filled()))).map_err(|e| e.to_string())?;
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::MiddleRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .draw()
            .map_err(|e| e.to_string())?;
        let mut chart = ChartBuilder::on(&bottom)
            .caption("agent robustness (filled: success, hollow: failure)", ("sans-serif", 16))
            .margin(10)
            .x_label_area_size(36)
            .y_label_area_size(50)
            .build_cartesian_2d((x0 - pad)..(x1 + pad), r0..r1)
            .map_err(|e| e.to_string())?;
        chart.configure_mesh().x_desc(xname.as_str()).y_desc(yname.as_str()).draw().map_err(|e| e.to_string())?;
        for (_, color, pts) in &series {
            let color = *color;
            let line: Vec<(f64, f64)> = pts.iter().filter(|p| p.1.is_finite()).map(|(x, r, _)| (*x, *r)).collect();
            chart.draw_series(LineSeries::new(line, color.stroke_width(1))).map_err(|e| e.to_string())?;
            chart
                .draw_series(pts.iter().filter(|p| p.1.is_finite()).map(|(x, r, s)| {
                    if *s {
                        Circle::new((*x, *r), 4, color.filled())
                    } else {
                        Circle::new((*x, *r), 4, color.stroke_width(2))
                    }
                }))
                .map_err(|e| e.to_string())?;
        }
        chart
            .draw_series(std::iter::once(PathElement::new(vec![(x0 - pad, 0.0), (x1 + pad, 0.0)], BLACK.stroke_width(1))))
            .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}

/// 1, or the power of ten that brings `[lo, hi]` (finite) to magnitudes below 10 when either end
/// is 10¹⁵ or more: then the span `(hi − lo)/s` and the padding around it are finite.
fn axis_scale(lo: f64, hi: f64) -> f64 {
    let m = lo.abs().max(hi.abs());
    if m.is_finite() && m >= 1e15 {
        // Parsed, not `powi`: `10f64.powi(308)` is 1.0000000000000006e308.
        format!("1e{}", m.log10().floor() as i32).parse().unwrap_or(1.0)
    } else {
        1.0
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn huge_axes_are_scaled_to_a_finite_span() {
        let s = super::axis_scale(-1.7e308, 1.7e308);
        assert_eq!(s, 1e308);
        assert!((1.7e308 / s - -1.7e308 / s).is_finite());
        assert_eq!(super::axis_scale(0.2, 2.0), 1.0);
    }
}
