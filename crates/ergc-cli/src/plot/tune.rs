//! The four panels of the paper's Figure 2: loss, mean Δ and completion times per iteration, and
//! Δ over time for the first and last iterations with the goal visits marked.

use plotters::prelude::*;

use super::figure::{self, err, Entry, Swatch};
use super::palette;
use super::run::dsm_svg;
use ergc::tune::TuneResult;

/// A labelled, coloured series of (iteration, value) points.
type Series<'a> = (&'a str, RGBColor, Vec<(f64, f64)>);

/// One panel of an iteration figure: its y axis words and its series.
type Stack<'a> = (&'a str, &'a [Series<'a>]);

/// Data this close to 0 relative to their far end (`lo ≤ NEAR_ZERO·hi` for data ≥ 0) are drawn
/// on an axis from 0 ([`fit_range`]).
pub const NEAR_ZERO: f64 = 0.25;

/// The y range of an iteration panel for data in `[lo, hi]`: the data padded by 8 % of their
/// span (at least 0.1 % of their magnitude, so a constant series sits mid-panel), with 0 kept as
/// the near end when the data are near it — `0 ≤ lo ≤ NEAR_ZERO·hi`, or the mirror for data
/// ≤ 0 — so a loss falling toward 0 is seen against 0, while completion times of 28–29 s fill
/// the panel instead of a sliver above a 0 s origin. Non-finite ends give `[0, 1]`.
pub fn fit_range(lo: f64, hi: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (0.0, 1.0);
    }
    let (lo, hi) = (lo.min(hi), lo.max(hi));
    let scale = lo.abs().max(hi.abs());
    let pad = (0.08 * (hi - lo)).max(1e-3 * scale).max(if scale == 0.0 { 1.0 } else { 0.0 });
    let low = if hi > 0.0 && lo >= 0.0 && lo <= NEAR_ZERO * hi { 0.0 } else { lo - pad };
    let high = if lo < 0.0 && hi <= 0.0 && hi >= NEAR_ZERO * lo { 0.0 } else { hi + pad };
    (low, high)
}

/// Line plots over the iterations, one panel per entry of `stacks` (stacked, each with its own
/// y range, [`fit_range`]), the legend of every series below. Returns the SVG text.
fn iteration_svg(title: &str, stacks: &[Stack]) -> Result<String, String> {
    let mut x1 = 1.0f64;
    for (_, series) in stacks {
        for (_, _, pts) in series.iter() {
            for (x, _) in pts {
                x1 = x1.max(*x);
            }
        }
    }
    let width = 560u32;
    let height = if stacks.len() > 1 { 240u32 } else { 320u32 };
    let mut top = figure::TITLE + 16;
    let mut panels = Vec::with_capacity(stacks.len());
    for (y_label, series) in stacks {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for (_, _, pts) in series.iter() {
            for (_, y) in pts {
                lo = lo.min(*y);
                hi = hi.max(*y);
            }
        }
        let (y0, y1) = fit_range(lo, hi);
        let mut panel = figure::panel("iteration-value", (width, height), |root| {
            let mut chart = ChartBuilder::on(root)
                .margin(10)
                .margin_right(figure::RIGHT)
                .x_label_area_size(40)
                .y_label_area_size(64)
                .build_cartesian_2d(figure::axis(0.0, x1), figure::axis(y0, y1))
                .map_err(err)?;
            let mut mesh = chart.configure_mesh();
            figure::style_mesh(&mut mesh);
            mesh.x_desc("iteration").y_desc(*y_label).draw().map_err(err)?;
            for (_, color, pts) in series.iter() {
                let color = *color;
                chart.draw_series(LineSeries::new(pts.clone(), color.stroke_width(2))).map_err(err)?;
                chart.draw_series(pts.iter().map(|p| Circle::new(*p, 3, color.filled()))).map_err(err)?;
            }
            Ok(chart.plotting_area().get_pixel_range())
        })?;
        panel.at = (0, top as i32);
        panels.push(panel);
        top += height;
    }
    let entries: Vec<Entry> = stacks
        .iter()
        .flat_map(|(_, series)| series.iter())
        .map(|(l, c, _)| Entry::new(*l, Swatch::Line { color: *c, dash: None, width: 2 }))
        .collect();
    let lw = width - 20;
    let lh = figure::legend_height(&entries, lw);
    Ok(figure::compose((width, top + lh + 20), figure::Size::Screen, title, &panels, &entries, (10, (top + 5) as i32), lw))
}

/// `loss.svg`, `dsm_mean.svg`, `completion.svg` and `dsm_first_last.svg`, in that order.
/// The files [`tune_plots`] draws, in its order.
pub const TUNE_PLOTS: [&str; 4] = ["loss.svg", "dsm_mean.svg", "completion.svg", "dsm_first_last.svg"];

pub fn tune_plots(name: &str, result: &TuneResult) -> Result<Vec<(&'static str, String)>, String> {
    let it = &result.iterations;
    let pts = |f: &dyn Fn(&ergc::tune::Iteration) -> Option<f64>| -> Vec<(f64, f64)> {
        it.iter().filter_map(|r| f(r).filter(|v| v.is_finite()).map(|v| (r.iteration as f64, v))).collect()
    };
    let loss = iteration_svg(&format!("{name}: tracking loss"), &[("L", &[("loss", palette::AGENT, pts(&|r| Some(r.loss)))])])?;
    let dsm = iteration_svg(
        &format!("{name}: mean DSM over [0, t_a]"),
        &[("mean Δ", &[("mean Δ", palette::AGENT, pts(&|r| Some(r.dsm_mean)))])],
    )?;
    // The times and their gap on panels of their own: on one axis the gap (under a second) pulls
    // it down to 0 and the times (tens of seconds) barely move.
    let completion = iteration_svg(
        &format!("{name}: completion times"),
        &[
            ("time [s]", &[("t_g", palette::GOVERNOR, pts(&|r| r.t_g)), ("t_a", palette::AGENT, pts(&|r| r.t_a))]),
            ("gap [s]", &[("|t_g − t_a|", palette::GOAL, pts(&|r| r.gap()))]),
        ],
    )?;
    let (first, fv) = &result.first;
    let (last, lv) = &result.best_run;
    let mark = |trace: &ergc::sim::trace::Trace, visits: &[f64]| -> Vec<(f64, f64)> {
        visits
            .iter()
            .filter_map(|t| {
                let k = trace.t.iter().position(|x| (x - t).abs() < 1e-9)?;
                Some((*t, trace.dsm[k]))
            })
            .collect()
    };
    let mut marks = mark(first, fv);
    marks.extend(mark(last, lv));
    let first_label = "first iteration";
    let last_label = format!("best iteration ({})", result.best_iterate().iteration);
    let dsm_first_last = dsm_svg(
        &format!("{name}: Δ, first vs best iteration (goal visits marked)"),
        &[(first_label, palette::KEEP_IN, &first.t, &first.dsm), (&last_label, palette::AGENT, &last.t, &last.dsm)],
        &marks,
        figure::Size::Screen,
    )?;
    Ok(TUNE_PLOTS.into_iter().zip([loss, dsm, completion, dsm_first_last]).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_y_range_fits_the_data_and_keeps_0_only_near_it() {
        // Completion times far from 0: the range hugs them (8 % pad).
        let (lo, hi) = fit_range(28.36, 29.08);
        assert!((lo - (28.36 - 0.0576)).abs() < 1e-9 && (hi - (29.08 + 0.0576)).abs() < 1e-9, "{lo} {hi}");
        // A loss from 3.87 down to 0.84 (0.22 of its top) and a gap down to 0.09 s: from 0.
        assert_eq!(fit_range(0.836, 3.874).0, 0.0);
        assert_eq!(fit_range(0.09, 0.72).0, 0.0);
        // Mean Δ 1.55–1.82: not near 0.
        assert!(fit_range(1.55, 1.82).0 > 1.5);
        // Negative data near 0 end at 0; data across 0 keep it inside.
        assert_eq!(fit_range(-4.0, -0.5).1, 0.0);
        let (lo, hi) = fit_range(-1.0, 2.0);
        assert!(lo < -1.0 && hi > 2.0);
        // A constant series sits mid-panel with a visible range; zeros and non-finite data draw.
        let (lo, hi) = fit_range(30.0, 30.0);
        assert!(lo < 30.0 && hi > 30.0 && hi - lo >= 0.05, "{lo} {hi}");
        let (lo, hi) = fit_range(0.0, 0.0);
        assert!(lo < 0.0 && hi > 0.0);
        assert_eq!(fit_range(f64::INFINITY, f64::NEG_INFINITY), (0.0, 1.0));
    }
}
