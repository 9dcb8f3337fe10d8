//! What each plant kind is, in one place: its name, output dimension, start (as a state and as
//! an output), the inflation of obstacles, the relative degree the HOCBF baseline uses, and the
//! parameters `tune` may step. Its linear model (A, B, C, K) is [`super::model::linear_model`];
//! parsing a `plant` item is `check/items.rs`; the rigid body of a quadrotor is `sim/quadrotor.rs`.
//! Adding a plant kind is a variant of [`PlantKind`] plus an arm in each function here and in
//! `linear_model` (the compiler and the commands only call these).

use super::typed::PlantKind;
use crate::compile::hocbf::MAX_ORDER;

impl PlantKind {
    /// The kind's name as the language spells it (`plant double_integrator { … }`).
    pub fn name(&self) -> &'static str {
        match self {
            PlantKind::DoubleIntegrator { .. } => "double_integrator",
            PlantKind::IntegratorChain { .. } => "integrator_chain",
            PlantKind::Linear { .. } => "linear",
            PlantKind::Quadrotor { .. } => "quadrotor",
        }
    }

    /// Dimension p of the output y = Cx (2 or 3 for the built-in kinds).
    pub fn output_dim(&self) -> usize {
        match self {
            PlantKind::DoubleIntegrator { dim, .. } | PlantKind::IntegratorChain { dim, .. } => *dim,
            PlantKind::Linear { c, .. } => c.rows,
            PlantKind::Quadrotor { .. } => 3,
        }
    }

    /// The initial state x₀ (length `n`, the state dimension of the linear model): the start
    /// position with zero derivatives for the chains and the quadrotor's reference model, the
    /// given start for a linear plant.
    pub fn initial_state(&self, n: usize) -> Vec<f64> {
        match self {
            PlantKind::DoubleIntegrator { start, .. } | PlantKind::IntegratorChain { start, .. } => {
                let mut x = vec![0.0; n];
                x[..start.len()].copy_from_slice(start);
                x
            }
            PlantKind::Quadrotor { start, .. } => {
                let mut x = vec![0.0; n];
                x[..3].copy_from_slice(start);
                x
            }
            PlantKind::Linear { start, .. } => start.clone(),
        }
    }

    /// The start as an output `y₀ = C x₀` (the start position; `C·start` for a linear plant).
    pub fn start_output(&self) -> Vec<f64> {
        match self {
            PlantKind::DoubleIntegrator { start, .. } | PlantKind::IntegratorChain { start, .. } => start.clone(),
            PlantKind::Quadrotor { start, .. } => start.to_vec(),
            PlantKind::Linear { c, start, .. } => (0..c.rows).map(|i| (0..c.cols).map(|j| c.get(i, j) * start[j]).sum()).collect(),
        }
    }

    /// How far every obstacle is inflated for this vehicle: the quadrotor's arm, else 0.
    pub fn inflation(&self) -> f64 {
        match self {
            PlantKind::Quadrotor { arm, .. } => *arm,
            _ => 0.0,
        }
    }

    /// The relative degree r of the HOCBF baseline's ψ-chain: 2 for the double integrator, the
    /// order of an integrator chain up to [`MAX_ORDER`]; None where the baseline does not apply
    /// (E0413).
    pub fn hocbf_order(&self) -> Option<usize> {
        match self {
            PlantKind::DoubleIntegrator { .. } => Some(2),
            PlantKind::IntegratorChain { order, .. } if *order <= MAX_ORDER => Some(*order),
            _ => None,
        }
    }

    /// The parameters `tune { params = (…) }` may name.
    pub fn tunable_parameters(&self) -> &'static [&'static str] {
        match self {
            PlantKind::DoubleIntegrator { .. } | PlantKind::Quadrotor { .. } => &["kp", "kd"],
            PlantKind::IntegratorChain { .. } => &["gains"],
            PlantKind::Linear { .. } => &["K"],
        }
    }
}
