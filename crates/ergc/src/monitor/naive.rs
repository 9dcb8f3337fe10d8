//! A reference evaluator written straight from the definitions in `docs/semantics.md`, with
//! robustness (`f64`) and Boolean satisfaction (`bool`) computed separately, in
//! O(n · window²) per operator. The property tests check the fast evaluator against it.

use crate::check::typed::{CmpOp, FormulaId, Formulas, Op, Region};

use super::eval::TraceView;
use super::window::in_window;

/// Every node's robustness and satisfaction at every sample.
pub(crate) struct Reference {
    pub robustness: Vec<Vec<f64>>,
    pub satisfied: Vec<Vec<bool>>,
}

/// Evaluates every node of `formulas` at every sample of `trace` (all inputs valid).
pub(crate) fn evaluate(formulas: &Formulas, regions: &[Region], trace: TraceView<'_>) -> Reference {
    let times = trace.times;
    let n = times.len();
    let mut rho: Vec<Vec<f64>> = Vec::new();
    let mut sat: Vec<Vec<bool>> = Vec::new();
    for node in &formulas.nodes {
        let mut r = vec![0.0; n];
        let mut s = vec![false; n];
        for k in 0..n {
            let window = |interval| (k..n).filter(move |&j| in_window(times, k, j, interval));
            (r[k], s[k]) = match &node.op {
                Op::True => (f64::INFINITY, true),
                Op::False => (f64::NEG_INFINITY, false),
                Op::Compare { diff, op } => {
                    let mut e = 0.0;
                    for &(signal, coefficient) in &diff.terms {
                        e += coefficient * trace.columns[signal][k];
                    }
                    let e = e + diff.constant;
                    match op {
                        CmpOp::Gt => (e, e > 0.0),
                        CmpOp::Ge => (e, e >= 0.0),
                        CmpOp::Lt => (-e, e < 0.0),
                        CmpOp::Le => (-e, e <= 0.0),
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
                        let lhs_min = (k..=j).map(|i| rho[*lhs][i]).fold(f64::INFINITY, f64::min);
                        best = best.max(rho[*rhs][j].min(lhs_min));
                        holds |= sat[*rhs][j] && (k..=j).all(|i| sat[*lhs][i]);
                    }
                    (best, holds)
                }
            };
        }
        rho.push(r);
        sat.push(s);
    }
    Reference { robustness: rho, satisfied: sat }
}

/// The first witness of an `F` or `U` node at sample `k`, by definition.
pub(crate) fn first_witness(formulas: &Formulas, reference: &Reference, times: &[f64], node: FormulaId, k: usize) -> Option<usize> {
    let sat = &reference.satisfied;
    let n = times.len();
    match &formulas.nodes[node].op {
        Op::Eventually { interval, body, .. } => (k..n).find(|&j| in_window(times, k, j, *interval) && sat[*body][j]),
        Op::Until { interval, lhs, rhs, .. } => {
            (k..n).find(|&j| in_window(times, k, j, *interval) && sat[*rhs][j] && (k..=j).all(|i| sat[*lhs][i]))
        }
        _ => None,
    }
}
