//! Spectra, the Hurwitz test, controllability and stabilisability.

use nalgebra::{DMatrix, DVector, Schur};

use super::jacobi::svd;
use super::{check_shape, check_square, LinalgError};

/// Iteration budget for the QR algorithm (Schur form) on an `n × n` problem.
fn iteration_budget(n: usize) -> usize {
    1000 + 100 * n
}

/// A real eigenvalue whose real part is within this margin of zero, relative to
/// `max(1, ‖A‖_F)`, counts as *not* stable: `√ε ≈ 1.5e-8`, the accuracy of a computed
/// eigenvalue of a 2×2 Jordan block.
pub(super) fn stability_margin(a: &DMatrix<f64>) -> f64 {
    f64::EPSILON.sqrt() * a.norm().max(1.0)
}

/// The eigenvalues `(re, im)` of a square matrix, sorted by decreasing real part, then by
/// decreasing imaginary part.
///
/// Computed from the real Schur form (Francis double-shift QR, `nalgebra::Schur`) of the
/// balanced matrix `D⁻¹AD` (Parlett–Reinsch, diagonal `D` of powers of two); complex
/// eigenvalues come in conjugate pairs. nalgebra's QR has no exceptional shifts and stalls on
/// some structured matrices (e.g. the 4×4 cyclic permutation); when it does, the QR is retried
/// on `HᵀAH` for two fixed Householder reflectors `H` (an orthogonal similarity, so the
/// spectrum is unchanged but the Hessenberg form differs). A Schur form `QTQᵀ` that differs
/// from its input by more than `1000 n ε ‖A‖_max` is rejected the same way.
///
/// A repeated eigenvalue of a non-diagonalisable matrix is only accurate to about `√ε · ‖A‖`
/// (e.g. the Jordan block of `[[0,1],[-4,-4]]` gives `−2 ± O(1e-8)`, possibly with a tiny
/// imaginary part), which is a property of the problem, not of the algorithm.
///
/// Errors: `a` not square or not finite; the QR iteration not converging on any attempt.
pub fn eigenvalues(a: &DMatrix<f64>) -> Result<Vec<(f64, f64)>, LinalgError> {
    let n = check_square("a", a)?;
    if n == 0 {
        // nalgebra's Schur::complex_eigenvalues underflows on a 0×0 matrix.
        return Ok(Vec::new());
    }
    let iterations = iteration_budget(n);
    let balanced = balance(a);
    let mut attempts = vec![balanced.clone()];
    for seed in [0.618_033_988_749_895, 0.414_213_562_373_095] {
        // v_i = frac((i + 1)·seed) − 1/2: a fixed, generic direction.
        let v = DVector::from_fn(n, |i, _| ((i + 1) as f64 * seed).fract() - 0.5);
        let vv = v.norm_squared();
        if vv > 0.0 {
            let h = DMatrix::identity(n, n) - (&v * v.transpose()) * (2.0 / vv);
            attempts.push(&h * &balanced * &h);
        }
    }
    for m in attempts {
        let Some(schur) = Schur::try_new(m.clone(), f64::EPSILON, iterations) else {
            continue;
        };
        let mut out: Vec<(f64, f64)> = schur.complex_eigenvalues().iter().map(|z| (z.re, z.im)).collect();
        // Accept only a decomposition that reproduces its input (nalgebra's SVD, at least,
        // can return wrong factors without failing; see jacobi.rs).
        let (q, t) = schur.unpack();
        let error = super::max_abs(&(&q * t * q.transpose() - &m));
        let limit = 1e3 * (n as f64) * f64::EPSILON * super::max_abs(&m);
        if error.is_nan() || error > limit {
            continue;
        }
        if out.iter().any(|(re, im)| !re.is_finite() || !im.is_finite()) {
            return Err(LinalgError::NonFinite { what: "eigenvalues" });
        }
        out.sort_by(|x, y| y.0.total_cmp(&x.0).then(y.1.total_cmp(&x.1)));
        return Ok(out);
    }
    Err(LinalgError::NoConvergence { what: "Schur decomposition (QR algorithm)", iterations })
}

/// `D⁻¹ A D` for the diagonal `D` (powers of two, so exact) of Parlett–Reinsch balancing: each
/// row and column pair gets comparable 2-norms, which makes computed eigenvalues of badly
/// scaled matrices more accurate. At most 100 sweeps; scale factors stay in `[2⁻⁶⁰, 2⁶⁰]`.
fn balance(a: &DMatrix<f64>) -> DMatrix<f64> {
    let n = a.nrows();
    let mut m = a.clone();
    let mut d = vec![0i32; n]; // log₂ of the scale of row/column i
    for _ in 0..100 {
        let mut converged = true;
        for i in 0..n {
            let c: f64 = (0..n).filter(|&k| k != i).map(|k| m[(k, i)].powi(2)).sum::<f64>().sqrt();
            let r: f64 = (0..n).filter(|&k| k != i).map(|k| m[(i, k)].powi(2)).sum::<f64>().sqrt();
            if c == 0.0 || r == 0.0 || !c.is_finite() || !r.is_finite() {
                continue;
            }
            // f = 2^e with c·f ≈ r/f, i.e. e ≈ log₂(r/c)/2.
            let e = ((r / c).log2() / 2.0).round() as i32;
            let e = e.clamp(-60 - d[i], 60 - d[i]);
            if e == 0 {
                continue;
            }
            let f = 2f64.powi(e);
            // Only accept a clear improvement (as LAPACK's 0.95 rule).
            if (c * f).powi(2) + (r / f).powi(2) < 0.95 * (c * c + r * r) {
                converged = false;
                d[i] += e;
                for k in 0..n {
                    m[(k, i)] *= f;
                    m[(i, k)] /= f;
                }
            }
        }
        if converged {
            break;
        }
    }
    m
}

/// The eigenvalue `(re, im)` with the largest real part (its real part is the spectral
/// abscissa `α(A) = max Re λ`). For a 0×0 matrix returns `(−∞, 0)`.
///
/// Errors: as [`eigenvalues`].
pub fn spectral_abscissa(a: &DMatrix<f64>) -> Result<(f64, f64), LinalgError> {
    Ok(eigenvalues(a)?.first().copied().unwrap_or((f64::NEG_INFINITY, 0.0)))
}

/// `Ok(())` when `A` is Hurwitz: every eigenvalue has `Re λ < −√ε · max(1, ‖A‖_F)`.
///
/// The margin `√ε·max(1,‖A‖_F)` (≈ 1.5e-8 for a unit-size matrix) rejects matrices that are only
/// marginally stable to rounding, e.g. a perturbed Jordan block at 0.
///
/// Errors: [`LinalgError::NotHurwitz`] with the eigenvalue of largest real part; otherwise as
/// [`eigenvalues`].
pub fn is_hurwitz(a: &DMatrix<f64>) -> Result<(), LinalgError> {
    is_hurwitz_spectrum(a, &eigenvalues(a)?)
}

/// [`is_hurwitz`] for a matrix whose [`eigenvalues`] are already computed (sorted as
/// [`eigenvalues`] returns them, by decreasing real part), so a caller that needs both the
/// spectrum and the verdict runs the QR algorithm once.
///
/// Errors: [`LinalgError::NotHurwitz`] with the eigenvalue of largest real part.
pub fn is_hurwitz_spectrum(a: &DMatrix<f64>, eigenvalues: &[(f64, f64)]) -> Result<(), LinalgError> {
    let worst = eigenvalues.first().copied().unwrap_or((f64::NEG_INFINITY, 0.0));
    if worst.0 < -stability_margin(a) {
        Ok(())
    } else {
        Err(LinalgError::NotHurwitz { eigenvalue: worst })
    }
}

/// The Kalman controllability matrix `[B  AB  A²B  …  Aⁿ⁻¹B]` (`n × n·m`).
///
/// Errors: `a` not square, `b` not `n × m`, or either not finite.
pub fn controllability_matrix(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<DMatrix<f64>, LinalgError> {
    let n = check_square("a", a)?;
    check_shape("b", b, n, usize::MAX)?;
    let m = b.ncols();
    let mut out = DMatrix::zeros(n, n * m);
    let mut block = b.clone();
    for k in 0..n {
        out.view_mut((0, k * m), (n, m)).copy_from(&block);
        block = a * &block;
    }
    Ok(out)
}

/// `rank [B  AB  …  Aⁿ⁻¹B]`, the dimension of the controllable subspace of `(A, B)`.
///
/// Computed without forming the Kalman matrix, whose blocks `AᵏB` shrink or grow like `‖A‖ᵏ`
/// (with `A` scaled to unit norm, the 19th block of a chain of 19 integrators is `6⁻¹⁸ ≈ 1e-14`
/// and fell under the rank tolerance). Instead, the orthogonal staircase (block Krylov with
/// re-orthogonalisation; the controllability staircase form of Van Dooren): `V₀` = the left
/// singular vectors of `B` with `σ > √ε σ_max(B)`; then repeatedly `W = A Vₖ` with its
/// components along the basis so far removed (classical Gram–Schmidt, twice), and `Vₖ₊₁` = the
/// left singular vectors of `W` with `σ > √ε ‖A‖_F`, until no new direction appears or the
/// basis has `n` columns. Every step works on orthonormal vectors, so a chain of integrators
/// has `σ = 1` at every step, whatever its length.
///
/// The tolerance `√ε ≈ 1.5e-8` (the margin of [`is_hurwitz`]) is far above rounding: a plant
/// that is uncontrollable only up to rounding (a structural zero entered or formed inexactly,
/// e.g. `T A Tᵀ` for an orthogonal `T`) leaks rounding into the next direction, amplified by
/// the inverse sizes of the earlier steps, and must still count as uncontrollable. So a mode
/// coupled to the inputs more weakly than `√ε ‖A‖_F` counts as uncontrollable: its Lyapunov
/// energy and LQR gains would be ill-conditioned beyond use. `O(n³)` operations, `O(n²)`
/// memory.
///
/// Errors: `a` not square, `b` not `n × m`, either not finite; an SVD not converging.
pub fn controllability_rank(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<usize, LinalgError> {
    Ok(controllable_subspace(a, b)?.ncols())
}

/// Relative rank tolerance of the staircase, `√ε` (see [`controllability_rank`]).
const STAIRCASE_TOLERANCE: f64 = 1.490_116_119_384_765_6e-8;

/// An orthonormal basis (`n × r`) of the controllable subspace `span{B, AB, …}`, by the
/// staircase of [`controllability_rank`].
///
/// Errors: as [`controllability_rank`].
pub(super) fn controllable_subspace(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<DMatrix<f64>, LinalgError> {
    let n = check_square("a", a)?;
    check_shape("b", b, n, usize::MAX)?;
    let m = b.ncols();
    if n == 0 || m == 0 {
        return Ok(DMatrix::zeros(n, 0));
    }
    let first = svd("controllability staircase (SVD of B)", b)?;
    let sigma_max = first.sigma.first().copied().unwrap_or(0.0);
    let keep = first.rank(STAIRCASE_TOLERANCE * sigma_max);
    let mut new = first.u.columns(0, keep).into_owned();
    let mut basis = new.clone();
    let tol = STAIRCASE_TOLERANCE * a.norm();
    while new.ncols() > 0 && basis.ncols() < n {
        let mut w = a * &new;
        for _ in 0..2 {
            let along = basis.transpose() * &w;
            w -= &basis * along;
        }
        let step = svd("controllability staircase (SVD of A·V)", &w)?;
        let keep = step.rank(tol).min(n - basis.ncols());
        new = step.u.columns(0, keep).into_owned();
        let r = basis.ncols();
        basis = basis.insert_columns(r, keep, 0.0);
        basis.columns_mut(r, keep).copy_from(&new);
    }
    Ok(basis)
}

/// An orthonormal basis (`n × (n − r)`) of the orthogonal complement of the span of the
/// orthonormal columns of `v` (`n × r`): Gram–Schmidt (twice) on the unit vectors `e_i`, taking
/// at each step the one with the largest remaining component outside the span so far.
fn orthonormal_complement(v: &DMatrix<f64>) -> DMatrix<f64> {
    let (n, r) = v.shape();
    let mut w = DMatrix::<f64>::zeros(n, n - r);
    // remaining[i] = ‖e_i − [V W] [V W]ᵀ e_i‖² = 1 − ‖row i of [V W]‖².
    let mut remaining: Vec<f64> = (0..n).map(|i| 1.0 - v.row(i).norm_squared()).collect();
    let mut used = vec![false; n];
    for k in 0..(n - r) {
        let Some(i) = (0..n).filter(|&i| !used[i]).max_by(|&x, &y| remaining[x].total_cmp(&remaining[y])) else { break };
        used[i] = true;
        let mut x = DVector::<f64>::zeros(n);
        x[i] = 1.0;
        for _ in 0..2 {
            let along_v = v.transpose() * &x;
            x -= v * along_v;
            let done = w.columns(0, k);
            let along_w = done.transpose() * &x;
            x -= done * along_w;
        }
        let norm = x.norm();
        if norm > 0.0 {
            x /= norm;
        }
        for (j, rem) in remaining.iter_mut().enumerate() {
            *rem -= x[j] * x[j];
        }
        w.column_mut(k).copy_from(&x);
    }
    w
}

/// `true` when `(A, B)` is controllable: [`controllability_rank`] equals `n`.
///
/// Errors: as [`controllability_rank`].
pub fn is_controllable(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<bool, LinalgError> {
    Ok(controllability_rank(a, b)? == a.nrows())
}

/// `Ok(())` when `(A, B)` is stabilisable: every uncontrollable mode is stable, i.e. has
/// `Re λ < −√ε·max(1,‖A‖_F)` (the [`is_hurwitz`] margin).
///
/// The uncontrollable modes are the eigenvalues of `A₂₂ = Wᵀ A W`, where `W` is an
/// orthonormal basis of the orthogonal complement of the controllable subspace `span V` (the
/// staircase of [`controllability_rank`]): in the orthonormal basis `[V W]`, `A` is block upper
/// triangular `[[A₁₁, A₁₂], [0, A₂₂]]` and the uncontrollable part is `A₂₂` (Kalman
/// decomposition). `O(n³)` operations, where a PBH rank test at every unstable eigenvalue would
/// need one `2n × 2(n+m)` SVD per eigenvalue.
///
/// Errors: [`LinalgError::NotStabilisable`] with the uncontrollable mode of largest real part;
/// otherwise as [`eigenvalues`] and [`controllability_rank`].
pub fn is_stabilisable(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<(), LinalgError> {
    let basis = controllable_subspace(a, b)?;
    if basis.ncols() == a.nrows() {
        return Ok(());
    }
    let w = orthonormal_complement(&basis);
    let a22 = w.transpose() * a * &w;
    let worst = spectral_abscissa(&a22)?;
    if worst.0 < -stability_margin(a) {
        Ok(())
    } else {
        Err(LinalgError::NotStabilisable { eigenvalue: worst })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::{planar_closed_loop, planar_double_integrator};

    fn close(x: (f64, f64), y: (f64, f64), tol: f64) -> bool {
        (x.0 - y.0).abs() <= tol && (x.1 - y.1).abs() <= tol
    }

    #[test]
    fn known_spectra() {
        // Upper triangular: eigenvalues are the diagonal.
        let a = DMatrix::from_row_slice(3, 3, &[-1.0, 2.0, 3.0, 0.0, -5.0, 7.0, 0.0, 0.0, 0.5]);
        let ev = eigenvalues(&a).unwrap();
        let want = [(0.5, 0.0), (-1.0, 0.0), (-5.0, 0.0)];
        for (e, w) in ev.iter().zip(want) {
            assert!(close(*e, w, 1e-12), "{ev:?}");
        }
        // Damped rotation: −1 ± 2i.
        let a = DMatrix::from_row_slice(2, 2, &[-1.0, -2.0, 2.0, -1.0]);
        let ev = eigenvalues(&a).unwrap();
        assert!(close(ev[0], (-1.0, 2.0), 1e-12), "{ev:?}");
        assert!(close(ev[1], (-1.0, -2.0), 1e-12), "{ev:?}");
        // Companion matrix of (s+1)(s+2)(s+3) = s³ + 6s² + 11s + 6.
        let a = DMatrix::from_row_slice(3, 3, &[0.0, 1.0, 0.0, 0.0, 0.0, 1.0, -6.0, -11.0, -6.0]);
        let ev = eigenvalues(&a).unwrap();
        for (e, w) in ev.iter().zip([(-1.0, 0.0), (-2.0, 0.0), (-3.0, 0.0)]) {
            assert!(close(*e, w, 1e-10), "{ev:?}");
        }
        assert!(is_hurwitz(&a).is_ok());
    }

    #[test]
    fn structured_and_badly_scaled() {
        // Cyclic permutations: eigenvalues are the n-th roots of unity (nalgebra's plain QR
        // stalls on n = 4, 8, ...; the Householder retry handles them).
        for n in [3usize, 4, 5, 8, 12, 20] {
            let p = DMatrix::from_fn(n, n, |i, j| if (i + 1) % n == j { 1.0 } else { 0.0 });
            let ev = eigenvalues(&p).unwrap();
            assert_eq!(ev.len(), n);
            for (re, im) in &ev {
                assert!(((re * re + im * im).sqrt() - 1.0).abs() < 1e-10, "n = {n}: {ev:?}");
            }
            assert!((ev[0].0 - 1.0).abs() < 1e-10 && ev[0].1.abs() < 1e-10);
        }
        // D⁻¹ diag-similar to [[1,1,0],[1,2,1],[0,1,3]] (eigenvalues 2, 2 ± √3).
        let a = DMatrix::from_row_slice(3, 3, &[1.0, 1e6, 0.0, 1e-6, 2.0, 1e8, 0.0, 1e-8, 3.0]);
        let ev = eigenvalues(&a).unwrap();
        let s3 = 3.0_f64.sqrt();
        for (e, w) in ev.iter().zip([2.0 + s3, 2.0, 2.0 - s3]) {
            assert!((e.0 - w).abs() < 1e-13 && e.1 == 0.0, "{ev:?}");
        }
    }

    #[test]
    fn repeated_eigenvalue_of_double_integrator_loop() {
        // kp = kd = −4: s² + 4s + 4 = (s + 2)², a Jordan block.
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -4.0, -4.0]);
        let ev = eigenvalues(&a).unwrap();
        assert_eq!(ev.len(), 2);
        for e in &ev {
            assert!(close(*e, (-2.0, 0.0), 1e-6), "{ev:?}");
        }
        assert!(is_hurwitz(&a).is_ok());
        // The planar 4×4 version has −2 with algebraic multiplicity 4.
        let a4 = planar_closed_loop(-4.0, -4.0);
        let ev = eigenvalues(&a4).unwrap();
        assert_eq!(ev.len(), 4);
        for e in &ev {
            assert!(close(*e, (-2.0, 0.0), 1e-6), "{ev:?}");
        }
        assert!(is_hurwitz(&a4).is_ok());
    }

    #[test]
    fn hurwitz_rejects_marginal_and_unstable() {
        let di = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        assert_eq!(is_hurwitz(&di), Err(LinalgError::NotHurwitz { eigenvalue: (0.0, 0.0) }));
        let osc = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -1.0, 0.0]);
        match is_hurwitz(&osc) {
            Err(LinalgError::NotHurwitz { eigenvalue }) => {
                assert!(close(eigenvalue, (0.0, 1.0), 1e-12))
            }
            other => panic!("{other:?}"),
        }
        let nan = DMatrix::from_element(2, 2, f64::NAN);
        assert_eq!(is_hurwitz(&nan), Err(LinalgError::NonFinite { what: "a" }));
        let rect = DMatrix::zeros(2, 3);
        assert!(matches!(eigenvalues(&rect), Err(LinalgError::DimensionMismatch { .. })));
    }

    #[test]
    fn controllability() {
        let (a, b) = planar_double_integrator();
        assert_eq!(controllability_rank(&a, &b).unwrap(), 4);
        assert!(is_controllable(&a, &b).unwrap());
        assert!(is_stabilisable(&a, &b).is_ok());
        // Only the x axis actuated: rank 2, and the y axis (eigenvalue 0) is not stabilisable.
        let b1 = b.columns(0, 1).into_owned();
        assert_eq!(controllability_rank(&a, &b1).unwrap(), 2);
        assert!(!is_controllable(&a, &b1).unwrap());
        assert!(matches!(is_stabilisable(&a, &b1), Err(LinalgError::NotStabilisable { .. })));
        // An uncontrollable but stable mode is stabilisable.
        let a2 = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 0.0, -3.0]);
        let b2 = DMatrix::from_row_slice(2, 1, &[1.0, 0.0]);
        assert_eq!(controllability_rank(&a2, &b2).unwrap(), 1);
        assert!(is_stabilisable(&a2, &b2).is_ok());
        // An uncontrollable unstable oscillation 1 ± i.
        let a3 = DMatrix::from_row_slice(3, 3, &[1.0, -1.0, 0.0, 1.0, 1.0, 0.0, 0.0, 0.0, -1.0]);
        let b3 = DMatrix::from_row_slice(3, 1, &[0.0, 0.0, 1.0]);
        match is_stabilisable(&a3, &b3) {
            Err(LinalgError::NotStabilisable { eigenvalue }) => {
                assert!((eigenvalue.0 - 1.0).abs() < 1e-12 && (eigenvalue.1.abs() - 1.0).abs() < 1e-12)
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(controllability_rank(&a, &DMatrix::zeros(4, 2)).unwrap(), 0);
    }

    /// `dim` axes of a chain of `order` integrators each (the `integrator_chain` plant's open
    /// loop): state (axis-major) position, velocity, …; the input drives the last of each chain.
    fn integrator_chains(order: usize, dim: usize) -> (DMatrix<f64>, DMatrix<f64>) {
        let n = order * dim;
        let mut a = DMatrix::zeros(n, n);
        let mut b = DMatrix::zeros(n, dim);
        for axis in 0..dim {
            for k in 0..order - 1 {
                a[(axis * order + k, axis * order + k + 1)] = 1.0;
            }
            b[(axis * order + order - 1, axis)] = 1.0;
        }
        (a, b)
    }

    #[test]
    fn integrator_chains_are_controllable_at_every_order() {
        // 19 per axis (n = 38) was rank 36 with the ‖A‖-scaled Kalman matrix.
        for order in 1..=60 {
            for dim in 1..=3 {
                let (a, b) = integrator_chains(order, dim);
                assert_eq!(controllability_rank(&a, &b).unwrap(), order * dim, "order {order}, dim {dim}");
                assert!(is_stabilisable(&a, &b).is_ok());
                // Dropping the last axis's input leaves that chain (eigenvalue 0) uncontrollable.
                let b1 = b.columns(0, dim - 1).into_owned();
                assert_eq!(controllability_rank(&a, &b1).unwrap(), order * (dim - 1), "order {order}, dim {dim}, one input less");
                assert!(matches!(is_stabilisable(&a, &b1), Err(LinalgError::NotStabilisable { .. })));
            }
        }
    }

    use proptest::prelude::*;

    /// A random orthogonal `n × n` matrix (the Q of a QR factorisation of `m`).
    fn orthogonal(m: DMatrix<f64>) -> DMatrix<f64> {
        m.qr().q()
    }

    fn entries(len: usize) -> impl Strategy<Value = Vec<f64>> {
        prop::collection::vec(-2.0f64..2.0, len)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(256))]

        /// `A = T [[A₁₁, A₁₂], [0, A₂₂]] Tᵀ`, `B = T [B₁; 0]` with `T` orthogonal: the modes of
        /// `A₂₂` are uncontrollable, so the rank is at most `n₁`; generic `(A₁₁, B₁)` is
        /// controllable, so it is exactly `n₁`. Stabilisable exactly when `A₂₂` is Hurwitz.
        #[test]
        fn uncontrollable_modes_are_found(
            (n1, n2, m, a11, a12, a22, b1, t, shift) in (1usize..=6, 1usize..=4, 1usize..=2).prop_flat_map(|(n1, n2, m)| {
                let n = n1 + n2;
                (Just(n1), Just(n2), Just(m), entries(n1 * n1), entries(n1 * n2), entries(n2 * n2), entries(n1 * m), entries(n * n), -3.0f64..3.0)
            })
        ) {
            let n = n1 + n2;
            // (A₁₁, B₁) robustly controllable: the normalised Kalman matrix is not close to
            // rank deficient (else "rank n₁" is itself not decidable).
            let (a11, b1) = (DMatrix::from_row_slice(n1, n1, &a11), DMatrix::from_row_slice(n1, m, &b1));
            let kalman = controllability_matrix(&(&a11 / a11.norm().max(1e-300)), &(&b1 / b1.norm().max(1e-300))).unwrap();
            let sigma = crate::jacobi::svd("test", &kalman).unwrap().sigma;
            prop_assume!(sigma[n1 - 1] > 1e-3 * sigma[0]);
            let a22 = DMatrix::from_row_slice(n2, n2, &a22);
            let a22_abscissa = spectral_abscissa(&a22).unwrap().0;
            let a22 = &a22 - DMatrix::identity(n2, n2) * (a22_abscissa - shift);
            let mut block = DMatrix::zeros(n, n);
            block.view_mut((0, 0), (n1, n1)).copy_from(&a11);
            block.view_mut((0, n1), (n1, n2)).copy_from(&DMatrix::from_row_slice(n1, n2, &a12));
            block.view_mut((n1, n1), (n2, n2)).copy_from(&a22);
            let mut b = DMatrix::zeros(n, m);
            b.view_mut((0, 0), (n1, m)).copy_from(&b1);
            let t = orthogonal(DMatrix::from_row_slice(n, n, &t));
            let a = &t * block * t.transpose();
            let b = &t * b;
            let rank = controllability_rank(&a, &b).unwrap();
            prop_assert_eq!(rank, n1);
            prop_assert!(!is_controllable(&a, &b).unwrap());
            // The uncontrollable modes have real parts ≤ shift (equal for the rightmost one).
            let stable = shift < -0.01;
            let unstable = shift > 0.01;
            match is_stabilisable(&a, &b) {
                Ok(()) => prop_assert!(!unstable, "stabilisable with an uncontrollable mode at {shift}"),
                Err(LinalgError::NotStabilisable { eigenvalue }) => {
                    prop_assert!(!stable, "not stabilisable with uncontrollable modes ≤ {shift}: {eigenvalue:?}");
                }
                Err(e) => prop_assert!(false, "{e}"),
            }
        }

        /// Random dense `(A, B)` are controllable (generic), and so is any system with a
        /// controllable pair in its first block and nothing else (`n₂ = 0`).
        #[test]
        fn generic_systems_are_controllable((n, m, a, b) in (1usize..=12, 1usize..=3).prop_flat_map(|(n, m)| (Just(n), Just(m), entries(n * n), entries(n * m)))) {
            let a = DMatrix::from_row_slice(n, n, &a);
            let b = DMatrix::from_row_slice(n, m, &b);
            prop_assert_eq!(controllability_rank(&a, &b).unwrap(), n);
            prop_assert!(is_stabilisable(&a, &b).is_ok());
        }
    }
}
