//! The four panels of the paper's Figure 2: loss, mean Δ and completion times per iteration, and
//! Δ over time for the first and last iterations with the goal visits marked.

use plotters::prelude::*;

use super::figure::{self, err, Entry, Swatch};
use super::palette;
use super::run::dsm_svg;
use ergc::tune::TuneResult;

/// A labelled, coloured series of (iteration, value) points.
type Series<'a> = (&'a str, RGBColor, Vec<(f64, f64)>);

/// A line plot of one or more series over the iterations, the legend below. Returns the SVG text.
fn iteration_svg(title: &str, y_label: &str, series: &[Series]) -> Result<String, String> {
    let mut x1 = 1.0f64;
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (_, _, pts) in series {
        for (x, y) in pts {
            x1 = x1.max(*x);
            lo = lo.min(*y);
            hi = hi.max(*y);
        }
    }
    if !lo.is_finite() {
        (lo, hi) = (0.0, 1.0);
    }
    let pad = 0.08 * (hi - lo).max(1e-9 * hi.abs().max(1.0));
    let size = (560u32, 320u32);
    let top = figure::TITLE + 16;
    let mut panel = figure::panel("iteration-value", size, |root| {
        let mut chart = ChartBuilder::on(root)
            .margin(10)
            .margin_right(figure::RIGHT)
            .x_label_area_size(40)
            .y_label_area_size(64)
            .build_cartesian_2d(figure::axis(0.0, x1), figure::axis(lo - pad, hi + pad))
            .map_err(err)?;
        let mut mesh = chart.configure_mesh();
        figure::style_mesh(&mut mesh);
        mesh.x_desc("iteration").y_desc(y_label).draw().map_err(err)?;
        for (_, color, pts) in series {
            let color = *color;
            chart.draw_series(LineSeries::new(pts.clone(), color.stroke_width(2))).map_err(err)?;
            chart.draw_series(pts.iter().map(|p| Circle::new(*p, 3, color.filled()))).map_err(err)?;
        }
        Ok(chart.plotting_area().get_pixel_range())
    })?;
    panel.at = (0, top as i32);
    let entries: Vec<Entry> = series.iter().map(|(l, c, _)| Entry::new(*l, Swatch::Line { color: *c, dash: None, width: 2 })).collect();
    let lw = size.0 - 20;
    let lh = figure::legend_height(&entries, lw);
    let bottom = top + size.1;
    Ok(figure::compose((size.0, bottom + lh + 20), figure::Size::Screen, title, &[panel], &entries, (10, (bottom + 5) as i32), lw))
}

/// `loss.svg`, `dsm_mean.svg`, `completion.svg` and `dsm_first_last.svg`, in that order.
/// The files [`tune_plots`] draws, in its order.
pub const TUNE_PLOTS: [&str; 4] = ["loss.svg", "dsm_mean.svg", "completion.svg", "dsm_first_last.svg"];

pub fn tune_plots(name: &str, result: &TuneResult) -> Result<Vec<(&'static str, String)>, String> {
    let it = &result.iterations;
    let pts = |f: &dyn Fn(&ergc::tune::Iteration) -> Option<f64>| -> Vec<(f64, f64)> {
        it.iter().filter_map(|r| f(r).filter(|v| v.is_finite()).map(|v| (r.iteration as f64, v))).collect()
    };
    let loss = iteration_svg(&format!("{name}: tracking loss"), "L", &[("loss", palette::AGENT, pts(&|r| Some(r.loss)))])?;
    let dsm =
        iteration_svg(&format!("{name}: mean DSM over [0, t_a]"), "mean Δ", &[("mean Δ", palette::AGENT, pts(&|r| Some(r.dsm_mean)))])?;
    let completion = iteration_svg(
        &format!("{name}: completion times"),
        "time [s]",
        &[
            ("t_g", palette::GOVERNOR, pts(&|r| r.t_g)),
            ("t_a", palette::AGENT, pts(&|r| r.t_a)),
            ("|t_g − t_a|", palette::GOAL, pts(&|r| r.gap())),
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
