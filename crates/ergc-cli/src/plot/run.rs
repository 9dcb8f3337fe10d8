//! The plots of a run: the trajectory in views that fit the plant (`trajectory.svg`), Δ over
//! time (`dsm.svg`) and each conjunct over time (`conjuncts.svg`, in [`super::conjuncts`]).
//!
//! Views: a plant with two outputs gets the x–y plane; three outputs get three orthogonal
//! projections (top x–y, side x–z, front y–z), so a path that flies over a ball is seen to do
//! so; one output, or more than three, gets one time plot per output with the spec's
//! thresholds drawn as bands over their windows.

use plotters::prelude::*;

use ergc::check::Mission;
use ergc::compile::program::{Atom, TaskKind};
use ergc::compile::Program;
use ergc::geometry::Shape;
use ergc::sim::trace::Trace;

use super::figure::{self, err, Entry, Panel, Swatch};
use super::palette::{self, Role};

/// A region of the scene and what it is.
pub struct SceneRegion {
    /// The region's name.
    pub name: String,
    /// Its shape (2-D or 3-D, the plant's output dimension).
    pub shape: Shape,
    /// Its role in the spec.
    pub role: Role,
    /// How much the governor's barrier inflates it (the quadrotor's arm), 0 otherwise.
    pub inflation: f64,
}

/// One path to draw.
pub struct Path<'a> {
    /// Legend label.
    pub label: String,
    /// Colour.
    pub color: RGBColor,
    /// One column per output component.
    pub cols: &'a [Vec<f64>],
    /// The dash pattern (dash, gap) in pixels (the governor's [`palette::GOVERNOR_DASH`]);
    /// `None`: solid.
    pub dash: Option<(u32, u32)>,
    /// Line width in pixels.
    pub width: u32,
    /// Whether to mark its start and the time along it.
    pub marks: bool,
}

/// What a trajectory plot shows: the regions, the spec's tasks (for the bands of time plots)
/// and the paths, at sample times `t`.
pub struct Scene<'a> {
    /// Regions and obstacles.
    pub regions: Vec<SceneRegion>,
    /// The compiled program (its tasks' affine atoms become thresholds in time plots).
    pub program: &'a Program,
    /// The paths, drawn in order.
    pub paths: Vec<Path<'a>>,
    /// Sample times of the paths.
    pub t: &'a [f64],
    /// The plan the governor was guided by (an ERG run), drawn over the traces.
    pub plan: Option<ScenePlan>,
    /// For the screen or for print at a width ([`figure::Size`]).
    pub size: figure::Size,
}

/// The plan as the plots draw it ([`ergc::compile::Plan`] in columns): g_nom(t) and the reach
/// stages' waypoints.
pub struct ScenePlan {
    /// g_nom's sample times (empty without a guide).
    pub t: Vec<f64>,
    /// g_nom, one column per output component (empty without a guide).
    pub cols: Vec<Vec<f64>>,
    /// The waypoints' coordinates, one column per output component.
    pub points: Vec<Vec<f64>>,
    /// Each waypoint's t*.
    pub times: Vec<f64>,
}

impl ScenePlan {
    /// `program`'s plan in columns; `None` when it plans nothing (no guide and no reach stage).
    pub fn of(program: &Program) -> Option<ScenePlan> {
        let plan = program.plan();
        let p = program.plant.p;
        if plan.t.is_empty() && plan.waypoints.is_empty() {
            return None;
        }
        let at = |v: &[f64], k: usize| v.get(k).copied().unwrap_or(f64::NAN);
        let cols = if plan.t.is_empty() { Vec::new() } else { (0..p).map(|k| plan.g.iter().map(|g| at(g, k)).collect()).collect() };
        let points = (0..p).map(|k| plan.waypoints.iter().map(|w| at(&w.point, k)).collect()).collect();
        let times = plan.waypoints.iter().map(|w| w.t).collect();
        Some(ScenePlan { t: plan.t, cols, points, times })
    }

    /// The column sets a view must show (g_nom and the waypoints).
    fn extent(&self) -> [&[Vec<f64>]; 2] {
        [&self.cols, &self.points]
    }
}

/// The mission's regions with their roles and inflations.
pub fn scene_regions(mission: &Mission, program: &Program) -> Vec<SceneRegion> {
    let mut regions: Vec<SceneRegion> = mission
        .regions
        .iter()
        .map(|r| SceneRegion {
            name: r.name.clone(),
            shape: r.shape.clone(),
            role: palette::role(program, &r.name, &r.shape, r.obstacle),
            inflation: program.obstacles.iter().find(|o| o.name == r.name).map_or(0.0, |o| o.inflation),
        })
        .collect();
    // Backdrops first, solid things last.
    regions.sort_by_key(|r| match r.role {
        Role::KeepIn | Role::Unused => 0,
        Role::Goal | Role::Dwell | Role::Unchosen => 1,
        Role::Avoid => 2,
        Role::Obstacle => 3,
    });
    regions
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

/// The projection of a shape onto axes (i, j), as a planar shape (a 3-D ball's shadow is a
/// disc of the same radius, a box's a rectangle); a planar shape on (0, 1) is itself.
pub fn project(shape: &Shape, i: usize, j: usize) -> Option<Shape> {
    match shape {
        Shape::Ball { center, radius } if center.len() > i.max(j) => {
            Some(Shape::Ball { center: vec![center[i], center[j]], radius: *radius })
        }
        Shape::Box { lo, hi } if lo.len() > i.max(j) => Some(Shape::Box { lo: vec![lo[i], lo[j]], hi: vec![hi[i], hi[j]] }),
        Shape::Polygon { .. } if (i, j) == (0, 1) => Some(shape.clone()),
        _ => None,
    }
}

/// A planar shape grown by `r` for drawing (a ball's radius, a box's sides; corners stay square).
pub(crate) fn grown(shape: &Shape, r: f64) -> Shape {
    match shape {
        Shape::Ball { center, radius } => Shape::Ball { center: center.clone(), radius: radius + r },
        Shape::Box { lo, hi } => Shape::Box { lo: lo.iter().map(|v| v - r).collect(), hi: hi.iter().map(|v| v + r).collect() },
        other => other.clone(),
    }
}

/// The name of output axis `i`, as the language spells it.
pub fn axis_name(i: usize) -> String {
    match i {
        0 => "x".into(),
        1 => "y".into(),
        2 => "z".into(),
        k => format!("y{k}"),
    }
}

/// The time between marks along a path: 1, 2 or 5 times a power of ten, about six per run.
pub fn mark_step(horizon: f64) -> f64 {
    figure::nice_step(horizon, 6.0)
}

/// Samples nearest to every multiple of `step` after 0 (one per multiple, in order).
pub fn mark_samples(t: &[f64], step: f64) -> Vec<usize> {
    let Some(&t1) = t.last() else { return Vec::new() };
    let mut out = Vec::new();
    let mut k = 1;
    while step > 0.0 && k as f64 * step <= t1 + 1e-9 {
        let target = k as f64 * step;
        let i = t.partition_point(|x| *x < target);
        let i = if i > 0 && (i == t.len() || (t[i] - target).abs() > (target - t[i - 1]).abs()) { i - 1 } else { i };
        if out.last() != Some(&i) {
            out.push(i);
        }
        k += 1;
    }
    out
}

/// Time marks `(t, x, y)` joined where the path stands still: a mark closer than `near` to the
/// previous kept one is dropped and the kept one's label becomes the time range (`30–80 s`).
pub fn mark_clusters(marks: &[(f64, f64, f64)], near: f64) -> Vec<(f64, f64, String)> {
    let mut out: Vec<(f64, f64, f64, f64)> = Vec::new();
    for &(t, x, y) in marks {
        match out.last_mut() {
            Some(last) if ((x - last.1).powi(2) + (y - last.2).powi(2)).sqrt() < near => last.3 = t,
            _ => out.push((t, x, y, t)),
        }
    }
    out.into_iter()
        .map(|(t0, x, y, t1)| {
            let label = if t1 > t0 { format!("{}–{}", ergc::number::round(t0, 3), time_label(t1)) } else { time_label(t0) };
            (x, y, label)
        })
        .collect()
}

/// The label of the waypoints at one place: `t* 5 s`, `t* 5, 10 s`, or for more than three
/// `t* 20.4 … 200 s (10)`.
fn waypoint_label(times: &[f64]) -> String {
    let r = |t: f64| ergc::number::round(t, 3).to_string();
    match times {
        [t] => format!("t* {}", time_label(*t)),
        [_, _] | [_, _, _] => format!("t* {} s", times.iter().map(|t| r(*t)).collect::<Vec<_>>().join(", ")),
        [first, .., last] => format!("t* {} … {} s ({})", r(*first), r(*last), times.len()),
        [] => String::new(),
    }
}

/// A time as the marks label it: `5 s`, `2.5 s`.
fn time_label(t: f64) -> String {
    format!("{} s", ergc::number::round(t, 3))
}

/// The plan's line width in pixels (2: the layout checks keep it inside the data area).
const PLAN_WIDTH: u32 = 2;

/// The pixel size of the SVG font plotters writes for a [`figure::NOTE`] label: 0.81 of the
/// size asked for.
pub const NOTE_PX: f64 = figure::NOTE as f64 * 0.81;
/// The width of a character of a label, in em: 0.6, a little over a sans-serif face's average
/// (digits are 0.556 em), so that boxes estimated with it contain the glyphs.
pub const CHAR_EM: f64 = 0.6;

/// A label's box (width, height) in pixels: [`CHAR_EM`] per character, one [`NOTE_PX`] high.
pub fn text_size(text: &str) -> (i32, i32) {
    ((text.chars().count() as f64 * CHAR_EM * NOTE_PX).ceil() as i32, NOTE_PX.ceil() as i32)
}

/// An axis-aligned pixel box, `[x0, x1) × [y0, y1)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Box2 {
    /// Left.
    pub x0: i32,
    /// Top.
    pub y0: i32,
    /// Right.
    pub x1: i32,
    /// Bottom.
    pub y1: i32,
}

impl Box2 {
    /// The square of half-side `r` around `c`.
    fn around(c: (i32, i32), r: i32) -> Box2 {
        Box2 { x0: c.0 - r, y0: c.1 - r, x1: c.0 + r, y1: c.1 + r }
    }
    /// The box of a label whose top-left corner is `at`.
    fn of(at: (i32, i32), size: (i32, i32)) -> Box2 {
        Box2 { x0: at.0, y0: at.1, x1: at.0 + size.0, y1: at.1 + size.1 }
    }
    /// Whether the two boxes share an interior point.
    pub fn overlaps(&self, o: &Box2) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }
    fn inside(&self, o: &Box2) -> bool {
        self.x0 >= o.x0 && self.x1 <= o.x1 && self.y0 >= o.y0 && self.y1 <= o.y1
    }
    fn hits(&self, p: (i32, i32)) -> bool {
        p.0 >= self.x0 && p.0 < self.x1 && p.1 >= self.y0 && p.1 < self.y1
    }
}

/// A label to place: its text, colour, priority (0 first: names, then waypoints, then time
/// marks) and the top-left corners it may take, best first.
pub struct Label {
    /// The words.
    pub text: String,
    /// Their colour.
    pub color: RGBColor,
    /// Placed in increasing order of this.
    pub priority: u8,
    /// Candidate top-left corners, best first (pixels).
    pub candidates: Vec<(i32, i32)>,
}

/// A region's name: centred above its top, below its bottom, right of its right side, left of
/// its left side, then inside at its top (a region as large as the view).
fn name_candidates(top: (i32, i32), bottom: (i32, i32), left: (i32, i32), right: (i32, i32), size: (i32, i32)) -> Vec<(i32, i32)> {
    let (w, h) = size;
    let mid = (left.1 + right.1) / 2;
    vec![
        (top.0 - w / 2, top.1 - h - 2),
        (bottom.0 - w / 2, bottom.1 + 2),
        (right.0 + 3, mid - h / 2),
        (left.0 - w - 3, mid - h / 2),
        (top.0 - w / 2, top.1 + 3),
        (bottom.0 - w / 2, bottom.1 - h - 3),
        (top.0 - w / 2, mid - h / 2),
    ]
}

/// A mark's label: beside the mark at each of eight compass points, then twice as far.
fn mark_candidates(c: (i32, i32), size: (i32, i32)) -> Vec<(i32, i32)> {
    let (w, h) = size;
    let mut out = Vec::new();
    for d in [6, 14] {
        out.extend([
            (c.0 + d, c.1 - h - d / 2),
            (c.0 + d, c.1 + d / 2),
            (c.0 - w - d, c.1 - h - d / 2),
            (c.0 - w - d, c.1 + d / 2),
            (c.0 - w / 2, c.1 - h - d),
            (c.0 - w / 2, c.1 + d),
            (c.0 + d, c.1 - h / 2),
            (c.0 - w - d, c.1 - h / 2),
        ]);
    }
    out
}

/// Places `labels` without collisions: in order of priority, each takes its first candidate
/// whose box lies inside `area`, overlaps no label placed before it nor any `keep_out` box
/// (marks, the start ring), and crosses none of `lines` (the drawn paths, in pixels); failing
/// that, the first that only crosses a line. Each candidate is also tried moved just inside the
/// area. A region's name (priority 0) that fits nowhere takes the first candidate inside the
/// area that overlaps no placed label, else its first moved inside the area; a
/// mark's label that fits nowhere is left out (its mark stays). Returns the labels placed and
/// their top-left corners. No two returned boxes overlap unless a name had no free place.
pub fn place<'l>(labels: &'l [Label], area: Box2, keep_out: &[Box2], lines: &[Vec<(i32, i32)>]) -> Vec<(&'l Label, (i32, i32))> {
    let mut order: Vec<&Label> = labels.iter().collect();
    order.sort_by_key(|l| l.priority);
    let mut placed: Vec<(&Label, (i32, i32), Box2)> = Vec::new();
    for label in order {
        let size = text_size(&label.text);
        let free = |b: &Box2, placed: &[(&Label, (i32, i32), Box2)]| b.inside(&area) && !placed.iter().any(|p| p.2.overlaps(b));
        let clear = |b: &Box2| !keep_out.iter().any(|k| k.overlaps(b));
        let crosses = |b: &Box2| lines.iter().any(|l| l.iter().any(|p| b.hits(*p)) || l.windows(2).any(|w| segment_hits(b, w[0], w[1])));
        // Each candidate, then each moved just inside the area (a region at the view's edge).
        let clamp =
            |c: (i32, i32)| (c.0.clamp(area.x0, (area.x1 - size.0).max(area.x0)), c.1.clamp(area.y0, (area.y1 - size.1).max(area.y0)));
        let corners = label.candidates.iter().copied().chain(label.candidates.iter().map(|&c| clamp(c)));
        let boxes: Vec<((i32, i32), Box2)> = corners.map(|c| (c, Box2::of(c, size))).collect();
        let pick = boxes
            .iter()
            .find(|(_, b)| free(b, &placed) && clear(b) && !crosses(b))
            .or_else(|| boxes.iter().find(|(_, b)| free(b, &placed) && clear(b)))
            .or_else(|| (label.priority == 0).then(|| boxes.iter().find(|(_, b)| free(b, &placed))).flatten())
            .or_else(|| (label.priority == 0).then(|| boxes.get(label.candidates.len())).flatten());
        if let Some(&(c, b)) = pick {
            placed.push((label, c, b));
        }
    }
    placed.into_iter().map(|(l, c, _)| (l, c)).collect()
}

/// Whether the segment [a, b] passes through box `b` (sampled every pixel along it).
fn segment_hits(bx: &Box2, a: (i32, i32), b: (i32, i32)) -> bool {
    let n = (a.0 - b.0).abs().max((a.1 - b.1).abs()).max(1);
    if n > 4096 {
        return false;
    }
    (0..=n).any(|k| {
        let t = f64::from(k) / f64::from(n);
        bx.hits(((f64::from(a.0) + t * f64::from(b.0 - a.0)).round() as i32, (f64::from(a.1) + t * f64::from(b.1 - a.1)).round() as i32))
    })
}

const MARGIN: u32 = 10;
const X_LABELS: u32 = 44;
const Y_LABELS: u32 = 56;
const VIEW_CAPTION: u32 = 24;

/// The data extent of a view on output axes (i, j): the projected regions grown by their
/// inflation and every path's points, as (lower-left, upper-right); (−1, −1)–(1, 1) when there
/// is nothing finite to show. `trajectory.svg` and `report.html` frame their views with it.
pub(crate) fn view_extent<'a>(
    regions: &[(&SceneRegion, Shape)],
    paths: impl Iterator<Item = &'a [Vec<f64>]>,
    i: usize,
    j: usize,
) -> ((f64, f64), (f64, f64)) {
    let mut lo = (f64::INFINITY, f64::INFINITY);
    let mut hi = (f64::NEG_INFINITY, f64::NEG_INFINITY);
    let mut grow = |a: f64, b: f64| {
        if a.is_finite() && b.is_finite() {
            lo = (lo.0.min(a), lo.1.min(b));
            hi = (hi.0.max(a), hi.1.max(b));
        }
    };
    for (r, s) in regions {
        let (l, h) = grown(s, r.inflation).bounds();
        grow(l[0], l[1]);
        grow(h[0], h[1]);
    }
    for cols in paths {
        if cols.len() > i.max(j) {
            for (a, b) in cols[i].iter().zip(&cols[j]) {
                grow(*a, *b);
            }
        }
    }
    if !lo.0.is_finite() {
        return ((-1.0, -1.0), (1.0, 1.0));
    }
    // Clamped to what a plot can draw (figure::AXIS_LIMIT): a scene at ±1e308 is drawn clipped.
    let (x, y) = (figure::axis(lo.0, hi.0), figure::axis(lo.1, hi.1));
    ((x.start, y.start), (x.end, y.end))
}

/// One spatial view of the scene on output axes (i, j), `size` pixels, with equal scales on
/// both axes; `caption` names the view.
fn view(scene: &Scene, i: usize, j: usize, size: (u32, u32), caption: Option<&str>) -> Result<Panel, String> {
    let regions: Vec<(&SceneRegion, Shape)> = scene.regions.iter().filter_map(|r| Some((r, project(&r.shape, i, j)?))).collect();
    let plan_cols = scene.plan.iter().flat_map(ScenePlan::extent);
    let (lo, hi) = view_extent(&regions, scene.paths.iter().map(|p| p.cols).chain(plan_cols), i, j);
    // Equal scales: the data extents, padded, stretched to the plotting area's aspect.
    let cap = if caption.is_some() { VIEW_CAPTION } else { 0 };
    let pw = f64::from(size.0 - MARGIN - figure::RIGHT - Y_LABELS);
    let ph = f64::from(size.1 - 2 * MARGIN - X_LABELS - cap);
    let (dx, dy) = ((hi.0 - lo.0).max(1e-9) * 1.08, (hi.1 - lo.1).max(1e-9) * 1.08);
    let scale = (dx / pw).max(dy / ph);
    let (cx, cy) = (0.5 * (lo.0 + hi.0), 0.5 * (lo.1 + hi.1));
    let (hx, hy) = (0.5 * scale * pw, 0.5 * scale * ph);
    let (xn, yn) = (axis_name(i), axis_name(j));
    let axes = format!("{xn}-{yn}");
    let marks = mark_step(scene.t.last().copied().unwrap_or(1.0));
    figure::panel(&axes, size, |root| {
        let mut b = ChartBuilder::on(root);
        b.margin(MARGIN).margin_right(figure::RIGHT).x_label_area_size(X_LABELS).y_label_area_size(Y_LABELS);
        let x_ticks = scene.size.x_ticks(pw as u32);
        if let Some(c) = caption {
            b.caption(c, ("sans-serif", figure::AXIS));
        }
        let mut chart = b.build_cartesian_2d(figure::axis(cx - hx, cx + hx), figure::axis(cy - hy, cy + hy)).map_err(err)?;
        let mut mesh = chart.configure_mesh();
        figure::style_mesh(&mut mesh);
        if let Some(n) = x_ticks {
            mesh.x_labels(n);
        }
        let (xd, yd) = (format!("{xn} [m]"), format!("{yn} [m]"));
        mesh.x_desc(xd.as_str()).y_desc(yd.as_str()).draw().map_err(err)?;
        for (r, shape) in &regions {
            let pts = outline(shape);
            let color = r.role.color();
            if r.role.fill() > 0.0 {
                chart.draw_series(std::iter::once(Polygon::new(pts.clone(), color.mix(r.role.fill())))).map_err(err)?;
            }
            if let Some((a, b)) = r.role.dash() {
                chart.draw_series(DashedLineSeries::new(pts, a, b, color.stroke_width(1))).map_err(err)?;
            } else {
                chart.draw_series(std::iter::once(PathElement::new(pts, color.stroke_width(1)))).map_err(err)?;
            }
            if r.inflation > 0.0 {
                chart
                    .draw_series(DashedLineSeries::new(
                        outline(&grown(shape, r.inflation)),
                        palette::ARM_DASH.0,
                        palette::ARM_DASH.1,
                        color.stroke_width(1),
                    ))
                    .map_err(err)?;
            }
        }
        // Affine atoms on these two axes only (`z >= 0` seen from the side): the side where
        // they hold, shaded like a region of the same role.
        for (kind, c, d) in half_planes(scene.program, i, j) {
            let role = if kind == TaskKind::Eventually { Role::Goal } else { Role::KeepIn };
            let rect = [(cx - hx, cy - hy), (cx + hx, cy - hy), (cx + hx, cy + hy), (cx - hx, cy + hy)];
            let side = clip_half_plane(&rect, c, d);
            if side.len() >= 3 {
                chart.draw_series(std::iter::once(Polygon::new(side, role.color().mix(role.fill())))).map_err(err)?;
            }
            // Only the constraint's own line is stroked, never the view's edges, as the outline
            // of a region of the same role.
            if let Some((a, b)) = chord(&rect, c, d) {
                match role.dash() {
                    Some((on, off)) => chart.draw_series(DashedLineSeries::new([a, b], on, off, role.color().stroke_width(1))),
                    None => chart.draw_series(std::iter::once(PathElement::new(vec![a, b], role.color().stroke_width(1)))),
                }
                .map_err(err)?;
            }
        }
        // The labels of this view, placed last so that none covers another (see [`place`]):
        // every region's name, the waypoints' t*, the time marks along the marked path.
        let mut labels: Vec<Label> = Vec::new();
        for (r, shape) in &regions {
            let (l, h) = shape.bounds();
            let (top, bottom) = (chart.backend_coord(&(0.5 * (l[0] + h[0]), h[1])), chart.backend_coord(&(0.5 * (l[0] + h[0]), l[1])));
            let (left, right) = (chart.backend_coord(&(l[0], 0.5 * (l[1] + h[1]))), chart.backend_coord(&(h[0], 0.5 * (l[1] + h[1]))));
            labels.push(Label {
                text: r.name.clone(),
                color: r.role.color(),
                priority: 0,
                candidates: name_candidates(top, bottom, left, right, text_size(&r.name)),
            });
        }
        let mut keep_out: Vec<Box2> = Vec::new();
        let mut lines: Vec<Vec<(i32, i32)>> = Vec::new();
        for p in &scene.paths {
            if p.cols.len() <= i.max(j) {
                continue;
            }
            let pts: Vec<(f64, f64)> =
                p.cols[i].iter().zip(&p.cols[j]).filter(|(a, b)| a.is_finite() && b.is_finite()).map(|(a, b)| (*a, *b)).collect();
            draw_path(&mut chart, p, &pts)?;
            lines.push(figure::thin(&chart, pts.clone()).iter().map(|q| chart.backend_coord(q)).collect());
            if p.marks {
                let color = p.color;
                let ticks = mark_samples(scene.t, marks);
                let at: Vec<(f64, f64, f64)> = ticks
                    .iter()
                    .filter(|&&k| k < p.cols[i].len() && p.cols[i][k].is_finite() && p.cols[j][k].is_finite())
                    .map(|&k| (scene.t[k], p.cols[i][k], p.cols[j][k]))
                    .collect();
                let clusters = mark_clusters(&at, 0.06 * hx.max(hy));
                for (x, y, label) in &clusters {
                    let c = chart.backend_coord(&(*x, *y));
                    keep_out.push(Box2::around(c, 4));
                    labels.push(Label { text: label.clone(), color, priority: 2, candidates: mark_candidates(c, text_size(label)) });
                }
                chart
                    .draw_series(clusters.iter().map(|(x, y, _)| EmptyElement::at((*x, *y)) + Circle::new((0, 0), 3, color.filled())))
                    .map_err(err)?;
                if let Some(&s) = pts.first() {
                    draw_start(&mut chart, s)?;
                    keep_out.push(Box2::around(chart.backend_coord(&s), 7));
                }
            }
        }
        // The plan on top of the traces: g_nom dotted, each waypoint a diamond labelled with t*.
        if let Some(plan) = &scene.plan {
            if plan.cols.len() > i.max(j) {
                let pts: Vec<(f64, f64)> =
                    plan.cols[i].iter().zip(&plan.cols[j]).filter(|(a, b)| a.is_finite() && b.is_finite()).map(|(a, b)| (*a, *b)).collect();
                let thinned = figure::thin(&chart, pts);
                lines.push(thinned.iter().map(|q| chart.backend_coord(q)).collect());
                chart
                    .draw_series(DashedLineSeries::new(
                        thinned,
                        palette::PLAN_DASH.0,
                        palette::PLAN_DASH.1,
                        palette::PLAN.stroke_width(PLAN_WIDTH),
                    ))
                    .map_err(err)?;
            }
            if plan.points.len() > i.max(j) {
                // Waypoints at one place (a patrol's windows) share a diamond and a label.
                let mut at: Vec<((f64, f64), Vec<f64>)> = Vec::new();
                for (k, t) in plan.times.iter().enumerate() {
                    let (u, v) = (plan.points[i][k], plan.points[j][k]);
                    if !(u.is_finite() && v.is_finite()) {
                        continue;
                    }
                    let c = chart.backend_coord(&(u, v));
                    match at.iter_mut().find(|(q, _)| {
                        let d = chart.backend_coord(q);
                        (d.0 - c.0).abs() <= 4 && (d.1 - c.1).abs() <= 4
                    }) {
                        Some((_, times)) => times.push(*t),
                        None => at.push(((u, v), vec![*t])),
                    }
                }
                for ((u, v), times) in at {
                    chart
                        .draw_series(std::iter::once(
                            EmptyElement::at((u, v))
                                + Polygon::new(vec![(-6, 0), (0, -6), (6, 0), (0, 6)], WHITE.filled())
                                + PathElement::new(vec![(-6, 0), (0, -6), (6, 0), (0, 6), (-6, 0)], palette::PLAN.stroke_width(2)),
                        ))
                        .map_err(err)?;
                    let c = chart.backend_coord(&(u, v));
                    keep_out.push(Box2::around(c, 7));
                    let text = waypoint_label(&times);
                    labels.push(Label {
                        text: text.clone(),
                        color: palette::PLAN_TEXT,
                        priority: 1,
                        candidates: mark_candidates(c, text_size(&text)),
                    });
                }
            }
        }
        let (xr, yr) = chart.plotting_area().get_pixel_range();
        let area = Box2 { x0: xr.start, y0: yr.start, x1: xr.end, y1: yr.end };
        for (label, at) in place(&labels, area, &keep_out, &lines) {
            // On a white backing, so that a label over a fill or a path stays readable.
            let (w, h) = text_size(&label.text);
            root.draw(&Rectangle::new([(at.0 - 1, at.1), (at.0 + w + 1, at.1 + h)], WHITE.mix(0.75).filled())).map_err(err)?;
            let font = ("sans-serif", figure::NOTE).into_font().color(&label.color);
            root.draw(&Text::new(label.text.clone(), at, font)).map_err(err)?;
        }
        Ok(chart.plotting_area().get_pixel_range())
    })
}

/// The affine atoms of `program`'s tasks that depend on output axes `i` and `j` only, as
/// (task kind, (c_i, c_j), d) with the atom holding where `c_i·u + c_j·v + d ≥ 0`.
pub(crate) fn half_planes(program: &Program, i: usize, j: usize) -> Vec<(TaskKind, (f64, f64), f64)> {
    let mut out = Vec::new();
    for task in &program.tasks {
        for a in &task.h.atoms {
            if let Atom::Affine { coefficients, constant, .. } = a {
                let only = coefficients.iter().enumerate().all(|(k, c)| k == i || k == j || *c == 0.0);
                let (ci, cj) = (coefficients.get(i).copied().unwrap_or(0.0), coefficients.get(j).copied().unwrap_or(0.0));
                if only && (ci != 0.0 || cj != 0.0) {
                    out.push((task.kind, (ci, cj), *constant));
                }
            }
        }
    }
    out
}

/// The part of convex polygon `poly` where `c.0·u + c.1·v + d ≥ 0` (Sutherland–Hodgman against
/// one edge).
pub fn clip_half_plane(poly: &[(f64, f64)], c: (f64, f64), d: f64) -> Vec<(f64, f64)> {
    let f = |p: (f64, f64)| c.0 * p.0 + c.1 * p.1 + d;
    let mut out = Vec::new();
    for k in 0..poly.len() {
        let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
        let (fa, fb) = (f(a), f(b));
        if fa >= 0.0 {
            out.push(a);
        }
        if (fa >= 0.0) != (fb >= 0.0) {
            let s = fa / (fa - fb);
            out.push((a.0 + s * (b.0 - a.0), a.1 + s * (b.1 - a.1)));
        }
    }
    out
}

/// The segment of the line `c.0·u + c.1·v + d = 0` inside convex polygon `poly` (`None` when the
/// line misses it or only touches a corner): the boundary of the half-plane as drawn.
pub fn chord(poly: &[(f64, f64)], c: (f64, f64), d: f64) -> Option<((f64, f64), (f64, f64))> {
    let f = |p: (f64, f64)| c.0 * p.0 + c.1 * p.1 + d;
    let mut pts: Vec<(f64, f64)> = Vec::new();
    for k in 0..poly.len() {
        let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
        let (fa, fb) = (f(a), f(b));
        if fa == 0.0 {
            pts.push(a);
        }
        if (fa < 0.0 && fb > 0.0) || (fa > 0.0 && fb < 0.0) {
            let s = fa / (fa - fb);
            pts.push((a.0 + s * (b.0 - a.0), a.1 + s * (b.1 - a.1)));
        }
    }
    let first = *pts.first()?;
    let far = pts.iter().copied().max_by(|p, q| (p.0 - first.0).hypot(p.1 - first.1).total_cmp(&(q.0 - first.0).hypot(q.1 - first.1)))?;
    ((far.0 - first.0).hypot(far.1 - first.1) > 0.0).then_some((first, far))
}

/// The interval of output `axis` where every affine atom of `task` that depends on `axis` alone
/// holds (`None` if it has no such atom), as (lower, upper) bounds, ±∞ where open.
pub(crate) fn axis_band(atoms: &[Atom], axis: usize) -> Option<(f64, f64)> {
    let mut band = (f64::NEG_INFINITY, f64::INFINITY);
    let mut any = false;
    for a in atoms {
        if let Atom::Affine { coefficients, constant, .. } = a {
            let only = coefficients.iter().enumerate().all(|(k, c)| k == axis || *c == 0.0);
            let c = coefficients.get(axis).copied().unwrap_or(0.0);
            if only && c != 0.0 {
                // c·y + d ≥ 0.
                let threshold = -constant / c;
                if c > 0.0 {
                    band.0 = band.0.max(threshold);
                } else {
                    band.1 = band.1.min(threshold);
                }
                any = true;
            }
        }
    }
    any.then_some(band)
}

/// Output `axis` over time, with the paths and, for every task with a threshold on this output,
/// a band over its window (goal colour for `F`, stay-in grey for `G`).
fn time_view(scene: &Scene, axis: usize, size: (u32, u32)) -> Result<Panel, String> {
    let x_ticks = scene.size.x_ticks(size.0 - MARGIN - figure::RIGHT - Y_LABELS);
    let t1 = scene.t.last().copied().unwrap_or(1.0).max(1e-9);
    // (kind, window, band of the output).
    type Band = (TaskKind, (f64, f64), (f64, f64));
    let bands: Vec<Band> =
        scene.program.tasks.iter().filter_map(|task| Some((task.kind, task.window, axis_band(&task.h.atoms, axis)?))).collect();
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for p in &scene.paths {
        for v in p.cols.get(axis).into_iter().flatten().filter(|v| v.is_finite()) {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
    }
    for v in scene.plan.iter().flat_map(|p| p.cols.get(axis).into_iter().chain(p.points.get(axis))).flatten().filter(|v| v.is_finite()) {
        lo = lo.min(*v);
        hi = hi.max(*v);
    }
    for (_, _, (a, b)) in &bands {
        for v in [a, b].into_iter().filter(|v| v.is_finite()) {
            lo = lo.min(*v);
            hi = hi.max(*v);
        }
    }
    if !lo.is_finite() {
        (lo, hi) = (-1.0, 1.0);
    }
    let (lo, hi) = (lo.clamp(-figure::AXIS_LIMIT, figure::AXIS_LIMIT), hi.clamp(-figure::AXIS_LIMIT, figure::AXIS_LIMIT));
    let pad = 0.08 * (hi - lo).max(1e-6);
    let (y0, y1) = (lo - pad, hi + pad);
    let name = axis_name(axis);
    figure::panel(&format!("t-{name}"), size, |root| {
        let mut chart = ChartBuilder::on(root)
            .margin(MARGIN)
            .margin_right(figure::RIGHT)
            .x_label_area_size(X_LABELS)
            .y_label_area_size(Y_LABELS)
            .build_cartesian_2d(figure::axis(0.0, t1), figure::axis(y0, y1))
            .map_err(err)?;
        let mut mesh = chart.configure_mesh();
        figure::style_mesh(&mut mesh);
        if let Some(n) = x_ticks {
            mesh.x_labels(n);
        }
        let yd = format!("{name} [m]");
        mesh.x_desc("t [s]").y_desc(yd.as_str()).draw().map_err(err)?;
        for (kind, (a, b), (l, h)) in &bands {
            let color = if *kind == TaskKind::Eventually { palette::GOAL } else { palette::KEEP_IN };
            let (l, h) = (l.max(y0), h.min(y1));
            let alpha = if *kind == TaskKind::Eventually { 0.25 } else { 0.12 };
            chart.draw_series(std::iter::once(Rectangle::new([(*a, l), (b.min(t1), h)], color.mix(alpha).filled()))).map_err(err)?;
            chart.draw_series(std::iter::once(Rectangle::new([(*a, l), (b.min(t1), h)], color.stroke_width(1)))).map_err(err)?;
        }
        for p in &scene.paths {
            let Some(col) = p.cols.get(axis) else { continue };
            let pts: Vec<(f64, f64)> = scene.t.iter().zip(col).filter(|(_, v)| v.is_finite()).map(|(t, v)| (*t, *v)).collect();
            draw_path(&mut chart, p, &pts)?;
            if p.marks {
                if let Some(&s) = pts.first() {
                    draw_start(&mut chart, s)?;
                }
            }
        }
        // The plan over time: g_nom dotted, each waypoint a diamond at (t*, its coordinate).
        if let Some(plan) = &scene.plan {
            if let Some(col) = plan.cols.get(axis) {
                let pts: Vec<(f64, f64)> =
                    plan.t.iter().zip(col).filter(|(t, v)| v.is_finite() && **t <= t1).map(|(t, v)| (*t, *v)).collect();
                let thinned = figure::thin(&chart, pts);
                chart
                    .draw_series(DashedLineSeries::new(
                        thinned,
                        palette::PLAN_DASH.0,
                        palette::PLAN_DASH.1,
                        palette::PLAN.stroke_width(PLAN_WIDTH),
                    ))
                    .map_err(err)?;
            }
            if let Some(col) = plan.points.get(axis) {
                let at: Vec<(f64, f64)> =
                    plan.times.iter().zip(col).filter(|(t, v)| v.is_finite() && **t <= t1).map(|(t, v)| (*t, *v)).collect();
                chart
                    .draw_series(at.into_iter().map(|q| {
                        EmptyElement::at(q)
                            + Polygon::new(vec![(-6, 0), (0, -6), (6, 0), (0, 6)], WHITE.filled())
                            + PathElement::new(vec![(-6, 0), (0, -6), (6, 0), (0, 6), (-6, 0)], palette::PLAN.stroke_width(2))
                    }))
                    .map_err(err)?;
            }
        }
        Ok(chart.plotting_area().get_pixel_range())
    })
}

/// `pts` as `path` is drawn in every view: its colour, width and dash pattern.
fn draw_path(
    chart: &mut ChartContext<
        '_,
        SVGBackend<'_>,
        Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
    >,
    path: &Path<'_>,
    pts: &[(f64, f64)],
) -> Result<(), String> {
    let style = path.color.stroke_width(path.width);
    let thinned = figure::thin(chart, pts.to_vec());
    if let Some((a, b)) = path.dash {
        chart.draw_series(DashedLineSeries::new(thinned, a, b, style)).map_err(err)?;
    } else {
        chart.draw_series(LineSeries::new(thinned, style)).map_err(err)?;
    }
    Ok(())
}

/// The start marker, the same ring in every view: a white disc with the start colour's outline.
fn draw_start<DB: DrawingBackend>(
    chart: &mut ChartContext<'_, DB, Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>>,
    at: (f64, f64),
) -> Result<(), String> {
    let ring = EmptyElement::at(at) + Circle::new((0, 0), 6, WHITE.filled()) + Circle::new((0, 0), 6, palette::START.stroke_width(2));
    chart.draw_series(std::iter::once(ring)).map_err(err)?;
    Ok(())
}

/// The legend of a trajectory plot: the roles present, the paths, the start and time marks.
fn scene_legend(scene: &Scene, spatial: bool) -> Vec<Entry> {
    let mut entries = Vec::new();
    if spatial {
        let p = scene.paths.first().map_or(0, |p| p.cols.len());
        let pairs: &[(usize, usize)] = if p == 3 { &[(0, 1), (0, 2), (1, 2)] } else { &[(0, 1)] };
        let planes: Vec<TaskKind> = pairs.iter().flat_map(|&(i, j)| half_planes(scene.program, i, j)).map(|h| h.0).collect();
        for role in [Role::Goal, Role::Dwell, Role::KeepIn, Role::Avoid, Role::Obstacle, Role::Unchosen, Role::Unused] {
            let plane = match role {
                Role::Goal => planes.contains(&TaskKind::Eventually),
                Role::KeepIn => planes.contains(&TaskKind::Always),
                _ => false,
            };
            if plane || scene.regions.iter().any(|r| r.role == role) {
                entries.push(Entry::new(role.label(), Swatch::Patch { color: role.color(), fill: role.fill(), dash: role.dash() }));
            }
        }
        if scene.regions.iter().any(|r| r.inflation > 0.0) {
            entries.push(Entry::new("obstacle + arm", Swatch::Patch { color: palette::AVOID, fill: 0.0, dash: Some(palette::ARM_DASH) }));
        }
    } else {
        let kinds: Vec<TaskKind> = scene
            .program
            .tasks
            .iter()
            .filter(|t| (0..scene.paths.first().map_or(0, |p| p.cols.len())).any(|a| axis_band(&t.h.atoms, a).is_some()))
            .map(|t| t.kind)
            .collect();
        if kinds.contains(&TaskKind::Eventually) {
            entries.push(Entry::new("reach (F) over its window", Swatch::Patch { color: palette::GOAL, fill: 0.25, dash: None }));
        }
        if kinds.contains(&TaskKind::Always) {
            entries.push(Entry::new("stay in (G) over its window", Swatch::Patch { color: palette::KEEP_IN, fill: 0.12, dash: None }));
        }
    }
    for p in &scene.paths {
        entries.push(Entry::new(p.label.clone(), Swatch::Line { color: p.color, dash: p.dash, width: p.width.max(2) }));
    }
    if let Some(plan) = &scene.plan {
        if !plan.cols.is_empty() {
            entries.push(Entry::new(
                "plan g_nom (governor guide)",
                Swatch::Line { color: palette::PLAN, dash: Some(palette::PLAN_DASH), width: PLAN_WIDTH },
            ));
        }
        if !plan.times.is_empty() {
            entries.push(Entry::new("planned waypoint at t*", Swatch::Diamond { color: palette::PLAN }));
        }
    }
    if scene.paths.iter().any(|p| p.marks) {
        entries.push(Entry::new("start", Swatch::Dot { color: palette::START, filled: false, radius: 5 }));
        if spatial {
            let step = mark_step(scene.t.last().copied().unwrap_or(1.0));
            entries.push(Entry::new(
                format!("time, every {}", time_label(step)),
                Swatch::Dot { color: palette::AGENT, filled: true, radius: 3 },
            ));
        }
    }
    entries
}

/// The trajectory plot of a scene whose paths have `p` output components: the x–y plane for
/// p = 2, three orthogonal views for p = 3, one time plot per output otherwise; the legend
/// below the views. Returns the SVG text.
///
/// For print ([`figure::Size::Print`]) the layout is [`figure::Size::width`] pixels wide: the
/// x–y view keeps its 540 × 520 aspect, the three views of a 3-D plant sit side by side while
/// each keeps 250 px or more, else two to a row (each of the 350 × 380 aspect), else one under
/// another (each 3:2),
/// and the time plots keep their 240 px height.
pub fn trajectory_svg(title: &str, p: usize, scene: &Scene) -> Result<String, String> {
    let top = figure::TITLE + 16;
    let (mut panels, width, bottom) = match p {
        2 => {
            let w = scene.size.width(540);
            let h = w * 520 / 540;
            let mut v = view(scene, 0, 1, (w, h), None)?;
            v.at = (0, top as i32);
            (vec![v], w, top + h)
        }
        3 => {
            let width = scene.size.width(1050);
            let per_row = (width / 250).clamp(1, 3);
            let w = width / per_row;
            // Stacked views are flatter (2:3), so that three fit a column's page.
            let h = if per_row == 1 { w * 2 / 3 } else { w * 380 / 350 };
            let views = [(0, 1, "top (x-y)"), (0, 2, "side (x-z)"), (1, 2, "front (y-z)")];
            let mut out = Vec::new();
            for (k, (i, j, c)) in views.into_iter().enumerate() {
                let mut v = view(scene, i, j, (w, h), Some(c))?;
                let (col, row) = (k as u32 % per_row, k as u32 / per_row);
                v.at = ((col * w) as i32, (top + row * h) as i32);
                out.push(v);
            }
            (out, width, top + 3u32.div_ceil(per_row) * h)
        }
        _ => {
            let mut out = Vec::new();
            let (w, h) = (scene.size.width(600), 240u32);
            for axis in 0..p.max(1) {
                let mut v = time_view(scene, axis, (w, h))?;
                v.at = (0, (top + axis as u32 * h) as i32);
                out.push(v);
            }
            (out, w, top + p.max(1) as u32 * h)
        }
    };
    panels.shrink_to_fit();
    let entries = scene_legend(scene, p == 2 || p == 3);
    let lw = width - 2 * MARGIN;
    let lh = figure::legend_height(&entries, lw);
    Ok(figure::compose(
        (width, bottom + lh + 2 * MARGIN),
        scene.size,
        title,
        &panels,
        &entries,
        (MARGIN as i32, (bottom + MARGIN / 2) as i32),
        lw,
    ))
}

/// Δ as the axis shows it: values ≤ 0 (or non-finite) are not on a log axis; they are drawn
/// as marks on its floor instead.
fn log_floor(series: &[(&str, RGBColor, &[f64], &[f64])]) -> (f64, f64) {
    let positive = series.iter().flat_map(|s| s.3.iter().copied()).filter(|v| v.is_finite() && *v > 0.0);
    let (lo, hi) = positive.fold((f64::INFINITY, 0.0f64), |(a, b), v| (a.min(v), b.max(v)));
    if !lo.is_finite() {
        return (1e-3, 1.0);
    }
    // At least one decade shown, at most nine below the largest value.
    let floor = 10f64.powf((lo.log10() - 0.15).floor()).max(hi * 1e-9);
    let ceil = 10f64.powf((hi.log10() + 0.15).ceil());
    figure::log_axis(floor, ceil.max(floor * 10.0))
}

/// A tick value of the log axis: `0.001`, `1`, `100`, `1e-5`.
fn log_tick(v: f64) -> String {
    if (1e-3..1e5).contains(&v.abs()) {
        format!("{}", ergc::number::round(v, 6))
    } else {
        format!("{v:e}")
    }
}

/// Δ over time on a logarithmic axis, like the paper's Figure 2d but readable near zero:
/// samples with Δ ≤ 0 (the margin was lost, E0501) are drawn as marks on the axis floor, the
/// smallest positive Δ of the first series is labelled, and the goal visits (`marks`, on the
/// first series) are diamonds. Returns the SVG text, 600 × 320 px for the screen, as wide as
/// `print` says for print (the same height).
pub fn dsm_svg(
    title: &str,
    series: &[(&str, RGBColor, &[f64], &[f64])],
    marks: &[(f64, f64)],
    print: figure::Size,
) -> Result<String, String> {
    let t1 = series.iter().filter_map(|s| s.2.last().copied()).fold(1e-9f64, f64::max);
    let (floor, ceil) = log_floor(series);
    let size = (print.width(600), 320u32);
    let x_ticks = print.x_ticks(size.0 - MARGIN - figure::RIGHT - Y_LABELS - 8);
    let top = figure::TITLE + 16;
    let lost: Vec<f64> =
        series.iter().flat_map(|s| s.2.iter().zip(s.3).filter(|(_, v)| !v.is_nan() && **v <= 0.0).map(|(t, _)| *t)).collect();
    let mut panel = figure::panel("t-dsm", size, |root| {
        let mut chart = ChartBuilder::on(root)
            .margin(MARGIN)
            .margin_right(figure::RIGHT)
            .x_label_area_size(X_LABELS)
            .y_label_area_size(Y_LABELS + 8)
            .build_cartesian_2d(figure::axis(0.0, t1), (floor..ceil).log_scale())
            .map_err(err)?;
        let mut mesh = chart.configure_mesh();
        figure::style_mesh(&mut mesh);
        if let Some(n) = x_ticks {
            mesh.x_labels(n);
        }
        mesh.x_desc("t [s]").y_desc("Δ (log scale)").y_label_formatter(&|v| log_tick(*v)).draw().map_err(err)?;
        for (_, color, t, v) in series {
            let color = *color;
            // A line broken where Δ leaves the axis (Δ ≤ 0 or not finite).
            let mut run: Vec<(f64, f64)> = Vec::new();
            let mut runs = Vec::new();
            for (t, v) in t.iter().zip(v.iter()) {
                if v.is_finite() && *v > 0.0 {
                    run.push((*t, v.max(floor)));
                } else if !run.is_empty() {
                    runs.push(std::mem::take(&mut run));
                }
            }
            runs.push(run);
            for r in runs.into_iter().filter(|r| !r.is_empty()) {
                chart.draw_series(LineSeries::new(figure::thin(&chart, r), color.stroke_width(2))).map_err(err)?;
            }
        }
        chart
            .draw_series(lost.iter().map(|t| PathElement::new(vec![(*t, floor), (*t, floor * 1.6)], palette::WARNING.stroke_width(2))))
            .map_err(err)?;
        chart
            .draw_series(marks.iter().map(|(t, v)| {
                let y = if v.is_finite() && *v > 0.0 { v.max(floor) } else { floor };
                EmptyElement::at((*t, y)) + Polygon::new(vec![(-6, 0), (0, -6), (6, 0), (0, 6)], palette::GOAL.filled())
            }))
            .map_err(err)?;
        if let Some((_, _, t, v)) = series.first() {
            let min = t.iter().zip(v.iter()).filter(|(_, v)| v.is_finite() && **v > 0.0).min_by(|a, b| a.1.total_cmp(b.1));
            if let Some((tm, vm)) = min {
                // Right of the mark, or left of it where the plotting area ends.
                let text = format!("min {} at {}", ergc::number::human(*vm), time_label(*tm));
                let right = chart.plotting_area().get_pixel_range().0.end;
                let (x, w) = (chart.backend_coord(&(*tm, *vm)).0, text_size(&text).0);
                let dx = if x + 6 + w > right { -6 - w } else { 6 };
                chart
                    .draw_series(std::iter::once(
                        EmptyElement::at((*tm, *vm))
                            + Circle::new((0, 0), 5, palette::WARNING.stroke_width(2))
                            + Text::new(text, (dx, 4), ("sans-serif", figure::NOTE).into_font()),
                    ))
                    .map_err(err)?;
            }
        }
        Ok(chart.plotting_area().get_pixel_range())
    })?;
    panel.at = (0, top as i32);
    let mut entries: Vec<Entry> =
        series.iter().map(|(label, color, _, _)| Entry::new(*label, Swatch::Line { color: *color, dash: None, width: 2 })).collect();
    if !marks.is_empty() {
        entries.push(Entry::new("goal visit", Swatch::Diamond { color: palette::GOAL }));
    }
    entries.push(Entry::new("smallest Δ > 0", Swatch::Dot { color: palette::WARNING, filled: false, radius: 5 }));
    if !lost.is_empty() {
        entries.push(Entry::new(format!("Δ ≤ 0 ({} samples)", lost.len()), Swatch::Line { color: palette::WARNING, dash: None, width: 2 }));
    }
    let lw = size.0 - 2 * MARGIN;
    let lh = figure::legend_height(&entries, lw);
    let bottom = top + size.1;
    Ok(figure::compose(
        (size.0, bottom + lh + 2 * MARGIN),
        print,
        title,
        &[panel],
        &entries,
        (MARGIN as i32, (bottom + MARGIN / 2) as i32),
        lw,
    ))
}

/// The scene of an ERG or HOCBF run: governor (dashed, when there is one) and agent.
pub fn run_scene<'a>(mission: &Mission, program: &'a Program, trace: &'a Trace, reference: Option<&'a [Vec<f64>]>) -> Scene<'a> {
    let mut paths = vec![];
    if !trace.g.is_empty() {
        paths.push(Path {
            label: "governor g".into(),
            color: palette::GOVERNOR,
            cols: &trace.g,
            dash: Some(palette::GOVERNOR_DASH),
            width: 2,
            marks: false,
        });
    }
    if let Some(r) = reference {
        paths.push(Path { label: "reference x_d".into(), color: palette::REFERENCE, cols: r, dash: None, width: 1, marks: false });
    }
    let agent = if reference.is_some() { "vehicle x" } else { "agent y" };
    paths.push(Path { label: agent.into(), color: palette::AGENT, cols: &trace.y, dash: None, width: 2, marks: true });
    // The plan is the ERG governor's guide: drawn for a run with a governor.
    let plan = if trace.g.is_empty() { None } else { ScenePlan::of(program) };
    Scene { regions: scene_regions(mission, program), program, paths, t: &trace.t, plan, size: figure::Size::Screen }
}

/// The two plots of a run: `trajectory.svg` and `dsm.svg` (the quadrotor's `reference` x_d
/// drawn too), for the screen or for print (`size`).
pub fn run_plots(
    mission: &Mission,
    program: &Program,
    trace: &Trace,
    reference: Option<&[Vec<f64>]>,
    visits: &[f64],
    size: figure::Size,
) -> Result<(String, String), String> {
    let mut scene = run_scene(mission, program, trace, reference);
    scene.size = size;
    let traj = trajectory_svg(&format!("{}: trajectory", program.name), program.plant.p, &scene)?;
    let marks: Vec<(f64, f64)> = visits
        .iter()
        .filter_map(|t| {
            let k = trace.t.iter().position(|x| (x - t).abs() < 1e-9)?;
            Some((*t, *trace.dsm.get(k)?))
        })
        .collect();
    let dsm = dsm_svg(&format!("{}: dynamic safety margin Δ", program.name), &[("Δ", palette::AGENT, &trace.t, &trace.dsm)], &marks, size)?;
    Ok((traj, dsm))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn marks_fall_on_the_nearest_samples() {
        let t: Vec<f64> = (0..=300).map(|k| k as f64 * 0.1).collect();
        let m = mark_samples(&t, 5.0);
        assert_eq!(m, vec![50, 100, 150, 200, 250, 300]);
        assert_eq!(mark_step(80.0), 10.0);
        assert!(mark_samples(&[], 1.0).is_empty());
    }

    #[test]
    fn marks_where_the_path_stands_still_are_one_labelled_range() {
        let m = [(10.0, 0.0, 0.0), (20.0, 1.0, 0.0), (30.0, 2.0, 0.0), (40.0, 2.01, 0.0), (50.0, 2.0, 0.01)];
        let c = mark_clusters(&m, 0.1);
        let labels: Vec<&str> = c.iter().map(|c| c.2.as_str()).collect();
        assert_eq!(labels, ["10 s", "20 s", "30–50 s"]);
    }

    #[test]
    fn labels_at_one_point_are_placed_apart_inside_the_area_and_off_the_marks() {
        let area = Box2 { x0: 0, y0: 0, x1: 200, y1: 200 };
        let at = (100, 100);
        // Five time labels on one mark (where they would all take the same first place), and a
        // name there too: the name is placed first, the others around it.
        let mut labels: Vec<Label> = (0..5)
            .map(|k| {
                let text = format!("{} s", 10 * k);
                Label { candidates: mark_candidates(at, text_size(&text)), text, color: palette::AGENT, priority: 2 }
            })
            .collect();
        labels.push(Label { text: "goal".into(), color: palette::GOAL, priority: 0, candidates: mark_candidates(at, text_size("goal")) });
        let mark = Box2::around(at, 4);
        // A path through the mark, left to right.
        let path = vec![(0, 100), (200, 100)];
        let placed = place(&labels, area, &[mark], &[path]);
        assert_eq!(placed.len(), 6, "every label found a place");
        assert_eq!(placed[0].0.text, "goal", "the name first");
        let boxes: Vec<Box2> = placed.iter().map(|(l, c)| Box2::of(*c, text_size(&l.text))).collect();
        for (a, b) in boxes.iter().enumerate() {
            assert!(b.inside(&area) && !b.overlaps(&mark) && !b.hits((100, 100)), "{b:?}");
            assert!(boxes[a + 1..].iter().all(|c| !c.overlaps(b)), "{b:?} overlaps another of {boxes:?}");
            assert!(!segment_hits(b, (0, 100), (200, 100)), "{b:?} on the path");
        }
        // Without placement (every label at its first candidate) they would all overlap.
        let first: Vec<Box2> = labels.iter().map(|l| Box2::of(l.candidates[0], text_size(&l.text))).collect();
        assert!(first[0].overlaps(&first[1]));
        // A label that fits nowhere: a mark's is left out, a name is still shown (inside the area).
        let tiny = Box2 { x0: 0, y0: 0, x1: 30, y1: 12 };
        let crowded = [
            Label { text: "a long name".into(), color: palette::GOAL, priority: 0, candidates: vec![(-40, -40)] },
            Label { text: "50 s".into(), color: palette::AGENT, priority: 2, candidates: vec![(0, 0)] },
        ];
        let placed = place(&crowded, tiny, &[], &[]);
        assert_eq!(placed.iter().map(|p| p.0.text.as_str()).collect::<Vec<_>>(), ["a long name"]);
        assert_eq!(placed[0].1, (0, 0), "moved to the area's corner");
    }

    #[test]
    fn waypoints_at_one_place_share_a_label() {
        assert_eq!(waypoint_label(&[30.65]), "t* 30.65 s");
        assert_eq!(waypoint_label(&[5.0, 10.0]), "t* 5, 10 s");
        let patrol: Vec<f64> = (1..=10).map(|k| 20.0 * f64::from(k)).collect();
        assert_eq!(waypoint_label(&patrol), "t* 20 … 200 s (10)");
    }

    #[test]
    fn a_half_plane_clips_a_rectangle() {
        let rect = [(0.0, 0.0), (2.0, 0.0), (2.0, 2.0), (0.0, 2.0)];
        // v ≥ 0.5: the top part, a rectangle from v = 0.5 up.
        let top = clip_half_plane(&rect, (0.0, 1.0), -0.5);
        assert_eq!(top, vec![(2.0, 0.5), (2.0, 2.0), (0.0, 2.0), (0.0, 0.5)]);
        assert!(clip_half_plane(&rect, (0.0, 1.0), -5.0).is_empty());
        assert_eq!(clip_half_plane(&rect, (1.0, 0.0), 1.0).len(), 4);
    }

    #[test]
    fn a_half_plane_boundary_is_its_line_inside_the_view() {
        let rect = [(0.0, 0.0), (2.0, 0.0), (2.0, 1.0), (0.0, 1.0)];
        // y ≤ 0.5: the horizontal line across the view.
        let (a, b) = chord(&rect, (0.0, -1.0), 0.5).unwrap();
        assert_eq!((a.1, b.1), (0.5, 0.5));
        assert_eq!((a.0 - b.0).abs(), 2.0);
        // x + y ≤ 1.5: a diagonal chord, both ends on the line.
        let (a, b) = chord(&rect, (-1.0, -1.0), 1.5).unwrap();
        for p in [a, b] {
            assert!((p.0 + p.1 - 1.5).abs() < 1e-12, "{p:?}");
        }
        // A line beyond the view, or through one corner only, draws nothing.
        assert!(chord(&rect, (0.0, -1.0), 4.5).is_none());
        assert!(chord(&rect, (-1.0, -1.0), 3.0).is_none());
    }

    #[test]
    fn a_band_is_the_intersection_of_one_axis_thresholds() {
        let a = |c: Vec<f64>, d: f64| Atom::Affine { coefficients: c, constant: d, strict: false };
        // x ≥ 2.5 and x ≤ 3.5 (−x + 3.5 ≥ 0); x + y ≥ 0 depends on two axes.
        let atoms = [a(vec![1.0, 0.0], -2.5), a(vec![-1.0, 0.0], 3.5), a(vec![1.0, 1.0], 0.0)];
        assert_eq!(axis_band(&atoms, 0), Some((2.5, 3.5)));
        assert_eq!(axis_band(&atoms, 1), None);
    }

    #[test]
    fn samples_with_a_lost_margin_are_marked_on_the_floor_and_break_the_line() {
        let t: Vec<f64> = (0..10).map(f64::from).collect();
        let v = [1.0, 0.5, 0.1, 0.0, -0.2, -0.1, 0.05, 0.3, 1.0, 2.0];
        let svg = dsm_svg("lost", &[("Δ", palette::AGENT, &t, &v)], &[], figure::Size::Screen).unwrap();
        assert!(svg.contains("Δ ≤ 0 (3 samples)"), "{svg}");
        let polylines = |stroke: &str| {
            svg.lines().filter(|l| l.starts_with("<polyline") && l.contains(stroke) && l.contains(r#"stroke-width="2""#)).count()
        };
        assert_eq!(polylines(r##"stroke="#D55E00""##), 3, "one mark per sample with Δ ≤ 0");
        assert_eq!(polylines(r##"stroke="#000000""##), 2, "the line is broken where Δ ≤ 0");
    }

    #[test]
    fn the_log_axis_spans_whole_decades_around_the_positive_values() {
        let v = [0.049, 17.6, 0.0, -1.0, f64::INFINITY];
        let t = [0.0, 1.0, 2.0, 3.0, 4.0];
        let (lo, hi) = log_floor(&[("Δ", palette::GOAL, &t, &v)]);
        assert_eq!((lo, hi), (0.01, 100.0));
        assert_eq!(log_tick(0.001), "0.001");
        assert_eq!(log_tick(1e-5), "1e-5");
    }
}
