//! `plant double_integrator { dim, kp, kd, start }`: `ÿ = u` per axis with `u = kp (y − ȳ) + kd ẏ`
//! (`K = [kp·I kd·I]`, docs/method.md#erratum-2-the-gain-matrix), tuned by `kp` and `kd`. With
//! `u_max`, `kp = auto, kd = auto` (or both left out) lets the checker choose them ([`gains`]).

use nalgebra::DMatrix;

use super::{dimension, gains, required, Parsed, Tunable, TunableError};
use crate::check::error::CheckError;
use crate::check::model::{integrator_chain, LinearModel};
use crate::check::typed::PlantKind;
use crate::check::values::{Entries, Numbers};
use crate::syntax::ast::Block;

/// Reads the `plant double_integrator { … }` entries (the keys it accepts are returned with the kind).
pub(super) fn parse(n: &Numbers, entries: &mut Entries, body: &Block, problems: &mut Vec<CheckError>) -> Parsed {
    let dim = entries.get("dim").and_then(|e| dimension(n, &e.value, problems)).unwrap_or(2);
    let bounded = body.entries.iter().any(|e| e.key.name == "u_max");
    let gains = gains::read_gains(entries, &["kp", "kd"], bounded, problems, |entries, key, problems| {
        required(n, entries, key, problems).map(|(v, _)| v)
    });
    let start = entries.require("start", problems);
    let start_span = start.map_or(body.span, |e| e.value.span());
    let start = start.and_then(|e| n.numbers(&e.value, Some(dim), problems));
    let auto_gains = matches!(gains, Some(None));
    let k = match (gains, start) {
        // `auto`: placeholders until the checker chooses them (check::plants::gains).
        (Some(None), Some(start)) => Some(PlantKind::DoubleIntegrator { dim, kp: 0.0, kd: 0.0, start }),
        (Some(Some(g)), Some(start)) => Some(PlantKind::DoubleIntegrator { dim, kp: g[0], kd: g[1], start }),
        _ => None,
    };
    Parsed { kind: k, start_span, keys: &["dim", "kp", "kd", "start", "u_max"], auto_gains }
}

/// The chain of two integrators per axis with `K = [kp·I kd·I]`.
pub(super) fn linear_model(dim: usize, kp: f64, kd: f64) -> LinearModel {
    integrator_chain(2, dim, &[kp, kd])
}

/// `kp`, `kd` (each applied to every axis) of a double-integrator loop in `dim` axes:
/// `∂K/∂kp = [I 0]`, `∂K/∂kd = [0 I]`. Also the quadrotor's reference model's gains.
pub(super) fn tunables(requested: &[String], dim: usize, kp: f64, kd: f64) -> Result<Vec<Tunable>, TunableError> {
    let n = 2 * dim;
    let mut out = Vec::new();
    for name in requested {
        let (value, offset) = match name.as_str() {
            "kp" => (kp, 0),
            "kd" => (kd, dim),
            _ => return Err(TunableError::Unknown { name: name.clone(), accepted: vec!["kp".into(), "kd".into()] }),
        };
        let mut direction = DMatrix::zeros(dim, n);
        for j in 0..dim {
            direction[(j, offset + j)] = 1.0;
        }
        out.push(Tunable { name: name.clone(), value, direction });
    }
    Ok(out)
}

/// Sets `kp` or `kd` by name (other names are ignored).
pub(super) fn set(kp: &mut f64, kd: &mut f64, name: &str, value: f64) {
    match name {
        "kp" => *kp = value,
        "kd" => *kd = value,
        _ => {}
    }
}
