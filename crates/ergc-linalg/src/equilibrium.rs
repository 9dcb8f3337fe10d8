//! The equilibrium map `g ↦ (x̄_g, ū_g)` of a linear plant.

use nalgebra::DMatrix;

use super::jacobi::svd;

use super::{check_shape, check_square, max_abs, LinalgError};

/// The linear map from a constant reference `g` to the equilibrium it needs:
/// `x̄_g = mx · g`, `ū_g = mu · g`, with `A x̄_g + B ū_g = 0` and `C x̄_g = g` for every `g`.
#[derive(Clone, Debug, PartialEq)]
pub struct EquilibriumMap {
    /// `Mx` (`n × p`): `x̄_g = Mx g`.
    pub mx: DMatrix<f64>,
    /// `Mu` (`m × p`): `ū_g = Mu g`.
    pub mu: DMatrix<f64>,
    /// Dimension of the null space of `[[A, B], [C, 0]]`; 0 means the equilibrium is unique,
    /// otherwise `(Mx, Mu)` is the minimum-norm choice.
    pub nullity: usize,
}

/// Solves `[[A, B], [C, 0]] [x̄; ū] = [0; g]` for the linear map `g ↦ (x̄_g, ū_g)`.
///
/// Rule: `[Mx; Mu] = M⁺ [0; I_p]` with `M⁺` the (one-sided Jacobi) SVD pseudo-inverse (singular values
/// `≤ σ_max · max(rows, cols) · ε` treated as zero). When the equilibrium is unique
/// (`nullity = 0`) this is the solution; otherwise it is the one minimising `‖x̄‖² + ‖ū‖²`
/// jointly for every `g`, and `nullity` says how many directions were free.
///
/// Exactness is checked for each unit reference `g = e_j`: the max-abs residual of
/// `M [Mx e_j; Mu e_j] − [0; e_j]` must be `≤ 1e-9 · max(1, ‖M‖_max)`.
///
/// Errors: `a` not `n × n`, `b` not `n × m`, `c` not `p × n`, or not finite; the plant cannot
/// hold output `j` at a constant value ([`LinalgError::NoExactEquilibrium`], e.g. a double
/// integrator asked to hold a constant non-zero velocity); the (one-sided Jacobi) SVD not
/// converging.
pub fn equilibrium_map(a: &DMatrix<f64>, b: &DMatrix<f64>, c: &DMatrix<f64>) -> Result<EquilibriumMap, LinalgError> {
    let n = check_square("a", a)?;
    check_shape("b", b, n, usize::MAX)?;
    check_shape("c", c, usize::MAX, n)?;
    let (m, p) = (b.ncols(), c.nrows());
    let rows = n + p;
    let cols = n + m;
    let mut big = DMatrix::zeros(rows, cols);
    big.view_mut((0, 0), (n, n)).copy_from(a);
    big.view_mut((0, n), (n, m)).copy_from(b);
    big.view_mut((n, 0), (p, n)).copy_from(c);
    let mut rhs = DMatrix::zeros(rows, p);
    rhs.view_mut((n, 0), (p, p)).fill_with_identity();
    if cols == 0 || rows == 0 {
        return Ok(EquilibriumMap { mx: DMatrix::zeros(n, p), mu: DMatrix::zeros(m, p), nullity: 0 });
    }
    let decomposition = svd("equilibrium equations (SVD)", &big)?;
    let sigma_max = decomposition.sigma.first().copied().unwrap_or(0.0);
    let tol = sigma_max * (rows.max(cols) as f64) * f64::EPSILON;
    let rank = decomposition.rank(tol);
    let solution = decomposition.solve(&rhs, tol);
    let residual = &big * &solution - &rhs;
    let limit = 1e-9 * max_abs(&big).max(1.0);
    for j in 0..p {
        let r = residual.column(j).amax();
        if r.is_nan() || r > limit {
            return Err(LinalgError::NoExactEquilibrium { output: j, residual: r });
        }
    }
    Ok(EquilibriumMap {
        mx: solution.view((0, 0), (n, p)).into_owned(),
        mu: solution.view((n, 0), (m, p)).into_owned(),
        nullity: cols - rank,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::{planar_double_integrator, position_output};

    #[test]
    fn double_integrator_holds_position() {
        let (a, b) = planar_double_integrator();
        let eq = equilibrium_map(&a, &b, &position_output()).unwrap();
        let want_mx = DMatrix::from_row_slice(4, 2, &[1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
        assert!(max_abs(&(&eq.mx - want_mx)) < 1e-14, "{:?}", eq.mx);
        assert!(max_abs(&eq.mu) < 1e-14, "{:?}", eq.mu);
        assert_eq!(eq.nullity, 0);
    }

    #[test]
    fn plant_with_drift_needs_a_holding_input() {
        // ẋ = −x + u, y = x: x̄ = g, ū = g.
        let a = DMatrix::from_element(1, 1, -1.0);
        let b = DMatrix::from_element(1, 1, 1.0);
        let c = DMatrix::from_element(1, 1, 1.0);
        let eq = equilibrium_map(&a, &b, &c).unwrap();
        assert!((eq.mx[(0, 0)] - 1.0).abs() < 1e-14 && (eq.mu[(0, 0)] - 1.0).abs() < 1e-14);
    }

    #[test]
    fn velocity_output_cannot_be_held() {
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let c = DMatrix::from_row_slice(1, 2, &[0.0, 1.0]);
        match equilibrium_map(&a, &b, &c) {
            Err(LinalgError::NoExactEquilibrium { output: 0, residual }) => {
                assert!(residual > 0.1)
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn non_unique_picks_minimum_norm() {
        // ẋ = u (2 states), y = x₁: x̄ = (g, free), ū = 0; minimum norm sets x̄₂ = 0.
        let a = DMatrix::zeros(2, 2);
        let b = DMatrix::identity(2, 2);
        let c = DMatrix::from_row_slice(1, 2, &[1.0, 0.0]);
        let eq = equilibrium_map(&a, &b, &c).unwrap();
        assert_eq!(eq.nullity, 1);
        assert!((eq.mx[(0, 0)] - 1.0).abs() < 1e-14 && eq.mx[(1, 0)].abs() < 1e-14);
        assert!(max_abs(&eq.mu) < 1e-14);
    }
}
