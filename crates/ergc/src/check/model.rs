//! The linear model `ẋ = A x + B u`, `y = C x`, `u = K (x − x̄_g) + ū_g` behind each plant kind,
//! and the checks the checker owes on it (controllability, Hurwitz).

use nalgebra::DMatrix;

pub use super::plants::linear_model;
use super::typed::{LinearGain, PlantKind};
use crate::linalg::{self, EquilibriumMap, LinalgError};

/// A plant's linear model. For a quadrotor this is its double-integrator reference model.
#[derive(Clone, Debug)]
pub struct LinearModel {
    /// n × n.
    pub a: DMatrix<f64>,
    /// n × m.
    pub b: DMatrix<f64>,
    /// p × n.
    pub c: DMatrix<f64>,
    /// m × n, or `None` when an LQR gain is still to be computed.
    pub k: Option<DMatrix<f64>>,
}

/// The chain of `order` integrators per axis with `dim` axes: state `[y; ẏ; …; y^(r−1)]`
/// (blocks of `dim`), `B = [0; …; I]`, `C = [I 0 … 0]`, `K = [k₀I k₁I … k_{r−1}I]`.
pub fn integrator_chain(order: usize, dim: usize, gains: &[f64]) -> LinearModel {
    let n = order * dim;
    let mut a = DMatrix::zeros(n, n);
    for i in 0..(order - 1) * dim {
        a[(i, i + dim)] = 1.0;
    }
    let mut b = DMatrix::zeros(n, dim);
    let mut c = DMatrix::zeros(dim, n);
    let mut k = DMatrix::zeros(dim, n);
    for j in 0..dim {
        b[((order - 1) * dim + j, j)] = 1.0;
        c[(j, j)] = 1.0;
        for (i, g) in gains.iter().enumerate() {
            k[(j, i * dim + j)] = *g;
        }
    }
    LinearModel { a, b, c, k: Some(k) }
}

/// A plant's closed loop `ẋ = (A + BK) x + B (ū_g − K x̄_g)`: its model, the gain K (given, or
/// the LQR gain `K = −R⁻¹BᵀX` of the CARE), `A_cl = A + BK` with its Hurwitz test
/// (`max Re λ(A_cl) < 0`), and the equilibrium map `A x̄ + B ū = 0, C x̄ = g`. Computed once by
/// [`closed_loop`]: the checker reports on it (E0406, E0407, E0410) and keeps it in
/// [`super::typed::Plant::closed_loop`]; the compiler builds the plant program from it.
#[derive(Clone, Debug)]
pub struct ClosedLoop {
    /// The plant kind it was computed for.
    pub kind: PlantKind,
    /// The linear model (`model.k` is None for an LQR request; [`ClosedLoop::k`] is the gain).
    pub model: LinearModel,
    /// K, m × n.
    pub k: DMatrix<f64>,
    /// How K was obtained: `given` or `lqr`.
    pub k_source: &'static str,
    /// `A + BK`.
    pub a_cl: DMatrix<f64>,
    /// Whether `A + BK` is Hurwitz ([`linalg::is_hurwitz`]).
    pub hurwitz: Result<(), LinalgError>,
    /// The equilibrium map ([`linalg::equilibrium_map`]).
    pub equilibrium: Result<EquilibriumMap, LinalgError>,
}

/// The closed loop of `kind` (see [`ClosedLoop`]). Errors: the LQR request has no stabilising
/// solution (the only failure that leaves no K).
pub fn closed_loop(kind: &PlantKind) -> Result<ClosedLoop, LinalgError> {
    let model = linear_model(kind);
    let (k, k_source) = match (&model.k, kind) {
        (Some(k), _) => (k.clone(), "given"),
        (None, PlantKind::Linear { gain: LinearGain::Lqr { q, r }, .. }) => {
            (linalg::lqr(&model.a, &model.b, &q.to_dmatrix(), &r.to_dmatrix())?, "lqr")
        }
        (None, _) => unreachable!("linear_model leaves K to compute only for an LQR request"),
    };
    let a_cl = &model.a + &model.b * &k;
    let hurwitz = linalg::is_hurwitz(&a_cl);
    let equilibrium = linalg::equilibrium_map(&model.a, &model.b, &model.c);
    Ok(ClosedLoop { kind: kind.clone(), model, k, k_source, a_cl, hurwitz, equilibrium })
}
