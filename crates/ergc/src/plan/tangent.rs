//! The 2-D tangent graph (docs/method.md#planning).
//!
//! Each obstacle grown by `R = inflation + clearance` is a union of discs and the region between
//! them: a circle of radius r is the disc of radius r + R; a box or convex polygon is the rounded
//! polygon whose boundary is its vertices' discs of radius R (on each vertex's outer normal cone)
//! joined by the edges offset by R. A shortest path among such obstacles is a sequence of
//! segments tangent to the discs (an offset edge is the outer bitangent of two consecutive vertex
//! discs) and arcs along them, so it is a path in the graph whose nodes are the tangent points
//! with a direction of travel (counter-clockwise or clockwise around their disc) and whose edges
//! are the free tangent segments and the free arcs between consecutive points of a disc in that
//! direction. Each disc also carries break points — its cone's ends and where it crosses another
//! disc or an offset edge — so that every arc between consecutive points lies either wholly in
//! the free space or wholly outside it, and testing its midpoint is exact. Segments are tested
//! with the exact segment–shape distance ([`super::segment_distance`]).

use super::{cross, polyline_clearance, segment_distance, Cost, Method, NoRoute, Obstacle, Route};
use std::f64::consts::TAU;

/// Arcs are drawn as circumscribed chords turning at most this much each (rad).
const MAX_TURN: f64 = 0.15;

#[derive(Clone, Copy, Debug)]
struct Disc {
    c: [f64; 2],
    r: f64,
}

#[derive(Clone, Copy, Debug)]
struct Point {
    disc: usize,
    angle: f64,
}

#[derive(Clone, Copy, Debug)]
enum Edge {
    Line,
    /// An arc of `disc` from angle `from` sweeping `sweep` (signed: > 0 counter-clockwise).
    Arc {
        disc: usize,
        from: f64,
        sweep: f64,
    },
}

/// A free tangent segment: (from, its disc or None for an end point, to, its disc).
type Segment = ([f64; 2], Option<usize>, [f64; 2], Option<usize>);

struct Scene<'a> {
    obstacles: &'a [Obstacle<'a>],
    clearance: f64,
    tolerance: f64,
}

impl Scene<'_> {
    fn segment_free(&self, a: [f64; 2], b: [f64; 2]) -> bool {
        self.obstacles.iter().all(|o| segment_distance(o.shape, a, b) - o.inflation >= self.clearance - self.tolerance)
    }

    fn point_free(&self, p: [f64; 2]) -> bool {
        self.obstacles.iter().all(|o| o.shape.signed_distance(&p) - o.inflation >= self.clearance - self.tolerance)
    }
}

/// The vertices of a box or convex polygon, counter-clockwise (None for a disc).
fn vertices(shape: &crate::geometry::Shape) -> Option<Vec<[f64; 2]>> {
    use crate::geometry::Shape;
    match shape {
        Shape::Ball { .. } => None,
        Shape::Box { lo, hi } => Some(vec![[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]]),
        Shape::Polygon { vertices } => Some(vertices.clone()),
    }
}

fn angle_of(v: [f64; 2]) -> f64 {
    v[1].atan2(v[0]).rem_euclid(TAU)
}

fn on(d: &Disc, angle: f64) -> [f64; 2] {
    [d.c[0] + d.r * angle.cos(), d.c[1] + d.r * angle.sin()]
}

/// The shortest path from `start` to `goal` in the grown scene (the caller has checked that both
/// are free and the straight segment is not).
pub(super) fn shortest(obstacles: &[Obstacle], start: [f64; 2], goal: [f64; 2], clearance: f64) -> Result<Route, NoRoute> {
    let scale = obstacles.iter().map(|o| o.inflation).fold(clearance, f64::max);
    let scene = Scene { obstacles, clearance, tolerance: super::CLEARANCE_ROUNDING * scale.max(1.0) };
    let mut discs: Vec<Disc> = Vec::new();
    // Per disc: the break points' angles; the offset edges (for the crossings).
    let mut breaks: Vec<Vec<f64>> = Vec::new();
    let mut offset_edges: Vec<([f64; 2], [f64; 2])> = Vec::new();
    for o in obstacles {
        let grow = o.inflation + clearance;
        match vertices(o.shape) {
            None => {
                if let crate::geometry::Shape::Ball { center, radius } = o.shape {
                    discs.push(Disc { c: [center[0], center[1]], r: radius + grow });
                    breaks.push(vec![]);
                }
            }
            Some(v) => {
                let n = v.len();
                let normal = |i: usize| {
                    let (a, b) = (v[i], v[(i + 1) % n]);
                    let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
                    let len = crate::geometry::norm2(ex, ey);
                    [ey / len, -ex / len]
                };
                for i in 0..n {
                    let (before, after) = (normal((i + n - 1) % n), normal(i));
                    discs.push(Disc { c: v[i], r: grow });
                    breaks.push(vec![angle_of(before), angle_of(after)]);
                    let (a, b) = (v[i], v[(i + 1) % n]);
                    offset_edges.push(([a[0] + grow * after[0], a[1] + grow * after[1]], [b[0] + grow * after[0], b[1] + grow * after[1]]));
                }
            }
        }
    }
    // Crossings of each disc with the other discs and the offset edges.
    for i in 0..discs.len() {
        let d = discs[i];
        for (j, e) in discs.iter().enumerate() {
            if i == j {
                continue;
            }
            let (dx, dy) = (e.c[0] - d.c[0], e.c[1] - d.c[1]);
            let dist = crate::geometry::norm2(dx, dy);
            if dist <= 0.0 || dist >= d.r + e.r || dist <= (d.r - e.r).abs() {
                continue;
            }
            let base = dy.atan2(dx);
            let half = ((d.r * d.r + dist * dist - e.r * e.r) / (2.0 * d.r * dist)).clamp(-1.0, 1.0).acos();
            breaks[i].push((base + half).rem_euclid(TAU));
            breaks[i].push((base - half).rem_euclid(TAU));
        }
        for &(a, b) in &offset_edges {
            // |a + t(b − a) − c|² = r², t ∈ [0, 1].
            let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
            let (fx, fy) = (a[0] - d.c[0], a[1] - d.c[1]);
            let qa = ex * ex + ey * ey;
            let qb = 2.0 * (fx * ex + fy * ey);
            let qc = fx * fx + fy * fy - d.r * d.r;
            let disc = qb * qb - 4.0 * qa * qc;
            if qa <= 0.0 || disc < 0.0 {
                continue;
            }
            for t in [(-qb - disc.sqrt()) / (2.0 * qa), (-qb + disc.sqrt()) / (2.0 * qa)] {
                if (0.0..=1.0).contains(&t) {
                    breaks[i].push(angle_of([fx + t * ex, fy + t * ey]));
                }
            }
        }
    }
    let mut points: Vec<Point> = Vec::new();
    for (i, b) in breaks.iter().enumerate() {
        points.extend(b.iter().map(|&angle| Point { disc: i, angle }));
    }
    // Nodes: 2·point + direction (0 counter-clockwise, 1 clockwise), then the start and the goal.
    let mut adjacency: Vec<Vec<(usize, f64, Edge)>> = Vec::new();
    // Tangent segments between discs.
    let mut segments: Vec<Segment> = Vec::new();
    for i in 0..discs.len() {
        for j in i + 1..discs.len() {
            let (d1, d2) = (discs[i], discs[j]);
            let (dx, dy) = (d2.c[0] - d1.c[0], d2.c[1] - d1.c[1]);
            let dist = crate::geometry::norm2(dx, dy);
            if dist <= 0.0 {
                continue;
            }
            let (ux, uy) = (dx / dist, dy / dist);
            for s in [1.0, -1.0] {
                let r = (d1.r - s * d2.r) / dist;
                if r.abs() > 1.0 {
                    continue;
                }
                let q = (1.0 - r * r).max(0.0).sqrt();
                for k in [1.0, -1.0] {
                    let n = [r * ux - k * q * uy, r * uy + k * q * ux];
                    let p1 = [d1.c[0] + d1.r * n[0], d1.c[1] + d1.r * n[1]];
                    let p2 = [d2.c[0] + s * d2.r * n[0], d2.c[1] + s * d2.r * n[1]];
                    if scene.segment_free(p1, p2) {
                        segments.push((p1, Some(i), p2, Some(j)));
                    }
                }
            }
        }
    }
    // Tangents from the end points.
    for (end, p) in [(0usize, start), (1, goal)] {
        for (i, d) in discs.iter().enumerate() {
            let (dx, dy) = (p[0] - d.c[0], p[1] - d.c[1]);
            let dist = crate::geometry::norm2(dx, dy);
            if dist <= d.r * (1.0 + 1e-12) {
                continue;
            }
            let base = dy.atan2(dx);
            let alpha = (d.r / dist).clamp(-1.0, 1.0).acos();
            for a in [base + alpha, base - alpha] {
                let t = on(d, a);
                if scene.segment_free(p, t) {
                    if end == 0 {
                        segments.push((p, None, t, Some(i)));
                    } else {
                        segments.push((t, Some(i), p, None));
                    }
                }
            }
        }
    }
    // Points of the segments' ends.
    let mut seg_points: Vec<(Option<usize>, Option<usize>)> = Vec::new();
    for &(p1, i1, p2, i2) in &segments {
        let mut id = |p: [f64; 2], disc: Option<usize>| {
            disc.map(|i| {
                points.push(Point { disc: i, angle: angle_of([p[0] - discs[i].c[0], p[1] - discs[i].c[1]]) });
                points.len() - 1
            })
        };
        let a = id(p1, i1);
        let b = id(p2, i2);
        seg_points.push((a, b));
    }
    let (source, target) = (2 * points.len(), 2 * points.len() + 1);
    adjacency.resize(2 * points.len() + 2, Vec::new());
    let position = |k: usize| on(&discs[points[k].disc], points[k].angle);
    // The direction of travel around a disc at `p` moving along `t`: counter-clockwise when the
    // centre is on the left.
    let direction = |t: [f64; 2], p: [f64; 2], c: [f64; 2]| if cross(t, [c[0] - p[0], c[1] - p[1]]) > 0.0 { 0 } else { 1 };
    for (&(p1, i1, p2, i2), &(a, b)) in segments.iter().zip(&seg_points) {
        let t = [p2[0] - p1[0], p2[1] - p1[1]];
        let len = crate::geometry::norm2(t[0], t[1]);
        let back = [-t[0], -t[1]];
        match (a, b) {
            (Some(a), Some(b)) => {
                let (c1, c2) = (discs[i1.unwrap_or(0)].c, discs[i2.unwrap_or(0)].c);
                let (o1, o2) = (direction(t, p1, c1), direction(t, p2, c2));
                adjacency[2 * a + o1].push((2 * b + o2, len, Edge::Line));
                let (r1, r2) = (direction(back, p1, c1), direction(back, p2, c2));
                adjacency[2 * b + r2].push((2 * a + r1, len, Edge::Line));
            }
            (None, Some(b)) => {
                let o = direction(t, p2, discs[i2.unwrap_or(0)].c);
                adjacency[source].push((2 * b + o, len, Edge::Line));
            }
            (Some(a), None) => {
                let o = direction(t, p1, discs[i1.unwrap_or(0)].c);
                adjacency[2 * a + o].push((target, len, Edge::Line));
            }
            (None, None) => {}
        }
    }
    if scene.segment_free(start, goal) {
        adjacency[source].push((target, super::distance(&start, &goal), Edge::Line));
    }
    // Arcs between consecutive points of each disc.
    let mut by_disc: Vec<Vec<usize>> = vec![Vec::new(); discs.len()];
    for (k, p) in points.iter().enumerate() {
        by_disc[p.disc].push(k);
    }
    for (i, list) in by_disc.iter_mut().enumerate() {
        if list.len() < 2 {
            continue;
        }
        list.sort_by(|a, b| points[*a].angle.total_cmp(&points[*b].angle));
        let d = discs[i];
        for w in 0..list.len() {
            let (a, b) = (list[w], list[(w + 1) % list.len()]);
            let mut sweep = points[b].angle - points[a].angle;
            if w + 1 == list.len() {
                sweep += TAU;
            }
            let sweep = sweep.max(0.0);
            if !scene.point_free(on(&d, points[a].angle + 0.5 * sweep)) {
                continue;
            }
            let len = d.r * sweep;
            adjacency[2 * a].push((2 * b, len, Edge::Arc { disc: i, from: points[a].angle, sweep }));
            adjacency[2 * b + 1].push((2 * a + 1, len, Edge::Arc { disc: i, from: points[b].angle, sweep: -sweep }));
        }
    }
    let found = pathfinding::prelude::dijkstra(
        &source,
        |&u| adjacency[u].iter().map(|&(v, c, _)| (v, Cost(c))).collect::<Vec<_>>(),
        |&u| u == target,
    );
    let Some((nodes, Cost(length))) = found else {
        return Err(NoRoute::Separated);
    };
    let node_point = |u: usize| {
        if u == source {
            start
        } else if u == target {
            goal
        } else {
            position(u / 2)
        }
    };
    for turn in [MAX_TURN, MAX_TURN / 4.0, MAX_TURN / 16.0] {
        let mut poly: Vec<Vec<f64>> = vec![start.to_vec()];
        for w in nodes.windows(2) {
            let (u, v) = (w[0], w[1]);
            let edge = adjacency[u].iter().filter(|e| e.0 == v).min_by(|x, y| x.1.total_cmp(&y.1)).map(|e| e.2).unwrap_or(Edge::Line);
            match edge {
                Edge::Line => poly.push(node_point(v).to_vec()),
                Edge::Arc { disc, from, sweep } => {
                    let d = discs[disc];
                    let m = (sweep.abs() / turn).ceil().max(1.0) as usize;
                    let phi = sweep / m as f64;
                    let outer = Disc { c: d.c, r: d.r / (0.5 * phi).cos() };
                    for k in 0..m {
                        poly.push(on(&outer, from + (k as f64 + 0.5) * phi).to_vec());
                    }
                    poly.push(node_point(v).to_vec());
                }
            }
        }
        poly.dedup();
        let kept = polyline_clearance(obstacles, &poly);
        if kept >= clearance - scene.tolerance || turn < MAX_TURN / 8.0 {
            return Ok(Route { points: poly, length, clearance, kept, method: Method::TangentGraph });
        }
    }
    unreachable!("the last turn returns")
}
