//! Dense linear algebra for the controller: Lyapunov and Riccati equations, spectra,
//! controllability, exact discretisation, the dynamic-safety-margin constant κ and the
//! equilibrium map `g ↦ (x̄_g, ū_g)`.
//!
//! Everything here works on dense matrices with `nalgebra`'s
//! [`DMatrix<f64>`](nalgebra::DMatrix) and uses no LAPACK. Every solver costs `O(n³)` operations
//! and `O(n²)` memory (Lyapunov by Bartels–Stewart on a checked real Schur form, the CARE by the
//! sign iteration, controllability by the orthogonal staircase; `benches/scale.rs` times them up
//! to n = 200). Every function checks the shapes and finiteness of its inputs and returns a
//! [`LinalgError`] instead of panicking; nothing here calls `unwrap()` on a value that input can
//! reach.
//!
//! | function | equation |
//! |---|---|
//! | [`lyapunov`] | `A_clᵀ P + P A_cl = −Q`, `A_cl` Hurwitz |
//! | [`eigenvalues`], [`is_hurwitz`], [`is_hurwitz_spectrum`] | spectrum of `A`, `max Re λ < 0` |
//! | [`controllability_rank`], [`is_controllable`], [`is_stabilisable`] | `rank [B AB … Aⁿ⁻¹B]`, PBH test |
//! | [`care`], [`lqr`] | `AᵀX + XA − XBR⁻¹BᵀX + Q = 0`, `K = −R⁻¹BᵀX` |
//! | [`expm`], [`zoh`] | `e^M`; `[Φ Γ; 0 I] = exp([A E; 0 0]·dt)` |
//! | [`kappa`], [`quad_form_inv`] | `κ = λ_max(C P⁻¹ Cᵀ)`, `v P⁻¹ vᵀ` |
//! | [`symmetric_eigen`] | `(M + Mᵀ)/2 = V diag(λ) Vᵀ` (cyclic Jacobi) |
//! | [`optimized_lyapunov`] (with [`sdp::solve`]) | P minimising the DSM's brakes `κτ`, `K_iP⁻¹K_iᵀτ` s.t. `A_clᵀP + PA_cl ⪯ 0` |
//! | [`equilibrium_map`] | `A x̄ + B ū = 0`, `C x̄ = g` |

#![warn(missing_docs)]

use nalgebra::DMatrix;
use serde::Serialize;

mod design;
mod equilibrium;
mod expm;
mod jacobi;
mod lyapunov;
mod margin;
mod riccati;
mod schur;
pub mod sdp;
mod spectrum;

pub use design::{
    input_family, input_family_slot, input_family_slot_count, input_family_slots, input_lyapunov, optimized_lyapunov, DesignedLyapunov,
    MAX_DESIGN_STATES,
};
pub use equilibrium::{equilibrium_map, EquilibriumMap};
pub use expm::{expm, zoh};
pub use jacobi::{symmetric_eigen, SymmetricEigen};
pub use lyapunov::{lyapunov, lyapunov_residual};
pub use margin::{kappa, quad_form_inv};
pub use riccati::{care, care_residual, lqr, CareSolution};
pub use spectrum::{
    controllability_matrix, controllability_rank, eigenvalues, is_controllable, is_hurwitz, is_hurwitz_spectrum, is_stabilisable,
    spectral_abscissa,
};

/// What went wrong in a linear-algebra routine. Every variant names the quantity that failed
/// (`what` is the argument or intermediate, e.g. `"q"` or `"hamiltonian sign iteration"`).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum LinalgError {
    /// A matrix has the wrong shape: `expected` and `found` are `(rows, cols)`; a `usize::MAX`
    /// entry in `expected` means "any".
    DimensionMismatch {
        /// The argument whose shape is wrong.
        what: &'static str,
        /// The shape it should have.
        expected: (usize, usize),
        /// The shape it has.
        found: (usize, usize),
    },
    /// A scalar argument is out of its domain (e.g. a negative time step).
    InvalidArgument {
        /// The argument and its domain, e.g. `"dt (must be finite and ≥ 0)"`.
        what: &'static str,
    },
    /// An input or intermediate contains NaN or ±∞.
    NonFinite {
        /// The argument or intermediate that is not finite.
        what: &'static str,
    },
    /// A matrix that must be symmetric is not (relative asymmetry above `1e-10`).
    NotSymmetric {
        /// The offending argument.
        what: &'static str,
    },
    /// A matrix that must be Hurwitz has an eigenvalue `(re, im)` with `re ≥ −margin`
    /// (see [`is_hurwitz`]); the eigenvalue given has the largest real part.
    NotHurwitz {
        /// The eigenvalue `(re, im)` with the largest real part.
        eigenvalue: (f64, f64),
    },
    /// A matrix that must be positive definite (or semidefinite, for a weight `Q`) is not.
    NotPositiveDefinite {
        /// The offending argument.
        what: &'static str,
    },
    /// `(A, B)` has an uncontrollable mode `(re, im)` with `re ≥ 0`, so no feedback stabilises
    /// it (PBH test, see [`is_stabilisable`]).
    NotStabilisable {
        /// The uncontrollable, not-stable eigenvalue `(re, im)`.
        eigenvalue: (f64, f64),
    },
    /// A linear system that must have a unique solution is singular (to working precision).
    Singular {
        /// The system that is singular.
        what: &'static str,
    },
    /// An iteration did not converge within its budget.
    NoConvergence {
        /// The iteration that failed.
        what: &'static str,
        /// The number of iterations performed.
        iterations: usize,
    },
    /// The equilibrium equations `A x̄ + B ū = 0`, `C x̄ = g` have no exact solution for the
    /// unit reference `g = e_output`; `residual` is the max-abs residual of the least-squares
    /// solution.
    NoExactEquilibrium {
        /// The output index whose unit reference cannot be held.
        output: usize,
        /// Max-abs residual of the least-squares solution.
        residual: f64,
    },
}

impl std::fmt::Display for LinalgError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            LinalgError::DimensionMismatch { what, expected, found } => {
                write!(f, "`{what}` has shape {}×{}, expected {}×{}", found.0, found.1, dim_str(expected.0), dim_str(expected.1))
            }
            LinalgError::InvalidArgument { what } => write!(f, "invalid argument: {what}"),
            LinalgError::NonFinite { what } => write!(f, "`{what}` contains NaN or infinity"),
            LinalgError::NotSymmetric { what } => write!(f, "`{what}` is not symmetric"),
            LinalgError::NotHurwitz { eigenvalue } => {
                write!(f, "matrix is not Hurwitz: eigenvalue {} {:+}i has non-negative real part", eigenvalue.0, eigenvalue.1)
            }
            LinalgError::NotPositiveDefinite { what } => {
                write!(f, "`{what}` is not positive definite")
            }
            LinalgError::NotStabilisable { eigenvalue } => {
                write!(f, "(A, B) is not stabilisable: mode {} {:+}i is uncontrollable", eigenvalue.0, eigenvalue.1)
            }
            LinalgError::Singular { what } => write!(f, "{what} is singular"),
            LinalgError::NoConvergence { what, iterations } => {
                write!(f, "{what} did not converge in {iterations} iterations")
            }
            LinalgError::NoExactEquilibrium { output, residual } => write!(
                f,
                "the plant cannot hold output {output} at a constant reference \
                 (least-squares residual {residual:e})"
            ),
        }
    }
}

impl std::error::Error for LinalgError {}

fn dim_str(d: usize) -> String {
    if d == usize::MAX {
        "*".to_string()
    } else {
        d.to_string()
    }
}

/// Relative tolerance for "symmetric" inputs: `max|M − Mᵀ| ≤ SYMMETRY_TOL · max(1, max|M|)`.
const SYMMETRY_TOL: f64 = 1e-10;

/// Checks that `m` is finite.
fn check_finite(what: &'static str, m: &DMatrix<f64>) -> Result<(), LinalgError> {
    if m.iter().all(|x| x.is_finite()) {
        Ok(())
    } else {
        Err(LinalgError::NonFinite { what })
    }
}

/// Checks that `m` is a finite square matrix and returns its order.
fn check_square(what: &'static str, m: &DMatrix<f64>) -> Result<usize, LinalgError> {
    if m.nrows() != m.ncols() {
        return Err(LinalgError::DimensionMismatch { what, expected: (m.nrows(), m.nrows()), found: m.shape() });
    }
    check_finite(what, m)?;
    Ok(m.nrows())
}

/// Checks that `m` is finite with shape `rows × cols` (`usize::MAX` = any).
fn check_shape(what: &'static str, m: &DMatrix<f64>, rows: usize, cols: usize) -> Result<(), LinalgError> {
    let ok_r = rows == usize::MAX || m.nrows() == rows;
    let ok_c = cols == usize::MAX || m.ncols() == cols;
    if !(ok_r && ok_c) {
        return Err(LinalgError::DimensionMismatch { what, expected: (rows, cols), found: m.shape() });
    }
    check_finite(what, m)
}

/// Checks that a finite square `m` is symmetric to [`SYMMETRY_TOL`].
fn check_symmetric(what: &'static str, m: &DMatrix<f64>) -> Result<(), LinalgError> {
    let scale = max_abs(m).max(1.0);
    let asym = max_abs(&(m - m.transpose()));
    if asym <= SYMMETRY_TOL * scale {
        Ok(())
    } else {
        Err(LinalgError::NotSymmetric { what })
    }
}

/// `max_ij |m_ij|` (0 for an empty matrix).
fn max_abs(m: &DMatrix<f64>) -> f64 {
    m.iter().fold(0.0_f64, |acc, x| acc.max(x.abs()))
}

/// `(M + Mᵀ)/2`.
fn symmetrise(m: &DMatrix<f64>) -> DMatrix<f64> {
    (m + m.transpose()) * 0.5
}

/// Shared test fixtures: the paper's planar double integrator.
#[cfg(test)]
pub(crate) mod fixtures {
    use nalgebra::DMatrix;

    /// `A = [[0, I], [0, 0]]`, `B = [[0], [I]]` for state `(p_x, p_y, v_x, v_y)`.
    pub(crate) fn planar_double_integrator() -> (DMatrix<f64>, DMatrix<f64>) {
        let mut a = DMatrix::zeros(4, 4);
        a[(0, 2)] = 1.0;
        a[(1, 3)] = 1.0;
        let mut b = DMatrix::zeros(4, 2);
        b[(2, 0)] = 1.0;
        b[(3, 1)] = 1.0;
        (a, b)
    }

    /// `K = [[kp, 0, kd, 0], [0, kp, 0, kd]]` (docs/method.md#erratum-2-the-gain-matrix).
    pub(crate) fn planar_gain(kp: f64, kd: f64) -> DMatrix<f64> {
        DMatrix::from_row_slice(2, 4, &[kp, 0.0, kd, 0.0, 0.0, kp, 0.0, kd])
    }

    /// `A + B K`.
    pub(crate) fn planar_closed_loop(kp: f64, kd: f64) -> DMatrix<f64> {
        let (a, b) = planar_double_integrator();
        a + b * planar_gain(kp, kd)
    }

    /// `C = [I 0]` (position output).
    pub(crate) fn position_output() -> DMatrix<f64> {
        DMatrix::from_row_slice(2, 4, &[1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0])
    }
}

/// Randomised properties of the module as a whole.
#[cfg(test)]
mod properties {
    use super::jacobi::symmetric_eigenvalues;
    use super::*;
    use nalgebra::DVector;
    use proptest::prelude::*;

    /// A random `n × n` matrix with entries in `[-2, 2]`.
    fn matrix(n: usize, m: usize) -> impl Strategy<Value = DMatrix<f64>> {
        prop::collection::vec(-2.0f64..2.0, n * m).prop_map(move |v| DMatrix::from_row_slice(n, m, &v))
    }

    fn system() -> impl Strategy<Value = (DMatrix<f64>, DMatrix<f64>)> {
        (1usize..=8, 1usize..=3).prop_flat_map(|(n, m)| (matrix(n, n), matrix(n, m)))
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]

        #[test]
        fn lyapunov_residual_is_small((a, _) in system()) {
            let n = a.nrows();
            // Shift the spectrum into the left half-plane.
            let abscissa = spectral_abscissa(&a).unwrap().0;
            let a = &a - DMatrix::identity(n, n) * (abscissa + 0.5);
            let q = DMatrix::identity(n, n);
            let p = lyapunov(&a, &q).unwrap();
            let res = lyapunov_residual(&a, &p, &q).unwrap();
            prop_assert!(res <= 1e-10 * max_abs(&p).max(1.0), "residual {res:e}");
            // P ≻ 0 for Q ≻ 0.
            prop_assert!(symmetric_eigenvalues("test", &p).unwrap().min() > 0.0);
        }

        #[test]
        fn lqr_stabilises_and_solves_the_riccati_equation((a, b) in system()) {
            let (n, m) = b.shape();
            prop_assume!(is_controllable(&a, &b).unwrap());
            let q = DMatrix::identity(n, n);
            let r = DMatrix::identity(m, m);
            let sol = care(&a, &b, &q, &r).unwrap();
            let res = care_residual(&a, &b, &q, &r, &sol.x).unwrap();
            prop_assert!((res - sol.residual).abs() <= 1e-9 * res.max(1.0));
            prop_assert!(sol.relative_residual <= 1e-12, "{sol:?}");
            prop_assert!(is_hurwitz(&(&a + &b * &sol.k)).is_ok());
            let eig = symmetric_eigenvalues("test", &sol.x).unwrap();
            prop_assert!(eig.min() > 0.0, "X not positive definite");
        }

        #[test]
        fn expm_group_properties((a, _) in system(), s in 0.0f64..2.0, t in 0.0f64..2.0) {
            let n = a.nrows();
            let eye = DMatrix::<f64>::identity(n, n);
            let e_s = expm(&(&a * s)).unwrap();
            let e_t = expm(&(&a * t)).unwrap();
            let e_st = expm(&(&a * (s + t))).unwrap();
            let scale = max_abs(&e_st).max(1.0);
            prop_assert!(max_abs(&(&e_s * &e_t - &e_st)) <= 1e-12 * scale * max_abs(&e_s).max(1.0) * max_abs(&e_t).max(1.0));
            let e_minus = expm(&(&a * -s)).unwrap();
            prop_assert!(max_abs(&(&e_s * &e_minus - &eye)) <= 1e-12 * max_abs(&e_s).max(1.0) * max_abs(&e_minus).max(1.0));
        }

        #[test]
        fn zoh_composes_over_two_half_steps((a, e) in system(), dt in 0.001f64..1.0) {
            let (phi_h, gamma_h) = zoh(&a, &e, dt / 2.0).unwrap();
            let (phi, gamma) = zoh(&a, &e, dt).unwrap();
            let scale = max_abs(&phi).max(max_abs(&gamma)).max(1.0);
            prop_assert!(max_abs(&(&phi_h * &phi_h - &phi)) <= 1e-12 * scale);
            prop_assert!(max_abs(&(&phi_h * &gamma_h + &gamma_h - &gamma)) <= 1e-12 * scale);
        }

        #[test]
        fn equilibrium_map_is_exact_for_a_full_rank_plant((a, b) in system(), g in -5.0f64..5.0) {
            // y = first state; whenever the map exists it satisfies both equations.
            let n = a.nrows();
            let c = DMatrix::from_fn(1, n, |_, j| if j == 0 { 1.0 } else { 0.0 });
            if let Ok(eq) = equilibrium_map(&a, &b, &c) {
                let gv = DVector::from_element(1, g);
                let x = &eq.mx * &gv;
                let u = &eq.mu * &gv;
                prop_assert!((&a * &x + &b * &u).amax() <= 1e-8 * g.abs().max(1.0));
                prop_assert!((&c * &x - &gv).amax() <= 1e-8 * g.abs().max(1.0));
            }
        }
    }

    #[test]
    fn empty_and_extreme_inputs_do_not_panic() {
        let e = DMatrix::<f64>::zeros(0, 0);
        assert_eq!(eigenvalues(&e), Ok(vec![]));
        assert!(is_hurwitz(&e).is_ok());
        assert_eq!(lyapunov(&e, &e).map(|p| p.shape()), Ok((0, 0)));
        assert_eq!(expm(&e), Ok(e.clone()));
        assert_eq!(controllability_rank(&e, &DMatrix::zeros(0, 2)), Ok(0));
        assert_eq!(kappa(&e, &DMatrix::zeros(2, 0)), Ok(0.0));
        let eq = equilibrium_map(&e, &DMatrix::zeros(0, 1), &DMatrix::zeros(0, 0)).unwrap();
        assert_eq!((eq.mx.shape(), eq.mu.shape()), ((0, 0), (1, 0)));
        let (phi, gamma) = zoh(&e, &DMatrix::zeros(0, 2), 0.1).unwrap();
        assert_eq!((phi.shape(), gamma.shape()), ((0, 0), (0, 2)));
        let sol = care(&e, &DMatrix::zeros(0, 1), &e, &DMatrix::identity(1, 1)).unwrap();
        assert_eq!(sol.k.shape(), (1, 0));

        // No inputs: a stable plant gives X = the Lyapunov solution, an unstable one is refused.
        let a = DMatrix::from_row_slice(2, 2, &[-1.0, 2.0, 0.0, -3.0]);
        let (b0, r0) = (DMatrix::zeros(2, 0), DMatrix::zeros(0, 0));
        let q = DMatrix::identity(2, 2);
        let sol = care(&a, &b0, &q, &r0).unwrap();
        assert!(max_abs(&(&sol.x - lyapunov(&a, &q).unwrap())) < 1e-12);
        assert!(care_residual(&a, &b0, &q, &r0, &sol.x).unwrap() < 1e-12);
        assert!(matches!(care(&(-&a), &b0, &q, &r0), Err(LinalgError::NotStabilisable { .. })));
        assert_eq!(controllability_rank(&a, &b0), Ok(0));

        // Huge and tiny magnitudes: an answer or an error, never a panic or a silent NaN.
        for s in [1e-300, 1e-150, 1e150, 1e300] {
            let a = DMatrix::from_row_slice(2, 2, &[-1.0, 2.0, 0.5, -3.0]) * s;
            if let Ok(ev) = eigenvalues(&a) {
                assert!(ev.iter().all(|(re, im)| re.is_finite() && im.is_finite()));
                assert!((ev[0].0 + ev[1].0 - a.trace()).abs() <= 1e-12 * s * 4.0);
            }
            let sym = &a + a.transpose();
            let ev = jacobi::symmetric_eigenvalues("test", &sym).unwrap();
            assert!((ev.sum() - sym.trace()).abs() <= 1e-12 * s * 8.0, "{ev} for {s}");
            let _ = lyapunov(&a, &DMatrix::identity(2, 2));
            let _ = expm(&a);
            let _ = care(&a, &DMatrix::identity(2, 2), &q, &DMatrix::identity(2, 2));
            let _ = controllability_rank(&a, &DMatrix::identity(2, 1));
            let _ = equilibrium_map(&a, &DMatrix::identity(2, 1), &DMatrix::identity(1, 2));
            if let Ok(p) = lyapunov(&a, &q) {
                assert!(p.iter().all(|x| x.is_finite()));
            }
        }
    }

    #[test]
    fn errors_serialise_with_a_kind_tag() {
        let e = LinalgError::NotHurwitz { eigenvalue: (0.5, -1.0) };
        let json = serde_json::to_string(&e).unwrap();
        assert_eq!(json, r#"{"kind":"not_hurwitz","eigenvalue":[0.5,-1.0]}"#);
        assert_eq!(e.to_string(), "matrix is not Hurwitz: eigenvalue 0.5 -1i has non-negative real part");
    }
}
