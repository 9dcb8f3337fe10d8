//! A reference evaluator written straight from the definitions in `docs/semantics.md`, with
//! robustness (`f64`) and Boolean satisfaction (`bool`) computed separately, in
//! O(n · window²) per operator. The property tests check the fast evaluator against it.

use crate::check::typed::{CmpOp, FormulaId, Formulas, Op, Region};

use super::eval::{Semantics, TraceView};
use super::window::{in_past_window, in_window};

/// Every node's robustness and satisfaction at every sample.
pub(crate) struct Reference {
    pub robustness: Vec<Vec<f64>>,
    pub satisfied: Vec<Vec<bool>>,
}

/// `|x − y|`, with two equal infinities 0 apart (docs/semantics.md#the-rtamt-semantics).
fn distance(x: f64, y: f64) -> f64 {
    if x == y {
        0.0
    } else {
        (x - y).abs()
    }
}

/// Evaluates every node of `formulas` at every sample of `trace` (all inputs valid) in the
/// given semantics.
pub(crate) fn evaluate_in(formulas: &Formulas, regions: &[Region], trace: TraceView<'_>, semantics: Semantics) -> Reference {
    let rtamt = semantics == Semantics::Rtamt;
    let times = trace.times;
    let n = times.len();
    let mut rho: Vec<Vec<f64>> = Vec::new();
    let mut sat: Vec<Vec<bool>> = Vec::new();
    for node in &formulas.nodes {
        let mut r = vec![0.0; n];
        let mut s = vec![false; n];
        for k in 0..n {
            let window = |interval| (k..n).filter(move |&j| in_window(times, k, j, interval));
            let past = |interval| (0..=k).filter(move |&j| in_past_window(times, k, j, interval));
            (r[k], s[k]) = match &node.op {
                Op::True => (f64::INFINITY, true),
                Op::False => (f64::NEG_INFINITY, false),
                Op::Compare { diff, op } => {
                    // The exact value rounded once (docs/semantics.md, `Affine::eval`).
                    let e = diff.eval(&|signal| trace.columns[signal][k]);
                    match op {
                        CmpOp::Gt => (e, e > 0.0),
                        CmpOp::Ge => (e, e >= 0.0),
                        CmpOp::Lt => (-e, e < 0.0),
                        CmpOp::Le => (-e, e <= 0.0),
                        CmpOp::Eq => (-e.abs(), e == 0.0),
                        CmpOp::Ne => (e.abs(), e != 0.0),
                    }
                }
                Op::Region { region, negated } => {
                    let position = trace.position.unwrap();
                    let p: Vec<f64> = position.iter().map(|&s| trace.columns[s][k]).collect();
                    let sd = regions[*region].shape.signed_distance(&p);
                    if *negated {
                        (sd, sd > 0.0)
                    } else {
                        (-sd, -sd >= 0.0)
                    }
                }
                Op::Not(a) => (-rho[*a][k], !sat[*a][k]),
                Op::And(children) => {
                    (children.iter().map(|&c| rho[c][k]).fold(f64::INFINITY, f64::min), children.iter().all(|&c| sat[c][k]))
                }
                Op::Or(children) => {
                    (children.iter().map(|&c| rho[c][k]).fold(f64::NEG_INFINITY, f64::max), children.iter().any(|&c| sat[c][k]))
                }
                Op::Implies(a, b) => ((-rho[*a][k]).max(rho[*b][k]), !sat[*a][k] || sat[*b][k]),
                Op::Always { interval, body } => {
                    (window(*interval).map(|j| rho[*body][j]).fold(f64::INFINITY, f64::min), window(*interval).all(|j| sat[*body][j]))
                }
                Op::Eventually { interval, body, .. } => {
                    (window(*interval).map(|j| rho[*body][j]).fold(f64::NEG_INFINITY, f64::max), window(*interval).any(|j| sat[*body][j]))
                }
                Op::Until { interval, lhs, rhs, .. } => {
                    let mut best = f64::NEG_INFINITY;
                    let mut holds = false;
                    for j in window(*interval) {
                        // φ on [t_k, t_j]; rtamt: [t_k, t_j).
                        let until = if rtamt { j } else { j + 1 };
                        let lhs_min = (k..until).map(|i| rho[*lhs][i]).fold(f64::INFINITY, f64::min);
                        best = best.max(rho[*rhs][j].min(lhs_min));
                        holds |= sat[*rhs][j] && (k..until).all(|i| sat[*lhs][i]);
                    }
                    (best, holds)
                }
                Op::Once { interval, body } => {
                    (past(*interval).map(|j| rho[*body][j]).fold(f64::NEG_INFINITY, f64::max), past(*interval).any(|j| sat[*body][j]))
                }
                Op::Historically { interval, body } => {
                    (past(*interval).map(|j| rho[*body][j]).fold(f64::INFINITY, f64::min), past(*interval).all(|j| sat[*body][j]))
                }
                Op::Since { interval, lhs, rhs } => {
                    let mut best = f64::NEG_INFINITY;
                    let mut holds = false;
                    for j in past(*interval) {
                        // φ on [t_j, t_k]; rtamt: (t_j, t_k].
                        let from = if rtamt { j + 1 } else { j };
                        let lhs_min = (from..=k).map(|i| rho[*lhs][i]).fold(f64::INFINITY, f64::min);
                        best = best.max(rho[*rhs][j].min(lhs_min));
                        holds |= sat[*rhs][j] && (from..=k).all(|i| sat[*lhs][i]);
                    }
                    (best, holds)
                }
                Op::Prev(a) => {
                    if k == 0 {
                        (f64::INFINITY, true)
                    } else {
                        (rho[*a][k - 1], sat[*a][k - 1])
                    }
                }
                Op::Next(a) => {
                    if k + 1 == n {
                        (f64::INFINITY, true)
                    } else {
                        (rho[*a][k + 1], sat[*a][k + 1])
                    }
                }
                // rise φ = φ ∧ ¬φ⁻ and fall φ = ¬φ ∧ φ⁻, where φ⁻ is φ at the previous sample and
                // before the first sample reads as false (rise) or true (fall).
                Op::Rise(a) => {
                    let (before_rho, before_sat) = if k == 0 { (f64::NEG_INFINITY, false) } else { (rho[*a][k - 1], sat[*a][k - 1]) };
                    (rho[*a][k].min(-before_rho), sat[*a][k] && !before_sat)
                }
                Op::Fall(a) => {
                    let (before_rho, before_sat) = if k == 0 { (f64::INFINITY, true) } else { (rho[*a][k - 1], sat[*a][k - 1]) };
                    ((-rho[*a][k]).min(before_rho), !sat[*a][k] && before_sat)
                }
                Op::Iff(a, b) => {
                    let (ra, rb) = (rho[*a][k], rho[*b][k]);
                    let holds = sat[*a][k] == sat[*b][k];
                    if rtamt {
                        // rtamt's number with the Boolean verdict of the equivalence.
                        (-distance(ra, rb), holds)
                    } else {
                        ((-ra).max(rb).min((-rb).max(ra)), holds)
                    }
                }
                Op::Xor(a, b) => {
                    let (ra, rb) = (rho[*a][k], rho[*b][k]);
                    let holds = sat[*a][k] != sat[*b][k];
                    if rtamt {
                        (distance(ra, rb), holds)
                    } else {
                        (ra.min(-rb).max((-ra).min(rb)), holds)
                    }
                }
            };
        }
        rho.push(r);
        sat.push(s);
    }
    Reference { robustness: rho, satisfied: sat }
}

/// The first witness of an `F` or `U` node at sample `k`, by definition.
pub(crate) fn first_witness(
    formulas: &Formulas,
    reference: &Reference,
    times: &[f64],
    node: FormulaId,
    k: usize,
    half_open: bool,
) -> Option<usize> {
    let sat = &reference.satisfied;
    let n = times.len();
    match &formulas.nodes[node].op {
        Op::Eventually { interval, body, .. } => (k..n).find(|&j| in_window(times, k, j, *interval) && sat[*body][j]),
        Op::Until { interval, lhs, rhs, .. } => {
            let until = |j: usize| if half_open { j } else { j + 1 };
            (k..n).find(|&j| in_window(times, k, j, *interval) && sat[*rhs][j] && (k..until(j)).all(|i| sat[*lhs][i]))
        }
        _ => None,
    }
}
