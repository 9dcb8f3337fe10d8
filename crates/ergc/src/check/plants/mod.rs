//! What each plant kind is, in one place. Each kind has one file here with everything that is
//! particular to it — how its `plant KIND { … }` block is read, its linear model (A, B, C, K),
//! the parameters `tune` may step and how they enter K — and this module is the registration:
//! the name in `PLANT_KINDS`, a variant of [`PlantKind`] (`check/typed.rs`), and one arm per
//! function below (name, output dimension, start, inflation, the HOCBF's relative degree).
//! The checker, the compiler, the tuner and the commands only call these. The rigid body of a
//! quadrotor, a simulator rather than a description, is `sim/quadrotor.rs`.
//!
//! Adding a plant kind: a file `check/plants/KIND.rs` with `parse`, `linear_model` and (if it has
//! any) `tunables`/`set`, its variant, its name in `PLANT_KINDS`, and an arm in each match here
//! (the compiler rejects a missing arm).

mod double_integrator;
pub mod gains;
mod integrator_chain;
mod linear;
mod quadrotor;

use nalgebra::DMatrix;

use super::error::CheckError;
use super::model::LinearModel;
use super::typed::PlantKind;
use super::values::{Entries, Numbers};
use crate::jet::MAX_ORDER;
use crate::span::Span;
use crate::syntax::ast::{Block, Value};

/// The plant kinds of the language.
pub(crate) const PLANT_KINDS: &[&str] = &["double_integrator", "integrator_chain", "linear", "quadrotor"];

/// A `plant KIND { … }` block as read by its kind's `parse`: the kind (None after reporting
/// what is wrong), the span of its `start` entry, and the keys the kind accepts (`u_max` included).
pub(crate) struct Parsed {
    /// The kind, or None after reporting what is wrong.
    pub kind: Option<PlantKind>,
    /// The span of `start` (the block's when it is missing).
    pub start_span: Span,
    /// The keys the kind accepts.
    pub keys: &'static [&'static str],
    /// Whether the kind's gains are to be chosen ([`gains`]: `auto` or left out, with `u_max`);
    /// the kind then holds placeholder gains until [`PlantKind::set_gains`].
    pub auto_gains: bool,
}

/// Reads the block of the kind named `name`; None when no kind has that name.
pub(crate) fn parse(name: &str, n: &Numbers, entries: &mut Entries, body: &Block, problems: &mut Vec<CheckError>) -> Option<Parsed> {
    Some(match name {
        "double_integrator" => double_integrator::parse(n, entries, body, problems),
        "integrator_chain" => integrator_chain::parse(n, entries, body, problems),
        "linear" => linear::parse(n, entries, body, problems),
        "quadrotor" => quadrotor::parse(n, entries, body, problems),
        _ => return None,
    })
}

/// The linear model of a plant (the reference model for a quadrotor). The double integrator
/// uses `K = [kp·I kd·I]` — docs/method.md#erratum-2-the-gain-matrix: the paper's
/// `[[kp, kp, 0, 0], [0, 0, kd, kd]]` is a typo.
pub fn linear_model(kind: &PlantKind) -> LinearModel {
    match kind {
        PlantKind::DoubleIntegrator { dim, kp, kd, .. } => double_integrator::linear_model(*dim, *kp, *kd),
        PlantKind::IntegratorChain { order, dim, gains, .. } => integrator_chain::linear_model(*order, *dim, gains),
        PlantKind::Quadrotor { kp, kd, .. } => double_integrator::linear_model(3, *kp, *kd),
        PlantKind::Linear { a, b, c, gain, .. } => linear::linear_model(a, b, c, gain),
    }
}

/// One tunable parameter θ_i of a plant: its printed name (`kp`, `gains[1]`, `K[0,2]`), its value
/// in the mission, and `∂K/∂θ_i` (m × n; K is linear in every parameter).
#[derive(Clone, Debug)]
pub struct Tunable {
    /// The name as printed (`kp`, `gains[1]`, `K[0,2]`).
    pub name: String,
    /// θ_i in the mission.
    pub value: f64,
    /// `∂K/∂θ_i` (m × n).
    pub direction: DMatrix<f64>,
}

/// Why a plant's parameters cannot be tuned as asked.
#[derive(Clone, Debug, PartialEq)]
pub enum TunableError {
    /// A name the kind does not have, with the names it has.
    Unknown {
        /// The name asked for.
        name: String,
        /// The names the kind has.
        accepted: Vec<String>,
    },
    /// The kind has no tunable parameter in this form.
    Unsupported {
        /// Why, as a clause after "cannot tune this plant: ".
        reason: String,
    },
}

/// A required number, with its span (None after reporting why it is missing).
pub(super) fn required(n: &Numbers, entries: &mut Entries, key: &str, problems: &mut Vec<CheckError>) -> Option<(f64, Span)> {
    let e = entries.require(key, problems)?;
    n.number(&e.value, problems).map(|v| (v, e.value.span()))
}

/// `dim = 2 | 3`.
pub(super) fn dimension(n: &Numbers, v: &Value, problems: &mut Vec<CheckError>) -> Option<usize> {
    let d = n.integer(v, problems)?;
    if d == 2 || d == 3 {
        Some(d)
    } else {
        problems.push(CheckError::OutOfRange { span: v.span(), key: "dim".into(), allowed: "2 or 3".into(), value: d as f64 });
        None
    }
}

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
            PlantKind::DoubleIntegrator { .. } | PlantKind::IntegratorChain { .. } | PlantKind::Linear { .. } => 0.0,
        }
    }

    /// The relative degree r of the HOCBF baseline's ψ-chain: 2 for the double integrator, the
    /// order of an integrator chain up to [`MAX_ORDER`]; None where the baseline does not apply
    /// (E0413).
    pub fn hocbf_order(&self) -> Option<usize> {
        match self {
            PlantKind::DoubleIntegrator { .. } => Some(2),
            PlantKind::IntegratorChain { order, .. } => (*order <= MAX_ORDER).then_some(*order),
            PlantKind::Linear { .. } | PlantKind::Quadrotor { .. } => None,
        }
    }

    /// The parameters named in `requested` (each expanded: `gains` to every `gains[i]`, `K` to
    /// every entry), or the kind's default set when the mission has no `tune { params }`.
    pub fn tunables(&self, requested: Option<&[String]>) -> Result<Vec<Tunable>, TunableError> {
        let default = |names: &[&str]| -> Vec<String> { names.iter().map(|s| s.to_string()).collect() };
        let requested = requested.map_or_else(|| default(self.tunable_parameters()), <[String]>::to_vec);
        match self {
            PlantKind::DoubleIntegrator { dim, kp, kd, .. } => double_integrator::tunables(&requested, *dim, *kp, *kd),
            // The quadrotor's ERG loop runs on its 3-D double-integrator reference model.
            PlantKind::Quadrotor { kp, kd, .. } => double_integrator::tunables(&requested, 3, *kp, *kd),
            PlantKind::IntegratorChain { order, dim, gains, .. } => integrator_chain::tunables(&requested, *order, *dim, gains),
            PlantKind::Linear { gain, .. } => linear::tunables(&requested, gain),
        }
    }

    /// Sets the parameter printed `name` (a [`Tunable::name`]) to `value`; other names are ignored.
    pub fn set_tunable(&mut self, name: &str, value: f64) {
        match self {
            PlantKind::DoubleIntegrator { kp, kd, .. } | PlantKind::Quadrotor { kp, kd, .. } => double_integrator::set(kp, kd, name, value),
            PlantKind::IntegratorChain { gains, .. } => integrator_chain::set(gains, name, value),
            PlantKind::Linear { gain, .. } => linear::set(gain, name, value),
        }
    }

    /// Whether a run flies a rigid body (`sim/quadrotor.rs`, whose trace has the vehicle's own
    /// columns) rather than the linear model alone.
    pub fn rigid_body(&self) -> bool {
        match self {
            PlantKind::Quadrotor { .. } => true,
            PlantKind::DoubleIntegrator { .. } | PlantKind::IntegratorChain { .. } | PlantKind::Linear { .. } => false,
        }
    }

    /// The order r of the integrator chain per axis whose gains `auto` chooses ([`gains`]): 2 for
    /// a double integrator, the chain's order; None for the kinds without automatic gains.
    pub fn auto_gain_order(&self) -> Option<usize> {
        match self {
            PlantKind::DoubleIntegrator { .. } => Some(2),
            PlantKind::IntegratorChain { order, .. } => Some(*order),
            PlantKind::Linear { .. } | PlantKind::Quadrotor { .. } => None,
        }
    }

    /// The per-axis gains `k_0 … k_{r−1}` (`kp, kd` for a double integrator) of a kind with
    /// [`PlantKind::auto_gain_order`], else empty.
    pub fn chain_gains(&self) -> Vec<f64> {
        match self {
            PlantKind::DoubleIntegrator { kp, kd, .. } => vec![*kp, *kd],
            PlantKind::IntegratorChain { gains, .. } => gains.clone(),
            PlantKind::Linear { .. } | PlantKind::Quadrotor { .. } => vec![],
        }
    }

    /// Sets the per-axis gains of a kind with [`PlantKind::auto_gain_order`] (others: no change).
    pub fn set_gains(&mut self, values: &[f64]) {
        match self {
            PlantKind::DoubleIntegrator { kp, kd, .. } if values.len() == 2 => {
                *kp = values[0];
                *kd = values[1];
            }
            PlantKind::IntegratorChain { gains, .. } if gains.len() == values.len() => gains.copy_from_slice(values),
            _ => {}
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
