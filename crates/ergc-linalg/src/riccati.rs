//! The continuous algebraic Riccati equation and the LQR gain.

use nalgebra::DMatrix;

use super::jacobi::symmetric_eigenvalues;

use super::lyapunov::lyapunov_schur;
use super::schur::real_schur;
use super::spectrum::stability_margin;
use super::{check_shape, check_square, check_symmetric, is_hurwitz, is_stabilisable, max_abs, symmetrise, LinalgError};

/// Maximum number of Newton steps of the matrix-sign iteration.
const SIGN_MAX_ITERATIONS: usize = 100;
/// Maximum number of Newton–Kleinman refinement steps.
const KLEINMAN_MAX_STEPS: usize = 6;

/// The stabilising solution of the CARE and its optimal gain.
#[derive(Clone, Debug, PartialEq)]
pub struct CareSolution {
    /// `X = Xᵀ ⪰ 0` with `AᵀX + XA − XBR⁻¹BᵀX + Q = 0` and `A + BK` Hurwitz.
    pub x: DMatrix<f64>,
    /// `K = −R⁻¹BᵀX` (`m × n`): the LQR feedback `u = K x`.
    pub k: DMatrix<f64>,
    /// Max-abs residual of the CARE at `x` (see [`care_residual`]).
    pub residual: f64,
    /// `residual / max(|Aᵀ||X| + |X||A| + |X||G||X| + |Q|)` (`|·|` entrywise,
    /// `G = BR⁻¹Bᵀ`): the residual relative to the rounding error of evaluating it; ≤ `1e-10`
    /// on `Ok`, about `ε` when `X` is exact to working precision.
    pub relative_residual: f64,
    /// Iterations of the sign function that were needed.
    pub sign_iterations: usize,
    /// Newton–Kleinman refinement steps that were taken.
    pub kleinman_steps: usize,
}

/// The stabilising solution `X` of `AᵀX + XA − XBR⁻¹BᵀX + Q = 0` and `K = −R⁻¹BᵀX`.
///
/// Guarantees on `Ok`: `X` symmetric, `A + BK` Hurwitz (checked with
/// [`is_hurwitz`](super::is_hurwitz)), and
/// [`relative_residual`](CareSolution::relative_residual) `≤ 1e-10`: the max-abs residual of
/// `AᵀX + XA − XGX + Q` (`G = BR⁻¹Bᵀ`) divided by `max(|Aᵀ||X| + |X||A| + |X||G||X| + |Q|)`
/// (entrywise absolute values; the absolute residual of a nearly uncontrollable plant with
/// large `X` is large because rounding in `XGX` is). `u = Kx` minimises `∫ xᵀQx + uᵀRu dt`.
///
/// Method (no LAPACK): the matrix sign function `W = sign(H)` of the Hamiltonian
/// `H = [[A, −BR⁻¹Bᵀ], [−Q, −Aᵀ]]` by the Newton iteration `Z ← (Z/c + c Z⁻¹)/2` with
/// determinant scaling `c = |det Z|^{1/2n}` (Byers 1987); the stable invariant subspace
/// `span [I; X]` satisfies `W [I; X] = −[I; X]`, so `X` is the least-squares solution (Householder
/// QR) of `[W₁₂; W₂₂ + I] X = −[W₁₁ + I; W₂₁]`. `X` is then refined by Newton–Kleinman steps
/// `(A + BKⱼ)ᵀ Xⱼ₊₁ + Xⱼ₊₁ (A + BKⱼ) = −(Q + KⱼᵀRKⱼ)`, each one Schur form of `A + BKⱼ` (its
/// stability read off the form) and a Bartels–Stewart [`lyapunov`](super::lyapunov) solve on it,
/// while the residual is above the rounding level of its evaluation and for as long as it
/// decreases.
///
/// Why this method: every step is `O(n³)` with `O(n²)` memory (an inverse per sign iteration,
/// typically 6–10 of them; one QR; a Schur form per refinement step), it needs neither an
/// initial stabilising gain (Newton–Kleinman alone does) nor an ordered Schur form of the
/// Hamiltonian (the Schur method of Laub needs eigenvalue reordering, which nalgebra lacks), and
/// it converges globally for any Hamiltonian without imaginary-axis eigenvalues. The refinement
/// repairs the accuracy the sign iteration loses on ill-conditioned problems. Measured (release,
/// `benches/scale.rs`): about 40 ms at n = 60 and 1 s at n = 200, almost all of it the sign
/// iteration.
///
/// Errors: shapes or finiteness; `Q` or `R` not symmetric; `R` not positive definite or `Q` not
/// positive semidefinite ([`LinalgError::NotPositiveDefinite`]); `(A, B)` not stabilisable
/// ([`LinalgError::NotStabilisable`]); the sign iteration failing, e.g. because `H` has
/// eigenvalues on the imaginary axis (an unobservable mode of `(Q, A)` there)
/// ([`LinalgError::NoConvergence`], [`LinalgError::Singular`]).
pub fn care(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>) -> Result<CareSolution, LinalgError> {
    let n = check_square("a", a)?;
    check_shape("b", b, n, usize::MAX)?;
    let m = b.ncols();
    check_shape("q", q, n, n)?;
    check_shape("r", r, m, m)?;
    check_symmetric("q", q)?;
    check_symmetric("r", r)?;
    let r_chol = symmetrise(r).cholesky().ok_or(LinalgError::NotPositiveDefinite { what: "r" })?;
    let q = symmetrise(q);
    let q_min = symmetric_eigenvalues("eigenvalues of q", &q)?.iter().copied().fold(f64::INFINITY, f64::min);
    if n > 0 && q_min < -1e-12 * max_abs(&q).max(1.0) {
        return Err(LinalgError::NotPositiveDefinite { what: "q (must be positive semidefinite)" });
    }
    is_stabilisable(a, b)?;
    if n == 0 {
        return Ok(CareSolution {
            x: DMatrix::zeros(0, 0),
            k: DMatrix::zeros(m, 0),
            residual: 0.0,
            relative_residual: 0.0,
            sign_iterations: 0,
            kleinman_steps: 0,
        });
    }

    // G = B R⁻¹ Bᵀ.
    let r_inv_bt = r_chol.solve(&b.transpose());
    let g = symmetrise(&(b * &r_inv_bt));
    let mut h = DMatrix::zeros(2 * n, 2 * n);
    h.view_mut((0, 0), (n, n)).copy_from(a);
    h.view_mut((0, n), (n, n)).copy_from(&(-&g));
    h.view_mut((n, 0), (n, n)).copy_from(&(-&q));
    h.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));

    let (w, sign_iterations) = matrix_sign(&h)?;
    let w11 = w.view((0, 0), (n, n));
    let w12 = w.view((0, n), (n, n));
    let w21 = w.view((n, 0), (n, n));
    let w22 = w.view((n, n), (n, n));
    let eye = DMatrix::<f64>::identity(n, n);
    let mut lhs = DMatrix::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n)).copy_from(&w12);
    lhs.view_mut((n, 0), (n, n)).copy_from(&(w22 + &eye));
    let mut rhs = DMatrix::zeros(2 * n, n);
    rhs.view_mut((0, 0), (n, n)).copy_from(&(-(w11 + &eye)));
    rhs.view_mut((n, 0), (n, n)).copy_from(&(-w21));
    // Least squares by Householder QR: lhs = QR, X = R⁻¹ (Qᵀ rhs)₁..ₙ.
    let qr = lhs.qr();
    let r_factor = qr.r();
    let r_diag: Vec<f64> = r_factor.diagonal().iter().map(|d| d.abs()).collect();
    let (d_max, d_min) = r_diag.iter().fold((0.0f64, f64::INFINITY), |(hi, lo), d| (hi.max(*d), lo.min(*d)));
    // A rank test only (|r_ii| ≥ σ_min): the accuracy of X is checked below through the
    // residual and A + BK.
    if d_min.is_nan() || d_min <= d_max * (2 * n) as f64 * f64::EPSILON {
        return Err(LinalgError::Singular { what: "stable invariant subspace of the Hamiltonian (no stabilising solution)" });
    }
    let mut qtb = rhs;
    qr.q_tr_mul(&mut qtb);
    let singular = LinalgError::Singular { what: "stable invariant subspace of the Hamiltonian (no stabilising solution)" };
    let x0 = r_factor.solve_upper_triangular(&qtb.rows(0, n).into_owned()).ok_or(singular)?;
    let mut x = symmetrise(&x0);
    super::check_finite("riccati solution", &x)?;
    let mut residual = care_residual_with(a, &g, &q, &x);

    // Newton–Kleinman refinement, taken while the residual is above the rounding level of its
    // evaluation and kept only while it helps. Each step is one Schur form of A + BKⱼ: its
    // stability is read off the form, then the Lyapunov equation is solved on it.
    let mut kleinman_steps = 0;
    for _ in 0..KLEINMAN_MAX_STEPS {
        if residual <= 4.0 * f64::EPSILON * care_residual_scale(a, &g, &q, &x) {
            break;
        }
        let k = -r_chol.solve(&(b.transpose() * &x));
        let a_k = a + b * &k;
        if super::check_finite("a + bk", &a_k).is_err() {
            break;
        }
        let Ok(schur) = real_schur("Schur form of A + BK", &a_k) else { break };
        if schur.spectral_abscissa() >= -stability_margin(&a_k) {
            break;
        }
        let rhs_q = symmetrise(&(&q + k.transpose() * r * &k));
        let Ok(x_next) = lyapunov_schur(&a_k, &schur, &rhs_q) else {
            break;
        };
        let res_next = care_residual_with(a, &g, &q, &x_next);
        if res_next.is_nan() || res_next >= residual {
            break;
        }
        x = x_next;
        residual = res_next;
        kleinman_steps += 1;
    }

    let k = -r_chol.solve(&(b.transpose() * &x));
    is_hurwitz(&(a + b * &k))?;
    let relative_residual = residual / care_residual_scale(a, &g, &q, &x);
    if relative_residual.is_nan() || relative_residual > RELATIVE_RESIDUAL_LIMIT {
        return Err(LinalgError::NoConvergence {
            what: "Riccati solution (residual too large)",
            iterations: sign_iterations + kleinman_steps,
        });
    }
    Ok(CareSolution { x, k, residual, relative_residual, sign_iterations, kleinman_steps })
}

/// The LQR gain `K = −R⁻¹BᵀX` (`m × n`, feedback `u = Kx`) from the stabilising solution of
/// `AᵀX + XA − XBR⁻¹BᵀX + Q = 0`; `A + BK` is Hurwitz. See [`care`] for method and errors.
pub fn lqr(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>) -> Result<DMatrix<f64>, LinalgError> {
    Ok(care(a, b, q, r)?.k)
}

/// `max_ij |(AᵀX + XA − XBR⁻¹BᵀX + Q)_ij|`, the max-abs (absolute) CARE residual.
///
/// Errors: shapes or finiteness; `R` singular.
pub fn care_residual(a: &DMatrix<f64>, b: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>, x: &DMatrix<f64>) -> Result<f64, LinalgError> {
    let n = check_square("a", a)?;
    check_shape("b", b, n, usize::MAX)?;
    let m = b.ncols();
    check_shape("q", q, n, n)?;
    check_shape("r", r, m, m)?;
    check_shape("x", x, n, n)?;
    if m == 0 {
        // No inputs: G = BR⁻¹Bᵀ = 0 (and nalgebra's LU solve underflows on 0×0).
        return Ok(care_residual_with(a, &DMatrix::zeros(n, n), q, x));
    }
    let r_inv_bt = r.clone().lu().solve(&b.transpose()).ok_or(LinalgError::Singular { what: "r" })?;
    Ok(care_residual_with(a, &(b * r_inv_bt), q, x))
}

/// Limit on [`CareSolution::relative_residual`].
const RELATIVE_RESIDUAL_LIMIT: f64 = 1e-10;

/// `max(|Aᵀ||X| + |X||A| + |X||G||X| + |Q|)` with `|·|` taken entrywise: the size of the
/// rounding error of evaluating the residual, so the relative residual is about `ε` for a
/// solution that is exact to working precision (at least `f64::MIN_POSITIVE`).
fn care_residual_scale(a: &DMatrix<f64>, g: &DMatrix<f64>, q: &DMatrix<f64>, x: &DMatrix<f64>) -> f64 {
    let (a, g, q, x) = (a.abs(), g.abs(), q.abs(), x.abs());
    let t = a.transpose() * &x + &x * &a + &x * g * &x + q;
    max_abs(&t).max(f64::MIN_POSITIVE)
}

/// `max|AᵀX + XA − XGX + Q|` with `G = BR⁻¹Bᵀ` given.
fn care_residual_with(a: &DMatrix<f64>, g: &DMatrix<f64>, q: &DMatrix<f64>, x: &DMatrix<f64>) -> f64 {
    max_abs(&(a.transpose() * x + x * a - x * g * x + q))
}

/// `sign(H)` by the determinant-scaled Newton iteration; returns it and the iteration count.
fn matrix_sign(h: &DMatrix<f64>) -> Result<(DMatrix<f64>, usize), LinalgError> {
    let big_n = h.nrows() as f64;
    let mut z = h.clone();
    let mut scaling = true;
    for it in 1..=SIGN_MAX_ITERATIONS {
        let lu = z.clone().lu();
        let log_det: f64 = lu.u().diagonal().iter().map(|d| d.abs().ln()).sum();
        let z_inv =
            lu.try_inverse().ok_or(LinalgError::Singular { what: "Hamiltonian sign iteration (eigenvalue on the imaginary axis)" })?;
        let c = if scaling { (log_det / big_n).exp() } else { 1.0 };
        if !c.is_finite() || c <= 0.0 {
            return Err(LinalgError::NonFinite { what: "Hamiltonian sign iteration scaling" });
        }
        let z_next = (&z / c + z_inv * c) * 0.5;
        super::check_finite("Hamiltonian sign iteration", &z_next)?;
        let change = one_norm(&(&z_next - &z));
        let size = one_norm(&z_next);
        z = z_next;
        if change <= 1e-13 * size {
            return Ok((z, it));
        }
        // Scaling speeds up the early iterations; turn it off near convergence so the final
        // iterations converge quadratically.
        if change <= 1e-2 * size {
            scaling = false;
        }
    }
    // Accept a solution that stalled at a level the refinement can still fix.
    let check = one_norm(&(&z * &z - DMatrix::identity(z.nrows(), z.ncols())));
    if check <= 1e-8 * big_n {
        return Ok((z, SIGN_MAX_ITERATIONS));
    }
    Err(LinalgError::NoConvergence { what: "Hamiltonian sign iteration", iterations: SIGN_MAX_ITERATIONS })
}

/// Induced 1-norm (maximum column sum).
fn one_norm(m: &DMatrix<f64>) -> f64 {
    m.column_iter().map(|c| c.iter().map(|x| x.abs()).sum::<f64>()).fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::planar_double_integrator;

    fn m(r: usize, c: usize, v: &[f64]) -> DMatrix<f64> {
        DMatrix::from_row_slice(r, c, v)
    }

    #[test]
    fn scalar_closed_form() {
        // ẋ = a x + b u: X = r (a + √(a² + b²q/r)) / b², K = −(a + √(a² + b²q/r)) / b.
        for &(a, b, q, r) in &[(1.0_f64, 1.0, 1.0, 1.0), (-2.0, 0.5, 3.0, 0.1), (4.0, 2.0, 0.0, 1.0)] {
            let s = (a * a + b * b * q / r).sqrt();
            let sol = care(&m(1, 1, &[a]), &m(1, 1, &[b]), &m(1, 1, &[q]), &m(1, 1, &[r])).unwrap();
            let x = r * (a + s) / (b * b);
            assert!((sol.x[(0, 0)] - x).abs() <= 1e-12 * x.abs().max(1.0), "{sol:?}");
            assert!((sol.k[(0, 0)] + (a + s) / b).abs() <= 1e-12 * s.max(1.0), "{sol:?}");
        }
    }

    #[test]
    fn double_integrator_closed_form() {
        // ẍ = u, Q = I, R = 1: X = [[√3, 1], [1, √3]], K = −[1, √3].
        let a = m(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = m(2, 1, &[0.0, 1.0]);
        let q = DMatrix::identity(2, 2);
        let r = m(1, 1, &[1.0]);
        let sol = care(&a, &b, &q, &r).unwrap();
        let s3 = 3.0_f64.sqrt();
        assert!((sol.k[(0, 0)] + 1.0).abs() < 1e-12, "{sol:?}");
        assert!((sol.k[(0, 1)] + s3).abs() < 1e-12, "{sol:?}");
        let want_x = m(2, 2, &[s3, 1.0, 1.0, s3]);
        assert!(max_abs(&(&sol.x - want_x)) < 1e-12);
        let res = care_residual(&a, &b, &q, &r, &sol.x).unwrap();
        assert!(res <= 1e-9, "{res:e}");
        assert!(is_hurwitz(&(&a + &b * &sol.k)).is_ok());
        eprintln!(
            "LQR double integrator: K = {:?}, residual {:e}, sign its {}, NK steps {}",
            sol.k.as_slice(),
            res,
            sol.sign_iterations,
            sol.kleinman_steps
        );
    }

    #[test]
    fn planar_and_unstable_plants() {
        let (a, b) = planar_double_integrator();
        let q = DMatrix::from_diagonal(&nalgebra::DVector::from_vec(vec![10.0, 10.0, 1.0, 1.0]));
        let r = DMatrix::identity(2, 2) * 0.5;
        let sol = care(&a, &b, &q, &r).unwrap();
        assert!(sol.residual <= 1e-9);
        assert!(is_hurwitz(&(&a + &b * &sol.k)).is_ok());
        // An unstable, non-normal 5-state plant with one input.
        let a = DMatrix::from_fn(5, 5, |i, j| {
            if j == i + 1 {
                1.0
            } else if i == 4 {
                [0.5, -1.0, 2.0, 0.3, 1.0][j]
            } else {
                0.0
            }
        });
        let b = DMatrix::from_fn(5, 1, |i, _| if i == 4 { 1.0 } else { 0.0 });
        let q = DMatrix::identity(5, 5);
        let r = m(1, 1, &[0.01]);
        let sol = care(&a, &b, &q, &r).unwrap();
        let res = care_residual(&a, &b, &q, &r, &sol.x).unwrap();
        assert!(res <= 1e-9 * max_abs(&sol.x).max(1.0), "{res:e}");
        assert!(is_hurwitz(&(&a + &b * &sol.k)).is_ok());
    }

    #[test]
    fn errors() {
        let a = m(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = m(2, 1, &[0.0, 1.0]);
        let q = DMatrix::identity(2, 2);
        assert_eq!(lqr(&a, &b, &q, &m(1, 1, &[0.0])), Err(LinalgError::NotPositiveDefinite { what: "r" }));
        assert_eq!(lqr(&a, &b, &q, &m(1, 1, &[-1.0])), Err(LinalgError::NotPositiveDefinite { what: "r" }));
        assert!(matches!(lqr(&a, &b, &(-&q), &m(1, 1, &[1.0])), Err(LinalgError::NotPositiveDefinite { .. })));
        // Unstable uncontrollable mode.
        let a2 = m(2, 2, &[1.0, 0.0, 0.0, 2.0]);
        let b2 = m(2, 1, &[1.0, 0.0]);
        assert_eq!(lqr(&a2, &b2, &q, &m(1, 1, &[1.0])), Err(LinalgError::NotStabilisable { eigenvalue: (2.0, 0.0) }));
        // Q = 0 on a marginally stable oscillator: H has eigenvalues ±i, no stabilising X.
        let osc = m(2, 2, &[0.0, 1.0, -1.0, 0.0]);
        let res = lqr(&osc, &b, &DMatrix::zeros(2, 2), &m(1, 1, &[1.0]));
        assert!(
            matches!(res, Err(LinalgError::NoConvergence { .. } | LinalgError::Singular { .. } | LinalgError::NotHurwitz { .. })),
            "{res:?}"
        );
        assert!(matches!(lqr(&a, &m(3, 1, &[0.0, 1.0, 0.0]), &q, &m(1, 1, &[1.0])), Err(LinalgError::DimensionMismatch { what: "b", .. })));
    }

    /// Random unstable plants up to n = 200 (entries uniform in [−1, 1), shifted to spectral
    /// abscissa +0.5; two inputs), `Q = I`, `R = I`: the stabilising solution to a relative
    /// residual of 1e-12.
    #[test]
    fn random_plants_up_to_200_states() {
        use rand_core::SeedableRng;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        for n in [3usize, 10, 30, 60, 100, 200] {
            let m = crate::lyapunov::tests::random_matrix(&mut rng, n, n);
            let alpha = crate::spectral_abscissa(&m).unwrap().0;
            let a = &m - DMatrix::identity(n, n) * (alpha - 0.5);
            let b = crate::lyapunov::tests::random_matrix(&mut rng, n, 2);
            let (q, r) = (DMatrix::identity(n, n), DMatrix::identity(2, 2));
            let start = std::time::Instant::now();
            let sol = care(&a, &b, &q, &r).unwrap_or_else(|e| panic!("n = {n}: {e}"));
            eprintln!(
                "n = {n:3}: relative residual {:.1e}, sign iterations {}, Newton–Kleinman steps {}, {:.0?}",
                sol.relative_residual,
                sol.sign_iterations,
                sol.kleinman_steps,
                start.elapsed()
            );
            assert!(sol.relative_residual <= 1e-12, "n = {n}: {:e}", sol.relative_residual);
            assert!(is_hurwitz(&(&a + &b * &sol.k)).is_ok(), "n = {n}: A + BK not stable");
        }
    }

    /// Cases the property test found (nearly uncontrollable plants with ‖X‖ up to ~1e8, and the
    /// matrix on which nalgebra's SVD was inaccurate), kept as deterministic regressions.
    #[test]
    fn property_test_regressions() {
        let cases: [(&[f64], usize, &[f64], usize); 3] = [
            (
                &[
                    -1.8173559582421426,
                    1.7981377123966544,
                    1.7837351510230492,
                    0.22026675715593003,
                    0.7537066585479715,
                    0.0,
                    -0.7670694096932907,
                    0.5491091708302654,
                    1.0099121340740398,
                ],
                3,
                &[-0.9915267335759326, 0.7348574020068337, -0.10226228858552788],
                1,
            ),
            (
                &[
                    1.627956813659033,
                    0.6865314124052999,
                    1.124276750457954,
                    -0.9279367740542364,
                    -0.28215879519341625,
                    -0.47385887502773066,
                    -0.02449990349329073,
                    -0.5916524835644451,
                    0.5030577567815763,
                    0.7464245055294735,
                    -0.10706045840142368,
                    1.2390340900898638,
                    0.2978390124860722,
                    0.5115313525618032,
                    -1.482458599319782,
                    1.2822598729068369,
                    1.329359048137162,
                    -1.6106996162717595,
                    -0.4042053538914092,
                    1.0608515604231006,
                    -1.7081667394800977,
                    1.9074015398455817,
                    0.3412884822925892,
                    -1.113637253351027,
                    -0.407453963855219,
                    -1.880451171090715,
                    0.5207417098903976,
                    -0.5803162929344328,
                    -0.2853735323295566,
                    0.6457317979948246,
                    -1.9702250468069118,
                    -1.7242072550045762,
                    -0.34974829218425746,
                    -0.9318090962632284,
                    -1.7085105469791309,
                    -1.5439953106827553,
                ],
                6,
                &[
                    0.38763696701188866,
                    -0.6100989556766256,
                    -1.1337149038387622,
                    0.2136182159564764,
                    -0.7385095238482361,
                    1.076160111894026,
                ],
                1,
            ),
            (
                &[
                    1.0344138535569172,
                    -1.0182695030132223,
                    -1.8320301745733574,
                    -1.4041828732817718,
                    0.8940027697967396,
                    -1.0428725936653733,
                    1.043759205033996,
                    -1.5242787718177637,
                    -0.6649347193906592,
                    0.5621823409525863,
                    1.9663893543057334,
                    1.6371685198216601,
                    -1.5267018042122784,
                    -1.2359440109363766,
                    1.5104851715939673,
                    -1.26845003711265,
                    -1.2200189998246986,
                    1.8315090917379928,
                    0.5282255662620378,
                    -0.5303020953666157,
                    1.2475028750953354,
                    0.5764252656844018,
                    -0.6754903740892714,
                    -1.8863712263801062,
                    -1.6898624135348734,
                    0.4419261980843509,
                    1.1720245659702089,
                    -0.49348848418892177,
                    0.4753280228365265,
                    -1.7905144712131926,
                    -0.8153282970501212,
                    -1.251537685374621,
                    -0.5727612375449059,
                    -1.769704845569824,
                    0.08066946992216888,
                    -0.2424305834238263,
                    1.4645190706933464,
                    -0.04374684950754201,
                    1.1878328321022444,
                    -1.7881220703730771,
                    0.9326941675037893,
                    1.3384445284948474,
                    1.685824493764224,
                    -0.2786468998933996,
                    1.8434057331960394,
                    -0.6855222273216041,
                    -1.3060890458414045,
                    1.219506529489086,
                    -0.10520844019698476,
                    -0.7733416558146076,
                    0.9382219204751853,
                    0.10211599273821338,
                    1.1871226709764187,
                    -1.523538846919913,
                    0.30773869753163663,
                    -1.933905186949144,
                    0.389948419081677,
                    1.0509585111034803,
                    0.8931223885428077,
                    1.347058359192422,
                    -0.2784154636016223,
                    -0.05512934149141309,
                    -1.8688509781505593,
                    -1.7884475419900694,
                ],
                8,
                &[
                    1.4629061472846192,
                    0.9336444996072236,
                    -0.09582608586648562,
                    1.7455323791776258,
                    -1.616705769291315,
                    0.5113802146549261,
                    1.9631025982678234,
                    -0.7725371564370916,
                    1.3713555801053012,
                    -0.7021694489541005,
                    -1.6349900303105371,
                    -1.2473676356136056,
                    -0.8787887163481163,
                    0.3051506655615926,
                    1.670645998574578,
                    1.9947094514406465,
                    1.8646169963602117,
                    0.8962541441873836,
                    -1.590704103092067,
                    -0.8916193499148158,
                    0.7928785682302888,
                    1.1522815149003403,
                    0.6787915819510781,
                    1.1540369917950166,
                ],
                3,
            ),
        ];
        for (a, n, b, m) in cases {
            let a = DMatrix::from_column_slice(n, n, a);
            let b = DMatrix::from_column_slice(n, m, b);
            let q = DMatrix::identity(n, n);
            let r = DMatrix::identity(m, m);
            let sol = care(&a, &b, &q, &r).unwrap();
            assert!(sol.relative_residual <= 1e-12, "{sol:?}");
            assert!(is_hurwitz(&(&a + &b * &sol.k)).is_ok());
        }
    }
}
