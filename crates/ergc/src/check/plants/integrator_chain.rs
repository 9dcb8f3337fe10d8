//! `plant integrator_chain { order, dim, gains, start }`: `y^(r) = u` per axis with
//! `K = [k₀I k₁I … k_{r−1}I]`, tuned by `gains` (every `k_i`). With `u_max`, `gains = auto` (or
//! left out) lets the checker choose them ([`gains`]).

use nalgebra::DMatrix;

use super::{dimension, gains, Parsed, Tunable, TunableError};
use crate::check::error::CheckError;
use crate::check::model::{integrator_chain, LinearModel};
use crate::check::typed::PlantKind;
use crate::check::values::{Entries, Numbers};
use crate::syntax::ast::Block;

/// Reads the `plant integrator_chain { … }` entries (the keys it accepts are returned with the kind).
pub(super) fn parse(n: &Numbers, entries: &mut Entries, body: &Block, problems: &mut Vec<CheckError>) -> Parsed {
    let dim = entries.get("dim").and_then(|e| dimension(n, &e.value, problems)).unwrap_or(2);
    let order = entries.require("order", problems).and_then(|e| {
        let r = n.integer(&e.value, problems)?;
        if (1..=8).contains(&r) {
            Some(r)
        } else {
            problems.push(CheckError::OutOfRange { span: e.value.span(), key: "order".into(), allowed: "1 to 8".into(), value: r as f64 });
            None
        }
    });
    let bounded = body.entries.iter().any(|e| e.key.name == "u_max");
    let gains = gains::read_gains(entries, &["gains"], bounded, problems, |entries, key, problems| {
        entries.require(key, problems).and_then(|e| n.numbers(&e.value, order, problems))
    });
    let start = entries.require("start", problems);
    let start_span = start.map_or(body.span, |e| e.value.span());
    let start = start.and_then(|e| n.numbers(&e.value, Some(dim), problems));
    let auto_gains = matches!(gains, Some(None));
    let k = match (order, gains, start) {
        // `auto`: placeholders until the checker chooses them (check::plants::gains).
        (Some(order), Some(None), Some(start)) => Some(PlantKind::IntegratorChain { order, dim, gains: vec![0.0; order], start }),
        (Some(order), Some(Some(mut g)), Some(start)) => Some(PlantKind::IntegratorChain { order, dim, gains: g.remove(0), start }),
        _ => None,
    };
    Parsed { kind: k, start_span, keys: &["order", "dim", "gains", "start", "u_max"], auto_gains }
}

/// The chain of `order` integrators per axis ([`integrator_chain`]).
pub(super) fn linear_model(order: usize, dim: usize, gains: &[f64]) -> LinearModel {
    integrator_chain(order, dim, gains)
}

/// `gains[i]` for every `i` (`∂K/∂k_i` is the identity in block `i`); `gains` is the only name.
pub(super) fn tunables(requested: &[String], order: usize, dim: usize, gains: &[f64]) -> Result<Vec<Tunable>, TunableError> {
    let mut out = Vec::new();
    for name in requested {
        if name != "gains" {
            return Err(TunableError::Unknown { name: name.clone(), accepted: vec!["gains".into()] });
        }
        for (i, g) in gains.iter().enumerate() {
            let mut direction = DMatrix::zeros(dim, order * dim);
            for j in 0..dim {
                direction[(j, i * dim + j)] = 1.0;
            }
            out.push(Tunable { name: format!("gains[{i}]"), value: *g, direction });
        }
    }
    Ok(out)
}

/// Sets `gains[i]` by name (other names are ignored).
pub(super) fn set(gains: &mut [f64], name: &str, value: f64) {
    if let Some(i) = name.strip_prefix("gains[").and_then(|s| s.strip_suffix(']')).and_then(|s| s.parse::<usize>().ok()) {
        if let Some(g) = gains.get_mut(i) {
            *g = value;
        }
    }
}
