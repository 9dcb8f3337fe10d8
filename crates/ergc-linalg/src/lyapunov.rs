//! The continuous Lyapunov equation `A_clᵀ P + P A_cl = −Q`.

use nalgebra::DMatrix;

use super::schur::{real_schur, symmetric_sylvester, RealSchur};
use super::LinalgError;
use super::{check_shape, check_square, check_symmetric, is_hurwitz, max_abs, symmetrise};

/// The unique symmetric `P` with `A_clᵀ P + P A_cl = −Q`, for Hurwitz `A_cl` and symmetric `Q`.
///
/// Because `A_cl` is Hurwitz the solution is unique and equals `∫₀^∞ e^{A_clᵀt} Q e^{A_cl t} dt`,
/// so `Q ⪰ 0 ⇒ P ⪰ 0` and `Q ≻ 0 ⇒ P ≻ 0` (the Lyapunov energy `V = eᵀPe` then decreases at
/// rate `eᵀQe` along `ė = A_cl e`).
///
/// Method (Bartels–Stewart): the real Schur form `A_cl = U T Uᵀ` (checked, see the `schur`
/// module), then `Tᵀ X + X T = −UᵀQU` solved block by block down the quasi-triangular `T`, and
/// `P = U X Uᵀ`, symmetrised; then up to two steps of iterative refinement, each solving the same
/// equation for the residual `R = A_clᵀP + PA_cl + Q` with the same Schur form, taken while the
/// residual is above the rounding level `4ε (2‖A_cl‖₁ max|P| + max|Q|)` and kept while it
/// decreases. Cost `O(n³)` operations and `O(n²)` memory (the Kronecker form
/// `(I ⊗ A_clᵀ + A_clᵀ ⊗ I) vec P = −vec Q` is `O(n⁶)` and `O(n⁴)`); `benches/scale.rs` times it.
///
/// Errors: shapes or finiteness ([`LinalgError::DimensionMismatch`], [`LinalgError::NonFinite`]);
/// `Q` not symmetric; `A_cl` not Hurwitz ([`LinalgError::NotHurwitz`], see
/// [`is_hurwitz`](super::is_hurwitz)); the Schur form not converging
/// ([`LinalgError::NoConvergence`]).
pub fn lyapunov(a_cl: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<DMatrix<f64>, LinalgError> {
    let n = check_square("a_cl", a_cl)?;
    check_shape("q", q, n, n)?;
    check_symmetric("q", q)?;
    is_hurwitz(a_cl)?;
    let schur = real_schur("Schur form of a_cl (QR algorithm)", a_cl)?;
    lyapunov_schur(a_cl, &schur, q)
}

/// [`lyapunov`] for a finite `a_cl` whose checked Schur form is given and that the caller has
/// found Hurwitz (a Newton–Kleinman step of the CARE reads the stability of `A + BK` off the
/// same Schur form). `q` must be finite, symmetric and `n × n`.
///
/// Errors: a block of the Schur form singular ([`LinalgError::Singular`]); a non-finite
/// solution.
pub(super) fn lyapunov_schur(a_cl: &DMatrix<f64>, schur: &RealSchur, q: &DMatrix<f64>) -> Result<DMatrix<f64>, LinalgError> {
    if a_cl.nrows() == 0 {
        return Ok(DMatrix::zeros(0, 0));
    }
    let solve = |rhs: &DMatrix<f64>| -> Result<DMatrix<f64>, LinalgError> {
        // Aᵀ P + P A = −rhs  ⇔  Tᵀ X + X T = −Uᵀ rhs U with P = U X Uᵀ.
        let c = -(schur.u.transpose() * rhs * &schur.u);
        let x = symmetric_sylvester(schur, &symmetrise(&c))?;
        Ok(symmetrise(&(&schur.u * x * schur.u.transpose())))
    };
    let mut p = solve(q)?;
    super::check_finite("lyapunov solution", &p)?;
    let residual_of = |p: &DMatrix<f64>| symmetrise(&(a_cl.transpose() * p + p * a_cl + q));
    // max_ij (|A_clᵀ||P| + |P||A_cl| + |Q|)_ij ≤ 2‖A_cl‖₁ max|P| + max|Q|: the size of the rounding
    // error of evaluating the residual, below which refinement cannot help.
    let a_one = a_cl.column_iter().map(|c| c.iter().map(|x| x.abs()).sum::<f64>()).fold(0.0, f64::max);
    let rounding = |p: &DMatrix<f64>| 4.0 * f64::EPSILON * (2.0 * a_one * max_abs(p) + max_abs(q));
    let mut r = residual_of(&p);
    let mut size = max_abs(&r);
    // Refinement: P + ΔP with A_clᵀΔP + ΔP A_cl = −R.
    for _ in 0..2 {
        if size <= rounding(&p) {
            break;
        }
        let Ok(dp) = solve(&r) else { break };
        let next = &p + dp;
        let r_next = residual_of(&next);
        let size_next = max_abs(&r_next);
        if size_next.is_nan() || size_next >= size {
            break;
        }
        (p, r, size) = (next, r_next, size_next);
    }
    super::check_finite("lyapunov solution", &p)?;
    Ok(p)
}

/// `max_ij |(AᵀP + PA + Q)_ij|`, the max-abs (absolute, unscaled) residual of the Lyapunov
/// equation `AᵀP + PA = −Q`.
///
/// Errors: `a`, `p`, `q` not all `n × n` or not finite.
pub fn lyapunov_residual(a: &DMatrix<f64>, p: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<f64, LinalgError> {
    let n = check_square("a", a)?;
    check_shape("p", p, n, n)?;
    check_shape("q", q, n, n)?;
    Ok(max_abs(&(a.transpose() * p + p * a + q)))
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::fixtures::planar_closed_loop;

    #[test]
    fn scalar() {
        // 2aP = −q ⇒ P = −q/(2a).
        let a = DMatrix::from_element(1, 1, -3.0);
        let q = DMatrix::from_element(1, 1, 2.0);
        let p = lyapunov(&a, &q).unwrap();
        assert!((p[(0, 0)] - 1.0 / 3.0).abs() < 1e-15);
    }

    #[test]
    fn paper_double_integrator_closed_form() {
        // Per axis A_cl = [[0,1],[−6,−4]], Q = I:
        // P = [[29/24, 1/12], [1/12, 7/48]] (hand-solved), the same on both axes.
        let a = planar_closed_loop(-6.0, -4.0);
        let q = DMatrix::identity(4, 4);
        let p = lyapunov(&a, &q).unwrap();
        let res = lyapunov_residual(&a, &p, &q).unwrap();
        assert!(res <= 1e-10, "residual {res:e}");
        let want = [
            (0, 0, 29.0 / 24.0),
            (1, 1, 29.0 / 24.0),
            (0, 2, 1.0 / 12.0),
            (1, 3, 1.0 / 12.0),
            (2, 2, 7.0 / 48.0),
            (3, 3, 7.0 / 48.0),
            (0, 1, 0.0),
            (0, 3, 0.0),
            (2, 3, 0.0),
        ];
        for (i, j, v) in want {
            assert!((p[(i, j)] - v).abs() < 1e-14, "P[{i},{j}] = {}", p[(i, j)]);
            assert_eq!(p[(i, j)], p[(j, i)]);
        }
        eprintln!("Lyapunov residual (paper gains, Q = I): {res:e}");
    }

    #[test]
    fn repeated_eigenvalue_and_larger_system() {
        let a = planar_closed_loop(-4.0, -4.0);
        let q = DMatrix::identity(4, 4);
        let p = lyapunov(&a, &q).unwrap();
        assert!(lyapunov_residual(&a, &p, &q).unwrap() <= 1e-10);
        // A 12×12 stable non-normal matrix: −2I + strictly upper part.
        let n = 12;
        let a = DMatrix::from_fn(n, n, |i, j| {
            if i == j {
                -2.0
            } else if j > i {
                ((i + 2 * j) % 5) as f64 * 0.3 - 0.6
            } else {
                0.0
            }
        });
        let q = DMatrix::from_fn(n, n, |i, j| if i == j { 2.0 } else { 0.1 });
        let p = lyapunov(&a, &q).unwrap();
        let res = lyapunov_residual(&a, &p, &q).unwrap();
        assert!(res <= 1e-10 * max_abs(&p).max(1.0), "residual {res:e}");
    }

    /// `n × n` entries uniform in `[-1, 1)` from ChaCha8 (seeded: the test is deterministic).
    pub(crate) fn random_matrix(rng: &mut rand_chacha::ChaCha8Rng, rows: usize, cols: usize) -> DMatrix<f64> {
        use rand_core::Rng;
        DMatrix::from_fn(rows, cols, |_, _| (rng.next_u64() >> 11) as f64 / (1u64 << 52) as f64 - 1.0)
    }

    /// Random stable systems up to n = 200: `A = M − (α(M) + 0.5) I` (spectral abscissa −0.5),
    /// and a non-normal one (`−I + 2·strictly upper`), each solved with a residual of a few ε
    /// relative to the size of the terms: `‖AᵀP + PA + Q‖ ≤ 100 n ε (2‖A‖‖P‖ + ‖Q‖)` (max-abs
    /// norms), and `P ≻ 0` for `Q = I`.
    #[test]
    fn random_stable_systems_up_to_200_states() {
        use rand_core::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(2026);
        for n in [1usize, 2, 5, 10, 30, 60, 100, 200] {
            let m = random_matrix(&mut rng, n, n);
            let alpha = crate::spectral_abscissa(&m).unwrap().0;
            let shifted = &m - DMatrix::identity(n, n) * (alpha + 0.5);
            let upper = DMatrix::from_fn(n, n, |i, j| {
                if j > i {
                    2.0 * m[(i, j)]
                } else if i == j {
                    -1.0
                } else {
                    0.0
                }
            });
            for (name, a) in [("shifted", shifted), ("non-normal", upper)] {
                let q = DMatrix::identity(n, n);
                let p = lyapunov(&a, &q).unwrap_or_else(|e| panic!("n = {n} {name}: {e}"));
                let res = lyapunov_residual(&a, &p, &q).unwrap();
                let scale = 2.0 * max_abs(&a) * max_abs(&p) + 1.0;
                let relative = res / scale;
                assert!(relative <= 100.0 * n as f64 * f64::EPSILON, "n = {n} {name}: relative residual {relative:e}");
                let low = crate::jacobi::symmetric_eigenvalues("test", &p).unwrap().min();
                assert!(low > 0.0, "n = {n} {name}: P not positive definite ({low:e})");
                eprintln!("n = {n:3} {name:10}: residual {res:.1e}, relative {relative:.1e}, max|P| {:.1e}", max_abs(&p));
            }
        }
    }

    #[test]
    fn errors() {
        let di = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let q = DMatrix::identity(2, 2);
        assert!(matches!(lyapunov(&di, &q), Err(LinalgError::NotHurwitz { .. })));
        let a = DMatrix::from_row_slice(2, 2, &[-1.0, 0.0, 0.0, -1.0]);
        let q_asym = DMatrix::from_row_slice(2, 2, &[1.0, 1.0, 0.0, 1.0]);
        assert_eq!(lyapunov(&a, &q_asym), Err(LinalgError::NotSymmetric { what: "q" }));
        assert!(matches!(lyapunov(&a, &DMatrix::identity(3, 3)), Err(LinalgError::DimensionMismatch { what: "q", .. })));
    }
}
