//! `report.html`: one self-contained page per run, comparison or sweep that replays it — the
//! scene with the agent and governor moving along their paths under a time slider, Δ, the
//! clearances and each conjunct's barrier with the same time cursor, and the report's verdict
//! and numbers (docs/reports.md).
//!
//! The page needs no network: its script and style ([`SCRIPT`], [`STYLE`]) and its data (one
//! JSON document in a `<script type="application/json">` element) are inline. The data holds
//! every k-th sample of the trace (at most [`MAX_SAMPLES`], the last always kept; the page says
//! which), numbers rounded to [`DIGITS`] significant digits (positions and times to
//! [`POSITION_DIGITS`]); the scene's geometry (each view's extent, the regions projected onto it)
//! is computed here with the functions `trajectory.svg` uses, so the page and the SVG agree.

use serde_json::{json, Map, Value};

use ergc::check::typed::Controller;
use ergc::check::Mission;
use ergc::compile::program::TaskKind;
use ergc::compile::Program;
use ergc::geometry::Shape;
use ergc::pipeline::sweep::Row;
use ergc::report::conjuncts::ConjunctSeries;
use ergc::sim::trace::Trace;
use plotters::style::RGBColor;

use super::palette::{self, Role};
use super::run::{axis_band, axis_name, grown, half_planes, outline, project, scene_regions, ScenePlan, SceneRegion};

/// The page's script: draws everything from the data, runs the slider and the play button.
pub const SCRIPT: &str = include_str!("html/page.js");
/// The page's style sheet.
pub const STYLE: &str = include_str!("html/page.css");

/// The most samples of a trace the page keeps (every k-th sample, k the smallest that fits).
pub const MAX_SAMPLES: usize = 800;
/// Significant digits of the page's values (Δ, clearances, barriers, slack).
pub const DIGITS: i32 = 4;
/// Significant digits of positions and times.
pub const POSITION_DIGITS: i32 = 6;

/// One run to show: a controller's trace, its conjunct series and its report.
pub struct PageRun<'a> {
    /// The controller that ran.
    pub controller: Controller,
    /// Its trace.
    pub trace: &'a Trace,
    /// The quadrotor's reference model x_d, drawn as a third path.
    pub reference: Option<&'a [Vec<f64>]>,
    /// Each task barrier over the trace ([`ergc::report::conjuncts::conjunct_series`]); empty if
    /// it could not be computed.
    pub conjuncts: Vec<ConjunctSeries>,
    /// The report as `report.json` has it.
    pub report: Value,
    /// The rows trace.csv holds when it was thinned (`--trace-every`, `--trace-dt`); `None`:
    /// every sample.
    pub trace_rows: Option<usize>,
}

/// The indices of the samples kept out of `n`: 0, k, 2k, … and `n − 1`, with k =
/// ⌈(n − 1)/(max − 1)⌉ (at least 1), so at most `max` (≥ 2) indices, the first and last
/// sample always among them.
pub fn decimate(n: usize, max: usize) -> (usize, Vec<usize>) {
    if n == 0 {
        return (1, Vec::new());
    }
    let max = max.max(2);
    let every = (n - 1).div_ceil(max - 1).max(1);
    (every, every_kth(n, every))
}

/// The indices 0, k, 2k, … below `n` and `n − 1` (none for `n` = 0).
fn every_kth(n: usize, every: usize) -> Vec<usize> {
    let mut kept: Vec<usize> = (0..n).step_by(every.max(1)).collect();
    if n > 0 && kept.last() != Some(&(n - 1)) {
        kept.push(n - 1);
    }
    kept
}

/// `v` rounded to `digits` significant digits, as the page's JSON has it: a number when finite,
/// `"nan"`, `"inf"` or `"-inf"` otherwise (the project's rule for numbers, never `null`).
pub fn number(v: f64, digits: i32) -> Value {
    if let Some(word) = ergc::number::non_finite(v) {
        return Value::from(word);
    }
    if v == 0.0 {
        return Value::from(0);
    }
    let magnitude = v.abs().log10().floor() as i32;
    let r = ergc::number::round(v, digits - 1 - magnitude);
    // A value so large or small that rounding cannot scale it stays as it is.
    Value::from(if r.is_finite() { r } else { v })
}

/// The values of `column` at the samples `kept` (NaN past its end), rounded; an empty column
/// (a series the run does not have, as Δ without a governor) stays empty.
fn column(column: &[f64], kept: &[usize], digits: i32) -> Value {
    if column.is_empty() {
        return json!([]);
    }
    Value::Array(kept.iter().map(|&k| number(column.get(k).copied().unwrap_or(f64::NAN), digits)).collect())
}

fn columns(cols: &[Vec<f64>], kept: &[usize], digits: i32) -> Value {
    Value::Array(cols.iter().map(|c| column(c, kept, digits)).collect())
}

/// A colour as CSS writes it.
pub fn css(c: RGBColor) -> String {
    format!("#{:02x}{:02x}{:02x}", c.0, c.1, c.2)
}

fn role_name(role: Role) -> &'static str {
    match role {
        Role::Goal => "goal",
        Role::Dwell => "dwell",
        Role::KeepIn => "keep_in",
        Role::Avoid => "avoid",
        Role::Obstacle => "obstacle",
        Role::Unused => "unused",
        Role::Unchosen => "unchosen",
    }
}

/// A dash pattern as SVG's `stroke-dasharray` writes it.
fn dash((on, off): (u32, u32)) -> String {
    format!("{on} {off}")
}

/// The palette, the page's legend words, fills and dash patterns by role, and the dash patterns
/// of the dashed series (the same as `trajectory.svg`'s).
fn colors() -> Value {
    let roles: Map<String, Value> = [Role::Goal, Role::Dwell, Role::KeepIn, Role::Avoid, Role::Obstacle, Role::Unchosen, Role::Unused]
        .into_iter()
        .map(|r| {
            let v = json!({ "color": css(r.color()), "fill": r.fill(), "dash": r.dash().map(dash), "label": r.label() });
            (role_name(r).to_string(), v)
        })
        .collect();
    json!({
        "roles": roles,
        "agent": css(palette::AGENT),
        "governor": css(palette::GOVERNOR),
        "reference": css(palette::REFERENCE),
        "plan": css(palette::PLAN),
        "plan_text": css(palette::PLAN_TEXT),
        "start": css(palette::START),
        "warning": css(palette::WARNING),
        "goal": css(palette::GOAL),
        "keep_in": css(palette::KEEP_IN),
        "grid": css(palette::GRID),
        "dash": {
            "governor": dash(palette::GOVERNOR_DASH),
            "plan": dash(palette::PLAN_DASH),
            "arm": dash(palette::ARM_DASH),
            "t_star": dash(palette::T_STAR_DASH),
        },
        "erg": css(palette::controller(Controller::Erg)),
        "hocbf": css(palette::controller(Controller::Hocbf)),
    })
}

/// A planar shape as the page draws it: a circle, or a closed outline.
fn shape(s: &Shape) -> Value {
    let p = |v: f64| number(v, POSITION_DIGITS);
    match s {
        Shape::Ball { center, radius } => json!({ "circle": [p(center[0]), p(center[1]), p(*radius)] }),
        other => json!({ "points": outline(other).into_iter().map(|(x, y)| json!([p(x), p(y)])).collect::<Vec<_>>() }),
    }
}

/// One spatial view on output axes (i, j): its extent (the regions grown by their inflation and
/// every path, as `trajectory.svg`'s view), the regions projected onto it and the affine atoms'
/// half-planes as exact lines (normal and offset).
fn view(regions: &[SceneRegion], program: &Program, paths: &[&[Vec<f64>]], i: usize, j: usize, caption: &str) -> Value {
    let projected: Vec<(&SceneRegion, Shape)> = regions.iter().filter_map(|r| Some((r, project(&r.shape, i, j)?))).collect();
    let (lo, hi) = super::run::view_extent(&projected, paths.iter().copied(), i, j);
    // Padded by 4 % each side, as the SVG's view.
    let (px, py) = (0.04 * (hi.0 - lo.0).max(1e-9), 0.04 * (hi.1 - lo.1).max(1e-9));
    let (lo, hi) = ((lo.0 - px, lo.1 - py), (hi.0 + px, hi.1 + py));
    // Each half-plane as its exact line c_i·u + c_j·v + d = 0 (holding where ≥ 0): the page clips
    // the line and its side to the view it draws (wider than the data box when the scales are
    // equal), so nothing but the constraint's own boundary is ever stroked.
    let planes: Vec<Value> = half_planes(program, i, j)
        .into_iter()
        .map(|(kind, c, d)| {
            let role = if kind == TaskKind::Eventually { Role::Goal } else { Role::KeepIn };
            json!({ "role": role_name(role), "normal": [c.0, c.1], "offset": d })
        })
        .collect();
    let regions: Vec<Value> = projected
        .iter()
        .map(|(r, s)| {
            let mut v = json!({ "name": r.name, "role": role_name(r.role), "shape": shape(s) });
            if r.inflation > 0.0 {
                v["inflated"] = shape(&grown(s, r.inflation));
            }
            v
        })
        .collect();
    let p = |v: f64| number(v, POSITION_DIGITS);
    json!({
        "u": i, "v": j, "caption": caption,
        "u_name": axis_name(i), "v_name": axis_name(j),
        "lo": [p(lo.0), p(lo.1)], "hi": [p(hi.0), p(hi.1)],
        "regions": regions, "planes": planes,
    })
}

/// The scene of a page: spatial views for 2 or 3 outputs (as `trajectory.svg`), else the
/// spec's thresholds per output for the time plots of the outputs.
fn scene(mission: &Mission, program: &Program, paths: &[&[Vec<f64>]], plan: Option<&ScenePlan>) -> Value {
    let regions = scene_regions(mission, program);
    let p = program.plant.p;
    let views: Vec<Value> = match p {
        2 => vec![view(&regions, program, paths, 0, 1, "x-y")],
        3 => [(0, 1, "top (x-y)"), (0, 2, "side (x-z)"), (1, 2, "front (y-z)")]
            .into_iter()
            .map(|(i, j, c)| view(&regions, program, paths, i, j, c))
            .collect(),
        _ => Vec::new(),
    };
    let bands: Vec<Value> = (0..if views.is_empty() { p } else { 0 })
        .flat_map(|axis| {
            program.tasks.iter().filter_map(move |task| {
                let (l, h) = axis_band(&task.h.atoms, axis)?;
                let kind = if task.kind == TaskKind::Eventually { "F" } else { "G" };
                Some(json!({ "axis": axis, "kind": kind, "window": [number(task.window.0, POSITION_DIGITS), number(task.window.1, POSITION_DIGITS)], "band": [number(l, POSITION_DIGITS), number(h, POSITION_DIGITS)] }))
            })
        })
        .collect();
    let mut doc = json!({ "p": p, "axes": (0..p).map(axis_name).collect::<Vec<_>>(), "views": views, "bands": bands });
    if let Some(plan) = plan {
        let all: Vec<usize> = (0..plan.t.len()).collect();
        let waypoints: Vec<Value> = (0..plan.times.len())
            .map(|k| {
                let point: Vec<Value> = plan.points.iter().map(|c| number(c[k], POSITION_DIGITS)).collect();
                json!({ "t": number(plan.times[k], POSITION_DIGITS), "point": point })
            })
            .collect();
        doc["plan"] =
            json!({ "t": column(&plan.t, &all, POSITION_DIGITS), "g": columns(&plan.cols, &all, POSITION_DIGITS), "waypoints": waypoints });
    }
    doc
}

/// One run's series at the kept samples.
fn run_data(run: &PageRun, obstacles: &[String], kept: &[usize], label: &str) -> Value {
    let tr = run.trace;
    let conjuncts: Vec<Value> = run
        .conjuncts
        .iter()
        .map(|c| {
            json!({
                "clause": c.clause,
                "kind": if c.kind == TaskKind::Eventually { "F" } else { "G" },
                "window": [number(c.window.0, POSITION_DIGITS), number(c.window.1, POSITION_DIGITS)],
                "t_star": number(c.t_star, POSITION_DIGITS),
                "barrier": column(&c.barrier, kept, DIGITS),
                "robustness": column(&c.robustness, kept, DIGITS),
            })
        })
        .collect();
    let clearance: Vec<Value> =
        obstacles.iter().zip(&tr.clearance).map(|(name, c)| json!({ "name": name, "values": column(c, kept, DIGITS) })).collect();
    json!({
        "controller": run.controller.name(),
        "label": label,
        "color": css(palette::controller(run.controller)),
        "agent": if run.reference.is_some() { "vehicle" } else { "agent" },
        "t": column(&tr.t, kept, POSITION_DIGITS),
        "y": columns(&tr.y, kept, POSITION_DIGITS),
        "g": columns(&tr.g, kept, POSITION_DIGITS),
        "reference": run.reference.map_or(json!([]), |r| columns(r, kept, POSITION_DIGITS)),
        "dsm": column(&tr.dsm, kept, DIGITS),
        "governor_clearance": column(&tr.governor_clearance, kept, DIGITS),
        "clearance": clearance,
        "slack": column(&tr.slack, kept, DIGITS),
        "conjuncts": conjuncts,
        "report": run.report,
    })
}

/// The page of one run (`simulate`) or of several controllers on one mission (`compare`): the
/// runs in the order given, each decimated on its own samples by the same k (the longest
/// trace's). Errs only if the data cannot be serialised.
pub fn run_page(title: &str, mission: &Mission, program: &Program, runs: &[PageRun]) -> Result<String, String> {
    let n = runs.iter().map(|r| r.trace.len()).max().unwrap_or(0);
    let (every, _) = decimate(n, MAX_SAMPLES);
    let obstacles: Vec<String> = program.obstacles.iter().map(|o| o.name.clone()).collect();
    // The plan the ERG governor was guided by (docs/method.md#planning), when a run has a governor.
    let plan = if runs.iter().any(|r| !r.trace.g.is_empty()) { ScenePlan::of(program) } else { None };
    let mut paths: Vec<&[Vec<f64>]> = Vec::new();
    for r in runs {
        paths.push(&r.trace.y);
        paths.push(&r.trace.g);
        paths.extend(r.reference);
    }
    if let Some(plan) = &plan {
        paths.push(&plan.cols);
        paths.push(&plan.points);
    }
    let data: Vec<Value> = runs
        .iter()
        .map(|r| {
            let kept = every_kth(r.trace.len(), every);
            let label = match r.controller {
                Controller::Erg => "ERG",
                Controller::Hocbf => "HOCBF",
            };
            run_data(r, &obstacles, &kept, label)
        })
        .collect();
    let page = if runs.len() > 1 { "compare" } else { "run" };
    let doc = json!({
        "page": page,
        "title": title,
        "mission": mission.name,
        "colors": colors(),
        "decimation": { "every": every, "samples": n, "trace_rows": runs.first().and_then(|r| r.trace_rows) },
        "scene": scene(mission, program, &paths, plan.as_ref()),
        "runs": data,
    });
    page_html(title, &doc)
}

/// The page of a sweep: one line per grid point and controller (the best run over α for the
/// HOCBF, as `sweep.svg`), its summary, and the figures over the first parameter. A sweep keeps
/// no trace per point, so the page has no scene: its slider steps through the grid points.
pub fn sweep_page(title: &str, params: &[String], best: &[&Row]) -> Result<String, String> {
    let points: Vec<Value> = best
        .iter()
        .map(|r| {
            let summary = r.summary.as_ref().map_or(Ok(Value::Null), serde_json::to_value).map_err(|e| e.to_string())?;
            let others: Vec<String> =
                params.iter().zip(&r.job.values).skip(1).map(|(p, v)| format!("{}={}", p, ergc::number::round(*v, 4))).collect();
            let series = if others.is_empty() {
                r.job.controller.name().to_string()
            } else {
                format!("{} {}", r.job.controller.name(), others.join(" "))
            };
            Ok(json!({
                "point": r.job.point,
                "values": r.job.values.iter().map(|v| number(*v, POSITION_DIGITS)).collect::<Vec<_>>(),
                "controller": r.job.controller.name(),
                "alphas": r.alphas.map(|(a, b)| json!([number(a, DIGITS), number(b, DIGITS)])),
                "series": series,
                "status": r.status.to_string(),
                "summary": summary,
            }))
        })
        .collect::<Result<_, String>>()?;
    // One colour per series, in each controller's family (as sweep.svg).
    let mut series: Vec<(String, Controller)> = Vec::new();
    for (p, r) in points.iter().zip(best) {
        let label = p["series"].as_str().unwrap_or("").to_string();
        if !series.iter().any(|s| s.0 == label) {
            series.push((label, r.job.controller));
        }
    }
    let mut seen: Vec<Controller> = Vec::new();
    let series: Vec<Value> = series
        .into_iter()
        .map(|(label, c)| {
            let k = seen.iter().filter(|s| **s == c).count();
            seen.push(c);
            json!({ "label": label, "controller": c.name(), "color": css(palette::controller_series(c, k)) })
        })
        .collect();
    let doc = json!({
        "page": "sweep",
        "title": title,
        "colors": colors(),
        "params": params,
        "series": series,
        "points": points,
    });
    page_html(title, &doc)
}

/// `s` safe inside HTML text and attribute values.
fn escape_html(s: &str) -> String {
    s.replace('&', "&amp;").replace('<', "&lt;").replace('>', "&gt;").replace('"', "&quot;")
}

/// `doc` as the text of a `<script type="application/json">` element: JSON with every `<`
/// written `\u003c`, so no string in it (a mission or region name) can close the element or
/// open a comment; `JSON.parse` reads it back unchanged.
pub fn script_json(doc: &Value) -> Result<String, String> {
    let text = serde_json::to_string(doc).map_err(|e| e.to_string())?;
    Ok(text.replace('<', "\\u003c"))
}

/// The whole page: style, data and script inline, nothing fetched.
fn page_html(title: &str, doc: &Value) -> Result<String, String> {
    let data = script_json(doc)?;
    let title = escape_html(title);
    Ok(format!(
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<meta name=\"viewport\" content=\"width=device-width, initial-scale=1\">\n\
<meta http-equiv=\"Content-Security-Policy\" content=\"default-src 'none'; script-src 'unsafe-inline'; style-src 'unsafe-inline'; img-src data:\">\n\
<title>{title}</title>\n<style>\n{STYLE}</style>\n</head>\n<body>\n<h1>{title}</h1>\n<noscript>This page draws the run with JavaScript; trace.csv and report.json hold the same data.</noscript>\n\
<script id=\"ergc-data\" type=\"application/json\">{data}</script>\n<script>\n{SCRIPT}</script>\n</body>\n</html>\n"
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_the_first_and_last_sample_and_at_most_max() {
        let (every, kept) = decimate(8001, 800);
        assert_eq!(every, 11);
        assert_eq!(kept.first(), Some(&0));
        assert_eq!(kept.last(), Some(&8000));
        assert!(kept.len() <= 800, "{}", kept.len());
        assert!(kept.windows(2).all(|w| w[1] > w[0] && w[1] - w[0] <= every));
        // A last sample off the stride is still kept.
        assert_eq!(decimate(10, 4), (3, vec![0, 3, 6, 9]));
        assert_eq!(decimate(11, 4), (4, vec![0, 4, 8, 10]));
        // Short traces are kept whole.
        assert_eq!(decimate(5, 800), (1, vec![0, 1, 2, 3, 4]));
        assert_eq!(decimate(1, 800), (1, vec![0]));
        assert_eq!(decimate(0, 800), (1, vec![]));
    }

    #[test]
    fn numbers_keep_their_significant_digits_and_spell_non_finite_values() {
        assert_eq!(number(0.049330265938577804, 4), json!(0.04933));
        assert_eq!(number(12345.678, 4), json!(12350.0));
        assert_eq!(number(-2.259411708155671, 6), json!(-2.25941));
        assert_eq!(number(0.0, 4), json!(0));
        assert_eq!(number(f64::NAN, 4), json!("nan"));
        assert_eq!(number(f64::INFINITY, 4), json!("inf"));
        assert_eq!(number(f64::NEG_INFINITY, 4), json!("-inf"));
        assert_eq!(number(1e-300, 4), json!(1e-300));
    }

    #[test]
    fn a_name_cannot_close_the_data_script() {
        let doc = json!({ "title": "</script><script>alert(1)</script>", "note": "<!-- x" });
        let text = script_json(&doc).unwrap();
        assert!(!text.contains('<'), "{text}");
        let back: Value = serde_json::from_str(&text).unwrap();
        assert_eq!(back, doc);
        let page = page_html("a </script> b", &doc).unwrap();
        // The only closing tags are the two script elements' own.
        assert_eq!(page.matches("</script>").count(), 2, "{page}");
        assert!(page.contains("<title>a &lt;/script&gt; b</title>"));
    }

    #[test]
    fn the_page_is_self_contained() {
        let page = page_html("t", &json!({})).unwrap();
        for fetch in ["src=", "href=", "@import", "fetch(", "XMLHttpRequest", "https://"] {
            assert!(!page.contains(fetch), "the page refers to `{fetch}`");
        }
        // `url(…)` only names an element of the page (a clip path), never a file.
        assert_eq!(page.matches("url(").count(), page.matches("url(#").count());
        // The one address in it is the SVG namespace, a name rather than a resource.
        assert_eq!(page.matches("http://").count(), page.matches("http://www.w3.org/2000/svg").count());
        assert!(page.contains(SCRIPT) && page.contains(STYLE));
    }

    /// The data of the page, read back out of it.
    fn data_of(page: &str) -> Value {
        let start = page.find("type=\"application/json\">").unwrap() + "type=\"application/json\">".len();
        let end = start + page[start..].find("</script>").unwrap();
        serde_json::from_str(&page[start..end]).unwrap()
    }

    #[test]
    fn the_run_data_is_the_trace_at_every_k_th_sample() {
        let source = include_str!("../../../../specs/paper/double_integrator.stl");
        let loaded = ergc::pipeline::load(0, source, &ergc::pipeline::LoadOptions::default()).expect("the paper mission loads");
        let run = ergc::pipeline::simulate(&loaded, loaded.controller()).expect("it runs");
        let trace = &run.trace;
        let conjuncts =
            ergc::report::conjuncts::conjunct_series(&loaded.mission, &loaded.program, &loaded.source, trace, &trace.y).unwrap();
        let report: Value = serde_json::from_str(&run.report_json().unwrap()).unwrap();
        let shown = PageRun { controller: run.controller, trace, reference: None, conjuncts, report: report.clone(), trace_rows: None };
        let page = run_page("paper", &loaded.mission, &loaded.program, &[shown]).unwrap();
        let d = data_of(&page);
        let n = trace.len();
        let (every, kept) = decimate(n, MAX_SAMPLES);
        assert_eq!(d["decimation"], json!({ "every": every, "samples": n, "trace_rows": null }));
        let r = &d["runs"][0];
        assert_eq!(r["report"], report, "the report as report.json has it");
        let t = r["t"].as_array().unwrap();
        assert_eq!(t.len(), kept.len());
        assert_eq!(t[0].as_f64(), Some(0.0));
        assert_eq!(t.last().unwrap().as_f64().unwrap(), trace.t[n - 1]);
        for (j, &k) in kept.iter().enumerate() {
            for (c, col) in trace.y.iter().enumerate() {
                let v = r["y"][c][j].as_f64().unwrap();
                assert!((v - col[k]).abs() <= 1e-5 * col[k].abs().max(1e-3), "y{c} at sample {k}: {v} vs {}", col[k]);
            }
            let g = r["g"][0][j].as_f64().unwrap();
            assert!((g - trace.g[0][k]).abs() <= 1e-5 * trace.g[0][k].abs().max(1e-3));
            let dsm = r["dsm"][j].as_f64().unwrap();
            assert!((dsm - trace.dsm[k]).abs() <= 1e-3 * trace.dsm[k].abs());
        }
        // One clearance column per obstacle, one conjunct per task barrier; inactive barrier
        // samples are spelled "nan".
        assert_eq!(r["clearance"].as_array().unwrap().len(), loaded.program.obstacles.len());
        assert_eq!(r["conjuncts"].as_array().unwrap().len(), loaded.program.tasks.len());
        assert!(r["conjuncts"][0]["barrier"].as_array().unwrap().contains(&json!("nan")));
        // The scene: one x-y view holding every region of the mission.
        let views = d["scene"]["views"].as_array().unwrap();
        assert_eq!(views.len(), 1);
        assert_eq!(views[0]["regions"].as_array().unwrap().len(), loaded.mission.regions.len());
        let obstacle = views[0]["regions"].as_array().unwrap().iter().find(|r| r["role"] == "obstacle").unwrap();
        assert!(obstacle["shape"]["circle"].is_array(), "{obstacle}");
        assert_eq!(d["colors"]["roles"]["obstacle"]["color"], json!(css(palette::AVOID)));
    }
}
