//! The plot of a sweep: success and robustness against the first swept param.

use ergc::check::typed::Controller;
use ergc::pipeline::sweep::Row;

use super::figure::{self, err, Entry, Swatch};
use super::palette;

/// One series of the sweep plot: its label, controller, colour and (x, robustness, success) points.
type Series = (String, Controller, plotters::style::RGBColor, Vec<(f64, f64, bool)>);

/// The caption of the success panel: "HOCBF at its best alpha" only when an HOCBF series is drawn.
pub fn success_caption(controllers: &[Controller]) -> &'static str {
    if controllers.contains(&Controller::Hocbf) {
        "success (safe and satisfied; HOCBF at its best alpha)"
    } else {
        "success (safe and satisfied)"
    }
}

/// Success (best over α for the HOCBF) and best robustness against the first parameter, one
/// series per controller and combination of the other parameters.
///
/// The success panel has one row per series (its label on the y axis): a filled mark where the
/// run succeeded, a ring where it failed, at the series' own row — no offset encodes anything.
/// Colours: each controller's family in order ([`palette::controller_series`]). The legend is below both panels.
pub fn sweep_svg(title: &str, params: &[String], best: &[&Row]) -> Result<String, String> {
    use plotters::prelude::*;
    let mut series: Vec<Series> = Vec::new();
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
            Some(s) => s.3.push((x, o.robustness, o.success())),
            None => series.push((label, r.job.controller, palette::AGENT, vec![(x, o.robustness, o.success())])),
        }
    }
    let mut seen = Vec::new();
    for s in &mut series {
        s.2 = palette::controller_series(s.1, seen.iter().filter(|c| **c == s.1).count());
        seen.push(s.1);
    }
    let xs = series.iter().flat_map(|s| s.3.iter().map(|p| p.0));
    let (mut x0, mut x1) = xs.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| (a.min(x), b.max(x)));
    if !x0.is_finite() {
        (x0, x1) = (0.0, 1.0);
    }
    // Axes in units of a power of ten when the values are huge: plotters' tick search loops on
    // a span that overflows (`--param a=-1.7e308:1.7e308:3`).
    let sx = axis_scale(x0, x1);
    (x0, x1) = (x0 / sx, x1 / sx);
    let rs = series.iter().flat_map(|s| s.3.iter().map(|p| p.1)).filter(|v| v.is_finite());
    let (rlo, rhi) = rs.fold((0.0f64, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
    let sy = axis_scale(rlo, rhi);
    for s in &mut series {
        for p in &mut s.3 {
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
    let unit = |s: f64| if s == 1.0 { String::new() } else { format!(" (×{})", ergc::number::Plain(s)) };
    let xname = format!("{}{}", params.first().map_or("point", String::as_str), unit(sx));
    let yname = format!("robustness{}", unit(sy));
    let rows = series.len().max(1);
    let width = 640u32;
    let top = figure::TITLE + 16;
    let strip_h = 90 + 26 * rows as u32;
    let labels: Vec<String> = series.iter().map(|s| s.0.clone()).collect();
    let label_w = 16 + labels.iter().map(|l| l.chars().count()).max().unwrap_or(4) as u32 * 8;
    let controllers: Vec<Controller> = series.iter().map(|s| s.1).collect();
    let mut strip = figure::panel("param-success", (width, strip_h), |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(success_caption(&controllers), ("sans-serif", figure::AXIS))
            .margin(10)
            .margin_right(figure::RIGHT)
            .x_label_area_size(40)
            .y_label_area_size(label_w.max(56))
            .build_cartesian_2d(figure::axis(x0 - pad, x1 + pad), -0.5f64..(rows as f64 - 0.5))
            .map_err(err)?;
        let mut mesh = chart.configure_mesh();
        figure::style_mesh(&mut mesh);
        let name = |v: &f64| {
            let k = v.round();
            if (v - k).abs() < 1e-6 && k >= 0.0 {
                labels.get(rows - 1 - k as usize).cloned().unwrap_or_default()
            } else {
                String::new()
            }
        };
        mesh.x_desc(xname.as_str()).y_labels(rows).y_label_formatter(&name).draw().map_err(err)?;
        for (k, (_, _, color, pts)) in series.iter().enumerate() {
            let color = *color;
            let row = (rows - 1 - k) as f64;
            chart
                .draw_series(pts.iter().map(|(x, _, ok)| {
                    if *ok {
                        Circle::new((*x, row), 6, color.filled())
                    } else {
                        Circle::new((*x, row), 6, color.stroke_width(2))
                    }
                }))
                .map_err(err)?;
        }
        Ok(chart.plotting_area().get_pixel_range())
    })?;
    strip.at = (0, top as i32);
    let rob_h = 300u32;
    let mut robustness = figure::panel("param-robustness", (width, rob_h), |root| {
        let mut chart = ChartBuilder::on(root)
            .caption("agent robustness", ("sans-serif", figure::AXIS))
            .margin(10)
            .margin_right(figure::RIGHT)
            .x_label_area_size(40)
            .y_label_area_size(label_w.max(56))
            .build_cartesian_2d(figure::axis(x0 - pad, x1 + pad), figure::axis(r0, r1))
            .map_err(err)?;
        let mut mesh = chart.configure_mesh();
        figure::style_mesh(&mut mesh);
        mesh.x_desc(xname.as_str()).y_desc(yname.as_str()).draw().map_err(err)?;
        chart.draw_series(std::iter::once(PathElement::new(vec![(x0 - pad, 0.0), (x1 + pad, 0.0)], BLACK.stroke_width(1)))).map_err(err)?;
        for (_, _, color, pts) in &series {
            let color = *color;
            let line: Vec<(f64, f64)> = pts.iter().filter(|p| p.1.is_finite()).map(|(x, r, _)| (*x, *r)).collect();
            chart.draw_series(LineSeries::new(line, color.stroke_width(2))).map_err(err)?;
            chart
                .draw_series(pts.iter().filter(|p| p.1.is_finite()).map(|(x, r, s)| {
                    if *s {
                        Circle::new((*x, *r), 5, color.filled())
                    } else {
                        Circle::new((*x, *r), 5, color.stroke_width(2))
                    }
                }))
                .map_err(err)?;
        }
        Ok(chart.plotting_area().get_pixel_range())
    })?;
    robustness.at = (0, (top + strip_h) as i32);
    let mut entries: Vec<Entry> =
        series.iter().map(|(l, _, c, _)| Entry::new(l.clone(), Swatch::Line { color: *c, dash: None, width: 2 })).collect();
    entries.push(Entry::new("success", Swatch::Dot { color: palette::AGENT, filled: true, radius: 5 }));
    entries.push(Entry::new("failure", Swatch::Dot { color: palette::AGENT, filled: false, radius: 5 }));
    let bottom = top + strip_h + rob_h;
    let lw = width - 20;
    let lh = figure::legend_height(&entries, lw);
    Ok(figure::compose(
        (width, bottom + lh + 20),
        figure::Size::Screen,
        &format!("{title}: sweep"),
        &[strip, robustness],
        &entries,
        (10, (bottom + 5) as i32),
        lw,
    ))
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

    #[test]
    fn the_caption_names_the_hocbf_only_when_it_is_drawn() {
        use ergc::check::typed::Controller;
        assert!(!super::success_caption(&[Controller::Erg, Controller::Erg]).contains("HOCBF"));
        assert!(super::success_caption(&[Controller::Erg, Controller::Hocbf]).contains("HOCBF at its best alpha"));
    }
}
