//! A figure: a title, one or more panels drawn by plotters, and a legend drawn beside them —
//! never on top of the data.
//!
//! The SVG it writes has a structure that tests read without rendering: each panel is a
//! `<g class="view" data-axes="…">` holding the nested plotters `<svg x=… y=…>` and a
//! `<rect class="data-area">` (the plotting area, in figure coordinates, drawn as the frame);
//! the legend is one `<g class="legend">` whose first child is its `<rect class="legend-box">`.

use std::fmt::Write;
use std::ops::Range;

use plotters::coord::Shift;
use plotters::prelude::*;

use super::palette;

/// Font sizes as plotters takes them (its SVG writes 0.81 of each, in pixels); the legend and the
/// title, written here, are in pixels. Chosen so that a figure about 540 px wide shown at a
/// paper's column width (3.5 in) has tick labels of about 6 pt and axis words of about 7 pt.
pub const TITLE: u32 = 17;
/// Axis descriptions.
pub const AXIS: u32 = 17;
/// Tick labels.
pub const TICK: u32 = 15;
/// Legend entries.
pub const LEGEND: u32 = 14;
/// Labels next to marks (times along a path).
pub const NOTE: u32 = 13;

/// The right margin of every panel: room for the last x tick label, which plotters centres on
/// the axis end.
pub const RIGHT: u32 = 24;

/// 7 pt (1/72 in each) in millimetres: the smallest text a printed figure may have.
pub const PT7_MM: f64 = 7.0 * 25.4 / 72.0;
/// The smallest text of every figure in pixels: a label next to a mark ([`NOTE`], of which
/// plotters' SVG writes 1/1.24, 10.48 px); tick labels are 12.1 px, legend entries 14 px.
pub const SMALLEST_PX: f64 = NOTE as f64 / 1.24;
/// The narrowest and widest print width `--figure-width` takes, in millimetres (at 60 mm a
/// figure is 254 px wide, the least that leaves a plotting area beside the axis labels).
pub const PRINT_MM: (f64, f64) = (60.0, 400.0);

/// How a figure is sized.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum Size {
    /// For the screen: each figure's own layout width in pixels.
    #[default]
    Screen,
    /// For print, `W` millimetres wide: the layout is [`Size::width`] pixels wide, and the SVG says
    /// `width="W mm"` with that many pixels in its `viewBox`, so the fonts and lines, fixed in
    /// pixels, print at a size set by W: the smallest text at 7 pt or a little more, a 2 px line
    /// 2·W/width mm (0.47 mm at 88 mm).
    Print(f64),
}

impl Size {
    /// The layout width in pixels: `screen` for the screen; for a print width of W mm,
    /// ⌊W·[`SMALLEST_PX`]/[`PT7_MM`]⌋, the widest at which the smallest text prints at ≥ 7 pt
    /// (88 mm: 373 px, 1 px = 0.236 mm; 178 mm: 755 px).
    pub fn width(self, screen: u32) -> u32 {
        match self {
            Size::Screen => screen,
            Size::Print(mm) => (mm * SMALLEST_PX / PT7_MM).floor() as u32,
        }
    }

    /// The most x tick labels for a plotting area `pw` pixels wide: plotters' own choice on the
    /// screen (`None`); one per 48 px (at least 3) for print, so that tick labels of a narrow
    /// figure stay apart.
    pub fn x_ticks(self, pw: u32) -> Option<usize> {
        match self {
            Size::Screen => None,
            Size::Print(_) => Some((pw as usize / 48).clamp(3, 10)),
        }
    }

    /// The `width="…" height="…"` of an SVG whose `viewBox` is `w` × `h` pixels.
    pub fn physical(self, w: u32, h: u32) -> String {
        match self {
            Size::Screen => format!(r#"width="{w}" height="{h}""#),
            Size::Print(mm) => {
                let hm = mm * f64::from(h) / f64::from(w.max(1));
                format!(r#"width="{}mm" height="{}mm""#, ergc::number::round(mm, 2), ergc::number::round(hm, 2))
            }
        }
    }
}

/// Any plotters error, as text.
/// The largest axis end the plots draw: data beyond it is clipped at the edge. Spans up to
/// 2·10³⁰⁰ leave the tick search room (an axis to ±10³⁰⁸ overflowed its span to ∞ and the
/// search never ended).
pub const AXIS_LIMIT: f64 = 1e300;

/// A drawable linear axis range from data ends `lo ≤ hi`: both clamped to ±[`AXIS_LIMIT`], a
/// non-finite pair replaced by `[−1, 1]`, and a span below 10⁻⁹ of the ends' magnitude (where
/// the ticks would not advance in floating point) widened around the middle.
pub fn axis(lo: f64, hi: f64) -> std::ops::Range<f64> {
    let (lo, hi) = (lo.clamp(-AXIS_LIMIT, AXIS_LIMIT), hi.clamp(-AXIS_LIMIT, AXIS_LIMIT));
    if lo.is_nan() || hi.is_nan() {
        return -1.0..1.0;
    }
    let (lo, hi) = (lo.min(hi), lo.max(hi));
    let least = 1e-9 * lo.abs().max(hi.abs()).max(1e-290);
    if hi - lo >= least {
        return lo..hi;
    }
    let mid = 0.5 * lo + 0.5 * hi;
    (mid - least)..(mid + least)
}

/// A drawable logarithmic axis range: both ends within `[1/AXIS_LIMIT, AXIS_LIMIT]`, at least a
/// factor 10 apart.
pub fn log_axis(lo: f64, hi: f64) -> (f64, f64) {
    let clamp = |v: f64| if v.is_nan() { 1.0 } else { v.clamp(1.0 / AXIS_LIMIT, AXIS_LIMIT) };
    let (lo, hi) = (clamp(lo), clamp(hi));
    if hi >= 10.0 * lo {
        (lo, hi)
    } else if lo * 10.0 <= AXIS_LIMIT {
        (lo, lo * 10.0)
    } else {
        (AXIS_LIMIT / 10.0, AXIS_LIMIT)
    }
}

pub fn err<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// One panel: plotters' SVG, where it sits in the figure and its plotting area.
pub struct Panel {
    /// What the axes are (`x-y`, `t-x`, …), written as `data-axes`.
    pub axes: String,
    /// Top-left corner in the figure.
    pub at: (i32, i32),
    /// The SVG text plotters drew.
    pub svg: String,
    /// The plotting area in panel pixels: x range and y range.
    pub data: (Range<i32>, Range<i32>),
}

/// Draws a panel of `size` pixels with `draw`, which builds the chart and returns its plotting
/// area's pixel range (`chart.plotting_area().get_pixel_range()`).
pub fn panel(
    axes: &str,
    size: (u32, u32),
    draw: impl FnOnce(&DrawingArea<SVGBackend, Shift>) -> Result<(Range<i32>, Range<i32>), String>,
) -> Result<Panel, String> {
    let mut svg = String::new();
    let data;
    {
        let root = SVGBackend::with_string(&mut svg, size).into_drawing_area();
        data = draw(&root)?;
        root.present().map_err(err)?;
    }
    Ok(Panel { axes: axes.to_string(), at: (0, 0), svg, data })
}

/// How a legend entry is drawn.
#[derive(Clone, Copy)]
pub enum Swatch {
    /// A line segment.
    Line {
        /// Colour.
        color: RGBColor,
        /// The dash pattern (dash, gap) in pixels, as the series is drawn; `None`: solid.
        dash: Option<(u32, u32)>,
        /// Width in pixels.
        width: u32,
    },
    /// A filled patch with an outline.
    Patch {
        /// Colour.
        color: RGBColor,
        /// Fill opacity.
        fill: f64,
        /// The outline's dash pattern (dash, gap) in pixels, as the region is drawn; `None`:
        /// solid.
        dash: Option<(u32, u32)>,
    },
    /// A round mark; `filled` or a ring.
    Dot {
        /// Colour.
        color: RGBColor,
        /// Filled or a ring.
        filled: bool,
        /// Radius in pixels.
        radius: u32,
    },
    /// A diamond mark.
    Diamond {
        /// Colour.
        color: RGBColor,
    },
}

/// One legend entry.
pub struct Entry {
    /// The words.
    pub label: String,
    /// The sample drawn before them.
    pub swatch: Swatch,
}

impl Entry {
    /// An entry.
    pub fn new(label: impl Into<String>, swatch: Swatch) -> Entry {
        Entry { label: label.into(), swatch }
    }
}

/// `#RRGGBB`.
pub fn hex(c: RGBColor) -> String {
    format!("#{:02X}{:02X}{:02X}", c.0, c.1, c.2)
}

/// Text escaped for SVG.
pub fn escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for ch in s.chars() {
        match ch {
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '&' => out.push_str("&amp;"),
            '"' => out.push_str("&quot;"),
            '\'' => out.push_str("&apos;"),
            c => out.push(c),
        }
    }
    out
}

const SWATCH_W: i32 = 26;
const ROW_H: i32 = 20;
const PAD: i32 = 8;

/// An entry's width: the swatch, a gap and the text (0.58 em per character, the average width
/// of a sans-serif face).
fn entry_width(e: &Entry) -> i32 {
    SWATCH_W + 6 + (e.label.chars().count() as f64 * LEGEND as f64 * 0.58).ceil() as i32 + 18
}

/// The rows of a legend at most `width` wide: the entries of each row, and the legend's height.
fn rows(entries: &[Entry], width: i32) -> (Vec<Vec<usize>>, i32) {
    let mut rows: Vec<Vec<usize>> = Vec::new();
    let mut used = 0;
    for (k, e) in entries.iter().enumerate() {
        let w = entry_width(e);
        match rows.last_mut() {
            Some(row) if used + w <= width - 2 * PAD => {
                row.push(k);
                used += w;
            }
            _ => {
                rows.push(vec![k]);
                used = w;
            }
        }
    }
    let h = if rows.is_empty() { 0 } else { rows.len() as i32 * ROW_H + 2 * PAD - 4 };
    (rows, h)
}

/// The height a legend of `entries` needs below panels `width` wide (0 without entries).
pub fn legend_height(entries: &[Entry], width: u32) -> u32 {
    rows(entries, width as i32).1 as u32
}

/// The figure: `title` on top, the panels where they are, the legend in the box at `legend_at`
/// (top-left corner) `legend_width` wide. The caller lays out panels and legend so that they do
/// not overlap; [`legend_height`] says how tall the legend is.
///
/// `print` sets the SVG's physical size: the pixels of `size` are its `viewBox` either way.
pub fn compose(
    size: (u32, u32),
    print: Size,
    title: &str,
    panels: &[Panel],
    entries: &[Entry],
    legend_at: (i32, i32),
    legend_width: u32,
) -> String {
    let (w, h) = size;
    let mut s = String::new();
    let physical = print.physical(w, h);
    let _ = writeln!(s, r#"<svg {physical} viewBox="0 0 {w} {h}" xmlns="http://www.w3.org/2000/svg" font-family="sans-serif">"#);
    let _ = writeln!(s, r##"<rect class="background" x="0" y="0" width="{w}" height="{h}" fill="#FFFFFF"/>"##);
    // A title wider than the figure (0.6 em a character) is set smaller, down to the smallest
    // text's size.
    let fits = f64::from(w.saturating_sub(16)) / (0.6 * title.chars().count().max(1) as f64);
    let title_px = ergc::number::round(fits.clamp(SMALLEST_PX, f64::from(TITLE)), 2);
    let _ = writeln!(
        s,
        r#"<text class="title" x="{}" y="{}" text-anchor="middle" font-size="{title_px}">{}</text>"#,
        w / 2,
        TITLE + 6,
        escape(title)
    );
    for p in panels {
        let _ = writeln!(s, r#"<g class="view" data-axes="{}">"#, escape(&p.axes));
        // plotters writes `<svg width=… height=… viewBox=… xmlns=…>`; place it.
        let body = p.svg.trim_start();
        let body =
            body.strip_prefix("<svg ").map_or_else(|| body.to_string(), |rest| format!("<svg x=\"{}\" y=\"{}\" {rest}", p.at.0, p.at.1));
        s.push_str(body.trim_end());
        s.push('\n');
        let (xs, ys) = &p.data;
        let _ = writeln!(
            s,
            r##"<rect class="data-area" x="{}" y="{}" width="{}" height="{}" fill="none" stroke="#000000" stroke-width="1"/>"##,
            p.at.0 + xs.start,
            p.at.1 + ys.start,
            xs.end - xs.start,
            ys.end - ys.start
        );
        s.push_str("</g>\n");
    }
    if !entries.is_empty() {
        let (rows, lh) = rows(entries, legend_width as i32);
        let (x0, y0) = legend_at;
        let _ = writeln!(s, r#"<g class="legend" font-size="{LEGEND}">"#);
        let _ = writeln!(
            s,
            r##"<rect class="legend-box" x="{x0}" y="{y0}" width="{legend_width}" height="{lh}" fill="#FFFFFF" stroke="#999999" stroke-width="1"/>"##
        );
        for (r, row) in rows.iter().enumerate() {
            let mut x = x0 + PAD;
            let y = y0 + PAD + r as i32 * ROW_H + ROW_H / 2 - 2;
            for &k in row {
                let e = &entries[k];
                swatch(&mut s, e.swatch, x, y);
                let _ = writeln!(s, r#"<text x="{}" y="{}" dominant-baseline="central">{}</text>"#, x + SWATCH_W + 6, y, escape(&e.label));
                x += entry_width(e);
            }
        }
        s.push_str("</g>\n");
    }
    s.push_str("</svg>\n");
    s
}

/// The ` stroke-dasharray="a b"` attribute of a dash pattern (empty for a solid line): the
/// legend draws a series' swatch with the pattern plotters' `DashedLineSeries::new(_, a, b, _)`
/// draws the series with.
fn dasharray(dash: Option<(u32, u32)>) -> String {
    dash.map_or_else(String::new, |(a, b)| format!(r#" stroke-dasharray="{a} {b}""#))
}

/// A legend swatch centred vertically at `y`, starting at `x`.
fn swatch(s: &mut String, sw: Swatch, x: i32, y: i32) {
    match sw {
        Swatch::Line { color, dash, width } => {
            let dash = dasharray(dash);
            let _ = writeln!(
                s,
                r#"<line x1="{x}" y1="{y}" x2="{}" y2="{y}" stroke="{}" stroke-width="{width}"{dash}/>"#,
                x + SWATCH_W,
                hex(color)
            );
        }
        Swatch::Patch { color, fill, dash } => {
            let dash = dasharray(dash);
            let _ = writeln!(
                s,
                r#"<rect x="{x}" y="{}" width="{SWATCH_W}" height="12" fill="{c}" fill-opacity="{fill}" stroke="{c}" stroke-width="1"{dash}/>"#,
                y - 6,
                c = hex(color)
            );
        }
        Swatch::Dot { color, filled, radius } => {
            let fill = if filled { hex(color) } else { "#FFFFFF".to_string() };
            let _ = writeln!(
                s,
                r#"<circle cx="{}" cy="{y}" r="{radius}" fill="{fill}" stroke="{}" stroke-width="2"/>"#,
                x + SWATCH_W / 2,
                hex(color)
            );
        }
        Swatch::Diamond { color } => {
            let c = x + SWATCH_W / 2;
            let _ = writeln!(s, r#"<polygon points="{},{y} {c},{} {},{y} {c},{}" fill="{}"/>"#, c - 6, y - 6, c + 6, y + 6, hex(color));
        }
    }
}

/// Styles a mesh the same way in every panel: a light grid without minor lines, axis words at
/// [`AXIS`], tick labels at [`TICK`].
pub fn style_mesh<X, Y>(m: &mut plotters::chart::MeshStyle<'_, '_, X, Y, SVGBackend<'_>>)
where
    X: plotters::coord::ranged1d::Ranged,
    Y: plotters::coord::ranged1d::Ranged,
{
    m.bold_line_style(palette::GRID.stroke_width(1))
        .light_line_style(TRANSPARENT)
        .label_style(("sans-serif", TICK))
        .axis_desc_style(("sans-serif", AXIS));
}

/// The points of a line without consecutive points on the same pixel (the first of each run is
/// kept). plotters writes every point at integer pixels, so the drawn line is the same and the
/// file much smaller: a run has thousands of samples per few hundred pixels.
pub fn thin<X, Y>(chart: &ChartContext<'_, SVGBackend<'_>, Cartesian2d<X, Y>>, pts: Vec<(f64, f64)>) -> Vec<(f64, f64)>
where
    X: plotters::coord::ranged1d::Ranged<ValueType = f64>,
    Y: plotters::coord::ranged1d::Ranged<ValueType = f64>,
{
    let mut out = Vec::with_capacity(pts.len());
    let mut last = None;
    for p in pts {
        let px = chart.backend_coord(&p);
        if last != Some(px) {
            out.push(p);
            last = Some(px);
        }
    }
    out
}

/// A "nice" step (1, 2 or 5 times a power of ten) that splits `span` into about `parts`.
pub fn nice_step(span: f64, parts: f64) -> f64 {
    if !(span.is_finite() && span > 0.0) {
        return 1.0;
    }
    let raw = span / parts;
    let mag = 10f64.powf(raw.log10().floor());
    let f = raw / mag;
    let m = if f < 1.5 {
        1.0
    } else if f < 3.5 {
        2.0
    } else if f < 7.5 {
        5.0
    } else {
        10.0
    };
    m * mag
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_steps_are_one_two_five() {
        assert_eq!(nice_step(80.0, 8.0), 10.0);
        assert_eq!(nice_step(30.0, 6.0), 5.0);
        assert_eq!(nice_step(0.3, 3.0), 0.1);
        assert!((nice_step(50.0, 6.0) - 10.0).abs() < 1e-12);
        assert_eq!(nice_step(f64::NAN, 6.0), 1.0);
    }

    #[test]
    fn thinning_keeps_every_pixel_the_line_visits_in_order() {
        let mut svg = String::new();
        let root = SVGBackend::with_string(&mut svg, (200, 100)).into_drawing_area();
        let chart = ChartBuilder::on(&root).build_cartesian_2d(0.0..1.0, 0.0..1.0).unwrap();
        let pts: Vec<(f64, f64)> = (0..=5000).map(|k| f64::from(k) / 5000.0).map(|x| (x, x * x)).collect();
        let pixels = |p: &[(f64, f64)]| {
            let mut v: Vec<_> = p.iter().map(|q| chart.backend_coord(q)).collect();
            v.dedup();
            v
        };
        let thinned = thin(&chart, pts.clone());
        assert!(thinned.len() < 400, "{}", thinned.len());
        assert_eq!(pixels(&thinned), pixels(&pts));
        assert_eq!(thinned.len(), pixels(&pts).len());
    }

    #[test]
    fn a_print_width_sets_the_smallest_text_to_seven_points() {
        for mm in [PRINT_MM.0, 88.0, 178.0, PRINT_MM.1] {
            let px = Size::Print(mm).width(540);
            // The smallest text printed: SMALLEST_PX of px pixels across mm millimetres.
            let printed = SMALLEST_PX * mm / f64::from(px);
            assert!((PT7_MM..PT7_MM * 1.02).contains(&printed), "{mm} mm: {px} px, {printed} mm");
        }
        assert_eq!(Size::Print(88.0).width(540), 373);
        assert_eq!(Size::Screen.width(540), 540);
        assert_eq!(Size::Print(88.0).physical(375, 400), r#"width="88mm" height="93.87mm""#);
        assert_eq!(Size::Print(88.0).x_ticks(283), Some(5));
        assert_eq!(Size::Screen.x_ticks(283), None);
    }

    #[test]
    fn a_legend_wraps_into_rows_no_wider_than_asked() {
        let e: Vec<Entry> =
            (0..9).map(|k| Entry::new(format!("entry number {k}"), Swatch::Line { color: palette::AGENT, dash: None, width: 2 })).collect();
        let (rows, h) = rows(&e, 400);
        assert!(rows.len() >= 3, "{rows:?}");
        for row in &rows {
            assert!(row.iter().map(|&k| entry_width(&e[k])).sum::<i32>() <= 400 - 2 * PAD);
        }
        assert_eq!(h, rows.len() as i32 * ROW_H + 2 * PAD - 4);
        let svg = compose((400, 400), Size::Screen, "a < b & c", &[], &e, (0, 300), 400);
        assert!(svg.contains("a &lt; b &amp; c") && svg.contains(r#"class="legend-box""#));
    }
}
