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

impl Shape {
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
    /// `p.len()` must equal [`Shape::dim`].
    pub fn signed_distance(&self, p: &[f64]) -> f64 {
        self.signed_distance_grad(p, None)
    }

    /// Signed distance, and its gradient with respect to `p` written into `grad` when given.
    ///
    /// Where the distance is not differentiable (a ball's centre, a box's medial axis) the
    /// gradient is a valid one-sided choice with norm ≤ 1 (zero at a ball's centre).
    pub fn signed_distance_grad(&self, p: &[f64], grad: Option<&mut [f64]>) -> f64 {
        match self {
            Shape::Ball { center, radius } if p.len() == 2 && center.len() == 2 => {
                // The planar disc, unrolled: the simulator's hot path.
                let (dx, dy) = (p[0] - center[0], p[1] - center[1]);
                let norm = (dx * dx + dy * dy).sqrt();
                if let Some(g) = grad {
                    if norm > 0.0 {
                        g[0] = dx / norm;
                        g[1] = dy / norm;
                    } else {
                        g[0] = 0.0;
                        g[1] = 0.0;
                    }
                }
                norm - radius
            }
            Shape::Ball { center, radius } => {
                let mut norm2 = 0.0;
                for (pi, ci) in p.iter().zip(center) {
                    norm2 += (pi - ci) * (pi - ci);
                }
                let norm = norm2.sqrt();
                if let Some(g) = grad {
                    for i in 0..p.len() {
                        g[i] = if norm > 0.0 { (p[i] - center[i]) / norm } else { 0.0 };
                    }
                }
                norm - radius
            }
            Shape::Box { lo, hi } => box_sd(lo, hi, p, grad, false).0,
            Shape::Polygon { vertices } => polygon_sd(vertices, p, grad, false).0,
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
            Shape::Box { lo, hi } => box_sd(lo, hi, p, None, true).1,
            Shape::Polygon { vertices } => polygon_sd(vertices, p, None, true).1,
        }
    }

    /// The largest value of `−sd` over the shape (the depth of its deepest point): the radius
    /// of a ball, half the smallest side of a box, the inradius-like Chebyshev depth of a polygon
    /// (approximated by the best vertex-free interior sample; exact for boxes and balls).
    pub fn max_depth(&self) -> f64 {
        match self {
            Shape::Ball { radius, .. } => *radius,
            Shape::Box { lo, hi } => lo.iter().zip(hi).map(|(l, h)| 0.5 * (h - l)).fold(f64::INFINITY, f64::min),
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
                let depth = |q: [f64; 2]| -polygon_sd(vertices, &q, None, false).0;
                const H: f64 = std::f64::consts::FRAC_1_SQRT_2;
                let mut best = depth(c);
                let mut step = vertices.iter().map(|v| ((v[0] - c[0]).powi(2) + (v[1] - c[1]).powi(2)).sqrt()).fold(0.0, f64::max);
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

/// Signed distance to an axis-aligned box (exact Euclidean), with its gradient into `grad` and,
/// when `want_piece`, the active [`Piece`] (otherwise a placeholder).
fn box_sd(lo: &[f64], hi: &[f64], p: &[f64], grad: Option<&mut [f64]>, want_piece: bool) -> (f64, Piece) {
    let n = p.len();
    // q_i = |p_i − centre_i| − half_i: positive components are outside along axis i.
    let mut outside2 = 0.0;
    let mut inside_max = f64::NEG_INFINITY;
    let mut inside_axis = 0;
    let mut outside_axes = 0;
    let mut outside_axis = 0;
    let mut q = [0.0f64; 3];
    let mut sign = [0.0f64; 3];
    for i in 0..n {
        let c = 0.5 * (lo[i] + hi[i]);
        let h = 0.5 * (hi[i] - lo[i]);
        let d = p[i] - c;
        sign[i] = if d >= 0.0 { 1.0 } else { -1.0 };
        q[i] = d.abs() - h;
        if q[i] > 0.0 {
            outside2 += q[i] * q[i];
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
    // A face: sd = sign_i (p_i − c_i) − h_i.
    let face = |i: usize| {
        let c = 0.5 * (lo[i] + hi[i]);
        let h = 0.5 * (hi[i] - lo[i]);
        let mut normal = [0.0; 3];
        normal[i] = sign[i];
        Piece::Linear { normal, offset: -sign[i] * c - h }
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
                    center[i] = 0.5 * (lo[i] + hi[i]) + sign[i] * 0.5 * (hi[i] - lo[i]);
                }
            }
            Piece::Norm { center, mask, radius: 0.0 }
        }
    };
    let piece = if want_piece { piece() } else { NO_PIECE };
    if outside2 > 0.0 {
        let dist = outside2.sqrt();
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

/// Signed distance to a convex counter-clockwise polygon (exact Euclidean), with its gradient
/// into `grad` and, when `want_piece`, the active [`Piece`] (otherwise a placeholder): the edge
/// of largest depth inside (or on the boundary), the nearest edge when the nearest point is
/// inside it, else the nearest vertex.
fn polygon_sd(vertices: &[[f64; 2]], p: &[f64], grad: Option<&mut [f64]>, want_piece: bool) -> (f64, Piece) {
    let n = vertices.len();
    let (px, py) = (p[0], p[1]);
    let mut inside = true;
    let mut best_edge_depth = f64::NEG_INFINITY;
    let mut best_normal = [0.0, 0.0];
    let mut best_edge = 0;
    let mut closest2 = f64::INFINITY;
    let mut closest = [0.0, 0.0];
    let mut closest_edge = 0;
    let mut closest_t = 0.0;
    for i in 0..n {
        let a = vertices[i];
        let b = vertices[(i + 1) % n];
        let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
        let len = (ex * ex + ey * ey).sqrt();
        // Outward normal of a counter-clockwise edge.
        let (nx, ny) = (ey / len, -ex / len);
        let s = nx * (px - a[0]) + ny * (py - a[1]);
        if s > 0.0 {
            inside = false;
        }
        if s > best_edge_depth {
            best_edge_depth = s;
            best_normal = [nx, ny];
            best_edge = i;
        }
        let t = (((px - a[0]) * ex + (py - a[1]) * ey) / (len * len)).clamp(0.0, 1.0);
        let c = [a[0] + t * ex, a[1] + t * ey];
        let d2 = (px - c[0]).powi(2) + (py - c[1]).powi(2);
        if d2 < closest2 {
            closest2 = d2;
            closest = c;
            closest_edge = i;
            closest_t = t;
        }
    }
    let piece = || {
        let edge = |i: usize| {
            let a = vertices[i];
            let b = vertices[(i + 1) % n];
            let (ex, ey) = (b[0] - a[0], b[1] - a[1]);
            let len = (ex * ex + ey * ey).sqrt();
            let (nx, ny) = (ey / len, -ex / len);
            Piece::Linear { normal: [nx, ny, 0.0], offset: -(nx * a[0] + ny * a[1]) }
        };
        if inside || closest2 == 0.0 {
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
        let dist = closest2.sqrt();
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

/// Whether `vertices` form a strictly convex polygon, and in which orientation.
///
/// Returns `Some(true)` for counter-clockwise, `Some(false)` for clockwise, `None` when the
/// polygon is not strictly convex (a reflex or straight angle, repeated vertices, or
/// self-intersection).
pub fn convex_orientation(vertices: &[[f64; 2]]) -> Option<bool> {
    let n = vertices.len();
    if n < 3 {
        return None;
    }
    let mut sign = 0.0f64;
    let mut winding = 0.0;
    for i in 0..n {
        let a = vertices[i];
        let b = vertices[(i + 1) % n];
        let c = vertices[(i + 2) % n];
        let cross = (b[0] - a[0]) * (c[1] - b[1]) - (b[1] - a[1]) * (c[0] - b[0]);
        if cross == 0.0 || !cross.is_finite() {
            return None;
        }
        if sign == 0.0 {
            sign = cross.signum();
        } else if cross.signum() != sign {
            return None;
        }
        // Sum of exterior angles: ±2π for a simple convex polygon, a multiple for a star.
        let e1 = (b[1] - a[1]).atan2(b[0] - a[0]);
        let e2 = (c[1] - b[1]).atan2(c[0] - b[0]);
        let mut turn = e2 - e1;
        while turn > std::f64::consts::PI {
            turn -= 2.0 * std::f64::consts::PI;
        }
        while turn < -std::f64::consts::PI {
            turn += 2.0 * std::f64::consts::PI;
        }
        winding += turn;
    }
    if (winding.abs() - 2.0 * std::f64::consts::PI).abs() > 1e-6 {
        return None;
    }
    Some(sign > 0.0)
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
