//! The linear model `ẋ = A x + B u`, `y = C x`, `u = K (x − x̄_g) + ū_g` behind each plant kind,
//! and the checks the checker owes on it (controllability, Hurwitz).

use nalgebra::DMatrix;

use super::typed::{LinearGain, PlantKind};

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

/// The linear model of a plant (the reference model for a quadrotor).
///
/// The double integrator uses `K = [kp·I kd·I]` — docs/method.md#erratum-2-the-gain-matrix: the paper's
/// `[[kp, kp, 0, 0], [0, 0, kd, kd]]` is a typo.
pub fn linear_model(kind: &PlantKind) -> LinearModel {
    match kind {
        PlantKind::DoubleIntegrator { dim, kp, kd, .. } => integrator_chain(2, *dim, &[*kp, *kd]),
        PlantKind::IntegratorChain { order, dim, gains, .. } => integrator_chain(*order, *dim, gains),
        PlantKind::Quadrotor { kp, kd, .. } => integrator_chain(2, 3, &[*kp, *kd]),
        PlantKind::Linear { a, b, c, gain, .. } => LinearModel {
            a: a.to_dmatrix(),
            b: b.to_dmatrix(),
            c: c.to_dmatrix(),
            k: match gain {
                LinearGain::K(k) => Some(k.to_dmatrix()),
                LinearGain::Lqr { .. } => None,
            },
        },
    }
}
