//! The `monitor` stage: space robustness and Boolean satisfaction of an STL formula on a
//! sampled trace (`ergc monitor`, and the robustness `ergc simulate` reports).
//!
//! The semantics — discrete time over the samples, time windows measured from the first
//! sample with the tolerance of [`crate::time`], Donzé–Maler robustness, the closed-interval until, the end-of-trace rule, the
//! Boolean rule for `in`/`out` — are specified in `docs/semantics.md`; the evaluator follows it
//! exactly and costs O(n) per operator whatever the window lengths.
//!
//! Entry points: [`parse_trace`] (CSV text → [`TraceColumns`]), [`evaluate`] (a checked
//! [`Mission`] on parsed columns → [`Evaluation`]), [`evaluate_view`] (the same on borrowed
//! in-memory columns) and, lowest, [`evaluate_nodes`] (any nodes, results in a reusable
//! [`Workspace`]).

#![warn(missing_docs)]

mod eval;
#[cfg(test)]
mod naive;
mod online;
mod output;
mod stream;
#[cfg(test)]
mod tests;
mod trace;
mod value;
mod window;

pub use eval::{evaluate_nodes, evaluate_nodes_with, EvalError, Semantics, TraceView, Verdict, Workspace};
pub use online::{Bounds, BuildError, Final, Monitor, MonitorOptions, SampleError};
pub use output::{Conjunct, ConjunctKind, EvalOptions, Evaluation, NodeSignal};
pub use trace::{parse_trace, parse_trace_bytes, parse_trace_reader, CsvLocation, RowReader, TraceColumns, TraceError};
pub use window::{tolerance, within, TIME_TOLERANCE};

use crate::check::typed::{FormulaId, Formulas, Mission, Op, Region};

/// Evaluates `mission.spec` on a parsed trace whose `columns[i]` is `mission.signals[i]` (parse
/// it with `wanted` built from `mission.signals`, in order), with the position
/// `mission.position`.
pub fn evaluate(mission: &Mission, trace: &TraceColumns, options: &EvalOptions) -> Result<Evaluation, EvalError> {
    let columns = trace.column_slices();
    let view = TraceView { times: &trace.times, columns: &columns, position: mission.position.as_deref() };
    evaluate_view(&mission.formulas, &mission.regions, view, mission.spec, options, &mut Workspace::new())
}

/// Evaluates `root` on borrowed columns and summarises it as an [`Evaluation`]; `workspace`'s
/// buffers are reused (and hold every computed node's values afterwards).
pub fn evaluate_view(
    formulas: &Formulas,
    regions: &[Region],
    trace: TraceView<'_>,
    root: FormulaId,
    options: &EvalOptions,
    workspace: &mut Workspace,
) -> Result<Evaluation, EvalError> {
    evaluate_nodes_with(formulas, regions, trace, root, &options.signals, options.semantics, workspace)?;
    let times = trace.times;
    let at_start = |node: FormulaId| {
        // evaluate_nodes computed the root at sample 0, hence every conjunct there.
        workspace.value(node, 0).unwrap_or(Verdict { robustness: f64::NAN, satisfied: false })
    };
    let conjunct_ids = match &formulas.nodes[root].op {
        Op::And(children) => children.clone(),
        _ => vec![root],
    };
    let conjuncts = conjunct_ids
        .into_iter()
        .map(|node| {
            let verdict = at_start(node);
            let kind = match formulas.nodes[node].op {
                Op::Always { .. } => ConjunctKind::Always,
                Op::Eventually { .. } => ConjunctKind::Eventually,
                Op::Until { .. } => ConjunctKind::Until,
                _ => ConjunctKind::Other,
            };
            Conjunct {
                node,
                span: formulas.nodes[node].span,
                kind,
                robustness: verdict.robustness,
                satisfied: verdict.satisfied,
                witness_time: workspace.first_witness(formulas, times, node, 0).map(|j| times[j]),
            }
        })
        .collect();
    let signals = options
        .signals
        .iter()
        .map(|&node| {
            let (robustness, satisfied) = (0..times.len())
                .map(|k| {
                    let v = workspace.value(node, k).unwrap_or(Verdict { robustness: f64::NAN, satisfied: false });
                    (v.robustness, v.satisfied)
                })
                .unzip();
            NodeSignal { node, span: formulas.nodes[node].span, robustness, satisfied }
        })
        .collect();
    let root_verdict = at_start(root);
    Ok(Evaluation {
        start_time: times[0],
        samples: times.len(),
        robustness: root_verdict.robustness,
        satisfied: root_verdict.satisfied,
        conjuncts,
        signals,
    })
}
