//! `conjuncts.svg`: one panel per task barrier over time — the barrier the governor saw, the
//! agent's robustness of the task's state formula, the window, t* and the samples where the task
//! constraint used slack. This is what explains a relaxed or violated conjunct.

use plotters::prelude::*;

use ergc::compile::program::TaskKind;
use ergc::report::conjuncts::ConjunctSeries;
use ergc::report::SpecResult;

use super::figure::{self, err, Entry, Panel, Size, Swatch};
use super::palette;

/// The panels of [`conjuncts_svg`] share this size.
const SIZE: (u32, u32) = (600, 210);

/// Intervals [t_start, t_end] of consecutive samples that used slack
/// (`ergc::sim::trace::slack_used`, the threshold at which the run counts the task as relaxed, W0502).
pub fn slack_intervals(t: &[f64], slack: &[f64]) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::new();
    let mut open: Option<(f64, f64)> = None;
    for (t, s) in t.iter().zip(slack) {
        if ergc::sim::trace::slack_used(*s) {
            open = Some(open.map_or((*t, *t), |(a, _)| (a, *t)));
        } else if let Some(iv) = open.take() {
            out.push(iv);
        }
    }
    out.extend(open);
    out
}

/// One conjunct's panel, `width` pixels wide.
fn conjunct_panel(s: &ConjunctSeries, caption: &str, t: &[f64], relaxed: &[(f64, f64)], width: u32, print: Size) -> Result<Panel, String> {
    let x_ticks = print.x_ticks(width - 10 - figure::RIGHT - 56);
    let t1 = t.last().copied().unwrap_or(1.0).max(1e-9);
    let values = s.barrier.iter().chain(&s.robustness).copied().filter(|v| v.is_finite());
    let (lo, hi) = values.fold((0.0f64, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
    let (lo, hi) = (lo.clamp(-figure::AXIS_LIMIT, figure::AXIS_LIMIT), hi.clamp(-figure::AXIS_LIMIT, figure::AXIS_LIMIT));
    let pad = 0.08 * (hi - lo).max(1e-6);
    let (y0, y1) = (lo - pad, hi + pad);
    figure::panel("t-conjunct", (width, SIZE.1), |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(caption, ("sans-serif", figure::LEGEND + 1))
            .margin(10)
            .margin_right(figure::RIGHT)
            .x_label_area_size(40)
            .y_label_area_size(56)
            .build_cartesian_2d(figure::axis(0.0, t1), figure::axis(y0, y1))
            .map_err(err)?;
        let mut mesh = chart.configure_mesh();
        figure::style_mesh(&mut mesh);
        if let Some(n) = x_ticks {
            mesh.x_labels(n);
        }
        mesh.x_desc("t [s]").y_desc("value").draw().map_err(err)?;
        // The window, in the colour of what the task asks.
        let (a, b) = s.window;
        let window = if s.kind == TaskKind::Eventually { palette::GOAL } else { palette::KEEP_IN };
        chart.draw_series(std::iter::once(Rectangle::new([(a, y0), (b.min(t1), y1)], window.mix(0.12).filled()))).map_err(err)?;
        // Slack in use: a strip along the top.
        let strip = y1 - 0.06 * (y1 - y0);
        chart
            .draw_series(
                relaxed.iter().map(|(u, v)| Rectangle::new([(*u, strip), (v.max(u + t1 * 0.002), y1)], palette::WARNING.mix(0.7).filled())),
            )
            .map_err(err)?;
        chart.draw_series(std::iter::once(PathElement::new(vec![(0.0, 0.0), (t1, 0.0)], BLACK.stroke_width(1)))).map_err(err)?;
        if s.t_star.is_finite() {
            let ts = s.t_star;
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(ts, y0), (ts, y1)],
                    palette::T_STAR_DASH.0,
                    palette::T_STAR_DASH.1,
                    palette::GOAL.stroke_width(1),
                ))
                .map_err(err)?;
        }
        // The barrier while active: one line per run of active samples.
        let mut run: Vec<(f64, f64)> = Vec::new();
        let mut runs = Vec::new();
        for (t, v) in t.iter().zip(&s.barrier) {
            if v.is_finite() {
                run.push((*t, *v));
            } else if !run.is_empty() {
                runs.push(std::mem::take(&mut run));
            }
        }
        runs.push(run);
        for r in runs.into_iter().filter(|r| !r.is_empty()) {
            chart
                .draw_series(DashedLineSeries::new(
                    figure::thin(&chart, r),
                    palette::GOVERNOR_DASH.0,
                    palette::GOVERNOR_DASH.1,
                    palette::GOVERNOR.stroke_width(2),
                ))
                .map_err(err)?;
        }
        let pts: Vec<(f64, f64)> = t.iter().zip(&s.robustness).filter(|(_, v)| v.is_finite()).map(|(t, v)| (*t, *v)).collect();
        chart.draw_series(LineSeries::new(figure::thin(&chart, pts), palette::AGENT.stroke_width(2))).map_err(err)?;
        Ok(chart.plotting_area().get_pixel_range())
    })
}

/// `conjuncts.svg`: a panel per series, stacked on a shared time axis, captioned with the clause
/// and the agent's verdict on it (from `agent`, matched by clause text); 600 px wide for the
/// screen, as wide as `print` says for print. Returns the SVG text.
pub fn conjuncts_svg(
    title: &str,
    series: &[ConjunctSeries],
    agent: &SpecResult,
    t: &[f64],
    slack: &[f64],
    print: Size,
) -> Result<String, String> {
    let width = print.width(SIZE.0);
    let relaxed = slack_intervals(t, slack);
    let top = figure::TITLE + 16;
    let mut panels = Vec::new();
    for (k, s) in series.iter().enumerate() {
        let verdict = agent.conjuncts.iter().find(|c| c.clause == s.clause).map_or(String::new(), |c| {
            format!("  (ρ = {}, {})", ergc::number::round(c.robustness, 3), if c.satisfied { "ok" } else { "VIOLATED" })
        });
        // An until's two barriers share the clause; say which part each is.
        let shared = series.iter().filter(|o| o.clause == s.clause).count() > 1;
        let part = match (shared, s.kind) {
            (true, TaskKind::Always) => " [G part]",
            (true, TaskKind::Eventually) => " [F part]",
            _ => "",
        };
        let mut p = conjunct_panel(s, &format!("{}{part}{verdict}", s.clause), t, &relaxed, width, print)?;
        p.at = (0, (top + k as u32 * SIZE.1) as i32);
        panels.push(p);
    }
    let mut entries = Vec::new();
    if series.iter().any(|s| !s.barrier.is_empty()) {
        entries.push(Entry::new(
            "barrier b_i(g, t) while active",
            Swatch::Line { color: palette::GOVERNOR, dash: Some(palette::GOVERNOR_DASH), width: 2 },
        ));
    }
    entries.push(Entry::new("robustness of ψ_i on y(t)", Swatch::Line { color: palette::AGENT, dash: None, width: 2 }));
    if series.iter().any(|s| s.kind == TaskKind::Eventually) {
        entries.push(Entry::new("reach window", Swatch::Patch { color: palette::GOAL, fill: 0.12, dash: None }));
    }
    if series.iter().any(|s| s.kind == TaskKind::Always) {
        entries.push(Entry::new("stay window", Swatch::Patch { color: palette::KEEP_IN, fill: 0.12, dash: None }));
    }
    entries.push(Entry::new("t*", Swatch::Line { color: palette::GOAL, dash: Some(palette::T_STAR_DASH), width: 1 }));
    if !relaxed.is_empty() {
        entries.push(Entry::new("slack used (task relaxed)", Swatch::Patch { color: palette::WARNING, fill: 0.7, dash: None }));
    }
    let bottom = top + series.len() as u32 * SIZE.1;
    let lw = width - 20;
    let lh = figure::legend_height(&entries, lw);
    Ok(figure::compose((width, bottom + lh + 20), print, title, &panels, &entries, (10, (bottom + 5) as i32), lw))
}

#[cfg(test)]
mod tests {
    #[test]
    fn slack_intervals_join_consecutive_samples() {
        let t = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0];
        let s = [0.0, 0.5, 0.2, 0.0, 0.0, 1.0];
        assert_eq!(super::slack_intervals(&t, &s), vec![(1.0, 2.0), (5.0, 5.0)]);
        assert!(super::slack_intervals(&t, &[0.0; 6]).is_empty());
    }
}
