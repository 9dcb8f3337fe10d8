//! The plots' structure, read from the SVG text without rendering it: the legend lies outside
//! every data area, 3-D plants get one view per axis pair and 1-output plants a time plot,
//! goals and avoided regions differ in colour, the path has a start marker and time marks,
//! Δ is on a logarithmic axis, the sweep plot has no offsets and names the HOCBF only when it
//! ran, every conjunct has a panel; and the figures in docs/img are the current code's.

use std::path::{Path, PathBuf};
use std::process::Command;

/// One element of an SVG: its name, attributes, the text after it, and the offset of the
/// nested `<svg x= y=>` it sits in (so that its coordinates can be made absolute).
#[derive(Debug, Clone)]
struct Element {
    name: String,
    attrs: Vec<(String, String)>,
    text: String,
    offset: (f64, f64),
    /// The `data-axes` of the `<g class="view">` it is in, if any.
    view: Option<String>,
    /// Which view (in order) it is in.
    view_index: Option<usize>,
}

impl Element {
    fn attr(&self, k: &str) -> Option<&str> {
        self.attrs.iter().find(|(a, _)| a == k).map(|(_, v)| v.as_str())
    }
    fn num(&self, k: &str) -> f64 {
        self.attr(k).and_then(|v| v.parse().ok()).unwrap_or_else(|| panic!("{} has no number {k}: {:?}", self.name, self.attrs))
    }
    fn class(&self) -> Option<&str> {
        self.attr("class")
    }
    /// (x, y, width, height) of a rect, absolute.
    fn rect(&self) -> Rect {
        Rect { x: self.num("x") + self.offset.0, y: self.num("y") + self.offset.1, w: self.num("width"), h: self.num("height") }
    }
    /// The points of a polyline or polygon, absolute.
    fn points(&self) -> Vec<(f64, f64)> {
        self.attr("points")
            .unwrap_or("")
            .split_whitespace()
            .filter_map(|p| {
                let (x, y) = p.split_once(',')?;
                Some((x.parse::<f64>().ok()? + self.offset.0, y.parse::<f64>().ok()? + self.offset.1))
            })
            .collect()
    }
}

#[derive(Debug, Clone, Copy)]
struct Rect {
    x: f64,
    y: f64,
    w: f64,
    h: f64,
}

impl Rect {
    fn overlaps(&self, o: &Rect) -> bool {
        self.x < o.x + o.w && o.x < self.x + self.w && self.y < o.y + o.h && o.y < self.y + self.h
    }
    fn contains(&self, (x, y): (f64, f64), slack: f64) -> bool {
        x >= self.x - slack && x <= self.x + self.w + slack && y >= self.y - slack && y <= self.y + self.h + slack
    }
}

/// Every element of `svg`, in order (a small reader for the SVG plotters and `figure` write:
/// no comments, no CDATA, attributes in double quotes).
fn parse(svg: &str) -> Vec<Element> {
    let mut out = Vec::new();
    let mut offsets: Vec<(f64, f64)> = Vec::new();
    let mut views: Vec<Option<(usize, String)>> = Vec::new();
    let mut count = 0;
    for piece in svg.split('<').skip(1) {
        let Some((tag, text)) = piece.split_once('>') else { continue };
        if let Some(name) = tag.strip_prefix('/') {
            match name.trim() {
                "svg" => {
                    offsets.pop();
                }
                "g" => {
                    views.pop();
                }
                _ => {}
            }
            continue;
        }
        let tag = tag.trim_end_matches('/');
        let (name, rest) = tag.split_once(char::is_whitespace).unwrap_or((tag, ""));
        let mut attrs = Vec::new();
        let mut rest = rest.trim();
        while let Some((k, v)) = rest.split_once("=\"") {
            let Some((value, tail)) = v.split_once('"') else { break };
            attrs.push((k.trim().to_string(), value.to_string()));
            rest = tail.trim();
        }
        let offset = offsets.last().copied().unwrap_or((0.0, 0.0));
        let inside = views.last().cloned().flatten();
        let (view_index, view) = match inside {
            Some((k, v)) => (Some(k), Some(v)),
            None => (None, None),
        };
        let e = Element { name: name.to_string(), attrs, text: text.trim().to_string(), offset, view, view_index };
        if e.name == "svg" {
            let x: f64 = e.attr("x").and_then(|v| v.parse().ok()).unwrap_or(0.0);
            let y: f64 = e.attr("y").and_then(|v| v.parse().ok()).unwrap_or(0.0);
            offsets.push((offset.0 + x, offset.1 + y));
        }
        if e.name == "g" && !tag.ends_with('/') {
            if e.class() == Some("view") {
                views.push(Some((count, e.attr("data-axes").unwrap_or("").to_string())));
                count += 1;
            } else {
                views.push(views.last().cloned().flatten());
            }
        }
        out.push(e);
    }
    out
}

/// The data areas (absolute) by view, in order.
fn data_areas(elements: &[Element]) -> Vec<(String, Rect)> {
    elements.iter().filter(|e| e.class() == Some("data-area")).map(|e| (e.view.clone().unwrap_or_default(), e.rect())).collect()
}

/// The legend box, if there is one.
fn legend(elements: &[Element]) -> Option<Rect> {
    elements.iter().find(|e| e.class() == Some("legend-box")).map(Element::rect)
}

/// Checks the layout every figure keeps: a legend that overlaps no data area, and the data
/// (polylines two or more pixels wide) inside its view's data area. Returns the elements.
fn check_layout(svg: &str, what: &str) -> Vec<Element> {
    let e = parse(svg);
    let areas = data_areas(&e);
    assert!(!areas.is_empty(), "{what}: no data area");
    let legend = legend(&e).unwrap_or_else(|| panic!("{what}: no legend"));
    for (view, area) in &areas {
        assert!(!legend.overlaps(area), "{what}: the legend {legend:?} covers the data area of view {view} {area:?}");
    }
    let mut lines = 0;
    for p in e.iter().filter(|p| p.name == "polyline" && p.attr("stroke-width").is_some_and(|w| w.parse::<f64>().unwrap_or(0.0) >= 2.0)) {
        let k = p.view_index.unwrap_or_else(|| panic!("{what}: a data line outside any view"));
        let (view, area) = &areas[k];
        for pt in p.points() {
            assert!(area.contains(pt, 1.5), "{what}: point {pt:?} of a line in view {view} lies outside its data area {area:?}");
        }
        lines += 1;
    }
    assert!(lines > 0, "{what}: no data line");
    e
}

fn views(elements: &[Element]) -> Vec<String> {
    elements.iter().filter(|e| e.name == "g" && e.class() == Some("view")).filter_map(|e| e.attr("data-axes").map(str::to_string)).collect()
}

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// Runs `ergc ARGS --out DIR` and returns DIR.
fn ergc(name: &str, args: &[&str]) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("plots-{name}"));
    let _ = std::fs::remove_dir_all(&dir);
    let out = Command::new(env!("CARGO_BIN_EXE_ergc"))
        .args(args)
        .arg("--out")
        .arg(&dir)
        .current_dir(root())
        .env("NO_COLOR", "1")
        .output()
        .unwrap();
    let code = out.status.code();
    assert!(matches!(code, Some(0 | 3)), "{args:?}: {code:?}\n{}", String::from_utf8_lossy(&out.stderr));
    dir
}

fn read(dir: &Path, file: &str) -> String {
    std::fs::read_to_string(dir.join(file)).unwrap_or_else(|e| panic!("{}: {e}", dir.join(file).display()))
}

#[test]
fn planar_runs_have_one_view_a_start_marker_time_marks_and_the_legend_outside() {
    for spec in ["specs/paper/double_integrator.stl", "specs/examples/linear_gain.stl", "specs/examples/patrol.stl"] {
        let dir = ergc(Path::new(spec).file_stem().unwrap().to_str().unwrap(), &["simulate", spec]);
        for file in ["trajectory.svg", "dsm.svg", "conjuncts.svg"] {
            check_layout(&read(&dir, file), &format!("{spec} {file}"));
        }
        let e = parse(&read(&dir, "trajectory.svg"));
        assert_eq!(views(&e), ["x-y"], "{spec}");
        // The start: a ring of radius 6 at the agent's first point.
        let agent =
            e.iter().find(|p| p.name == "polyline" && p.attr("stroke") == Some("#000000") && p.attr("stroke-width") == Some("2")).unwrap();
        let start = agent.points()[0];
        let ring = e.iter().find(|c| c.name == "circle" && c.attr("r") == Some("6") && c.attr("stroke") == Some("#000000"));
        let ring = ring.unwrap_or_else(|| panic!("{spec}: no start ring"));
        let at = (ring.num("cx") + ring.offset.0, ring.num("cy") + ring.offset.1);
        assert!((at.0 - start.0).abs() <= 1.0 && (at.1 - start.1).abs() <= 1.0, "{spec}: start ring at {at:?}, path starts at {start:?}");
        // Time along the path: labelled marks.
        let marks: Vec<&str> = e
            .iter()
            .filter(|t| t.name == "text" && t.view.is_some() && t.text.ends_with(" s") && !t.text.starts_with("t*"))
            .map(|t| t.text.as_str())
            .collect();
        // (Where the agent stands still the marks join into one range: linear_gain has `5 s`, `10–30 s`.)
        assert!(
            marks.len() >= 2 && marks.iter().all(|m| m.chars().next().is_some_and(|c| c.is_ascii_digit())),
            "{spec}: time marks {marks:?}"
        );
    }
}

#[test]
fn three_dimensional_plants_get_one_view_per_axis_pair() {
    for (name, spec) in [("di3", "specs/examples/double_integrator_3d.stl"), ("quad", "specs/paper/quadrotor.stl")] {
        let dir = ergc(name, &["simulate", spec]);
        let svg = read(&dir, "trajectory.svg");
        let e = check_layout(&svg, spec);
        assert_eq!(views(&e), ["x-y", "x-z", "y-z"], "{spec}");
        // Every view draws the agent's path (a black two-pixel line).
        for v in ["x-y", "x-z", "y-z"] {
            let agent = e.iter().any(|p| p.view.as_deref() == Some(v) && p.name == "polyline" && p.attr("stroke") == Some("#000000"));
            assert!(agent, "{spec}: no agent path in view {v}");
        }
        assert!(!dir.join("trajectory_3d.svg").exists(), "the views are trajectory.svg's");
        if name == "di3" {
            // `G[0, 30] z >= 0` is seen from the side and the front, not from the top: the arena's
            // shadow and the half-space are the grey (stay-in) fills of those views.
            let grey = |v: &str| {
                e.iter().filter(|p| p.view.as_deref() == Some(v) && p.name == "polygon" && p.attr("fill") == Some("#8C8C8C")).count()
            };
            assert_eq!((grey("x-y"), grey("x-z"), grey("y-z")), (1, 2, 2));
        }
        check_layout(&read(&dir, "conjuncts.svg"), spec);
    }
}

#[test]
fn a_one_output_plant_gets_a_time_plot_with_its_thresholds() {
    let dir = ergc("rail", &["simulate", "specs/examples/linear_rail.stl"]);
    let e = check_layout(&read(&dir, "trajectory.svg"), "linear_rail");
    assert_eq!(views(&e), ["t-x"]);
    // The reach band (goal blue) and the stay-in band (grey) are drawn over their windows.
    let fills: Vec<&str> = e.iter().filter(|r| r.name == "rect" && r.view.is_some()).filter_map(|r| r.attr("fill")).collect();
    assert!(fills.contains(&"#0072B2") && fills.contains(&"#8C8C8C"), "{fills:?}");
}

#[test]
fn goals_and_avoided_regions_are_drawn_in_different_colours() {
    // A goal, a region to keep out of and an obstacle.
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("plots-avoid-spec");
    std::fs::create_dir_all(&dir).unwrap();
    let spec = dir.join("avoid.stl");
    std::fs::write(
        &spec,
        "plant double_integrator { kp = -6  kd = -4  start = (0, 0) }\n\
         simulate { dt = 0.01, horizon = 20 }\n\
         region goal = circle((4, 0), 0.5)\n\
         region pond = box((1.5, 1), (2.5, 2))\n\
         obstacle rock = circle((2, -1.2), 0.4)\n\
         spec F[2, 15] in(goal) & G[0, 20] out(pond)\n",
    )
    .unwrap();
    let out = ergc("avoid", &["simulate", spec.to_str().unwrap()]);
    let e = check_layout(&read(&out, "trajectory.svg"), "avoid");
    let fills = |c: &str| e.iter().filter(|p| p.name == "polygon" && p.view.is_some() && p.attr("fill") == Some(c)).count();
    assert_eq!(fills("#0072B2"), 1, "one goal, in goal blue");
    assert_eq!(fills("#D55E00"), 2, "the avoided region and the obstacle, in the avoid colour");
    let legend: Vec<&str> = e.iter().filter(|t| t.name == "text" && t.view.is_none()).map(|t| t.text.as_str()).collect();
    assert!(legend.contains(&"avoid (out)") && legend.contains(&"goal (reach)") && legend.contains(&"obstacle"), "{legend:?}");
}

/// The y tick labels of a panel: (value, absolute y) of the numeric texts left of its data area.
fn y_ticks(e: &[Element], area: &Rect) -> Vec<(f64, f64)> {
    e.iter()
        .filter(|t| t.name == "text" && t.view.is_some())
        .filter_map(|t| {
            let v: f64 = t.text.parse().ok()?;
            let (x, y) = (t.num("x") + t.offset.0, t.num("y") + t.offset.1);
            (x < area.x && y >= area.y - 2.0 && y <= area.y + area.h + 2.0).then_some((v, y))
        })
        .collect()
}

#[test]
fn the_dsm_axis_is_logarithmic_so_the_smallest_margin_is_visible() {
    let dir = ergc("dsm", &["simulate", "specs/paper/double_integrator.stl"]);
    let e = check_layout(&read(&dir, "dsm.svg"), "dsm");
    let (_, area) = data_areas(&e)[0];
    let ticks = y_ticks(&e, &area);
    assert!(ticks.len() >= 3, "{ticks:?}");
    // Equal steps of log10(value) are equal steps of pixels.
    let slope = (ticks[1].1 - ticks[0].1) / (ticks[1].0.log10() - ticks[0].0.log10());
    for w in ticks.windows(2) {
        let s = (w[1].1 - w[0].1) / (w[1].0.log10() - w[0].0.log10());
        assert!((s - slope).abs() < 0.02 * slope.abs(), "not a log axis: {ticks:?}");
    }
    let (lo, hi) = ticks.iter().fold((f64::INFINITY, 0.0f64), |(a, b), t| (a.min(t.0), b.max(t.0)));
    assert!(hi / lo >= 100.0, "{ticks:?}");
    // The smallest margin (0.059 at 17.58 s on the paper mission) sits well above the floor.
    let min = e.iter().find(|c| c.name == "circle" && c.attr("r") == Some("5") && c.view.is_some()).expect("min marker");
    let y = min.num("cy") + min.offset.1;
    // (On a linear axis up to Δ = 17.8 it would be 0.3 % of the height above zero.)
    assert!(area.y + area.h - y > 0.1 * area.h, "min Δ at {y}, data area {area:?}");
    let label = e.iter().find(|t| t.name == "text" && t.text.starts_with("min 0.059")).map(|t| t.text.clone());
    assert_eq!(label.as_deref(), Some("min 0.059165 at 17.58 s"));
}

#[test]
fn the_sweep_plot_has_no_offsets_and_names_the_hocbf_only_when_it_ran() {
    let args = ["sweep", "specs/paper/narrow_passage.stl", "--param", "gap=0.4:1.6:3", "--controller", "erg"];
    let dir = ergc("sweep-erg", &args);
    let svg = read(&dir, "sweep.svg");
    assert!(!svg.contains("HOCBF"), "an ERG-only sweep does not mention the HOCBF");
    let e = check_layout(&svg, "sweep erg");
    let strip = data_areas(&e).into_iter().find(|(v, _)| v == "param-success").unwrap().1;
    let marks: Vec<&Element> = e.iter().filter(|c| c.name == "circle" && c.view.as_deref() == Some("param-success")).collect();
    assert_eq!(marks.len(), 3);
    for m in &marks {
        // One series: its row is the middle of the strip, success or not.
        let y = m.num("cy") + m.offset.1;
        assert!((y - (strip.y + strip.h / 2.0)).abs() <= 1.0, "mark at {y}, strip {strip:?}");
    }

    let args = [
        "sweep",
        "specs/paper/narrow_passage.stl",
        "--param",
        "gap=0.4:1.6:3",
        "--param",
        "umax=10,3",
        "--controller",
        "both",
        "--alpha-grid",
        "1,2",
    ];
    let dir = ergc("sweep-both", &args);
    let svg = read(&dir, "sweep.svg");
    assert!(svg.contains("HOCBF at its best alpha"));
    let e = check_layout(&svg, "sweep both");
    let strip = data_areas(&e).into_iter().find(|(v, _)| v == "param-success").unwrap().1;
    let mut rows: Vec<f64> =
        e.iter().filter(|c| c.name == "circle" && c.view.as_deref() == Some("param-success")).map(|c| c.num("cy") + c.offset.1).collect();
    assert_eq!(rows.len(), 12, "3 gaps × 4 series");
    rows.sort_by(f64::total_cmp);
    rows.dedup_by(|a, b| (*a - *b).abs() < 1.0);
    assert_eq!(rows.len(), 4, "one row per series: {rows:?}");
    for (k, y) in rows.iter().enumerate() {
        let centre = strip.y + strip.h * (k as f64 + 0.5) / 4.0;
        assert!((y - centre).abs() <= 1.0, "row {k} at {y}, expected {centre}");
    }
    // Filled marks are the successes of sweep.csv's best rows, hollow ones the failures.
    let filled =
        e.iter().filter(|c| c.name == "circle" && c.view.as_deref() == Some("param-success") && c.attr("fill") != Some("none")).count();
    let csv = read(&dir, "sweep.csv");
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap_or_else(|| panic!("no {name} in {header:?}"));
    let (ctl, gap, umax, safe, satisfied) = (col("controller"), col("gap"), col("umax"), col("safe"), col("satisfied"));
    // A success at a grid point and controller: safe and satisfied at some α.
    let mut best: std::collections::BTreeMap<(String, String, String), bool> = Default::default();
    for line in lines {
        let f: Vec<&str> = line.split(',').collect();
        let ok = f[safe] == "true" && f[satisfied] == "true";
        *best.entry((f[ctl].to_string(), f[gap].to_string(), f[umax].to_string())).or_insert(false) |= ok;
    }
    assert_eq!(filled, best.values().filter(|v| **v).count(), "{best:?}");
}

#[test]
fn every_conjunct_has_a_panel() {
    let dir = ergc("conjuncts", &["simulate", "specs/paper/double_integrator.stl"]);
    let e = check_layout(&read(&dir, "conjuncts.svg"), "conjuncts");
    assert_eq!(views(&e), ["t-conjunct"; 3]);
    let captions: Vec<String> = e.iter().filter(|t| t.name == "text" && t.view.is_some()).map(|t| t.text.clone()).collect();
    for clause in ["F[5, 30] in(goal1)", "F[30, 80] in(goal2)", "G[0, 80] in(arena)"] {
        assert!(captions.iter().any(|c| c.starts_with(clause) && c.contains("ok")), "{clause}: {captions:?}");
    }
    // The paper run uses no slack: no slack strip is named (the stalled governor's run, below,
    // has one).
    assert!(!e.iter().any(|t| t.text == "slack used (task relaxed)"));
    // The barrier the governor saw (dashed, governor colour) is drawn in every panel.
    for k in 0..3 {
        let n = e.iter().filter(|p| p.name == "polyline" && p.attr("stroke") == Some("#E69F00")).filter(|p| p.view.is_some()).count();
        assert!(n > 0, "panel {k}");
    }

    // A run that relaxes its task: the slack strip is drawn and named.
    let dir = ergc("conjuncts-slack", &["simulate", "specs/examples/stalled_governor.stl"]);
    let e = check_layout(&read(&dir, "conjuncts.svg"), "conjuncts slack");
    assert!(e.iter().any(|t| t.text == "slack used (task relaxed)"));

    // Without a governor (the HOCBF), only the robustness is drawn.
    let dir = ergc("conjuncts-hocbf", &["simulate", "specs/paper/double_integrator.stl", "--controller", "hocbf"]);
    let svg = read(&dir, "conjuncts.svg");
    check_layout(&svg, "conjuncts hocbf");
    assert!(!svg.contains("barrier b_i"), "no governor, no barrier");
}

#[test]
fn the_comparison_and_the_tuning_plots_keep_the_legend_off_the_data() {
    let dir = ergc("compare", &["compare", "specs/paper/double_integrator.stl"]);
    let e = check_layout(&read(&dir, "trajectory.svg"), "compare");
    assert_eq!(views(&e), ["x-y"]);
    // The HOCBF agent in its controller's colour, the ERG agent black.
    let line = |c: &str| e.iter().any(|p| p.name == "polyline" && p.view.is_some() && p.attr("stroke") == Some(c));
    assert!(line("#CC79A7") && line("#000000"));
    // …the ERG's drawn after (on top of) the HOCBF's.
    let last = |c: &str| e.iter().rposition(|p| p.name == "polyline" && p.view.is_some() && p.attr("stroke") == Some(c));
    assert!(last("#000000") > last("#CC79A7"), "the ERG agent is under the HOCBF's");

    let dir = ergc("tune", &["tune", "specs/examples/integrator_chain.stl", "--iterations", "2"]);
    for file in ["loss.svg", "dsm_mean.svg", "completion.svg", "dsm_first_last.svg"] {
        check_layout(&read(&dir, file), file);
    }
}

/// The plan's colour (Okabe–Ito sky blue, `palette::PLAN`).
const PLAN: &str = "#56B4E9";

/// The legend's words, in order.
fn legend_words(e: &[Element]) -> Vec<&str> {
    e.iter().filter(|t| t.name == "text" && t.view.is_none() && t.class() != Some("title")).map(|t| t.text.as_str()).collect()
}

#[test]
fn the_plan_is_drawn_inside_the_picture_and_named_in_the_legend() {
    // The slalom's route round the pylons: g_nom dotted in the plan's colour, the waypoint a
    // diamond labelled with t*, both inside the data area (check_layout), both in the legend.
    let dir = ergc("plan-slalom", &["simulate", "specs/examples/slalom.stl"]);
    let e = check_layout(&read(&dir, "trajectory.svg"), "slalom");
    let (_, area) = data_areas(&e)[0];
    let plan: Vec<(f64, f64)> = e
        .iter()
        .filter(|p| p.name == "polyline" && p.view.is_some() && p.attr("stroke") == Some(PLAN) && p.attr("stroke-width") == Some("2"))
        .flat_map(Element::points)
        .collect();
    assert!(plan.len() > 20, "the plan's dotted line: {} points", plan.len());
    assert!(plan.iter().all(|p| area.contains(*p, 0.0)), "a point of the plan outside the data area {area:?}");
    // It goes round the middle pylon (from the bottom, y = −3.5 m): its lowest point lies well
    // below the start (y = 0, the start ring's centre).
    let ring = e.iter().find(|c| c.name == "circle" && c.attr("r") == Some("6") && c.attr("stroke") == Some("#000000")).unwrap();
    let start_y = ring.num("cy") + ring.offset.1;
    let lowest = plan.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
    assert!(lowest > start_y + 0.3 * area.h, "the plan's lowest pixel {lowest}, the start at {start_y}, area {area:?}");
    let labels: Vec<&str> = e.iter().filter(|t| t.name == "text" && t.view.is_some()).map(|t| t.text.as_str()).collect();
    assert!(labels.contains(&"t* 30.65 s"), "{labels:?}");
    let legend = legend_words(&e);
    assert!(legend.contains(&"plan g_nom (governor guide)") && legend.contains(&"planned waypoint at t*"), "{legend:?}");

    // The HOCBF baseline does not follow the plan: none is drawn for its run.
    let dir = ergc("plan-hocbf", &["simulate", "specs/paper/double_integrator.stl", "--controller", "hocbf"]);
    let svg = read(&dir, "trajectory.svg");
    assert!(!svg.contains(PLAN) && !svg.contains("plan g_nom"), "a plan drawn for the HOCBF");
    // A dwell (`G[10, 20] in(goal)`, the start outside) is a goal to reach and stay in, named.
    let dir = ergc("plan-dwell", &["simulate", "specs/examples/dwell.stl"]);
    let e = check_layout(&read(&dir, "trajectory.svg"), "dwell");
    assert!(legend_words(&e).contains(&"goal (reach and stay)"), "{:?}", legend_words(&e));
    assert!(!legend_words(&e).contains(&"stay in"), "{:?}", legend_words(&e));
    assert!(e.iter().any(|t| t.name == "text" && t.view.is_some() && t.text == "goal"), "the dwell region is named");
}

/// The box of an SVG text as plotters writes it: `font-size` px high, 0.6 em a character (as
/// the plots estimate it), placed by `text-anchor` and `dy` (0.76em: the top at y; -0.5ex: the
/// baseline half an ex above y; 0.5ex: centred), shrunk by half a pixel (touching is allowed).
fn text_box(t: &Element) -> Rect {
    let fs = t.num("font-size");
    let w = t.text.chars().count() as f64 * 0.6 * fs;
    let (x, y) = (t.num("x") + t.offset.0, t.num("y") + t.offset.1);
    let x0 = match t.attr("text-anchor") {
        Some("middle") => x - w / 2.0,
        Some("end") => x - w,
        _ => x,
    };
    let baseline = match t.attr("dy") {
        Some("0.76em") => y + 0.76 * fs,
        Some("-0.5ex") => y - 0.25 * fs,
        Some("0.5ex") => y + 0.25 * fs,
        _ => y,
    };
    let top = baseline - 0.76 * fs;
    Rect { x: x0 + 0.5, y: top + 0.5, w: w - 1.0, h: fs - 1.0 }
}

/// Every spec under specs/examples and specs/paper with a plant of 2 or 3 outputs, run, and
/// its trajectory.svg (the monitor-only specs draw none).
fn shipped_trajectories() -> Vec<(String, String)> {
    shipped_runs("shipped", &[]).into_iter().map(|(stem, dir)| (stem, read(&dir, "trajectory.svg"))).collect()
}

/// Every spec under specs/examples and specs/paper that draws a trajectory, run with `extra`
/// arguments into its own directory (named by `tag`): the spec's stem and the directory.
fn shipped_runs(tag: &str, extra: &[&str]) -> Vec<(String, PathBuf)> {
    let mut specs: Vec<PathBuf> = ["specs/examples", "specs/paper"]
        .iter()
        .flat_map(|d| std::fs::read_dir(root().join(d)).unwrap().map(|e| e.unwrap().path()))
        .filter(|p| p.extension().is_some_and(|x| x == "stl"))
        .collect();
    specs.sort();
    let mut out = Vec::new();
    for spec in specs {
        let stem = spec.file_stem().unwrap().to_str().unwrap().to_string();
        let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("plots-{tag}-{stem}"));
        let _ = std::fs::remove_dir_all(&dir);
        let status = Command::new(env!("CARGO_BIN_EXE_ergc"))
            .args(["simulate", spec.to_str().unwrap(), "--trace-every", "50"])
            .args(extra)
            .arg("--out")
            .arg(&dir)
            .current_dir(root())
            .env("NO_COLOR", "1")
            .output()
            .unwrap();
        if dir.join("trajectory.svg").is_file() {
            out.push((stem, dir));
        } else {
            // Only a mission without a plant (monitor-only) draws no trajectory.
            let text = std::fs::read_to_string(&spec).unwrap();
            assert!(!text.contains("plant "), "{stem}: no trajectory.svg: {}", String::from_utf8_lossy(&status.stderr));
        }
    }
    assert!(out.len() >= 25, "{} trajectories", out.len());
    out
}

/// The labels of the data — texts anchored inside a view's data area (tick labels and axis words
/// sit outside it) — each inside its data area and no two of a view overlapping.
fn check_data_labels(e: &[Element], spec: &str) {
    let areas = data_areas(e);
    let mut boxes: Vec<(usize, String, Rect)> = Vec::new();
    for t in e.iter().filter(|t| t.name == "text" && !t.text.is_empty()) {
        let Some(k) = t.view_index else { continue };
        let (x, y) = (t.num("x") + t.offset.0, t.num("y") + t.offset.1);
        if areas[k].1.contains((x, y), 0.0) && t.attr("transform").is_none() {
            let b = text_box(t);
            assert!(
                areas[k].1.contains((b.x, b.y), 1.0) && areas[k].1.contains((b.x + b.w, b.y + b.h), 1.0),
                "{spec}: label {:?} {b:?} leaves the data area {:?}",
                t.text,
                areas[k].1
            );
            boxes.push((k, t.text.clone(), b));
        }
    }
    for (a, (ka, ta, ba)) in boxes.iter().enumerate() {
        for (kb, tb, bb) in &boxes[a + 1..] {
            assert!(!(ka == kb && ba.overlaps(bb)), "{spec}: labels {ta:?} {ba:?} and {tb:?} {bb:?} overlap");
        }
    }
}

#[test]
fn no_two_labels_overlap_and_legends_list_what_is_drawn_on_the_shipped_specs() {
    for (spec, svg) in shipped_trajectories() {
        let e = check_layout(&svg, &spec);
        check_data_labels(&e, &spec);
        // Legends against what is drawn: every line in the legend is a line in a view, every
        // data line (two pixels or wider) in a view has its colour in the legend, every patch
        // in the legend is a fill in a view.
        let legend_index = e.iter().position(|g| g.class() == Some("legend")).expect("a legend");
        let legend = &e[legend_index..];
        let stroke = |p: &Element| p.attr("stroke").map(str::to_ascii_uppercase);
        let drawn_lines: Vec<String> = e
            .iter()
            .filter(|p| {
                p.name == "polyline" && p.view.is_some() && p.attr("stroke-width").is_some_and(|w| w.parse::<f64>().unwrap_or(0.0) >= 2.0)
            })
            .filter_map(stroke)
            .collect();
        let fills: Vec<String> = e
            .iter()
            .filter(|p| matches!(p.name.as_str(), "polygon" | "rect" | "circle") && p.view.is_some())
            .filter_map(|p| p.attr("fill").map(str::to_ascii_uppercase))
            .collect();
        let legend_lines: Vec<String> = legend.iter().filter(|l| l.name == "line").filter_map(stroke).collect();
        let legend_marks: Vec<String> = legend
            .iter()
            .filter(|l| matches!(l.name.as_str(), "circle" | "polygon"))
            .filter_map(|l| stroke(l).or(l.attr("fill").map(str::to_ascii_uppercase)))
            .collect();
        for c in &legend_lines {
            assert!(
                drawn_lines.contains(c) || e.iter().any(|p| p.name == "polyline" && p.view.is_some() && stroke(p).as_ref() == Some(c)),
                "{spec}: the legend's line {c} is not drawn"
            );
        }
        for c in &drawn_lines {
            assert!(legend_lines.contains(c) || legend_marks.contains(c), "{spec}: a line in {c} is drawn but not in the legend");
        }
        for r in legend.iter().filter(|r| r.name == "rect" && r.class() != Some("legend-box")) {
            let fill = r.attr("fill").map(str::to_ascii_uppercase).unwrap_or_default();
            let outline = stroke(r).unwrap_or_default();
            // A patch without fill (an unused region) is its outline.
            let drawn = if r.attr("fill-opacity") == Some("0") {
                e.iter().any(|p| p.name == "polyline" && p.view.is_some() && stroke(p).as_ref() == Some(&outline))
            } else {
                fills.contains(&fill)
            };
            assert!(drawn, "{spec}: the legend's patch {fill}/{outline} is drawn nowhere");
        }
    }
}

/// A print figure's checks: the SVG `mm` millimetres wide with a `viewBox` of the layout's
/// pixels; every text (the legend's at the legend's size) at 7 pt or more and every line 0.5 pt
/// or wider once printed; every text that is not turned (the y axis words are) inside the
/// figure, and no two of them overlapping — titles, tick labels, axis words, legend entries and
/// the data's labels alike.
fn check_print(svg: &str, mm: f64, what: &str) -> Vec<Element> {
    let e = parse(svg);
    let root = &e[0];
    assert_eq!(root.attr("width"), Some(format!("{mm}mm").as_str()), "{what}: {:?}", root.attrs);
    let vb: Vec<f64> = root.attr("viewBox").unwrap().split(' ').map(|v| v.parse().unwrap()).collect();
    let (w, h) = (vb[2], vb[3]);
    let height_mm: f64 = root.attr("height").unwrap().trim_end_matches("mm").parse().unwrap();
    assert!((height_mm - mm * h / w).abs() < 0.01, "{what}: height {height_mm} mm for a {w} x {h} view box");
    let mm_per_px = mm / w;
    let pt = 25.4 / 72.0;
    let legend_fs: f64 =
        e.iter().find(|g| g.class() == Some("legend")).and_then(|g| g.attr("font-size")).map_or(0.0, |f| f.parse().unwrap());
    let mut boxes: Vec<(String, Rect)> = Vec::new();
    for t in e.iter().filter(|t| t.name == "text" && !t.text.is_empty()) {
        let mut t = t.clone();
        if t.attr("font-size").is_none() {
            t.attrs.push(("font-size".into(), legend_fs.to_string()));
        }
        let fs = t.num("font-size");
        assert!(fs * mm_per_px >= 7.0 * pt - 1e-9, "{what}: {:?} at {fs} px prints at {:.2} pt", t.text, fs * mm_per_px / pt);
        if t.attr("transform").is_some() {
            continue;
        }
        // A legend entry is centred on its row (dominant-baseline central).
        let b = if t.attr("dominant-baseline") == Some("central") {
            let r = text_box(&t);
            Rect { y: t.num("y") + t.offset.1 - fs / 2.0 + 0.5, ..r }
        } else {
            text_box(&t)
        };
        assert!(
            b.x >= -0.5 && b.y >= -0.5 && b.x + b.w <= w + 0.5 && b.y + b.h <= h + 0.5,
            "{what}: {:?} {b:?} leaves the {w} x {h} figure",
            t.text
        );
        boxes.push((t.text.clone(), b));
    }
    for (a, (ta, ba)) in boxes.iter().enumerate() {
        for (tb, bb) in &boxes[a + 1..] {
            assert!(!ba.overlaps(bb), "{what}: {ta:?} {ba:?} and {tb:?} {bb:?} overlap");
        }
    }
    for l in e.iter().filter(|l| matches!(l.name.as_str(), "polyline" | "line" | "path")) {
        if let Some(sw) = l.attr("stroke-width").and_then(|v| v.parse::<f64>().ok()) {
            assert!(sw * mm_per_px >= 0.5 * pt - 1e-9, "{what}: a {sw} px line prints at {:.2} pt", sw * mm_per_px / pt);
        }
    }
    e
}

#[test]
fn figures_for_a_two_column_paper_keep_their_labels_apart_inside_the_view() {
    // 88 mm, one column of a two-column paper: every shipped spec's trajectory.svg (the
    // quadrotor's three views stacked), and the paper missions' dsm.svg, conjuncts.svg and
    // vehicle.svg.
    let runs = shipped_runs("column", &["--figure-width", "88mm"]);
    for (spec, dir) in &runs {
        let svg = read(dir, "trajectory.svg");
        let e = check_layout(&svg, spec);
        check_data_labels(&e, spec);
        check_print(&svg, 88.0, &format!("{spec} trajectory.svg"));
        assert_eq!(e[0].attr("viewBox").map(|v| v.split(' ').nth(2).unwrap().to_string()), Some("373".into()), "{spec}");
    }
    let by = |stem: &str| runs.iter().find(|(s, _)| s == stem).map(|(_, d)| d.clone()).unwrap();
    let quadrotor = read(&by("quadrotor"), "trajectory.svg");
    let areas = data_areas(&parse(&quadrotor));
    assert_eq!(areas.len(), 3);
    assert!(areas[0].1.y + areas[0].1.h <= areas[1].1.y && areas[1].1.y + areas[1].1.h <= areas[2].1.y, "stacked: {areas:?}");
    for (stem, files) in
        [("double_integrator", &["dsm.svg", "conjuncts.svg"][..]), ("quadrotor", &["dsm.svg", "conjuncts.svg", "vehicle.svg"][..])]
    {
        for file in files {
            let svg = read(&by(stem), file);
            if *file != "vehicle.svg" {
                check_layout(&svg, &format!("{stem} {file}"));
            }
            check_print(&svg, 88.0, &format!("{stem} {file}"));
        }
    }
    // 178 mm, the page's width: the quadrotor's views side by side again; 3.5 in is 88.9 mm.
    let dir = ergc("wide-quadrotor", &["simulate", "specs/paper/quadrotor.stl", "--figure-width", "178"]);
    let svg = read(&dir, "trajectory.svg");
    check_print(&svg, 178.0, "quadrotor at 178 mm");
    let areas = data_areas(&parse(&svg));
    assert!(areas.iter().all(|a| (a.1.y - areas[0].1.y).abs() < 1.0), "side by side: {areas:?}");
    let dir = ergc("inch-paper", &["simulate", "specs/paper/double_integrator.stl", "--figure-width", "3.5in"]);
    check_print(&read(&dir, "trajectory.svg"), 88.9, "3.5 in");
    let dir = ergc("column-compare", &["compare", "specs/paper/double_integrator.stl", "--figure-width", "88"]);
    let svg = read(&dir, "trajectory.svg");
    check_data_labels(&check_layout(&svg, "compare"), "compare");
    check_print(&svg, 88.0, "compare at 88 mm");
    // Out of range, or not a width: a usage error, nothing written.
    for bad in ["20mm", "1000", "wide", "nan"] {
        let out = Command::new(env!("CARGO_BIN_EXE_ergc"))
            .args(["simulate", "specs/paper/double_integrator.stl", "--no-write", "--figure-width", bad])
            .current_dir(root())
            .output()
            .unwrap();
        assert_eq!(out.status.code(), Some(2), "{bad}: {}", String::from_utf8_lossy(&out.stderr));
    }
}

/// A line as a view draws it: its view, stroke and width, and its dash pattern (dash, gap) in
/// pixels as measured from the polylines plotters wrote (`None`: one solid polyline).
#[derive(Debug)]
struct Drawn {
    view: usize,
    stroke: String,
    width: f64,
    dash: Option<(f64, f64)>,
}

fn polyline_length(p: &[(f64, f64)]) -> f64 {
    p.windows(2).map(|w| (w[1].0 - w[0].0).hypot(w[1].1 - w[0].1)).sum()
}

/// The mean of the middle 60 % of `v` (rounding to whole pixels makes single dashes and gaps
/// a pixel off either way; a gap between two lines drawn one after the other is an outlier).
fn trimmed_mean(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let cut = v.len() / 5;
    let middle = &v[cut..v.len() - cut];
    middle.iter().sum::<f64>() / middle.len() as f64
}

/// Every line drawn inside a data area, solid or dashed. plotters writes a dashed line as one
/// short polyline per dash, in order: a run of consecutive short open polylines of one stroke and
/// width in one view is one dashed line, its pattern the (trimmed) mean dash length and gap
/// (the distance from a dash's end to the next one's start); a run of fewer than four dashes is
/// not measured. A longer polyline, or a closed one (an outline), is a solid line, and so is a
/// stroked `<rect>` (a band); marks (closed, at most 14 px across) are not lines.
fn drawn_lines(e: &[Element]) -> Vec<Drawn> {
    let areas = data_areas(e);
    let mut out = Vec::new();
    // The dashes of the run being read: view, stroke, width and each dash's points.
    type Dashes = Option<(usize, String, f64, Vec<Vec<(f64, f64)>>)>;
    let mut run: Dashes = None;
    let flush = |run: &mut Dashes, out: &mut Vec<Drawn>| {
        if let Some((view, stroke, width, dashes)) = run.take() {
            if dashes.len() >= 4 {
                let lengths = dashes.iter().map(|d| polyline_length(d)).collect();
                let gaps = dashes.windows(2).map(|w| {
                    let (a, b) = (w[0][w[0].len() - 1], w[1][0]);
                    (b.0 - a.0).hypot(b.1 - a.1)
                });
                out.push(Drawn { view, stroke, width, dash: Some((trimmed_mean(lengths), trimmed_mean(gaps.collect()))) });
            }
        }
    };
    for el in e {
        let stroke = el.attr("stroke").map(str::to_ascii_uppercase).filter(|s| s != "NONE");
        let (Some(k), Some(stroke), true) = (el.view_index, stroke, matches!(el.name.as_str(), "polyline" | "rect")) else {
            flush(&mut run, &mut out);
            continue;
        };
        let area = areas[k].1;
        let inner = Rect { x: area.x + 1.0, y: area.y + 1.0, w: area.w - 2.0, h: area.h - 2.0 };
        let width = el.attr("stroke-width").and_then(|w| w.parse().ok()).unwrap_or(1.0);
        if el.name == "rect" {
            flush(&mut run, &mut out);
            let r = el.rect();
            if el.class().is_none() && inner.contains((r.x + r.w / 2.0, r.y + r.h / 2.0), 0.0) {
                out.push(Drawn { view: k, stroke, width, dash: None });
            }
            continue;
        }
        let pts = el.points();
        if pts.len() < 2 || !pts.iter().any(|p| inner.contains(*p, 0.0)) {
            flush(&mut run, &mut out);
            continue;
        }
        let closed = pts.len() > 2 && pts[0] == pts[pts.len() - 1];
        let (xs, ys) = (pts.iter().map(|p| p.0), pts.iter().map(|p| p.1));
        let across = (xs.clone().fold(f64::MIN, f64::max) - xs.fold(f64::MAX, f64::min))
            .max(ys.clone().fold(f64::MIN, f64::max) - ys.fold(f64::MAX, f64::min));
        if closed && across <= 14.0 {
            flush(&mut run, &mut out);
            continue;
        }
        if !closed && polyline_length(&pts) <= 12.0 {
            match &mut run {
                Some((v, s, w, dashes)) if *v == k && *s == stroke && *w == width => dashes.push(pts),
                _ => {
                    flush(&mut run, &mut out);
                    run = Some((k, stroke, width, vec![pts]));
                }
            }
        } else {
            flush(&mut run, &mut out);
            out.push(Drawn { view: k, stroke, width, dash: None });
        }
    }
    flush(&mut run, &mut out);
    out
}

/// A `stroke-dasharray="a b"` as (a, b); `None` without one.
fn dasharray(el: &Element) -> Option<(f64, f64)> {
    let d = el.attr("stroke-dasharray")?;
    let (a, b) = d.split_once(' ')?;
    Some((a.parse().ok()?, b.parse().ok()?))
}

/// Whether a measured pattern is the legend's: the dash within 1 px (plotters rounds every point
/// of a dash to whole pixels; the dashes of one colour differ by 2 px or more), the gap between
/// b/√2 and b (plotters measures the gap along the drawn points, a staircase of pixels on a
/// diagonal, the test straight across it), with the same pixel of slack.
fn same_dash(drawn: Option<(f64, f64)>, legend: Option<(f64, f64)>) -> bool {
    match (drawn, legend) {
        (None, None) => true,
        (Some(a), Some(b)) => (a.0 - b.0).abs() <= 1.0 && a.1 >= b.1 / 2f64.sqrt() - 1.0 && a.1 <= b.1 + 1.0,
        _ => false,
    }
}

#[test]
fn every_legend_swatch_has_the_dash_pattern_of_what_it_names() {
    // The plan is dotted, the governor dashed, an avoided region's outline dashed, an obstacle
    // grown by the arm dashed finer: each legend swatch shows its series' own pattern, measured
    // from the drawn dashes. A line swatch's colour is drawn only with its pattern; a patch's
    // outline pattern is among the outlines drawn in its colour; every data line (two pixels or
    // wider) has a line swatch of its colour and pattern.
    let mut checked = 0;
    for (spec, svg) in shipped_trajectories() {
        let e = parse(&svg);
        let drawn = drawn_lines(&e);
        let legend_index = e.iter().position(|g| g.class() == Some("legend")).expect("a legend");
        let legend = &e[legend_index..];
        let stroke = |p: &Element| p.attr("stroke").map(str::to_ascii_uppercase).unwrap_or_default();
        let mut line_swatches = Vec::new();
        for sw in legend.iter().filter(|l| l.name == "line") {
            let (c, want) = (stroke(sw), dasharray(sw));
            let series: Vec<&Drawn> = drawn.iter().filter(|d| d.stroke == c).collect();
            assert!(!series.is_empty(), "{spec}: the legend's line {c} is drawn nowhere (measurable)");
            for d in &series {
                assert!(
                    same_dash(d.dash, want),
                    "{spec}: the legend draws {c} with dashes {want:?}, view {} draws it with {:?}",
                    d.view,
                    d.dash
                );
            }
            line_swatches.push((c, want));
            checked += 1;
        }
        for sw in legend.iter().filter(|r| r.name == "rect" && r.class() != Some("legend-box")) {
            let (c, want) = (stroke(sw), dasharray(sw));
            let outlines: Vec<Option<(f64, f64)>> = drawn.iter().filter(|d| d.stroke == c).map(|d| d.dash).collect();
            assert!(
                outlines.iter().any(|d| same_dash(*d, want)),
                "{spec}: the legend's patch {c} has dashes {want:?}; its colour's outlines are drawn with {outlines:?}"
            );
            checked += 1;
        }
        for d in drawn.iter().filter(|d| d.width >= 2.0) {
            assert!(
                line_swatches.iter().any(|(c, want)| *c == d.stroke && same_dash(d.dash, *want)),
                "{spec}: a line {} with dashes {:?} in view {} has no swatch of its pattern in the legend {line_swatches:?}",
                d.stroke,
                d.dash,
                d.view
            );
        }
    }
    assert!(checked > 100, "{checked} swatches checked");
}

/// The figures docs/results.md, docs/results-tune.md and the README show, and the runs that draw
/// them.
const DOCS_FIGURES: [(&str, &str, &str, &[&str]); 3] = [
    ("simulate", "specs/paper/double_integrator.stl", "double_integrator", &["trajectory.svg", "dsm.svg", "conjuncts.svg"]),
    ("simulate", "specs/paper/quadrotor.stl", "quadrotor", &["trajectory.svg", "dsm.svg", "conjuncts.svg", "vehicle.svg"]),
    ("tune", "specs/examples/tune_open_windows.stl", "tune_open_windows", &["loss.svg", "dsm_mean.svg", "completion.svg"]),
];

#[test]
fn the_figures_in_docs_are_drawn_by_the_current_code() {
    // Regenerate with `ERGC_UPDATE_DOCS=1 cargo test --release -p ergc-cli --test plots docs`.
    let update = std::env::var_os("ERGC_UPDATE_DOCS").is_some();
    for (command, spec, name, files) in DOCS_FIGURES {
        let dir = ergc(&format!("docs-{name}"), &[command, spec]);
        for file in files {
            let drawn = read(&dir, file);
            let committed = root().join("docs/img").join(format!("{name}-{file}"));
            if update {
                std::fs::write(&committed, &drawn).unwrap();
            } else {
                let have = std::fs::read_to_string(&committed).unwrap_or_default();
                assert!(
                    have == drawn,
                    "{} is not what `ergc {command} {spec}` draws now; regenerate it (see this test)",
                    committed.display()
                );
            }
        }
    }
}

/// A region only the choice's other branch names (`dock_a` in either_dock.stl: the compiler
/// takes `dock_b`) is drawn as not chosen, named, and not as an unused region; on report.html's
/// data it has the role `unchosen`.
#[test]
fn the_unchosen_dock_is_drawn_as_not_chosen() {
    let dir = ergc("unchosen", &["simulate", "specs/examples/either_dock.stl"]);
    let e = check_layout(&read(&dir, "trajectory.svg"), "either_dock");
    let legend = legend_words(&e);
    assert!(legend.contains(&"branch not chosen"), "{legend:?}");
    assert!(!legend.contains(&"unused region"), "{legend:?}");
    assert!(e.iter().any(|t| t.name == "text" && t.view.is_some() && t.text == "dock_a"), "dock_a is named");
    let html = read(&dir, "report.html");
    assert!(html.contains(r#""name":"dock_a""#) && html.contains(r#""role":"unchosen""#), "the page's data names dock_a's role");
}
