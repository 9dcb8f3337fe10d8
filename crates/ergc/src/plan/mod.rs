//! The planning stage (docs/method.md#planning): shortest collision-free routes for the governor
//! between the compiler's stage targets, among the obstacles grown by a clearance.
//!
//! - **2-D** ([`tangent`]): every obstacle grown by `inflation + clearance` is a disc (a circle)
//!   or a rounded convex polygon (a box or polygon: its vertices' discs of radius `clearance`
//!   joined by the offset edges). The shortest path among such shapes is made of straight
//!   segments tangent to the discs and arcs along them, so the tangent graph — bitangents between
//!   the discs, tangents from the two end points, arcs between consecutive tangent points of a
//!   disc — contains it; Dijkstra (the `pathfinding` crate) finds it. The route is **exact**: the
//!   shortest path of the grown scene whenever one exists, and "no path" means none exists.
//! - **3-D** ([`grid`]): A* on a lattice of cells whose whole cell keeps the clearance, then
//!   line-of-sight shortcutting. **Resolution-complete only**: a refusal means no path through
//!   the lattice's free cells, not that no path exists.
//!
//! A returned [`Route`] is a polyline every point of which is at least `clearance` outside every
//! obstacle's inflated boundary (`sd(p) − inflation ≥ clearance`), checked on every segment with
//! the exact segment–shape distance ([`segment_distance`]) in 2-D and by Lipschitz sampling in
//! 3-D. The planner knows nothing about time or tasks: the compiler times the route
//! (compile/funnel.rs) and safety does not depend on it (the obstacle rows, Δ and the safe step
//! are unchanged).

pub mod grid;
pub mod tangent;

use crate::geometry::{norm2, Shape};
use serde::Serialize;

/// An obstacle as the planner sees it: its shape and the inflation of its barrier
/// (`b_obs = sd − inflation`).
#[derive(Clone, Copy, Debug)]
pub struct Obstacle<'a> {
    /// The shape.
    pub shape: &'a Shape,
    /// The barrier's inflation (the quadrotor's arm), 0 otherwise.
    pub inflation: f64,
}

/// How a route was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Method {
    /// The straight segment keeps the clearance.
    Straight,
    /// The 2-D tangent graph (exact shortest path).
    TangentGraph,
    /// The 3-D lattice A* with line-of-sight shortcutting (resolution-complete).
    Lattice,
}

/// A collision-free route.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Route {
    /// The polyline, from the start to the goal (arcs replaced by circumscribed chords, which
    /// lie outside the grown discs).
    pub points: Vec<Vec<f64>>,
    /// The length of the shortest path found (arcs measured as arcs), m.
    pub length: f64,
    /// The clearance asked for, m.
    pub clearance: f64,
    /// The smallest `sd − inflation` over the polyline (≥ `clearance` up to the relative
    /// [`CLEARANCE_ROUNDING`]), m.
    pub kept: f64,
    /// How it was found.
    pub method: Method,
}

impl Route {
    /// The length of the polyline (≥ [`Route::length`]).
    pub fn polyline_length(&self) -> f64 {
        self.points.windows(2).map(|w| distance(&w[0], &w[1])).sum()
    }

    /// The point at arc length `s` along the polyline (clamped to its ends).
    pub fn at_length(&self, s: f64) -> Vec<f64> {
        let mut left = s.max(0.0);
        for w in self.points.windows(2) {
            let l = distance(&w[0], &w[1]);
            if left <= l && l > 0.0 {
                let r = left / l;
                return w[0].iter().zip(&w[1]).map(|(a, b)| a + r * (b - a)).collect();
            }
            left -= l;
        }
        self.points.last().cloned().unwrap_or_default()
    }
}

/// Why no route was found.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum NoRoute {
    /// The start is within the clearance of an obstacle.
    StartBlocked,
    /// The goal is within the clearance of an obstacle.
    GoalBlocked,
    /// The grown obstacles separate the start from the goal (2-D: exactly; 3-D: on the lattice).
    Separated,
}

/// The relative rounding a clearance is kept up to: a point at `sd − inflation ≥ c·(1 − this)`
/// keeps clearance `c` (the distances are computed in f64; a route's tangent points lie on the
/// grown boundary exactly, up to rounding).
pub const CLEARANCE_ROUNDING: f64 = 1e-9;
/// The smallest clearance [`route`] plans with, m (a clearance asked for below it is raised to
/// it: a route must keep a positive clearance).
pub const MIN_CLEARANCE: f64 = 1e-9;

/// The shortest route from `start` to `goal` keeping `clearance > 0` from every obstacle's
/// inflated boundary: the straight segment when it keeps it, else the tangent graph (2-D) or the
/// lattice (3-D). `start` and `goal` have the obstacles' dimension (2 or 3).
pub fn route(obstacles: &[Obstacle], start: &[f64], goal: &[f64], clearance: f64) -> Result<Route, NoRoute> {
    let clearance = clearance.max(MIN_CLEARANCE);
    let blocked = |p: &[f64]| obstacles.iter().any(|o| o.shape.signed_distance(p) - o.inflation < clearance * (1.0 - CLEARANCE_ROUNDING));
    if blocked(start) {
        return Err(NoRoute::StartBlocked);
    }
    if blocked(goal) {
        return Err(NoRoute::GoalBlocked);
    }
    if start.len() == 2 {
        let kept = polyline_clearance(obstacles, &[start.to_vec(), goal.to_vec()]);
        if kept >= clearance * (1.0 - CLEARANCE_ROUNDING) {
            return Ok(Route {
                points: vec![start.to_vec(), goal.to_vec()],
                length: distance(start, goal),
                clearance,
                kept,
                method: Method::Straight,
            });
        }
        tangent::shortest(obstacles, [start[0], start[1]], [goal[0], goal[1]], clearance)
    } else {
        let step = 0.1 * clearance;
        if grid::segment_free(obstacles, start, goal, clearance, step) {
            return Ok(Route {
                points: vec![start.to_vec(), goal.to_vec()],
                length: distance(start, goal),
                clearance,
                kept: clearance,
                method: Method::Straight,
            });
        }
        grid::shortest(obstacles, start, goal, clearance)
    }
}

/// `‖a − b‖`.
pub fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt()
}

/// The smallest `sd − inflation` over a 2-D polyline: the exact segment–shape distance of every
/// segment to every obstacle (negative or 0 when a segment meets an obstacle).
pub fn polyline_clearance(obstacles: &[Obstacle], points: &[Vec<f64>]) -> f64 {
    let mut kept = f64::INFINITY;
    for w in points.windows(2) {
        let (a, b) = ([w[0][0], w[0][1]], [w[1][0], w[1][1]]);
        for o in obstacles {
            kept = kept.min(segment_distance(o.shape, a, b) - o.inflation);
        }
    }
    if points.len() == 1 {
        for o in obstacles {
            kept = kept.min(o.shape.signed_distance(&points[0]) - o.inflation);
        }
    }
    kept
}

/// The exact distance between the segment [a, b] and a 2-D shape: 0 when they meet (the
/// segment touches or enters the shape), else the smallest distance between the segment and
/// the shape's boundary (a circle: the centre's distance to the segment minus the radius; a box
/// or convex polygon: the smallest of the segment–edge distances).
pub fn segment_distance(shape: &Shape, a: [f64; 2], b: [f64; 2]) -> f64 {
    match shape {
        Shape::Ball { center, radius } => (point_segment(a, b, [center[0], center[1]]) - radius).max(0.0),
        Shape::Box { lo, hi } => polygon_distance(&[[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]], a, b),
        Shape::Polygon { vertices } => polygon_distance(vertices, a, b),
    }
}

fn polygon_distance(v: &[[f64; 2]], a: [f64; 2], b: [f64; 2]) -> f64 {
    let inside = |p: [f64; 2]| {
        (0..v.len()).all(|i| {
            let (p0, p1) = (v[i], v[(i + 1) % v.len()]);
            cross([p1[0] - p0[0], p1[1] - p0[1]], [p[0] - p0[0], p[1] - p0[1]]) >= 0.0
        })
    };
    if inside(a) || inside(b) {
        return 0.0;
    }
    let mut d = f64::INFINITY;
    for i in 0..v.len() {
        let (p0, p1) = (v[i], v[(i + 1) % v.len()]);
        if segments_cross(a, b, p0, p1) {
            return 0.0;
        }
        d = d.min(point_segment(p0, p1, a)).min(point_segment(p0, p1, b)).min(point_segment(a, b, p0));
    }
    d
}

/// The distance from `p` to the segment [a, b].
pub(crate) fn point_segment(a: [f64; 2], b: [f64; 2], p: [f64; 2]) -> f64 {
    let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
    let len2 = ex * ex + ey * ey;
    let t = if len2 > 0.0 { (((p[0] - a[0]) * ex + (p[1] - a[1]) * ey) / len2).clamp(0.0, 1.0) } else { 0.0 };
    norm2(p[0] - a[0] - t * ex, p[1] - a[1] - t * ey)
}

pub(crate) fn cross(u: [f64; 2], v: [f64; 2]) -> f64 {
    u[0] * v[1] - u[1] * v[0]
}

/// Whether the segments [a, b] and [c, d] meet (touching included).
fn segments_cross(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    let sub = |p: [f64; 2], q: [f64; 2]| [p[0] - q[0], p[1] - q[1]];
    let d1 = cross(sub(b, a), sub(c, a));
    let d2 = cross(sub(b, a), sub(d, a));
    let d3 = cross(sub(d, c), sub(a, c));
    let d4 = cross(sub(d, c), sub(b, c));
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0)) && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0)) {
        return true;
    }
    (d1 == 0.0 && point_segment(a, b, c) == 0.0)
        || (d2 == 0.0 && point_segment(a, b, d) == 0.0)
        || (d3 == 0.0 && point_segment(c, d, a) == 0.0)
        || (d4 == 0.0 && point_segment(c, d, b) == 0.0)
}

/// A path length as a graph cost: totally ordered by [`f64::total_cmp`] (lengths are finite and
/// non-negative), so the `pathfinding` searches can add and compare it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Cost(pub f64);

impl Eq for Cost {}

impl PartialOrd for Cost {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}

impl Ord for Cost {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0)
    }
}

impl std::ops::Add for Cost {
    type Output = Cost;
    fn add(self, other: Cost) -> Cost {
        Cost(self.0 + other.0)
    }
}

impl pathfinding::num_traits::Zero for Cost {
    fn zero() -> Self {
        Cost(0.0)
    }
    fn is_zero(&self) -> bool {
        self.0 == 0.0
    }
}

#[cfg(test)]
mod tests;
