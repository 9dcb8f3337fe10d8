//! Constants of the dynamic safety margin `Δ = d_s² − κ V` (docs/method.md#governor).

use nalgebra::{DMatrix, DVector};

use super::jacobi::symmetric_eigenvalues;
use super::LinalgError;
use super::{check_shape, check_square, check_symmetric, symmetrise};

/// `κ = λ_max(C P⁻¹ Cᵀ)`, the smallest constant with `‖C e‖² ≤ κ · eᵀ P e` for every `e`.
///
/// With `e = x − x̄_g` and `C x̄_g = g` this is `‖Cx − g‖² ≤ κ V(x, g)`, the bound behind the
/// dynamic safety margin `Δ = d_s² − κ V` (docs/method.md#erratum-1-kappa: the paper's `l²` with
/// `l = λ_max(L⁻¹CᵀCL⁻ᵀ)` is the same eigenvalue squared, which under-estimates the bound when
/// `l < 1`). Proof: with `P = LLᵀ`, `f = Lᵀe`, `‖Ce‖² = fᵀ(L⁻¹CᵀCL⁻ᵀ)f ≤ λ_max ‖f‖² = λ_max V`,
/// and `L⁻¹CᵀCL⁻ᵀ` has the same non-zero eigenvalues as `C P⁻¹ Cᵀ`. Equality holds for
/// `e = P⁻¹Cᵀv`, `v` a top eigenvector of `C P⁻¹ Cᵀ`.
///
/// `P⁻¹Cᵀ` comes from a Cholesky solve; the eigenvalue from a cyclic Jacobi eigensolver. Returns 0
/// when `C` has no rows or no columns.
///
/// Errors: `p` not square, symmetric and finite; `c` not `r × n`; `p` not positive definite.
pub fn kappa(p: &DMatrix<f64>, c: &DMatrix<f64>) -> Result<f64, LinalgError> {
    let n = check_square("p", p)?;
    check_shape("c", c, usize::MAX, n)?;
    check_symmetric("p", p)?;
    if n == 0 || c.nrows() == 0 {
        // Cx = 0 for every x: no output error to bound.
        return Ok(0.0);
    }
    let chol = symmetrise(p).cholesky().ok_or(LinalgError::NotPositiveDefinite { what: "p" })?;
    let m = c * chol.solve(&c.transpose());
    Ok(symmetric_eigenvalues("eigenvalues of C P⁻¹ Cᵀ", &m)?.max())
}

/// `vᵀ P⁻¹ v` for symmetric positive definite `P`: the per-row constant `K_i P⁻¹ K_iᵀ` of the
/// input-bound margin `Δ_u,i = (u_max − |ū_g,i|)² − (K_i P⁻¹ K_iᵀ) V` (pass `v = K_iᵀ`), the
/// smallest constant with `(vᵀe)² ≤ (vᵀP⁻¹v) · eᵀPe` for every `e` (Cauchy–Schwarz in the
/// `P` inner product).
///
/// Errors: `p` not square, symmetric and finite; `v.len() ≠ n` or not finite; `p` not positive
/// definite.
pub fn quad_form_inv(p: &DMatrix<f64>, v: &DVector<f64>) -> Result<f64, LinalgError> {
    let n = check_square("p", p)?;
    check_symmetric("p", p)?;
    let vm = DMatrix::from_column_slice(v.len(), 1, v.as_slice());
    check_shape("v", &vm, n, 1)?;
    if n == 0 {
        return Ok(0.0);
    }
    let chol = symmetrise(p).cholesky().ok_or(LinalgError::NotPositiveDefinite { what: "p" })?;
    Ok(v.dot(&chol.solve(v)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::{planar_closed_loop, planar_gain, position_output};
    use crate::lyapunov;
    use proptest::prelude::*;

    fn paper_p() -> DMatrix<f64> {
        lyapunov(&planar_closed_loop(-6.0, -4.0), &DMatrix::identity(4, 4)).unwrap()
    }

    /// The paper's literal constant `l = λ_max(L⁻¹ Cᵀ C L⁻ᵀ)` with `P = L Lᵀ`.
    fn paper_l(p: &DMatrix<f64>, c: &DMatrix<f64>) -> f64 {
        let l = p.clone().cholesky().unwrap().l();
        let l_inv = l.try_inverse().unwrap();
        let m = &l_inv * c.transpose() * c * l_inv.transpose();
        symmetric_eigenvalues("test", &m).unwrap().max()
    }

    fn energy(p: &DMatrix<f64>, e: &DVector<f64>) -> f64 {
        e.dot(&(p * e))
    }

    #[test]
    fn kappa_for_paper_gains_is_56_over_65() {
        let p = paper_p();
        let k = kappa(&p, &position_output()).unwrap();
        eprintln!("kappa (kp = -6, kd = -4, Q_V = I) = {k:.17} (56/65 = {:.17})", 56.0 / 65.0);
        assert!((k - 56.0 / 65.0).abs() <= 1e-14, "{k}");
        // Same eigenvalue as the paper's l (before squaring).
        let l = paper_l(&p, &position_output());
        assert!((l - k).abs() <= 1e-14, "l = {l}");
    }

    #[test]
    fn input_row_constant() {
        // K_1 = [kp, 0, kd, 0]; per axis P⁻¹ = [[56, −32], [−32, 464]]/65, so
        // K_1 P⁻¹ K_1ᵀ = (36·56 − 48·32 + 16·464)/65 = 7904/65.
        let p = paper_p();
        let k = planar_gain(-6.0, -4.0);
        for i in 0..2 {
            let row = k.row(i).transpose();
            let c = quad_form_inv(&p, &row).unwrap();
            assert!((c - 7904.0 / 65.0).abs() <= 1e-11, "{c}");
        }
    }

    #[test]
    fn literal_l_squared_is_violated_on_the_top_eigenvector() {
        // e = P⁻¹ Cᵀ v / √κ with v = e₁ (C P⁻¹ Cᵀ = κ I₂ here, so e₁ is a top eigenvector):
        // V = 1 and ‖Ce‖² = κ, tight for κ, but l² V = κ² < κ.
        let p = paper_p();
        let c = position_output();
        let k = kappa(&p, &c).unwrap();
        let l = paper_l(&p, &c);
        let chol = p.clone().cholesky().unwrap();
        let v = DVector::from_vec(vec![1.0, 0.0]);
        let e = chol.solve(&(c.transpose() * v)) / k.sqrt();
        let g = DVector::from_vec(vec![3.5, 4.0]);
        let x_bar = DVector::from_vec(vec![g[0], g[1], 0.0, 0.0]);
        let x = &x_bar + &e;
        let lhs = (&c * &x - &g).norm_squared();
        let v_x = energy(&p, &(&x - &x_bar));
        eprintln!(
            "counter-example: g = {:?}, x = {:?}, V = {v_x:.15}, ‖Cx−g‖² = {lhs:.15}, \
             κV = {:.15}, l²V = {:.15}, ‖Cx−g‖/√(l²V) = {:.6}",
            g.as_slice(),
            x.as_slice(),
            k * v_x,
            l * l * v_x,
            (lhs / (l * l * v_x)).sqrt()
        );
        assert!((v_x - 1.0).abs() < 1e-14);
        assert!((lhs - k * v_x).abs() < 1e-14, "κ is attained");
        assert!(lhs > l * l * v_x * 1.1, "l² under-estimates: {lhs} vs {}", l * l * v_x);
        // Exact values: e = (56, 0, −32, 0)/65/√(56/65).
        let want = [56.0 / 65.0, 0.0, -32.0 / 65.0, 0.0].map(|w| w / (56.0f64 / 65.0).sqrt());
        for i in 0..4 {
            assert!((e[i] - want[i]).abs() < 1e-14);
        }
    }

    #[test]
    fn errors() {
        let c = position_output();
        assert_eq!(kappa(&(-DMatrix::identity(4, 4)), &c), Err(LinalgError::NotPositiveDefinite { what: "p" }));
        assert!(matches!(kappa(&DMatrix::identity(3, 3), &c), Err(LinalgError::DimensionMismatch { what: "c", .. })));
        assert!(matches!(
            quad_form_inv(&DMatrix::identity(3, 3), &DVector::zeros(4)),
            Err(LinalgError::DimensionMismatch { what: "v", .. })
        ));
        assert_eq!(kappa(&DMatrix::identity(4, 4), &DMatrix::zeros(0, 4)), Ok(0.0));
    }

    proptest! {
        #[test]
        fn output_error_bounded_by_kappa_v(
            x in prop::collection::vec(-10.0f64..10.0, 4),
            g in prop::collection::vec(-10.0f64..10.0, 2),
        ) {
            let p = paper_p();
            let c = position_output();
            let k = kappa(&p, &c).unwrap();
            let x = DVector::from_vec(x);
            let g = DVector::from_vec(g);
            let x_bar = DVector::from_vec(vec![g[0], g[1], 0.0, 0.0]);
            let e = &x - &x_bar;
            let lhs = (&c * &x - &g).norm_squared();
            let bound = k * energy(&p, &e);
            prop_assert!(lhs <= bound * (1.0 + 1e-12) + f64::MIN_POSITIVE, "{lhs} > {bound}");
        }

        #[test]
        fn bounds_hold_for_random_gains(
            kp in -20.0f64..-0.1,
            kd in -20.0f64..-0.1,
            e in prop::collection::vec(-10.0f64..10.0, 4),
        ) {
            let p = lyapunov(&planar_closed_loop(kp, kd), &DMatrix::identity(4, 4)).unwrap();
            let c = position_output();
            let e = DVector::from_vec(e);
            let v = energy(&p, &e);
            let k = kappa(&p, &c).unwrap();
            prop_assert!((&c * &e).norm_squared() <= k * v * (1.0 + 1e-12) + f64::MIN_POSITIVE);
            let gain = planar_gain(kp, kd);
            for i in 0..2 {
                let row = gain.row(i).transpose();
                let ki = quad_form_inv(&p, &row).unwrap();
                prop_assert!(row.dot(&e).powi(2) <= ki * v * (1.0 + 1e-12) + f64::MIN_POSITIVE);
            }
        }
    }
}
