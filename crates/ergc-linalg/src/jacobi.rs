//! Jacobi methods: a one-sided (Hestenes) SVD, used instead of `nalgebra::SVD`, and a cyclic
//! Jacobi symmetric eigensolver, used instead of `nalgebra::SymmetricEigen`.
//!
//! Why not nalgebra's: on some well-conditioned inputs `nalgebra::SVD::try_new(m, true, true,
//! f64::EPSILON, _)` (0.34.2) returns factors whose product differs from `m` by ~1e-3 (see the
//! regression test below, found by the CARE property test); the wrong factors produced a
//! non-stabilising Riccati "solution". One-sided Jacobi is short, has no such failure mode, and
//! computes small singular values to high relative accuracy. Cost `O(sweeps · m n²)`, fine for
//! the small matrices here.

use nalgebra::{DMatrix, DVector};

use super::LinalgError;

/// Maximum number of Jacobi sweeps (convergence is quadratic; ~10 are typical).
const MAX_SWEEPS: usize = 80;

/// A thin singular value decomposition `M = U diag(σ) Vᵀ`.
#[derive(Clone, Debug)]
pub(super) struct Svd {
    /// `rows × k`, `k = min(rows, cols)`: orthonormal columns where `σ_i > 0`; a column with
    /// `σ_i = 0` may be zero.
    pub u: DMatrix<f64>,
    /// Singular values in decreasing order, length `k`.
    pub sigma: Vec<f64>,
    /// `cols × k`: orthonormal columns where `σ_i > 0` (all of them when `rows ≥ cols`); a
    /// column with `σ_i = 0` may be zero.
    pub v: DMatrix<f64>,
}

impl Svd {
    /// Number of singular values strictly above `tol`.
    pub fn rank(&self, tol: f64) -> usize {
        self.sigma.iter().filter(|s| **s > tol).count()
    }

    /// The minimum-norm least-squares solution `V Σ⁺ Uᵀ b`, treating `σ_i ≤ tol` as zero.
    pub fn solve(&self, b: &DMatrix<f64>, tol: f64) -> DMatrix<f64> {
        let utb = self.u.transpose() * b;
        let mut scaled = DMatrix::zeros(self.sigma.len(), b.ncols());
        for (i, s) in self.sigma.iter().enumerate() {
            if *s > tol {
                scaled.row_mut(i).copy_from(&(utb.row(i) / *s));
            }
        }
        &self.v * scaled
    }
}

/// The thin SVD of `m` by one-sided Jacobi rotations on the columns of `m` (or of `mᵀ` when `m`
/// is wide), until every column pair is orthogonal to `|u_pᵀu_q| ≤ √rows · ε ‖u_p‖ ‖u_q‖`.
/// Columns whose norm falls below `ε ‖m‖_F` are left alone and reported as `σ = 0` with a
/// zero `u` column (their direction is rounding noise), so singular values below `ε ‖m‖_F`
/// are not resolved — below any rank tolerance used here.
///
/// Errors: non-finite input; no convergence within [`MAX_SWEEPS`] sweeps.
pub(super) fn svd(what: &'static str, m: &DMatrix<f64>) -> Result<Svd, LinalgError> {
    super::check_finite(what, m)?;
    if m.nrows() < m.ncols() {
        let t = svd(what, &m.transpose())?;
        return Ok(Svd { u: t.v, sigma: t.sigma, v: t.u });
    }
    let (rows, cols) = m.shape();
    // Scale to unit max-abs so squared norms neither overflow nor underflow.
    let scale = super::max_abs(m);
    if cols == 0 || scale == 0.0 {
        return Ok(Svd { u: DMatrix::zeros(rows, cols), sigma: vec![0.0; cols], v: DMatrix::identity(cols, cols) });
    }
    let mut w = m / scale;
    let mut v = DMatrix::<f64>::identity(cols, cols);
    // Orthogonality tolerance (LAPACK dgesvj uses √rows · ε) and the squared norm below which
    // a column is numerically zero (its direction is rounding noise and cannot converge).
    let tol = (rows as f64).sqrt() * f64::EPSILON;
    let negligible = (f64::EPSILON * w.norm()).powi(2);
    let mut converged = false;
    for _ in 0..MAX_SWEEPS {
        let mut rotated = false;
        for p in 0..cols {
            for q in (p + 1)..cols {
                let alpha = w.column(p).norm_squared();
                let beta = w.column(q).norm_squared();
                let gamma = w.column(p).dot(&w.column(q));
                if alpha <= negligible || beta <= negligible || gamma.abs() <= tol * (alpha * beta).sqrt() {
                    continue;
                }
                rotated = true;
                let zeta = (beta - alpha) / (2.0 * gamma);
                let t = zeta.signum() / (zeta.abs() + (1.0 + zeta * zeta).sqrt());
                let c = 1.0 / (1.0 + t * t).sqrt();
                let s = c * t;
                rotate_columns(&mut w, p, q, c, s);
                rotate_columns(&mut v, p, q, c, s);
            }
        }
        if !rotated {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(LinalgError::NoConvergence { what, iterations: MAX_SWEEPS });
    }
    let norms: Vec<f64> = (0..cols).map(|j| w.column(j).norm()).collect();
    let mut order: Vec<usize> = (0..cols).collect();
    order.sort_by(|&i, &j| norms[j].total_cmp(&norms[i]));
    let mut u = DMatrix::zeros(rows, cols);
    let mut v_sorted = DMatrix::zeros(cols, cols);
    let mut sigma = Vec::with_capacity(cols);
    for (k, &j) in order.iter().enumerate() {
        let s = if norms[j] * norms[j] > negligible { norms[j] } else { 0.0 };
        if s > 0.0 {
            u.column_mut(k).copy_from(&(w.column(j) / s));
        }
        v_sorted.column_mut(k).copy_from(&v.column(j));
        sigma.push(s * scale);
    }
    Ok(Svd { u, sigma, v: v_sorted })
}

/// The eigenvalues of the symmetric part `(M + Mᵀ)/2` of a square `m`, in increasing order, by
/// cyclic Jacobi rotations until every off-diagonal entry satisfies
/// `|a_pq| ≤ max(ε √|a_pp a_qq|, ε ‖M‖_F)`. Each eigenvalue is then within about
/// `n ε ‖M‖_F` of the exact one (Weyl).
///
/// Errors: non-finite input; no convergence within [`MAX_SWEEPS`] sweeps.
pub(super) fn symmetric_eigenvalues(what: &'static str, m: &DMatrix<f64>) -> Result<DVector<f64>, LinalgError> {
    Ok(jacobi_eigen(what, m, false)?.values)
}

/// A symmetric eigendecomposition `(M + Mᵀ)/2 = V diag(λ) Vᵀ`.
#[derive(Clone, Debug, PartialEq)]
pub struct SymmetricEigen {
    /// The eigenvalues λ, in increasing order.
    pub values: DVector<f64>,
    /// Orthonormal eigenvectors, column `i` for `values[i]` (the identity when not asked for).
    pub vectors: DMatrix<f64>,
}

/// The eigenvalues and orthonormal eigenvectors of the symmetric part `(M + Mᵀ)/2` of a square
/// `m`, by the cyclic Jacobi method (rotations until every off-diagonal entry is at rounding
/// level, as for the eigenvalues of [`kappa`](crate::kappa)): the product of the rotations is
/// `V`, orthogonal to rounding, and `V diag(λ) Vᵀ` recomposes the input to about `n ε ‖M‖_F`.
/// Used instead of `nalgebra::SymmetricEigen` (module docs).
///
/// Errors: `m` not square; non-finite input; no convergence within the sweep budget.
pub fn symmetric_eigen(m: &DMatrix<f64>) -> Result<SymmetricEigen, LinalgError> {
    super::check_square("m", m)?;
    jacobi_eigen("m", m, true)
}

fn jacobi_eigen(what: &'static str, m: &DMatrix<f64>, vectors: bool) -> Result<SymmetricEigen, LinalgError> {
    super::check_finite(what, m)?;
    let n = m.nrows();
    // Work on M / max|M| so that norms neither overflow nor underflow.
    let scale = super::max_abs(m);
    if n == 0 || scale == 0.0 {
        return Ok(SymmetricEigen { values: DVector::zeros(n), vectors: DMatrix::identity(n, n) });
    }
    let mut a = super::symmetrise(&(m / scale));
    let mut v = DMatrix::<f64>::identity(n, n);
    // Rotate a pair only while |a_pq| > ε √|a_pp a_qq| (Demmel–Veselić's relative criterion)
    // and |a_pq| > ε ‖M‖_F (below that it is at the level of the rounding noise each rotation
    // leaves behind, and cannot be driven lower).
    let floor = f64::EPSILON * a.norm();
    let mut converged = false;
    for _ in 0..MAX_SWEEPS {
        let mut rotated = false;
        for p in 0..n {
            for q in (p + 1)..n {
                let apq = a[(p, q)];
                if apq.abs() <= floor || apq.abs() <= f64::EPSILON * (a[(p, p)] * a[(q, q)]).abs().sqrt() {
                    continue;
                }
                rotated = true;
                // Rotation J with (JᵀAJ)_pq = 0 (Golub & Van Loan, Algorithm 8.5.1).
                let tau = (a[(q, q)] - a[(p, p)]) / (2.0 * apq);
                let t = if tau >= 0.0 { 1.0 / (tau + (1.0 + tau * tau).sqrt()) } else { -1.0 / (-tau + (1.0 + tau * tau).sqrt()) };
                let c = 1.0 / (1.0 + t * t).sqrt();
                let s = t * c;
                rotate_columns(&mut a, p, q, c, s);
                let (rp, rq) = (a.row(p).into_owned(), a.row(q).into_owned());
                a.row_mut(p).copy_from(&(&rp * c - &rq * s));
                a.row_mut(q).copy_from(&(&rp * s + &rq * c));
                if vectors {
                    rotate_columns(&mut v, p, q, c, s);
                }
            }
        }
        if !rotated {
            converged = true;
            break;
        }
    }
    if !converged {
        return Err(LinalgError::NoConvergence { what, iterations: MAX_SWEEPS });
    }
    let mut order: Vec<usize> = (0..n).collect();
    order.sort_by(|&i, &j| a[(i, i)].total_cmp(&a[(j, j)]));
    let values = DVector::from_iterator(n, order.iter().map(|&i| a[(i, i)] * scale));
    let vectors = if vectors { DMatrix::from_fn(n, n, |r, k| v[(r, order[k])]) } else { v };
    Ok(SymmetricEigen { values, vectors })
}

/// `[x_p, x_q] ← [c x_p − s x_q, s x_p + c x_q]`.
fn rotate_columns(x: &mut DMatrix<f64>, p: usize, q: usize, c: f64, s: f64) {
    for i in 0..x.nrows() {
        let (xp, xq) = (x[(i, p)], x[(i, q)]);
        x[(i, p)] = c * xp - s * xq;
        x[(i, q)] = s * xp + c * xq;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::max_abs;

    fn check(m: &DMatrix<f64>) -> Svd {
        let d = svd("test", m).unwrap();
        let k = m.nrows().min(m.ncols());
        assert_eq!(d.sigma.len(), k);
        let rec = &d.u * DMatrix::from_diagonal(&DVector::from_vec(d.sigma.clone())) * d.v.transpose();
        let err = max_abs(&(&rec - m));
        assert!(err <= 1e-14 * max_abs(m).max(1.0), "recomposition error {err:e}");
        let r = d.rank(0.0);
        for x in [&d.u, &d.v] {
            let x = x.columns(0, r);
            assert!(max_abs(&(x.transpose() * x - DMatrix::identity(r, r))) <= 1e-14);
        }
        for w in d.sigma.windows(2) {
            assert!(w[0] >= w[1]);
        }
        d
    }

    #[test]
    fn known_singular_values() {
        // diag(3, −2, 0) under a permutation: σ = 3, 2, 0.
        let m = DMatrix::from_row_slice(3, 3, &[0.0, -2.0, 0.0, 3.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let d = check(&m);
        assert_eq!(d.rank(1e-12), 2);
        assert!((d.sigma[0] - 3.0).abs() < 1e-15 && (d.sigma[1] - 2.0).abs() < 1e-15);
        assert_eq!(d.sigma[2], 0.0);
        // Wide and tall rank-one matrices.
        let r1 = DMatrix::from_fn(2, 5, |i, j| (i + 1) as f64 * (j as f64 - 2.0));
        assert_eq!(check(&r1).rank(1e-12), 1);
        assert_eq!(check(&r1.transpose()).rank(1e-12), 1);
        let z = check(&DMatrix::zeros(3, 2));
        assert_eq!(z.sigma, vec![0.0, 0.0]);
    }

    #[test]
    fn regression_nalgebra_svd_recomposition() {
        // The 12×6 matrix [W₁₂; W₂₂ + I] from a CARE sign-function solve on which
        // nalgebra 0.34.2's SVD::try_new(.., f64::EPSILON, ..) recomposes with error 6.4e-4.
        let data = [
            -0.05321206329699823,
            0.10575803470198492,
            0.1121670802386859,
            -0.11248361393814332,
            -0.06126585472114165,
            -0.061123593653565386,
            0.11123659219335535,
            0.22977479814499335,
            -0.3717167742695716,
            -0.19390799242009737,
            0.5408561981911735,
            0.7921829133957292,
            0.10575803470198473,
            -0.37731952283786013,
            -0.43864247003807005,
            0.2751706456028164,
            0.01715014548685221,
            0.13537983201045733,
            -0.36766299135837577,
            1.4868533624388607,
            -0.5759607852457252,
            -1.0163104041899103,
            0.815150658285898,
            0.4139865659233684,
            0.112167080238686,
            -0.43864247003806994,
            -0.589180843641935,
            0.22996654119262702,
            -0.18967678937572532,
            0.24122058474313005,
            -0.5152180455702606,
            0.10568224558190631,
            1.611448862270222,
            0.42584030132812145,
            -0.408953009324472,
            0.3581557380211682,
            -0.1124836139381433,
            0.27517064560281634,
            0.22996654119262688,
            -0.34864567391987245,
            -0.32169151248882555,
            -0.010444316477221511,
            0.294331574556814,
            -0.2172398703383976,
            -0.5338532967560379,
            0.030869930917617916,
            0.463953993003004,
            0.31101563021692624,
            -0.06126585472114136,
            0.0171501454868523,
            -0.18967678937572535,
            -0.32169151248882555,
            -0.6745841773289367,
            0.2305642135366635,
            0.02661041163273472,
            0.488821151234322,
            -0.534930396227836,
            -0.3395212129755951,
            0.915053200776467,
            0.4024956800410024,
            -0.061123593653565414,
            0.1353798320104574,
            0.24122058474313007,
            -0.010444316477221632,
            0.23056421353666334,
            -0.2324303727371273,
            0.10457166632542267,
            -0.08725115145523284,
            0.34493805803176814,
            0.20280634802233244,
            0.30043150062258783,
            1.7250003514657273,
        ];
        let m = DMatrix::from_column_slice(12, 6, &data);
        let d = check(&m);
        // Reference values from nalgebra's SVD::new on the same matrix (which recomposes to
        // 7e-16) and on its transpose.
        let want =
            [2.777000363263348, 2.1415627660765355, 1.9387921151632448, 1.004649031181217, 0.0005770629111033412, 1.0046238552982926e-5];
        for (s, w) in d.sigma.iter().zip(want) {
            assert!((s - w).abs() <= 1e-12 * w.max(1e-3), "{:?}", d.sigma);
        }
    }

    #[test]
    #[allow(clippy::disallowed_methods)] // the comparison with nalgebra is the point of the test
    fn agrees_with_nalgebra_on_generic_matrices() {
        for (r, c) in [(4, 4), (7, 3), (3, 7), (10, 10)] {
            let m = DMatrix::from_fn(r, c, |i, j| (((i * 31 + j * 17 + 3) % 23) as f64 - 11.0) / 7.0);
            let d = check(&m);
            let theirs = nalgebra::SVD::new(m.clone(), false, false).singular_values;
            let mut theirs: Vec<f64> = theirs.iter().copied().collect();
            theirs.sort_by(|a, b| b.total_cmp(a));
            for (s, t) in d.sigma.iter().zip(&theirs) {
                assert!((s - t).abs() <= 1e-12 * d.sigma[0], "{:?} vs {theirs:?}", d.sigma);
            }
        }
    }

    #[test]
    #[allow(clippy::disallowed_methods)] // the comparison with nalgebra is the point of the test
    fn symmetric_eigenvalues_known_and_against_nalgebra() {
        // [[2, 1], [1, 2]]: 1 and 3; [[1,1,0],[1,2,1],[0,1,3]]: 2 − √3, 2, 2 + √3.
        let m = DMatrix::from_row_slice(2, 2, &[2.0, 1.0, 1.0, 2.0]);
        let ev = symmetric_eigenvalues("test", &m).unwrap();
        assert!((ev[0] - 1.0).abs() < 1e-15 && (ev[1] - 3.0).abs() < 1e-15, "{ev}");
        let m = DMatrix::from_row_slice(3, 3, &[1.0, 1.0, 0.0, 1.0, 2.0, 1.0, 0.0, 1.0, 3.0]);
        let ev = symmetric_eigenvalues("test", &m).unwrap();
        let s3 = 3.0_f64.sqrt();
        for (e, w) in ev.iter().zip([2.0 - s3, 2.0, 2.0 + s3]) {
            assert!((e - w).abs() < 1e-14, "{ev}");
        }
        for n in [1, 4, 9, 20] {
            let b = DMatrix::from_fn(n, n, |i, j| (((i * 13 + j * 7 + 1) % 17) as f64 - 8.0) / 5.0);
            let m = &b + b.transpose();
            let mine = symmetric_eigenvalues("test", &m).unwrap();
            let mut theirs: Vec<f64> = nalgebra::SymmetricEigen::new(m.clone()).eigenvalues.iter().copied().collect();
            theirs.sort_by(f64::total_cmp);
            for (a, b) in mine.iter().zip(&theirs) {
                assert!((a - b).abs() <= 1e-12 * m.norm(), "{mine} vs {theirs:?}");
            }
            // Trace is preserved.
            assert!((mine.sum() - m.trace()).abs() <= 1e-12 * m.norm().max(1.0));
        }
        assert_eq!(symmetric_eigenvalues("test", &DMatrix::zeros(0, 0)).unwrap().len(), 0);
    }

    #[test]
    fn symmetric_eigenvectors_recompose_and_are_orthonormal() {
        for n in [1, 2, 4, 9, 20] {
            let b = DMatrix::from_fn(n, n, |i, j| (((i * 13 + j * 7 + 1) % 17) as f64 - 8.0) / 5.0);
            let m = &b + b.transpose();
            let eig = symmetric_eigen(&m).unwrap();
            let rec = &eig.vectors * DMatrix::from_diagonal(&eig.values) * eig.vectors.transpose();
            assert!(max_abs(&(&rec - &m)) <= 1e-13 * m.norm().max(1.0), "n = {n}");
            let eye = DMatrix::<f64>::identity(n, n);
            assert!(max_abs(&(eig.vectors.transpose() * &eig.vectors - eye)) <= 1e-14 * n as f64);
            // The same values as the values-only solver, increasing.
            assert_eq!(eig.values, symmetric_eigenvalues("test", &m).unwrap());
            assert!(eig.values.as_slice().windows(2).all(|w| w[0] <= w[1]));
        }
        // A repeated eigenvalue: any orthonormal basis of its space is an answer.
        let m = DMatrix::from_row_slice(3, 3, &[2.0, 0.0, 0.0, 0.0, 2.0, 0.0, 0.0, 0.0, 5.0]);
        let eig = symmetric_eigen(&m).unwrap();
        assert_eq!(eig.values.as_slice(), &[2.0, 2.0, 5.0]);
        assert!((eig.vectors[(2, 2)].abs() - 1.0).abs() < 1e-15);
        assert!(matches!(symmetric_eigen(&DMatrix::zeros(2, 3)), Err(LinalgError::DimensionMismatch { .. })));
    }
}
