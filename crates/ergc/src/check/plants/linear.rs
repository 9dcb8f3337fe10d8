//! `plant linear { A, B, C, K | lqr { Q, R }, start }`: any LTI plant `ẋ = Ax + Bu`, `y = Cx`,
//! with a given gain (tuned entry by entry, `K[r,c]`) or an LQR design (not tunable).

use nalgebra::DMatrix;

use super::{Parsed, Tunable, TunableError};
use crate::check::error::CheckError;
use crate::check::model::LinearModel;
use crate::check::typed::{LinearGain, Matrix, PlantKind};
use crate::check::values::{describe, Entries, Numbers};
use crate::span::Span;
use crate::syntax::ast::{Block, Value};

/// Reads the `plant linear { … }` entries (the keys it accepts are returned with the kind).
pub(super) fn parse(n: &Numbers, entries: &mut Entries, body: &Block, problems: &mut Vec<CheckError>) -> Parsed {
    let a = entries.require("A", problems).map(|e| (n.matrix(&e.value, problems), e.value.span()));
    let b = entries.require("B", problems).map(|e| (n.matrix(&e.value, problems), e.value.span()));
    let c = entries.require("C", problems).map(|e| (n.matrix(&e.value, problems), e.value.span()));
    let k = entries.get("K").map(|e| (n.matrix(&e.value, problems), e.value.span()));
    let lqr = entries.get("lqr");
    let start = entries.require("start", problems);
    let start_span = start.map_or(body.span, |e| e.value.span());
    let gain_span = k.as_ref().map(|(_, span)| *span).or(lqr.map(|l| l.value.span())).unwrap_or(body.span);
    let gain = match (k, lqr) {
        (Some(_), Some(l)) => {
            problems.push(CheckError::DuplicateItem { span: l.key.span, what: "feedback gain (`K` and `lqr`)".into(), first: body.span });
            None
        }
        (Some((Some(k), _)), None) => Some(LinearGain::K(k)),
        (None, Some(l)) => lqr_request(n, &l.value, problems),
        (None, None) => {
            problems.push(CheckError::MissingKey { span: body.span, key: "K` or `lqr".into(), block: "plant linear".into() });
            None
        }
        _ => None,
    };
    let k = match (a, b, c, gain) {
        (Some((Some(a), sa)), Some((Some(b), sb)), Some((Some(c), sc)), Some(gain)) => {
            linear_shapes(&a, sa, &b, sb, &c, sc, &gain, gain_span, problems).then_some(()).and_then(|_| {
                let start = start.and_then(|e| n.numbers(&e.value, Some(a.rows), problems))?;
                Some(PlantKind::Linear { a, b, c, gain, start })
            })
        }
        _ => None,
    };
    Parsed { kind: k, start_span, keys: &["A", "B", "C", "K", "lqr", "start", "u_max"], auto_gains: false }
}

fn lqr_request(n: &Numbers, v: &Value, problems: &mut Vec<CheckError>) -> Option<LinearGain> {
    let Value::Block(block) = v else {
        problems.push(CheckError::WrongValue { span: v.span(), expected: "a block `lqr { Q = …, R = … }`".into(), found: describe(v) });
        return None;
    };
    let mut entries = Entries::new(block, "lqr", problems);
    let q = entries.require("Q", problems).and_then(|e| n.matrix(&e.value, problems));
    let r = entries.require("R", problems).and_then(|e| n.matrix(&e.value, problems));
    entries.finish(&["Q", "R"], problems);
    Some(LinearGain::Lqr { q: q?, r: r? })
}

#[allow(clippy::too_many_arguments)]
fn linear_shapes(
    a: &Matrix,
    sa: Span,
    b: &Matrix,
    sb: Span,
    c: &Matrix,
    sc: Span,
    gain: &LinearGain,
    gain_span: Span,
    problems: &mut Vec<CheckError>,
) -> bool {
    let before = problems.len();
    let n = a.rows;
    let mut expect = |m: &Matrix, span: Span, name: &str, rows: Option<usize>, cols: Option<usize>| {
        if rows.is_some_and(|r| r != m.rows) || cols.is_some_and(|c| c != m.cols) {
            problems.push(CheckError::MatrixShape { span, name: name.into(), expected: (rows, cols), found: (m.rows, m.cols) });
        }
    };
    expect(a, sa, "A", Some(a.cols), Some(a.rows));
    expect(b, sb, "B", Some(n), None);
    expect(c, sc, "C", None, Some(n));
    // The gain's sizes follow from B's; with a wrong B they would only repeat its error.
    let m = (b.rows == n).then_some(b.cols);
    match gain {
        LinearGain::K(k) => expect(k, gain_span, "K", m, Some(n)),
        LinearGain::Lqr { q, r } => {
            expect(q, gain_span, "Q", Some(n), Some(n));
            if m.is_some() {
                expect(r, gain_span, "R", m, m);
            }
        }
    }
    problems.len() == before
}

/// The model as written; `k` is None for an LQR request (computed by `model::closed_loop`).
pub(super) fn linear_model(a: &Matrix, b: &Matrix, c: &Matrix, gain: &LinearGain) -> LinearModel {
    LinearModel {
        a: a.to_dmatrix(),
        b: b.to_dmatrix(),
        c: c.to_dmatrix(),
        k: match gain {
            LinearGain::K(k) => Some(k.to_dmatrix()),
            LinearGain::Lqr { .. } => None,
        },
    }
}

/// Every entry `K[r,c]` of a given gain (`∂K/∂K_rc = e_r e_cᵀ`); `K` is the only name. An LQR
/// gain is not tunable: it is the CARE's solution, not a parameter.
pub(super) fn tunables(requested: &[String], gain: &LinearGain) -> Result<Vec<Tunable>, TunableError> {
    let LinearGain::K(k) = gain else {
        return Err(TunableError::Unsupported { reason: "its K comes from an LQR design; give K to tune it".into() });
    };
    let mut out = Vec::new();
    for name in requested {
        if name != "K" {
            return Err(TunableError::Unknown { name: name.clone(), accepted: vec!["K".into()] });
        }
        for r in 0..k.rows {
            for c in 0..k.cols {
                let mut direction = DMatrix::zeros(k.rows, k.cols);
                direction[(r, c)] = 1.0;
                out.push(Tunable { name: format!("K[{r},{c}]"), value: k.data[r * k.cols + c], direction });
            }
        }
    }
    Ok(out)
}

/// Sets `K[r,c]` by name (other names, and an LQR gain, are ignored).
pub(super) fn set(gain: &mut LinearGain, name: &str, value: f64) {
    let LinearGain::K(k) = gain else { return };
    let idx = name.strip_prefix("K[").and_then(|s| s.strip_suffix(']')).and_then(|s| s.split_once(','));
    if let Some((r, c)) = idx.and_then(|(r, c)| Some((r.parse::<usize>().ok()?, c.parse::<usize>().ok()?))) {
        if r < k.rows && c < k.cols {
            let cols = k.cols;
            k.data[r * cols + c] = value;
        }
    }
}
