//! The matrix exponential and exact zero-order-hold discretisation.

use nalgebra::DMatrix;

use super::{check_finite, check_shape, check_square, LinalgError};

/// Padé degrees and their `θ_m` (Higham 2005, Table 2.3): `‖A‖₁ ≤ θ_m` makes the `[m/m]`
/// approximant accurate to unit roundoff in exact arithmetic.
const THETA: [(usize, f64); 5] = [
    (3, 1.495585217958292e-2),
    (5, 2.539_398_330_063_23e-1),
    (7, 9.504178996162932e-1),
    (9, 2.097847961257068e0),
    (13, 5.371920351148152e0),
];

/// Coefficients `b_0 … b_m` of the `[m/m]` Padé approximant of `e^x`, for `m = 3, 5, 7, 9`.
fn pade_coefficients(m: usize) -> &'static [f64] {
    match m {
        3 => &[120.0, 60.0, 12.0, 1.0],
        5 => &[30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0],
        7 => &[17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0],
        _ => &[17643225600.0, 8821612800.0, 2075673600.0, 302702400.0, 30270240.0, 2162160.0, 110880.0, 3960.0, 90.0, 1.0],
    }
}

/// `[13/13]` Padé coefficients `b_0 … b_13`.
const B13: [f64; 14] = [
    64764752532480000.0,
    32382376266240000.0,
    7771770303897600.0,
    1187353796428800.0,
    129060195264000.0,
    10559470521600.0,
    670442572800.0,
    33522128640.0,
    1323241920.0,
    40840800.0,
    960960.0,
    16380.0,
    182.0,
    1.0,
];

/// The matrix exponential `e^M = Σ_k M^k / k!`.
///
/// Method: scaling and squaring with Padé approximants (Higham 2005, "The scaling and squaring
/// method for the matrix exponential revisited", Algorithm 2.3): the lowest degree
/// `m ∈ {3, 5, 7, 9}` with `‖M‖₁ ≤ θ_m`, else `[13/13]` on `M/2^s` with
/// `s = ⌈log₂(‖M‖₁/θ₁₃)⌉`, followed by `s` squarings. Backward error ≤ unit roundoff in exact
/// arithmetic; in floating point the forward error is of order `κ_exp(M) · ε`.
///
/// Errors: `m` not square or not finite; the Padé denominator `V − U` singular (cannot happen
/// for `‖M‖₁ ≤ θ_m` in exact arithmetic); overflow ([`LinalgError::NonFinite`]).
pub fn expm(m: &DMatrix<f64>) -> Result<DMatrix<f64>, LinalgError> {
    let n = check_square("m", m)?;
    let eye = DMatrix::<f64>::identity(n, n);
    if n == 0 {
        return Ok(eye);
    }
    let norm = one_norm(m);
    let a2 = m * m;
    for &(deg, theta) in &THETA[..4] {
        if norm <= theta {
            let b = pade_coefficients(deg);
            // U = M Σ b_{2j+1} M^{2j}, V = Σ b_{2j} M^{2j}.
            let mut power = eye.clone();
            let mut u_sum = &eye * b[1];
            let mut v = &eye * b[0];
            for j in 1..=deg / 2 {
                power = &power * &a2;
                u_sum += &power * b[2 * j + 1];
                v += &power * b[2 * j];
            }
            let u = m * u_sum;
            return pade_solve(&u, &v);
        }
    }
    let theta13 = THETA[4].1;
    let s = if norm > theta13 { (norm / theta13).log2().ceil().max(0.0) as i32 } else { 0 };
    let scale = 2f64.powi(-s);
    let a = m * scale;
    let a2 = &a2 * (scale * scale);
    let a4 = &a2 * &a2;
    let a6 = &a4 * &a2;
    let b = &B13;
    let u_inner = &a6 * (&a6 * b[13] + &a4 * b[11] + &a2 * b[9]) + &a6 * b[7] + &a4 * b[5] + &a2 * b[3] + &eye * b[1];
    let u = &a * u_inner;
    let v = &a6 * (&a6 * b[12] + &a4 * b[10] + &a2 * b[8]) + &a6 * b[6] + &a4 * b[4] + &a2 * b[2] + &eye * b[0];
    let mut r = pade_solve(&u, &v)?;
    for _ in 0..s {
        r = &r * &r;
    }
    check_finite("matrix exponential", &r)?;
    Ok(r)
}

/// `(V − U)⁻¹ (V + U)`.
fn pade_solve(u: &DMatrix<f64>, v: &DMatrix<f64>) -> Result<DMatrix<f64>, LinalgError> {
    let r = (v - u).lu().solve(&(v + u)).ok_or(LinalgError::Singular { what: "Padé denominator of the matrix exponential" })?;
    check_finite("matrix exponential", &r)?;
    Ok(r)
}

/// Induced 1-norm (maximum column sum).
fn one_norm(m: &DMatrix<f64>) -> f64 {
    m.column_iter().map(|c| c.iter().map(|x| x.abs()).sum::<f64>()).fold(0.0, f64::max)
}

/// Exact zero-order-hold discretisation `(Φ, Γ)` of `ẋ = A_cl x + E w` with `w` constant over a
/// step of length `dt`: `x_{k+1} = Φ x_k + Γ w_k`, where `Φ = e^{A_cl dt}` and
/// `Γ = ∫₀^dt e^{A_cl s} ds · E`.
///
/// Both come from one exponential of the augmented generator:
/// `[[Φ, Γ], [0, I]] = expm([[A_cl, E], [0, 0]] · dt)`. `A_cl` need not be invertible.
///
/// Errors: `a_cl` not `n × n`, `e` not `n × p`, non-finite entries; `dt` negative or not
/// finite ([`LinalgError::InvalidArgument`]); as [`expm`].
pub fn zoh(a_cl: &DMatrix<f64>, e: &DMatrix<f64>, dt: f64) -> Result<(DMatrix<f64>, DMatrix<f64>), LinalgError> {
    let n = check_square("a_cl", a_cl)?;
    check_shape("e", e, n, usize::MAX)?;
    if !(dt.is_finite() && dt >= 0.0) {
        return Err(LinalgError::InvalidArgument { what: "dt (must be finite and ≥ 0)" });
    }
    let p = e.ncols();
    let mut aug = DMatrix::zeros(n + p, n + p);
    aug.view_mut((0, 0), (n, n)).copy_from(&(a_cl * dt));
    aug.view_mut((0, n), (n, p)).copy_from(&(e * dt));
    let ex = expm(&aug)?;
    let phi = ex.view((0, 0), (n, n)).into_owned();
    let gamma = ex.view((0, n), (n, p)).into_owned();
    Ok((phi, gamma))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::{planar_double_integrator, planar_gain};
    use crate::max_abs;
    use nalgebra::DVector;

    #[test]
    fn rotation_generator() {
        for &t in &[0.001, 0.3, 1.0, 2.5, 10.0, 100.0] {
            let m = DMatrix::from_row_slice(2, 2, &[0.0, -t, t, 0.0]);
            let e = expm(&m).unwrap();
            let want = DMatrix::from_row_slice(2, 2, &[t.cos(), -t.sin(), t.sin(), t.cos()]);
            let err = max_abs(&(&e - &want));
            assert!(err <= 1e-13 * t.max(1.0), "t = {t}: error {err:e}");
        }
    }

    #[test]
    fn nilpotent_and_diagonal() {
        // N strictly upper triangular 3×3: e^{tN} = I + tN + t²N²/2.
        for &t in &[0.01, 1.0, 7.0, 40.0] {
            let n = DMatrix::from_row_slice(3, 3, &[0.0, t, 0.0, 0.0, 0.0, t, 0.0, 0.0, 0.0]);
            let want = DMatrix::from_row_slice(3, 3, &[1.0, t, t * t / 2.0, 0.0, 1.0, t, 0.0, 0.0, 1.0]);
            let err = max_abs(&(expm(&n).unwrap() - &want));
            assert!(err <= 1e-14 * (t * t).max(1.0), "t = {t}: {err:e}");
        }
        let d = DVector::from_vec(vec![-30.0, -1.0, 0.0, 0.5, 3.0]);
        let e = expm(&DMatrix::from_diagonal(&d)).unwrap();
        for i in 0..5 {
            let want = d[i].exp();
            assert!((e[(i, i)] - want).abs() <= 1e-14 * want.max(1.0), "{i}");
        }
        assert_eq!(expm(&DMatrix::zeros(3, 3)).unwrap(), DMatrix::identity(3, 3));
    }

    #[test]
    #[allow(clippy::disallowed_methods)] // the comparison with nalgebra is the point of the test
    fn agrees_with_nalgebra_exp() {
        for scale in [0.01, 0.2, 0.9, 2.0, 5.0, 30.0] {
            let m = DMatrix::from_fn(4, 4, |i, j| ((3 * i + 5 * j) % 7) as f64 / 7.0 - 0.45) * scale;
            let mine = expm(&m).unwrap();
            let theirs = m.exp();
            let err = max_abs(&(&mine - &theirs)) / max_abs(&theirs).max(1.0);
            assert!(err <= 1e-12, "scale {scale}: {err:e}");
        }
    }

    /// RK4 integration of ẋ = A x + E w with constant w.
    fn rk4(a: &DMatrix<f64>, e: &DMatrix<f64>, w: &DVector<f64>, x0: &DVector<f64>, t: f64, steps: usize) -> DVector<f64> {
        let h = t / steps as f64;
        let ew = e * w;
        let f = |x: &DVector<f64>| a * x + &ew;
        let mut x = x0.clone();
        for _ in 0..steps {
            let k1 = f(&x);
            let k2 = f(&(&x + &k1 * (h / 2.0)));
            let k3 = f(&(&x + &k2 * (h / 2.0)));
            let k4 = f(&(&x + &k3 * h));
            x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        }
        x
    }

    #[test]
    fn zoh_matches_fine_rk4_on_paper_loop() {
        // ẋ = A x + B K (x − x̄_g), x̄_g = Ĉ g with Ĉ = [I; 0]: A_cl = A + BK, E = −B K Ĉ.
        let (a, b) = planar_double_integrator();
        let k = planar_gain(-6.0, -4.0);
        let a_cl = &a + &b * &k;
        let c_hat = DMatrix::from_row_slice(4, 2, &[1.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
        let e = -(&b * &k * &c_hat);
        let x0 = DVector::from_vec(vec![0.3, -1.2, 2.0, 0.7]);
        let g = DVector::from_vec(vec![3.5, 4.0]);
        let mut worst: f64 = 0.0;
        for &dt in &[0.01, 0.1, 1.0] {
            let (phi, gamma) = zoh(&a_cl, &e, dt).unwrap();
            let exact = &phi * &x0 + &gamma * &g;
            let fine = rk4(&a_cl, &e, &g, &x0, dt, 10_000);
            let err = (exact - fine).amax();
            worst = worst.max(err);
            assert!(err <= 1e-9, "dt = {dt}: {err:e}");
        }
        // Φ is e^{A_cl dt}, and x̄_g is an equilibrium of the discrete map: Φ x̄ + Γ g = x̄.
        let (phi, gamma) = zoh(&a_cl, &e, 0.05).unwrap();
        let x_bar = &c_hat * &g;
        assert!((&phi * &x_bar + &gamma * &g - &x_bar).amax() <= 1e-13);
        assert!(max_abs(&(phi - expm(&(&a_cl * 0.05)).unwrap())) <= 1e-15);
        eprintln!("ZOH vs 10,000-step RK4, max-abs state discrepancy: {worst:e}");
    }

    #[test]
    fn errors() {
        assert!(matches!(expm(&DMatrix::zeros(2, 3)), Err(LinalgError::DimensionMismatch { .. })));
        assert_eq!(expm(&DMatrix::from_element(2, 2, f64::INFINITY)), Err(LinalgError::NonFinite { what: "m" }));
        let a = DMatrix::identity(2, 2);
        assert_eq!(zoh(&a, &DMatrix::zeros(2, 1), f64::NAN), Err(LinalgError::InvalidArgument { what: "dt (must be finite and ≥ 0)" }));
        assert_eq!(zoh(&a, &DMatrix::zeros(2, 1), -1.0), Err(LinalgError::InvalidArgument { what: "dt (must be finite and ≥ 0)" }));
        assert!(matches!(zoh(&a, &DMatrix::zeros(3, 1), 0.1), Err(LinalgError::DimensionMismatch { what: "e", .. })));
        // Overflow is reported, not returned as infinity.
        assert!(matches!(expm(&(DMatrix::identity(2, 2) * 1000.0)), Err(LinalgError::NonFinite { .. })));
    }
}
