//! Dense linear algebra for the controller: Lyapunov and Riccati equations, spectra,
//! controllability, exact discretisation, the dynamic-safety-margin constant κ and the
//! equilibrium map `g ↦ (x̄_g, ū_g)`.
//!
//! Everything here works on small dense matrices (`n ≲ 20`) with `nalgebra`'s
//! [`DMatrix<f64>`](nalgebra::DMatrix) and uses no LAPACK. Every function checks the shapes and
//! finiteness of its inputs and returns a [`LinalgError`] instead of panicking; nothing here
//! calls `unwrap()` on a value that input can reach.
//!
//! | function | equation |
//! |---|---|
//! | [`lyapunov`] | `A_clᵀ P + P A_cl = −Q`, `A_cl` Hurwitz |
//! | [`eigenvalues`], [`is_hurwitz`] | spectrum of `A`, `max Re λ < 0` |
//! | [`controllability_rank`], [`is_controllable`], [`is_stabilisable`] | `rank [B AB … Aⁿ⁻¹B]`, PBH test |
//! | [`care`], [`lqr`] | `AᵀX + XA − XBR⁻¹BᵀX + Q = 0`, `K = −R⁻¹BᵀX` |
//! | [`expm`], [`zoh`] | `e^M`; `[Φ Γ; 0 I] = exp([A E; 0 0]·dt)` |
//! | [`kappa`], [`quad_form_inv`] | `κ = λ_max(C P⁻¹ Cᵀ)`, `v P⁻¹ vᵀ` |
//! | [`equilibrium_map`] | `A x̄ + B ū = 0`, `C x̄ = g` |

#![warn(missing_docs)]

use nalgebra::{DMatrix, SymmetricEigen};
use serde::Serialize;

mod equilibrium;
mod expm;
mod lyapunov;
mod margin;
mod riccati;
mod spectrum;

pub use equilibrium::{equilibrium_map, EquilibriumMap};
pub use expm::{expm, zoh};
pub use lyapunov::{lyapunov, lyapunov_residual};
pub use margin::{kappa, quad_form_inv};
pub use riccati::{care, care_residual, lqr, CareSolution};
pub use spectrum::{
    controllability_matrix, controllability_rank, eigenvalues, is_controllable, is_hurwitz,
    is_stabilisable, spectral_abscissa,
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
            LinalgError::DimensionMismatch {
                what,
                expected,
                found,
            } => write!(
                f,
                "`{what}` has shape {}×{}, expected {}×{}",
                found.0,
                found.1,
                dim_str(expected.0),
                dim_str(expected.1)
            ),
            LinalgError::InvalidArgument { what } => write!(f, "invalid argument: {what}"),
            LinalgError::NonFinite { what } => write!(f, "`{what}` contains NaN or infinity"),
            LinalgError::NotSymmetric { what } => write!(f, "`{what}` is not symmetric"),
            LinalgError::NotHurwitz { eigenvalue } => write!(
                f,
                "matrix is not Hurwitz: eigenvalue {} {:+}i has non-negative real part",
                eigenvalue.0, eigenvalue.1
            ),
            LinalgError::NotPositiveDefinite { what } => {
                write!(f, "`{what}` is not positive definite")
            }
            LinalgError::NotStabilisable { eigenvalue } => write!(
                f,
                "(A, B) is not stabilisable: mode {} {:+}i is uncontrollable",
                eigenvalue.0, eigenvalue.1
            ),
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
        return Err(LinalgError::DimensionMismatch {
            what,
            expected: (m.nrows(), m.nrows()),
            found: m.shape(),
        });
    }
    check_finite(what, m)?;
    Ok(m.nrows())
}

/// Checks that `m` is finite with shape `rows × cols` (`usize::MAX` = any).
fn check_shape(
    what: &'static str,
    m: &DMatrix<f64>,
    rows: usize,
    cols: usize,
) -> Result<(), LinalgError> {
    let ok_r = rows == usize::MAX || m.nrows() == rows;
    let ok_c = cols == usize::MAX || m.ncols() == cols;
    if !(ok_r && ok_c) {
        return Err(LinalgError::DimensionMismatch {
            what,
            expected: (rows, cols),
            found: m.shape(),
        });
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

/// Symmetric eigendecomposition with a bounded iteration budget.
fn symmetric_eigen(
    what: &'static str,
    m: &DMatrix<f64>,
) -> Result<SymmetricEigen<f64, nalgebra::Dyn>, LinalgError> {
    let iterations = 1000 + 100 * m.nrows();
    SymmetricEigen::try_new(symmetrise(m), f64::EPSILON, iterations)
        .ok_or(LinalgError::NoConvergence { what, iterations })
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

    /// `K = [[kp, 0, kd, 0], [0, kp, 0, kd]]` (mission.md Erratum 2).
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
