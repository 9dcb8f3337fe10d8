//! A small dense semidefinite-program solver: primal log-barrier path following (Boyd &
//! Vandenberghe, *Convex Optimization*, §11.3 and §11.6), for the few-variable SDPs of the
//! controller design ([`crate::optimized_lyapunov`]).
//!
//! The problem is
//!
//! ```text
//! minimise cᵀy   subject to   F_k(y) = F_k,0 + Σ_a y_a F_k,a  ⪰ 0,   k = 1 … K,
//! ```
//!
//! with every `F_k,a` symmetric. Starting from a strictly feasible `y₀`, the method minimises
//! `s·cᵀy − Σ_k log det F_k(y)` by Newton's method for an increasing `s`; the minimiser `y*(s)`
//! is feasible and at most `m/s` above the optimum, `m = Σ_k dim F_k` (the matrices
//! `Z_k = F_k(y*(s))⁻¹/s` are dual feasible with exactly that duality gap). It stops when
//! `m/s ≤ tolerance · max(1, |cᵀy|)` and returns that bound as `gap` (exact for exact centring;
//! a centring that stalls in rounding is accepted as done, which makes it approximate).
//!
//! Why not Clarabel: its semidefinite cone needs a system BLAS/LAPACK, which a fresh machine
//! does not have; these problems have at most a few hundred variables and small blocks, where a
//! dense Newton barrier method with Cholesky factorisations (nalgebra's, which are sound) is
//! fast and exact enough. Every Newton system and every block is factored by Cholesky, never
//! by an eigen-decomposition.

use nalgebra::{DMatrix, DVector};

use crate::LinalgError;

/// One linear matrix inequality `F(y) = constant + Σ_a y_a coefficients[a] ⪰ 0`. Invariant: all
/// matrices are square, of one size, symmetric and finite; `coefficients[a]` is `None` when
/// variable `a` does not appear in this block.
#[derive(Clone, Debug)]
pub struct Lmi {
    /// `F_0`.
    pub constant: DMatrix<f64>,
    /// `F_a`, one per variable (`None`: zero).
    pub coefficients: Vec<Option<DMatrix<f64>>>,
}

impl Lmi {
    /// `F(y)`.
    pub fn at(&self, y: &DVector<f64>) -> DMatrix<f64> {
        let mut f = self.constant.clone();
        for (a, fa) in self.coefficients.iter().enumerate() {
            if let Some(fa) = fa {
                f += fa * y[a];
            }
        }
        f
    }
}

/// `minimise cost·y subject to every LMI`.
#[derive(Clone, Debug)]
pub struct Sdp {
    /// `c`.
    pub cost: DVector<f64>,
    /// The blocks `F_k(y) ⪰ 0`.
    pub lmis: Vec<Lmi>,
}

/// A solution of [`solve`].
#[derive(Clone, Debug, PartialEq)]
pub struct SdpSolution {
    /// The variables (strictly feasible).
    pub y: DVector<f64>,
    /// `cᵀy`.
    pub objective: f64,
    /// A bound on `cᵀy − optimum` (the duality gap `m/s`).
    pub gap: f64,
    /// Newton steps taken over all centring steps.
    pub newton_steps: usize,
}

/// Barrier-method settings.
#[derive(Clone, Copy, Debug)]
pub struct SdpOptions {
    /// Stop when the gap bound is below `tolerance · max(1, |cᵀy|)`.
    pub tolerance: f64,
    /// Factor by which `s` grows between centring steps.
    pub growth: f64,
    /// Newton steps allowed in all.
    pub max_newton_steps: usize,
    /// Newton steps per centring before it counts as done.
    pub max_centring_steps: usize,
}

impl Default for SdpOptions {
    fn default() -> Self {
        SdpOptions { tolerance: 1e-9, growth: 10.0, max_newton_steps: 2_000, max_centring_steps: 60 }
    }
}

/// `−Σ_k log det F_k(y)`, or `None` when some `F_k(y)` is not positive definite.
fn barrier(sdp: &Sdp, y: &DVector<f64>) -> Option<f64> {
    let mut value = 0.0;
    for lmi in &sdp.lmis {
        let chol = lmi.at(y).cholesky()?;
        let log_det: f64 = chol.l_dirty().diagonal().iter().map(|d| 2.0 * d.ln()).sum();
        if !log_det.is_finite() {
            return None;
        }
        value -= log_det;
    }
    Some(value)
}

/// Gradient and Hessian of the barrier at a strictly feasible `y`:
/// `∂_a φ = −Σ_k tr(F_k⁻¹ F_k,a)`, `∂_a∂_b φ = Σ_k tr(F_k⁻¹ F_k,a F_k⁻¹ F_k,b)`, from
/// `G_k,a = L_k⁻¹ F_k,a L_k⁻ᵀ` with `F_k = L_k L_kᵀ`: `tr(G_k,a)` and `⟨G_k,a, G_k,b⟩`.
fn derivatives(sdp: &Sdp, y: &DVector<f64>) -> Option<(DVector<f64>, DMatrix<f64>)> {
    let nv = y.len();
    let mut grad = DVector::zeros(nv);
    let mut hess = DMatrix::zeros(nv, nv);
    for lmi in &sdp.lmis {
        let chol = lmi.at(y).cholesky()?;
        let l = chol.l();
        let k = l.nrows();
        let used: Vec<usize> = (0..nv).filter(|a| lmi.coefficients[*a].is_some()).collect();
        // Columns: vec(G_a) for the variables this block uses.
        let mut g = DMatrix::zeros(k * k, used.len());
        for (col, &a) in used.iter().enumerate() {
            let fa = lmi.coefficients[a].as_ref()?;
            let left = l.solve_lower_triangular(fa)?;
            let ga = l.solve_lower_triangular(&left.transpose())?;
            grad[a] -= ga.trace();
            g.column_mut(col).copy_from_slice(ga.as_slice());
        }
        let block = g.transpose() * &g;
        for (i, &a) in used.iter().enumerate() {
            for (j, &b) in used.iter().enumerate() {
                hess[(a, b)] += block[(i, j)];
            }
        }
    }
    Some((grad, hess))
}

/// Solves `sdp` from the strictly feasible `start` (see the module documentation).
///
/// Errors: `start` not strictly feasible (`InvalidArgument`), shapes inconsistent
/// (`DimensionMismatch`), non-finite data (`NonFinite`), or no convergence within
/// `options.max_newton_steps` (`NoConvergence`, e.g. an unbounded problem).
pub fn solve(sdp: &Sdp, start: &DVector<f64>, options: &SdpOptions) -> Result<SdpSolution, LinalgError> {
    let nv = sdp.cost.len();
    if start.len() != nv {
        return Err(LinalgError::DimensionMismatch { what: "start", expected: (nv, 1), found: (start.len(), 1) });
    }
    if sdp.cost.iter().chain(start.iter()).any(|v| !v.is_finite()) {
        return Err(LinalgError::NonFinite { what: "sdp cost or start" });
    }
    let mut m = 0usize;
    for lmi in &sdp.lmis {
        let k = lmi.constant.nrows();
        if lmi.constant.ncols() != k || lmi.coefficients.len() != nv {
            return Err(LinalgError::DimensionMismatch { what: "lmi", expected: (k, k), found: lmi.constant.shape() });
        }
        for f in std::iter::once(&lmi.constant).chain(lmi.coefficients.iter().flatten()) {
            if f.shape() != (k, k) {
                return Err(LinalgError::DimensionMismatch { what: "lmi coefficient", expected: (k, k), found: f.shape() });
            }
            if f.iter().any(|v| !v.is_finite()) {
                return Err(LinalgError::NonFinite { what: "lmi coefficient" });
            }
        }
        m += k;
    }
    let mut y = start.clone();
    if barrier(sdp, &y).is_none() {
        return Err(LinalgError::InvalidArgument { what: "start (must be strictly feasible)" });
    }
    let infeasible_step = LinalgError::NoConvergence { what: "sdp barrier method", iterations: options.max_newton_steps };
    let mut s = 1.0;
    let mut steps = 0usize;
    loop {
        // Centring: minimise f(y) = s·cᵀy + φ(y) by damped Newton steps.
        let mut centring_steps = 0;
        loop {
            if steps >= options.max_newton_steps {
                return Err(infeasible_step);
            }
            steps += 1;
            centring_steps += 1;
            let (gphi, hess) = derivatives(sdp, &y).ok_or(LinalgError::NotPositiveDefinite { what: "sdp block" })?;
            let grad = &sdp.cost * s + gphi;
            // The Newton system, scaled by its diagonal (the variables can differ by many orders
            // of magnitude); a tiny ridge keeps a degenerate direction from stopping the solve.
            let d: DVector<f64> = hess.diagonal().map(|h| if h > 0.0 && h.is_finite() { 1.0 / h.sqrt() } else { 1.0 });
            let scaled = DMatrix::from_fn(nv, nv, |i, j| hess[(i, j)] * d[i] * d[j]) + DMatrix::identity(nv, nv) * 1e-13;
            let chol = scaled.cholesky().ok_or(LinalgError::NotPositiveDefinite { what: "sdp newton system" })?;
            let step = -chol.solve(&grad.component_mul(&d)).component_mul(&d);
            let decrement = -grad.dot(&step);
            if !decrement.is_finite() || y.amax() > 1e100 {
                // The iterates run away: the problem is unbounded below (or badly scaled).
                return Err(infeasible_step);
            }
            // λ²/2 bounds f(y) − min f: below 1e-7 the centring error is far under the gap.
            if decrement <= 2e-7 {
                break;
            }
            let f0 = s * sdp.cost.dot(&y) + barrier(sdp, &y).ok_or(LinalgError::NotPositiveDefinite { what: "sdp block" })?;
            let mut alpha = 1.0;
            let mut decrease = 0.0;
            for _ in 0..80 {
                let trial = &y + &step * alpha;
                if let Some(phi) = barrier(sdp, &trial) {
                    let f = s * sdp.cost.dot(&trial) + phi;
                    if f <= f0 - 0.25 * alpha * decrement && f < f0 {
                        y = trial;
                        decrease = f0 - f;
                        break;
                    }
                }
                alpha *= 0.5;
            }
            // No real decrease along the Newton direction (rounding, or an ill-conditioned
            // Hessian near the boundary), or a long centring: y is as centred as this
            // precision allows, and the next s continues from it. The gap bound is then
            // approximate, which the callers (who verify their solution) tolerate.
            if decrease <= 1e-12 * f0.abs().max(1.0) || centring_steps >= options.max_centring_steps {
                break;
            }
        }
        let objective = sdp.cost.dot(&y);
        let gap = m as f64 / s;
        if gap <= options.tolerance * objective.abs().max(1.0) {
            return Ok(SdpSolution { y, objective, gap, newton_steps: steps });
        }
        s *= options.growth;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scalar(v: f64) -> DMatrix<f64> {
        DMatrix::from_element(1, 1, v)
    }

    /// An LP as an SDP of 1×1 blocks: min x + y s.t. x ≥ 1, y ≥ 2, x + y ≤ 10 → 3.
    #[test]
    fn a_linear_program_in_scalar_blocks() {
        let lmi = |c: f64, a: f64, b: f64| Lmi { constant: scalar(c), coefficients: vec![Some(scalar(a)), Some(scalar(b))] };
        let sdp =
            Sdp { cost: DVector::from_vec(vec![1.0, 1.0]), lmis: vec![lmi(-1.0, 1.0, 0.0), lmi(-2.0, 0.0, 1.0), lmi(10.0, -1.0, -1.0)] };
        let sol = solve(&sdp, &DVector::from_vec(vec![3.0, 3.0]), &SdpOptions::default()).unwrap();
        assert!((sol.objective - 3.0).abs() < 1e-7, "{sol:?}");
        assert!(sol.gap < 1e-8);
    }

    /// The largest eigenvalue as an SDP: min t s.t. tI − A ⪰ 0 gives λ_max(A).
    #[test]
    fn the_largest_eigenvalue_of_a_symmetric_matrix() {
        let a = DMatrix::from_row_slice(3, 3, &[2.0, 1.0, 0.0, 1.0, 3.0, 1.0, 0.0, 1.0, 4.0]);
        let sdp = Sdp {
            cost: DVector::from_vec(vec![1.0]),
            lmis: vec![Lmi { constant: -a.clone(), coefficients: vec![Some(DMatrix::identity(3, 3))] }],
        };
        let sol = solve(&sdp, &DVector::from_vec(vec![10.0]), &SdpOptions::default()).unwrap();
        // λ_max = 3 + √3 for this tridiagonal matrix.
        assert!((sol.objective - (3.0 + 3f64.sqrt())).abs() < 1e-7, "{sol:?}");
    }

    #[test]
    fn an_infeasible_start_is_refused() {
        let sdp =
            Sdp { cost: DVector::from_vec(vec![1.0]), lmis: vec![Lmi { constant: scalar(-1.0), coefficients: vec![Some(scalar(1.0))] }] };
        assert!(matches!(solve(&sdp, &DVector::from_vec(vec![0.5]), &SdpOptions::default()), Err(LinalgError::InvalidArgument { .. })));
    }

    #[test]
    fn an_unbounded_problem_does_not_converge() {
        // min x s.t. x ≤ 1 (unbounded below): the barrier method runs away and stops.
        let sdp =
            Sdp { cost: DVector::from_vec(vec![1.0]), lmis: vec![Lmi { constant: scalar(1.0), coefficients: vec![Some(scalar(-1.0))] }] };
        let options = SdpOptions { max_newton_steps: 200, ..SdpOptions::default() };
        assert!(matches!(solve(&sdp, &DVector::from_vec(vec![0.0]), &options), Err(LinalgError::NoConvergence { .. })));
    }
}
