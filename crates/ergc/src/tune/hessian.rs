//! Second derivatives in g of the barriers the governor QP uses: the signed distance of each
//! shape and the smooth-min predicate functions h(g). The sensitivity of the QP data needs them
//! (the QP rows hold ∇sd(g) and ∇h(g), and g moves with θ).
//!
//! Rule at non-smooth points (the same one-sided choice as the gradients in
//! [`crate::geometry`]): the Hessian of the active branch. Inside a box or polygon sd is a
//! maximum of affine functions, so its Hessian is 0; outside it is the distance to the nearest
//! face, edge or vertex.

use crate::compile::{Atom, StateFunction};
use crate::geometry::Shape;
use crate::smooth::SmoothMin;

/// Largest output dimension (the geometry is 2-D or 3-D).
pub const MAX_P: usize = 3;

/// `∇² sd(p)` of `shape`, row-major `p × p` into `out` (which must hold `p·p` entries): the
/// Hessian of the piece active at p ([`Shape::piece`], [`crate::geometry::Piece::hessian`]).
///
/// Ball: `(I − n nᵀ)/‖p − c‖` (0 at the centre). Box outside: 0 on a face, `(S − n nᵀ)/d` on an
/// edge or corner (`S` the diagonal indicator of the axes on which p is outside: the curvature of
/// a cylinder or sphere). Polygon outside: `(I − n nᵀ)/d` when the nearest point is a vertex, 0
/// when it is inside an edge. Inside a box or polygon: 0.
pub fn signed_distance_hessian(shape: &Shape, p: &[f64], out: &mut [f64]) {
    shape.piece(p).hessian(p, out);
}

/// One atom's value, gradient (into `grad`) and Hessian (into `hess`, row-major).
fn atom_derivatives(atom: &Atom, g: &[f64], grad: &mut [f64], hess: &mut [f64]) -> f64 {
    let p = g.len();
    grad[..p].iter_mut().for_each(|v| *v = 0.0);
    hess[..p * p].iter_mut().for_each(|v| *v = 0.0);
    let value = atom.eval(g, Some((&mut grad[..p], 1.0)));
    if let Atom::Region { shape, negated, .. } = atom {
        signed_distance_hessian(shape, g, hess);
        if !*negated {
            hess[..p * p].iter_mut().for_each(|v| *v = -*v);
        }
    }
    value
}

/// `h(g)`, `∇h(g)` and `∇²h(g)` of a smooth-min predicate `h = smin_η(h_1, …, h_n)`:
/// `∇h = Σ w_j ∇h_j`, `∇²h = Σ w_j (∇²h_j − η ∇h_j ∇h_jᵀ) + η ∇h ∇hᵀ` with the softmax weights
/// of [`crate::smooth`]. With one atom, h is that atom.
pub fn state_function_derivatives(h: &StateFunction, g: &[f64], grad: &mut [f64], hess: &mut [f64]) -> f64 {
    let p = g.len();
    if h.atoms.len() == 1 {
        return atom_derivatives(&h.atoms[0], g, grad, hess);
    }
    let s = h.smooth_min(g);
    grad[..p].iter_mut().for_each(|v| *v = 0.0);
    hess[..p * p].iter_mut().for_each(|v| *v = 0.0);
    let mut ag = [0.0f64; MAX_P];
    let mut ah = [0.0f64; MAX_P * MAX_P];
    for a in &h.atoms {
        let hj = atom_derivatives(a, g, &mut ag, &mut ah);
        let w = s.weight(hj);
        SmoothMin::add_gradient(w, &ag[..p], &mut grad[..p]);
        s.add_hessian(w, &ag[..p], &ah[..p * p], &mut hess[..p * p]);
    }
    s.finish_hessian(&grad[..p], &mut hess[..p * p]);
    s.value()
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Central differences of the exact gradient.
    fn fd_hessian(shape: &Shape, p: &[f64]) -> Vec<f64> {
        let n = p.len();
        let eps = 1e-6;
        let mut out = vec![0.0; n * n];
        for j in 0..n {
            let mut a = p.to_vec();
            let mut b = p.to_vec();
            a[j] += eps;
            b[j] -= eps;
            let mut ga = vec![0.0; n];
            let mut gb = vec![0.0; n];
            shape.signed_distance_grad(&a, Some(&mut ga));
            shape.signed_distance_grad(&b, Some(&mut gb));
            for i in 0..n {
                out[i * n + j] = (ga[i] - gb[i]) / (2.0 * eps);
            }
        }
        out
    }

    #[test]
    fn hessians_match_differences_of_the_gradient() {
        let shapes = [
            (Shape::Ball { center: vec![1.0, -0.5], radius: 0.7 }, vec![vec![2.1, 0.3], vec![1.2, -0.4]]),
            (
                Shape::Box { lo: vec![0.0, 0.0, 0.0], hi: vec![1.0, 2.0, 3.0] },
                vec![vec![1.5, 2.5, 1.0], vec![1.5, 1.0, 1.0], vec![-0.5, 2.7, 3.4], vec![0.4, 1.1, 1.3]],
            ),
            (Shape::Polygon { vertices: vec![[0.0, 0.0], [2.0, 0.0], [1.0, 1.5]] }, vec![vec![2.5, -0.5], vec![1.0, -0.7], vec![1.0, 0.5]]),
        ];
        for (shape, points) in &shapes {
            for p in points {
                let n = p.len();
                let mut h = vec![0.0; n * n];
                signed_distance_hessian(shape, p, &mut h);
                let fd = fd_hessian(shape, p);
                for (a, b) in h.iter().zip(&fd) {
                    assert!((a - b).abs() < 1e-6, "{shape:?} at {p:?}: {h:?} vs {fd:?}");
                }
            }
        }
    }

    #[test]
    fn smooth_min_hessian_matches_differences() {
        let h = StateFunction {
            atoms: vec![
                Atom::Region {
                    name: "a".into(),
                    shape: Shape::Ball { center: vec![0.0, 0.0], radius: 2.0 },
                    negated: false,
                    strict: false,
                },
                Atom::Affine { coefficients: vec![0.3, -1.0], constant: 0.5, strict: false },
                Atom::Region { name: "b".into(), shape: Shape::Ball { center: vec![1.0, 1.0], radius: 0.5 }, negated: true, strict: true },
            ],
            eta: 2.0,
            h_max: 2.0,
        };
        let g = [0.4, -0.3];
        let mut grad = [0.0; 3];
        let mut hess = [0.0; 9];
        state_function_derivatives(&h, &g, &mut grad, &mut hess);
        let eps = 1e-6;
        for j in 0..2 {
            let mut a = g;
            let mut b = g;
            a[j] += eps;
            b[j] -= eps;
            let (mut ga, mut gb) = ([0.0; 2], [0.0; 2]);
            h.eval_grad(&a, &mut ga);
            h.eval_grad(&b, &mut gb);
            for i in 0..2 {
                let fd = (ga[i] - gb[i]) / (2.0 * eps);
                assert!((hess[i * 2 + j] - fd).abs() < 1e-6, "({i},{j}): {} vs {fd}", hess[i * 2 + j]);
            }
        }
        let mut g2 = [0.0; 2];
        h.eval_grad(&g, &mut g2);
        assert!((grad[0] - g2[0]).abs() < 1e-12 && (grad[1] - g2[1]).abs() < 1e-12);
    }
}
