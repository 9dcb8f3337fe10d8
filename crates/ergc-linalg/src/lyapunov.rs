//! The continuous Lyapunov equation `A_clᵀ P + P A_cl = −Q`.

use nalgebra::{DMatrix, DVector};

use super::LinalgError;
use super::{check_shape, check_square, check_symmetric, is_hurwitz, max_abs, symmetrise};

/// The unique symmetric `P` with `A_clᵀ P + P A_cl = −Q`, for Hurwitz `A_cl` and symmetric `Q`.
///
/// Because `A_cl` is Hurwitz the solution is unique and equals `∫₀^∞ e^{A_clᵀt} Q e^{A_cl t} dt`,
/// so `Q ⪰ 0 ⇒ P ⪰ 0` and `Q ≻ 0 ⇒ P ≻ 0` (the Lyapunov energy `V = eᵀPe` then decreases at
/// rate `eᵀQe` along `ė = A_cl e`).
///
/// Method: the Kronecker form `(I ⊗ A_clᵀ + A_clᵀ ⊗ I) vec(P) = −vec(Q)` (column-major `vec`),
/// an `n² × n²` LU solve with partial pivoting, two steps of iterative refinement on the same
/// factors, then `P ← (P + Pᵀ)/2`. Cost `O(n⁶)`: meant for `n ≲ 20`.
///
/// Errors: shapes or finiteness ([`LinalgError::DimensionMismatch`], [`LinalgError::NonFinite`]);
/// `Q` not symmetric; `A_cl` not Hurwitz ([`LinalgError::NotHurwitz`], see
/// [`is_hurwitz`](super::is_hurwitz)); the Kronecker system singular to working precision.
pub fn lyapunov(a_cl: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<DMatrix<f64>, LinalgError> {
    let n = check_square("a_cl", a_cl)?;
    check_shape("q", q, n, n)?;
    check_symmetric("q", q)?;
    is_hurwitz(a_cl)?;
    if n == 0 {
        // nalgebra's LU solve underflows on a 0×0 system.
        return Ok(DMatrix::zeros(0, 0));
    }
    let at = a_cl.transpose();
    let eye = DMatrix::<f64>::identity(n, n);
    let kron = eye.kronecker(&at) + at.kronecker(&eye);
    let rhs = DVector::from_iterator(n * n, q.iter().map(|x| -x));
    let lu = kron.clone().lu();
    let singular = LinalgError::Singular { what: "Lyapunov equation (Kronecker system)" };
    let mut x = lu.solve(&rhs).ok_or(singular.clone())?;
    for _ in 0..2 {
        let r = &rhs - &kron * &x;
        let dx = lu.solve(&r).ok_or(singular.clone())?;
        x += dx;
    }
    let p = symmetrise(&DMatrix::from_column_slice(n, n, x.as_slice()));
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
mod tests {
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
