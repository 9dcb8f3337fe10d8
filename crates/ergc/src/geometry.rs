//! Shapes and their signed distance functions.
//!
//! Every shape's [`Shape::signed_distance`] is positive outside, negative inside and zero on the
//! boundary; it is the exact Euclidean signed distance, so `‖∇sd‖ = 1` wherever it is
//! differentiable. Region predicates use `in(R) = −sd`, obstacle barriers use `sd`.

use serde::Serialize;

/// A region's shape in 2-D or 3-D.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "shape", rename_all = "snake_case")]
pub enum Shape {
    /// A disc (2-D `circle`) or a ball (3-D `ball`). Invariant: `radius > 0`.
    Ball {
        /// Centre, length 2 or 3.
        center: Vec<f64>,
        /// Radius, > 0.
        radius: f64,
    },
    /// An axis-aligned box. Invariant: `lo[i] < hi[i]`, same length 2 or 3.
    Box {
        /// Lower corner.
        lo: Vec<f64>,
        /// Upper corner.
        hi: Vec<f64>,
    },
    /// A convex polygon in 2-D. Invariant: ≥ 3 vertices, counter-clockwise, strictly convex
    /// (no repeated or collinear consecutive vertices).
    Polygon {
        /// Vertices in counter-clockwise order.
        vertices: Vec<[f64; 2]>,
    },
}

/// The radius of a point given as a shape, m (absolute): a ball this small is the point to
/// every distance the compiler takes (its signed distance is the distance to the centre less
/// 1 nm).
pub const POINT_RADIUS: f64 = 1e-9;

impl Shape {
    /// The point `center` as a shape: a ball of [`POINT_RADIUS`].
    pub fn point(center: Vec<f64>) -> Shape {
        Shape::Ball { center, radius: POINT_RADIUS }
    }

    /// The dimension of the space the shape lives in.
    pub fn dim(&self) -> usize {
        match self {
            Shape::Ball { center, .. } => center.len(),
            Shape::Box { lo, .. } => lo.len(),
            Shape::Polygon { .. } => 2,
        }
    }

    /// Signed distance from `p` to the shape's boundary: positive outside, negative inside.
    ///
    /// `p.len()` must equal [`Shape::dim`]. See [`Shape::signed_distance_grad`] for how overflow
    /// is avoided.
    pub fn signed_distance(&self, p: &[f64]) -> f64 {
        self.signed_distance_grad(p, None)
    }

    /// Signed distance, and its gradient with respect to `p` written into `grad` when given.
    ///
    /// Where the distance is not differentiable (a ball's centre, a box's medial axis) the
    /// gradient is a valid one-sided choice with norm ≤ 1 (zero at a ball's centre).
    ///
    /// No intermediate overflows or underflows for finite `p` and shape data: Euclidean norms
    /// are taken with [`norm2`] / [`norm3`] (no squares of large or tiny numbers), and when a
    /// coordinate difference itself overflows (coordinates beyond `f64::MAX / 2` in magnitude of
    /// opposite sign) the distance is recomputed on the half-scaled problem,
    /// `sd_S(p) = 2 · sd_{S/2}(p/2)` (halving is exact). The result is therefore the correctly
    /// computed distance to within a few ulps whenever it is representable, and `±∞` only when
    /// `|sd| > f64::MAX`; a caller must treat a non-finite distance as unknown, never as "far
    /// from every obstacle".
    pub fn signed_distance_grad(&self, p: &[f64], mut grad: Option<&mut [f64]>) -> f64 {
        let d = self.scaled_distance(p, grad.as_deref_mut(), 1.0);
        if d.is_finite() || !p.iter().all(|v| v.is_finite()) {
            return d;
        }
        2.0 * self.scaled_distance(p, grad, 0.5)
    }

    /// `sd_{sS}(s p)` for the scale `s` (1 or ½): every coordinate of `p` and of the shape is
    /// multiplied by `s` as it is read (exact for powers of two), so the shape is not copied.
    fn scaled_distance(&self, p: &[f64], grad: Option<&mut [f64]>, s: f64) -> f64 {
        match self {
            Shape::Ball { center, radius } if p.len() == 2 && center.len() == 2 => {
                // The planar disc, unrolled: the simulator's hot path.
                let (dx, dy) = (p[0] * s - center[0] * s, p[1] * s - center[1] * s);
                let norm = norm2(dx, dy);
                if let Some(g) = grad {
                    if norm > 0.0 {
                        g[0] = dx / norm;
                        g[1] = dy / norm;
                    } else {
                        g[0] = 0.0;
                        g[1] = 0.0;
                    }
                }
                norm - radius * s
            }
            Shape::Ball { center, radius } => {
                let mut d = [0.0f64; 3];
                for ((di, pi), ci) in d.iter_mut().zip(p).zip(center) {
                    *di = pi * s - ci * s;
                }
                let norm = norm3(d[0], d[1], d[2]);
                if let Some(g) = grad {
                    for (gi, di) in g.iter_mut().zip(&d).take(p.len()) {
                        *gi = if norm > 0.0 { di / norm } else { 0.0 };
                    }
                }
                norm - radius * s
            }
            Shape::Box { lo, hi } => box_sd(lo, hi, p, grad, s, false).0,
            Shape::Polygon { vertices } => polygon_sd(vertices, p, grad, s, false).0,
        }
    }

    /// The smooth piece of the signed distance active at `p` (see [`Piece`]): the case split
    /// of [`Shape::signed_distance_grad`] itself, so the piece's value and gradient at `p` are
    /// the signed distance and its gradient there. The HOCBF's Taylor jets and the tuner's
    /// Hessians differentiate this piece.
    pub fn piece(&self, p: &[f64]) -> Piece {
        match self {
            Shape::Ball { center, radius } => {
                let mut c = [0.0; 3];
                let mut mask = [false; 3];
                for i in 0..p.len().min(3) {
                    c[i] = center[i];
                    mask[i] = true;
                }
                Piece::Norm { center: c, mask, radius: *radius }
            }
            Shape::Box { lo, hi } => box_sd(lo, hi, p, None, 1.0, true).1,
            Shape::Polygon { vertices } => polygon_sd(vertices, p, None, 1.0, true).1,
        }
    }

    /// The largest value of `−sd` over the shape (the depth of its deepest point): the radius
    /// of a ball, half the smallest side of a box, the inradius-like Chebyshev depth of a polygon
    /// (approximated by the best vertex-free interior sample; exact for boxes and balls).
    pub fn max_depth(&self) -> f64 {
        match self {
            Shape::Ball { radius, .. } => *radius,
            Shape::Box { lo, hi } => lo.iter().zip(hi).map(|(l, h)| 0.5 * h - 0.5 * l).fold(f64::INFINITY, f64::min),
            Shape::Polygon { vertices } => {
                // The Chebyshev centre of a convex polygon maximises min_i (o_i − n_iᵀp); the
                // depth is concave, so a few rounds of a shrinking pattern search from the
                // centroid find it to a relative precision of ~1e-9.
                let n = vertices.len() as f64;
                let mut c = [0.0, 0.0];
                for v in vertices {
                    c[0] += v[0] / n;
                    c[1] += v[1] / n;
                }
                let depth = |q: [f64; 2]| -self.signed_distance(&q);
                const H: f64 = std::f64::consts::FRAC_1_SQRT_2;
                let mut best = depth(c);
                // The farthest vertex from the centroid, from halves (a difference of two
                // coordinates may overflow), capped so the halving below terminates.
                let mut step = vertices
                    .iter()
                    .map(|v| 2.0 * norm2(0.5 * v[0] - 0.5 * c[0], 0.5 * v[1] - 0.5 * c[1]))
                    .fold(0.0, f64::max)
                    .min(f64::MAX);
                while step > 1e-10 * (1.0 + best.abs()) {
                    let mut moved = false;
                    for (dx, dy) in [(1.0, 0.0), (-1.0, 0.0), (0.0, 1.0), (0.0, -1.0), (H, H), (-H, H), (H, -H), (-H, -H)] {
                        let q = [c[0] + step * dx, c[1] + step * dy];
                        let d = depth(q);
                        if d > best {
                            best = d;
                            c = q;
                            moved = true;
                        }
                    }
                    if !moved {
                        step *= 0.5;
                    }
                }
                best
            }
        }
    }

    /// An axis-aligned bounding box `(lo, hi)` of the shape.
    pub fn bounds(&self) -> (Vec<f64>, Vec<f64>) {
        match self {
            Shape::Ball { center, radius } => (center.iter().map(|c| c - radius).collect(), center.iter().map(|c| c + radius).collect()),
            Shape::Box { lo, hi } => (lo.clone(), hi.clone()),
            Shape::Polygon { vertices } => {
                let mut lo = vec![f64::INFINITY; 2];
                let mut hi = vec![f64::NEG_INFINITY; 2];
                for v in vertices {
                    for i in 0..2 {
                        lo[i] = lo[i].min(v[i]);
                        hi[i] = hi[i].max(v[i]);
                    }
                }
                (lo, hi)
            }
        }
    }
}

/// The smooth piece of a signed distance that is active at a point: `sd = nᵀp + offset`
/// (a box face, a polygon edge, or any point inside a box or polygon, where sd is the largest
/// of the affine face distances), or `sd = ‖mask ∘ (p − c)‖ − radius` (a ball; a box edge or
/// corner, whose norm runs over the axes on which p is outside; a polygon vertex).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Piece {
    /// A box face or a polygon edge (outside its end points) or inside a box or polygon.
    Linear {
        /// n.
        normal: [f64; 3],
        /// offset.
        offset: f64,
    },
    /// A ball, a box edge or corner, a polygon vertex.
    Norm {
        /// c (only the masked axes matter).
        center: [f64; 3],
        /// The axes in the norm.
        mask: [bool; 3],
        /// radius.
        radius: f64,
    },
}

impl Piece {
    /// `∇² sd(p)` of the piece, row-major `p × p` into `out` (`p = p.len()`): 0 for a linear
    /// piece; `(S − u uᵀ)/r` for a norm piece, with `e = mask ∘ (p − c)`, `r = ‖e‖`, `u = e/r`
    /// and S the diagonal of the mask (0 at the centre, where the distance has no Hessian).
    pub fn hessian(&self, p: &[f64], out: &mut [f64]) {
        let n = p.len().min(3);
        out[..n * n].iter_mut().for_each(|v| *v = 0.0);
        if let Piece::Norm { center, mask, .. } = self {
            let mut e = [0.0f64; 3];
            for i in 0..n {
                if mask[i] {
                    e[i] = p[i] - center[i];
                }
            }
            let r = (0..n).map(|i| e[i] * e[i]).sum::<f64>().sqrt();
            if r > 0.0 {
                for i in 0..n {
                    for j in 0..n {
                        let s = if i == j && mask[i] { 1.0 } else { 0.0 };
                        out[i * n + j] = (s - (e[i] / r) * (e[j] / r)) / r;
                    }
                }
            }
        }
    }
}

/// `‖(x, y)‖₂`, without overflow or underflow: `√(x² + y²)` when the sum of squares is a
/// normal, finite number (then it is accurate to about 1 ulp), otherwise [`f64::hypot`] (which
/// scales). `∞` if either is infinite, NaN if either is NaN and neither infinite.
#[inline]
pub fn norm2(x: f64, y: f64) -> f64 {
    let s = x * x + y * y;
    if s.is_finite() && s >= SQUARES_SAFE_MIN {
        s.sqrt()
    } else {
        x.hypot(y)
    }
}

/// `‖(x, y, z)‖₂`, without overflow or underflow: as [`norm2`], with the fallback
/// `hypot(hypot(x, y), z)`.
#[inline]
pub fn norm3(x: f64, y: f64, z: f64) -> f64 {
    let s = x * x + y * y + z * z;
    if s.is_finite() && s >= SQUARES_SAFE_MIN {
        s.sqrt()
    } else {
        x.hypot(y).hypot(z)
    }
}

/// Below this a sum of squares may hold an underflowed (subnormal or zero) square:
/// `f64::MIN_POSITIVE / ε = 2⁻⁹⁷⁰`. At or above it the largest square is normal and any
/// underflowed one is below `ε` relative to the sum.
const SQUARES_SAFE_MIN: f64 = f64::MIN_POSITIVE / f64::EPSILON;

/// Signed distance to an axis-aligned box (exact Euclidean), every coordinate scaled by `s`,
/// with its gradient into `grad` and, when `want_piece` (at `s = 1`), the active [`Piece`]
/// (otherwise a placeholder).
fn box_sd(lo: &[f64], hi: &[f64], p: &[f64], grad: Option<&mut [f64]>, s: f64, want_piece: bool) -> (f64, Piece) {
    let n = p.len();
    // q_i = |p_i − centre_i| − half_i: positive components are outside along axis i.
    let mut outside = [0.0f64; 3];
    let mut inside_max = f64::NEG_INFINITY;
    let mut inside_axis = 0;
    let mut outside_axes = 0;
    let mut outside_axis = 0;
    let mut q = [0.0f64; 3];
    let mut sign = [0.0f64; 3];
    for i in 0..n {
        let (l, h, x) = (lo[i] * s, hi[i] * s, p[i] * s);
        // q_i = |p_i − c_i| − half_i = max(p_i − hi_i, lo_i − p_i), taken in the second form:
        // one rounding from the data, where the first loses ulp(c_i) to cancellation (a 2·10¹⁵
        // box rounds its centre to 1/16). An overflowing difference is the caller's half-scale
        // retry.
        let (above, below) = (x - h, l - x);
        sign[i] = if above >= below { 1.0 } else { -1.0 };
        q[i] = above.max(below);
        if q[i] > 0.0 {
            outside[i] = q[i];
            if outside_axes == 0 {
                outside_axis = i;
            }
            outside_axes += 1;
        }
        if q[i] > inside_max {
            inside_max = q[i];
            inside_axis = i;
        }
    }
    // A face: sd = sign_i (p_i − c_i) − h_i, that is p_i − hi_i or lo_i − p_i (exact offsets).
    let face = |i: usize| {
        let mut normal = [0.0; 3];
        normal[i] = sign[i];
        Piece::Linear { normal, offset: if sign[i] > 0.0 { -hi[i] } else { lo[i] } }
    };
    let piece = || match outside_axes {
        0 => face(inside_axis),
        1 => face(outside_axis),
        _ => {
            // An edge or corner: the distance to the nearest corner over the outside axes.
            let mut center = [0.0; 3];
            let mut mask = [false; 3];
            for i in 0..n {
                if q[i] > 0.0 {
                    mask[i] = true;
                    center[i] = if sign[i] > 0.0 { hi[i] } else { lo[i] };
                }
            }
            Piece::Norm { center, mask, radius: 0.0 }
        }
    };
    let piece = if want_piece { piece() } else { NO_PIECE };
    if outside.iter().any(|o| *o > 0.0) {
        let dist = norm3(outside[0], outside[1], outside[2]);
        if let Some(g) = grad {
            for i in 0..n {
                g[i] = if q[i] > 0.0 { sign[i] * q[i] / dist } else { 0.0 };
            }
        }
        (dist, piece)
    } else {
        if let Some(g) = grad {
            for (i, gi) in g.iter_mut().enumerate().take(n) {
                *gi = if i == inside_axis { sign[i] } else { 0.0 };
            }
        }
        (inside_max, piece)
    }
}

/// What [`box_sd`] and [`polygon_sd`] return as the piece when none is asked for.
const NO_PIECE: Piece = Piece::Linear { normal: [0.0; 3], offset: 0.0 };

/// Signed distance to a convex counter-clockwise polygon (exact Euclidean), every coordinate
/// scaled by `s`, with its gradient into `grad` and, when `want_piece` (at `s = 1`), the active
/// [`Piece`] (otherwise a placeholder): the edge of largest depth inside (or on the boundary),
/// the nearest edge when the nearest point is inside it, else the nearest vertex. Edge
/// directions are normalised before any product, so no square of a coordinate is formed.
fn polygon_sd(vertices: &[[f64; 2]], p: &[f64], grad: Option<&mut [f64]>, s: f64, want_piece: bool) -> (f64, Piece) {
    let n = vertices.len();
    let (px, py) = (p[0] * s, p[1] * s);
    let mut inside = true;
    let mut best_edge_depth = f64::NEG_INFINITY;
    let mut best_normal = [0.0, 0.0];
    let mut best_edge = 0;
    let mut closest_dist = f64::INFINITY;
    let mut closest = [0.0, 0.0];
    let mut closest_edge = 0;
    let mut closest_t = 0.0;
    // An overflowed edge or offset makes every later product meaningless: the result is then
    // NaN, and the caller recomputes on the half-scaled problem (where none can overflow).
    let mut finite = true;
    for i in 0..n {
        let a = [vertices[i][0] * s, vertices[i][1] * s];
        let b = [vertices[(i + 1) % n][0] * s, vertices[(i + 1) % n][1] * s];
        let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
        let len = norm2(ex, ey);
        // Unit direction and outward normal of a counter-clockwise edge.
        let (ux, uy) = (ex / len, ey / len);
        let (nx, ny) = (uy, -ux);
        let (wx, wy) = (px - a[0], py - a[1]);
        finite &= len.is_finite() && wx.is_finite() && wy.is_finite();
        let depth = nx * wx + ny * wy;
        if depth > 0.0 {
            inside = false;
        }
        if depth > best_edge_depth {
            best_edge_depth = depth;
            best_normal = [nx, ny];
            best_edge = i;
        }
        // The closest point of the edge: a + t·e, t = clamp((w·u)/len, 0, 1).
        let t = ((wx * ux + wy * uy) / len).clamp(0.0, 1.0);
        let c = [a[0] + t * ex, a[1] + t * ey];
        let d = norm2(px - c[0], py - c[1]);
        if d < closest_dist {
            closest_dist = d;
            closest = c;
            closest_edge = i;
            closest_t = t;
        }
    }
    if !finite {
        return (f64::NAN, NO_PIECE);
    }
    let piece = || {
        let edge = |i: usize| {
            let a = vertices[i];
            let b = vertices[(i + 1) % n];
            let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
            let len = norm2(ex, ey);
            let (nx, ny) = (ey / len, -ex / len);
            Piece::Linear { normal: [nx, ny, 0.0], offset: -(nx * a[0] + ny * a[1]) }
        };
        if inside || closest_dist == 0.0 {
            edge(best_edge)
        } else if closest_t > 0.0 && closest_t < 1.0 {
            edge(closest_edge)
        } else {
            let v = if closest_t <= 0.0 { vertices[closest_edge] } else { vertices[(closest_edge + 1) % n] };
            Piece::Norm { center: [v[0], v[1], 0.0], mask: [true, true, false], radius: 0.0 }
        }
    };
    let piece = if want_piece { piece() } else { NO_PIECE };
    if inside {
        if let Some(g) = grad {
            g[0] = best_normal[0];
            g[1] = best_normal[1];
        }
        (best_edge_depth, piece)
    } else {
        let dist = closest_dist;
        if let Some(g) = grad {
            if dist > 0.0 {
                g[0] = (px - closest[0]) / dist;
                g[1] = (py - closest[1]) / dist;
            } else {
                g[0] = best_normal[0];
                g[1] = best_normal[1];
            }
        }
        (dist, piece)
    }
}

/// Why a vertex list is not a strictly convex polygon (see [`convexity`]). Vertex indices are
/// 0-based positions in the list.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum PolygonDefect {
    /// Fewer than three vertices.
    TooFewVertices,
    /// Vertex `index` equals the vertex before it (for `index = 0`: the last vertex repeats
    /// the first, closing the polygon by hand).
    RepeatedVertex {
        /// The repeated vertex's second occurrence (0 when it is the first, repeated last).
        index: usize,
    },
    /// Vertex `index` lies on the straight line through its two neighbours.
    CollinearVertex {
        /// The vertex.
        index: usize,
        /// `true` when it lies between them (a vertex in the middle of an edge), `false` when
        /// the boundary turns back on itself there (a spike of zero width).
        between: bool,
    },
    /// The boundary turns the other way at vertex `index` than at the first vertex: the
    /// polygon is concave there.
    Reflex {
        /// The vertex.
        index: usize,
    },
    /// Every turn has the same sign but the boundary winds around more than once (a star).
    SelfIntersecting,
}

/// Whether `vertices` form a strictly convex polygon: `Ok(true)` for counter-clockwise order,
/// `Ok(false)` for clockwise, otherwise the first defect found, in the order of
/// [`PolygonDefect`]'s variants (so a repeated vertex is reported as such, not as a straight or
/// reflex angle).
///
/// The turn at vertex `b` (between `a` before it and `c` after it) is the sign of
/// `(b − a) × (c − b)`; strictly convex means every turn is non-zero with the same sign and
/// the exterior angles sum to `±2π`. The cross products are taken on the vertices scaled by a
/// power of two (exact) so that the largest coordinate is about 1: no product overflows or
/// underflows for polygons with coordinates anywhere in the range of `f64`.
pub fn convexity(vertices: &[[f64; 2]]) -> Result<bool, PolygonDefect> {
    let n = vertices.len();
    if n < 3 {
        return Err(PolygonDefect::TooFewVertices);
    }
    for i in 0..n {
        if vertices[i] == vertices[(i + n - 1) % n] {
            return Err(PolygonDefect::RepeatedVertex { index: i });
        }
    }
    let largest = vertices.iter().flatten().fold(0.0f64, |m, v| m.max(v.abs()));
    // 2^-k with 2^(k−1) < largest ≤ 2^k, k clamped so the factor stays a finite power of two.
    let k = largest.log2().ceil().clamp(-1000.0, 1023.0) as i32;
    let scale = 2f64.powi(-k);
    let at = |i: usize| {
        let v = vertices[i % n];
        [v[0] * scale, v[1] * scale]
    };
    let mut crosses = Vec::with_capacity(n);
    let mut winding = 0.0;
    let mut area2 = 0.0;
    for i in 0..n {
        let (a, b, c) = (at(i + n - 1), at(i), at(i + 1));
        let (e1, e2) = ([b[0] - a[0], b[1] - a[1]], [c[0] - b[0], c[1] - b[1]]);
        let cross = e1[0] * e2[1] - e1[1] * e2[0];
        if cross == 0.0 || !cross.is_finite() {
            let between = e1[0] * e2[0] + e1[1] * e2[1] > 0.0;
            return Err(PolygonDefect::CollinearVertex { index: i, between });
        }
        crosses.push(cross);
        area2 += b[0] * c[1] - c[0] * b[1];
        // Sum of exterior angles: ±2π for a simple convex polygon, a multiple for a star.
        let mut turn = e2[1].atan2(e2[0]) - e1[1].atan2(e1[0]);
        while turn > std::f64::consts::PI {
            turn -= 2.0 * std::f64::consts::PI;
        }
        while turn < -std::f64::consts::PI {
            turn += 2.0 * std::f64::consts::PI;
        }
        winding += turn;
    }
    // The orientation is the sign of the (shoelace) area, so the vertices reported as reflex
    // are the ones turning against it, whichever vertex comes first.
    let sign = if area2 != 0.0 { area2.signum() } else { crosses[0].signum() };
    if let Some(index) = crosses.iter().position(|c| c.signum() != sign) {
        return Err(PolygonDefect::Reflex { index });
    }
    if (winding.abs() - 2.0 * std::f64::consts::PI).abs() > 1e-6 {
        return Err(PolygonDefect::SelfIntersecting);
    }
    Ok(sign > 0.0)
}

/// Whether `vertices` form a strictly convex polygon, and in which orientation: `Some(true)`
/// for counter-clockwise, `Some(false)` for clockwise, `None` when [`convexity`] finds a defect.
pub fn convex_orientation(vertices: &[[f64; 2]]) -> Option<bool> {
    convexity(vertices).ok()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn numeric_grad(shape: &Shape, p: &[f64]) -> Vec<f64> {
        let h = 1e-6;
        (0..p.len())
            .map(|i| {
                let mut a = p.to_vec();
                let mut b = p.to_vec();
                a[i] += h;
                b[i] -= h;
                (shape.signed_distance(&a) - shape.signed_distance(&b)) / (2.0 * h)
            })
            .collect()
    }

    #[test]
    fn hand_computed_distances() {
        let disc = Shape::Ball { center: vec![1.0, 1.0], radius: 0.5 };
        assert!((disc.signed_distance(&[1.0, 3.0]) - 1.5).abs() < 1e-15);
        assert!((disc.signed_distance(&[1.0, 1.0]) + 0.5).abs() < 1e-15);
        let b = Shape::Box { lo: vec![0.0, 0.0], hi: vec![2.0, 1.0] };
        assert!((b.signed_distance(&[3.0, 2.0]) - 2f64.sqrt()).abs() < 1e-15);
        assert!((b.signed_distance(&[1.0, 0.25]) + 0.25).abs() < 1e-15);
        assert!((b.signed_distance(&[1.0, -0.5]) - 0.5).abs() < 1e-15);
        let tri = Shape::Polygon { vertices: vec![[0.0, 0.0], [2.0, 0.0], [0.0, 2.0]] };
        assert!((tri.signed_distance(&[-1.0, -1.0]) - 2f64.sqrt()).abs() < 1e-15);
        assert!((tri.signed_distance(&[0.5, 0.25]) + 0.25).abs() < 1e-15);
        assert!((tri.signed_distance(&[2.0, 2.0]) - 2f64.sqrt()).abs() < 1e-12);
        let b3 = Shape::Box { lo: vec![0.0; 3], hi: vec![1.0; 3] };
        assert!((b3.signed_distance(&[0.5, 0.5, 0.5]) + 0.5).abs() < 1e-15);
        assert!((b3.max_depth() - 0.5).abs() < 1e-15);
        assert!((tri.max_depth() - (2.0 - 2f64.sqrt())).abs() < 1e-8);
    }

    #[test]
    fn convexity_and_orientation() {
        assert_eq!(convex_orientation(&[[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]), Some(true));
        assert_eq!(convex_orientation(&[[0.0, 0.0], [0.0, 1.0], [1.0, 0.0]]), Some(false));
        let dart = [[0.0, 0.0], [2.0, 1.0], [0.0, 2.0], [1.0, 1.0]];
        assert_eq!(convex_orientation(&dart), None);
        let collinear = [[0.0, 0.0], [1.0, 0.0], [2.0, 0.0], [0.0, 1.0]];
        assert_eq!(convex_orientation(&collinear), None);
        // A pentagram has every turn the same sign but winds twice.
        let star: Vec<[f64; 2]> = (0..5)
            .map(|k| {
                let a = std::f64::consts::PI / 2.0 + 4.0 * std::f64::consts::PI * k as f64 / 5.0;
                [a.cos(), a.sin()]
            })
            .collect();
        assert_eq!(convex_orientation(&star), None);
    }

    #[test]
    fn distances_of_huge_and_tiny_shapes_do_not_overflow() {
        // The squared distance 4e308 overflows; the distance 2e154 does not.
        let rock = Shape::Ball { center: vec![2e154, 0.0], radius: 3e154 };
        assert!((rock.signed_distance(&[0.0, 0.0]) + 1e154).abs() <= 1e139, "{}", rock.signed_distance(&[0.0, 0.0]));
        let ball = Shape::Ball { center: vec![2e154, 0.0, 1.0], radius: 3e154 };
        assert!((ball.signed_distance(&[0.0, 0.0, 1.0]) + 1e154).abs() <= 1e139);
        // A coordinate difference that overflows (2e308): recomputed from halves.
        let far = Shape::Ball { center: vec![-1e308, 0.0], radius: 1e308 };
        let d = far.signed_distance(&[1e308, 0.0]);
        assert!((d - 1e308).abs() <= 1e293, "{d}");
        let mut g = [0.0; 2];
        far.signed_distance_grad(&[1e308, 1e308], Some(&mut g));
        assert!((g[0] - 2.0 / 5f64.sqrt()).abs() < 1e-12 && (g[1] - 1.0 / 5f64.sqrt()).abs() < 1e-12, "{g:?}");
        // Beyond f64: the true distance 3.4e308 − 1 is not representable, so it is +∞, never finite-and-wrong.
        let beyond = Shape::Ball { center: vec![-1.7e308, 0.0], radius: 1.0 };
        assert_eq!(beyond.signed_distance(&[1.7e308, 0.0]), f64::INFINITY);
        // Tiny: the squares underflow to 0, the distance does not.
        let speck = Shape::Ball { center: vec![0.0, 0.0], radius: 1e-300 };
        let mut g = [0.0; 2];
        let d = speck.signed_distance_grad(&[3e-300, 4e-300], Some(&mut g));
        assert!((d - 4e-300).abs() <= 1e-314, "{d:e}");
        assert!((g[0] - 0.6).abs() < 1e-15 && (g[1] - 0.8).abs() < 1e-15, "{g:?}");
        // Boxes: the centre and half-widths of a box wider than f64::MAX.
        let slab = Shape::Box { lo: vec![-1.5e308, -1.0], hi: vec![1.5e308, 1.0] };
        assert_eq!(slab.signed_distance(&[0.0, 5.0]), 4.0);
        assert_eq!(slab.signed_distance(&[0.0, 0.5]), -0.5);
        assert_eq!(slab.max_depth(), 1.0);
        let cube = Shape::Box { lo: vec![1e200; 3], hi: vec![3e200; 3] };
        assert!((cube.signed_distance(&[0.0; 3]) - 3f64.sqrt() * 1e200).abs() <= 1e186);
        // A polygon of 1e300-sized edges, and one near f64::MAX.
        let tri = Shape::Polygon { vertices: vec![[0.0, 0.0], [2e300, 0.0], [0.0, 2e300]] };
        assert!((tri.signed_distance(&[-1e300, -1e300]) - 2f64.sqrt() * 1e300).abs() <= 1e286);
        assert!((tri.max_depth() - (2.0 - 2f64.sqrt()) * 1e300).abs() <= 1e292, "{}", tri.max_depth());
        let wide = Shape::Polygon { vertices: vec![[-1.5e308, -1.0], [1.5e308, -1.0], [0.0, 1.0]] };
        assert!((wide.signed_distance(&[0.0, -2.0]) - 1.0).abs() < 1e-12, "{}", wide.signed_distance(&[0.0, -2.0]));
        assert_eq!(convex_orientation(&[[-1.5e308, -1.0], [1.5e308, -1.0], [0.0, 1.0]]), Some(true));
        assert_eq!(convex_orientation(&[[0.0, 0.0], [1e-310, 0.0], [0.0, 1e-310]]), Some(true));
    }

    #[test]
    fn a_huge_box_keeps_its_centimetres() {
        // 1 cm inside the top face of a 2·10¹⁵ m wall: |p − c| − half rounded the centre to
        // 1/16 and gave +0.0625 (outside); the face distances are exact.
        let wall = Shape::Box { lo: vec![-1e15, -1e15], hi: vec![1e15, 0.05] };
        assert_eq!(wall.signed_distance(&[0.0, 0.04]), 0.04 - 0.05);
        assert_eq!(wall.signed_distance(&[0.0, 0.06]), 0.06 - 0.05);
        assert_eq!(wall.signed_distance(&[3.0, 0.05]), 0.0);
        let mut g = [0.0; 2];
        wall.signed_distance_grad(&[0.0, 0.04], Some(&mut g));
        assert_eq!(g, [0.0, 1.0]);
        // The active piece is the same face, with an exact offset.
        match wall.piece(&[0.0, 0.04]) {
            Piece::Linear { normal, offset } => assert_eq!((normal[1], offset), (1.0, -0.05)),
            other => panic!("{other:?}"),
        }
    }

    /// `m · 2^e` for a double of bounded range (`boxed`), exactly in integers.
    fn parts(x: f64) -> (i128, i32) {
        if x == 0.0 {
            return (0, 0);
        }
        let bits = x.to_bits();
        let exponent = ((bits >> 52) & 0x7ff) as i32;
        let mantissa = (bits & ((1u64 << 52) - 1)) | (1u64 << 52);
        let zeros = mantissa.trailing_zeros();
        ((if x < 0.0 { -1 } else { 1 }) * (mantissa >> zeros) as i128, exponent - 1075 + zeros as i32)
    }

    /// `x · 2^64` as an integer: exact for the numbers below, whose lowest bit is at 2^−50 or
    /// above and which are below 2^58.
    fn fixed(x: f64) -> i128 {
        let (m, e) = parts(x);
        assert!((-64..60).contains(&e), "{x:e}");
        m << (e + 64)
    }

    fn boxed() -> impl Strategy<Value = f64> {
        (-(1i64 << 20)..(1i64 << 20), -30i32..36).prop_map(|(k, q)| k as f64 * 2f64.powi(q))
    }

    proptest! {
        /// Inside a box, and outside it along one axis, the signed distance is
        /// `max_i max(p_i − hi_i, lo_i − p_i)` = `max_i |p_i − c_i| − half_i`, computed here
        /// exactly in integers (at 2^−64) on boxes from
        /// 10⁻⁹ to 10¹⁸ wide and points near their faces: the result is that value rounded once.
        #[test]
        fn box_distance_is_the_exact_value_rounded_once(
            lo in prop::array::uniform3(boxed()),
            width in prop::array::uniform3(boxed()),
            near in prop::array::uniform3(boxed()),
            face in prop::array::uniform3(0usize..3),
            dim in 2usize..4,
        ) {
            let hi: Vec<f64> = (0..dim).map(|i| lo[i] + width[i].abs().max(2f64.powi(-30))).collect();
            prop_assume!((0..dim).all(|i| hi[i] > lo[i] && (hi[i] - lo[i]) == width[i].abs().max(2f64.powi(-30))));
            // Each coordinate near a face (or the centre), offset by a small number.
            let p: Vec<f64> = (0..dim)
                .map(|i| match face[i] {
                    0 => lo[i] + near[i] * 2f64.powi(-20),
                    1 => hi[i] + near[i] * 2f64.powi(-20),
                    _ => 0.5 * lo[i] + 0.5 * hi[i] + near[i],
                })
                .collect();
            let shape = Shape::Box { lo: lo[..dim].to_vec(), hi: hi.clone() };
            let d = shape.signed_distance(&p);
            // Exact: 2·(|p − c| − half) = |2p − lo − hi| − (hi − lo), in units of 2^−64.
            let q: Vec<i128> = (0..dim).map(|i| {
                let (p2, l, h) = (2 * fixed(p[i]), fixed(lo[i]), fixed(hi[i]));
                (p2 - l - h).abs() - (h - l)
            }).collect();
            let outside = q.iter().filter(|&&x| x > 0).count();
            if outside <= 1 {
                let max = *q.iter().max().unwrap();
                // max / 2 in units of 2^−64: round once (i128 → f64 is to nearest, even).
                let expected = (max as f64) * 2f64.powi(-65);
                prop_assert_eq!(d, expected, "p {:?} box {:?}..{:?}", p, &lo[..dim], hi);
            } else {
                let exact = q.iter().filter(|&&x| x > 0).map(|&x| (x as f64 * 2f64.powi(-65)).powi(2)).sum::<f64>().sqrt();
                prop_assert!((d - exact).abs() <= 4.0 * f64::EPSILON * exact, "{d:e} vs {exact:e}");
            }
        }
    }

    #[test]
    fn polygon_defects_are_named() {
        use PolygonDefect::*;
        let square = [[1.0, 1.0], [3.0, 1.0], [3.0, 3.0], [1.0, 3.0]];
        assert_eq!(convexity(&square), Ok(true));
        assert_eq!(convexity(&square[..2]), Err(TooFewVertices));
        let closed = [[1.0, 1.0], [3.0, 1.0], [3.0, 3.0], [1.0, 3.0], [1.0, 1.0]];
        assert_eq!(convexity(&closed), Err(RepeatedVertex { index: 0 }));
        let doubled = [[1.0, 1.0], [3.0, 1.0], [3.0, 1.0], [3.0, 3.0], [1.0, 3.0]];
        assert_eq!(convexity(&doubled), Err(RepeatedVertex { index: 2 }));
        let mid_edge = [[1.0, 1.0], [2.0, 1.0], [3.0, 1.0], [3.0, 3.0], [1.0, 3.0]];
        assert_eq!(convexity(&mid_edge), Err(CollinearVertex { index: 1, between: true }));
        let spike = [[1.0, 1.0], [3.0, 1.0], [2.0, 1.0], [3.0, 3.0]];
        assert_eq!(convexity(&spike), Err(CollinearVertex { index: 1, between: false }));
        // The L-shape: the reflex corner (2, 2) is vertex 3, whichever vertex the list starts at.
        let l_shape = [[1.0, 1.0], [3.0, 1.0], [3.0, 2.0], [2.0, 2.0], [2.0, 3.0], [1.0, 3.0]];
        assert_eq!(convexity(&l_shape), Err(Reflex { index: 3 }));
        let mut rotated = l_shape;
        rotated.rotate_left(3);
        assert_eq!(convexity(&rotated), Err(Reflex { index: 0 }));
        let star: Vec<[f64; 2]> = (0..5)
            .map(|k| {
                let a = std::f64::consts::PI / 2.0 + 4.0 * std::f64::consts::PI * k as f64 / 5.0;
                [a.cos(), a.sin()]
            })
            .collect();
        assert_eq!(convexity(&star), Err(SelfIntersecting));
    }

    fn shapes() -> impl Strategy<Value = Shape> {
        prop_oneof![
            (-5.0..5.0f64, -5.0..5.0f64, 0.1..3.0f64).prop_map(|(x, y, r)| Shape::Ball { center: vec![x, y], radius: r }),
            (-5.0..5.0f64, -5.0..5.0f64, 0.1..3.0f64, 0.1..3.0f64)
                .prop_map(|(x, y, w, h)| { Shape::Box { lo: vec![x, y], hi: vec![x + w, y + h] } }),
            (-5.0..5.0f64, -5.0..5.0f64, 0.5..3.0f64, 3usize..8).prop_map(|(x, y, r, n)| {
                let vertices = (0..n)
                    .map(|k| {
                        let a = 2.0 * std::f64::consts::PI * k as f64 / n as f64 + 0.3;
                        [x + r * a.cos(), y + r * a.sin()]
                    })
                    .collect();
                Shape::Polygon { vertices }
            }),
        ]
    }

    proptest! {
        /// The analytic gradient matches central differences away from kinks, and has norm 1.
        #[test]
        fn gradient_matches_finite_differences(shape in shapes(), x in -8.0..8.0f64, y in -8.0..8.0f64) {
            let p = [x, y];
            let mut g = [0.0; 2];
            let d = shape.signed_distance_grad(&p, Some(&mut g));
            let fd = numeric_grad(&shape, &p);
            let norm = (g[0] * g[0] + g[1] * g[1]).sqrt();
            prop_assert!((norm - 1.0).abs() < 1e-9 || d.abs() < 1e-9);
            // Finite differences straddle a kink with probability ~ h / feature size; accept
            // either a match or a point whose perturbation changes the active piece.
            let fd_norm = (fd[0] * fd[0] + fd[1] * fd[1]).sqrt();
            if (fd_norm - 1.0).abs() < 1e-4 {
                prop_assert!((g[0] - fd[0]).abs() < 1e-4 && (g[1] - fd[1]).abs() < 1e-4,
                    "grad {:?} fd {:?}", g, fd);
            }
        }

        /// Scaling the shape and the point by 2^k scales the distance by 2^k, from coordinates
        /// of 1e-270 to 1e271: no square of a coordinate overflows or underflows.
        #[test]
        fn distance_is_homogeneous_over_the_range_of_f64(shape in shapes(), x in -8.0..8.0f64, y in -8.0..8.0f64, k in -900i32..900) {
            let s = 2f64.powi(k);
            let scaled = match &shape {
                Shape::Ball { center, radius } => Shape::Ball { center: center.iter().map(|c| c * s).collect(), radius: radius * s },
                Shape::Box { lo, hi } => Shape::Box { lo: lo.iter().map(|c| c * s).collect(), hi: hi.iter().map(|c| c * s).collect() },
                Shape::Polygon { vertices } => Shape::Polygon { vertices: vertices.iter().map(|v| [v[0] * s, v[1] * s]).collect() },
            };
            let d = shape.signed_distance(&[x, y]);
            let ds = scaled.signed_distance(&[x * s, y * s]);
            prop_assert!((ds / s - d).abs() <= 1e-13 * d.abs().max(1.0), "{ds:e} vs {d:e} × 2^{k}");
            if let Shape::Polygon { vertices } = &scaled {
                prop_assert_eq!(convex_orientation(vertices), Some(true));
            }
        }

        /// The signed distance is 1-Lipschitz and a point moved along −∇sd by sd (outside)
        /// lands on the boundary.
        #[test]
        fn distance_is_lipschitz(shape in shapes(), a in prop::array::uniform2(-8.0..8.0f64), b in prop::array::uniform2(-8.0..8.0f64)) {
            let da = shape.signed_distance(&a);
            let db = shape.signed_distance(&b);
            let dist = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
            prop_assert!((da - db).abs() <= dist + 1e-12);
            if da > 1e-6 {
                let mut g = [0.0; 2];
                shape.signed_distance_grad(&a, Some(&mut g));
                let q = [a[0] - da * g[0], a[1] - da * g[1]];
                prop_assert!(shape.signed_distance(&q).abs() < 1e-9);
            }
        }
    }
}
