//! Each task barrier over time: what the governor saw (`b_i = h_i(g) − λ_i L_i τ_ε − γ_i(t)`
//! while the barrier is active, docs/method.md#agent-level-task-barriers) and how well the agent met the task's state formula (`ρ_ψ(y(t))`), the two
//! curves that explain a relaxed or violated conjunct (`conjuncts.svg`).

use serde::Serialize;

use crate::check::typed::Mission;
use crate::compile::program::{TaskBarrier, TaskKind};
use crate::compile::{Program, TaskSwitch};
use crate::monitor::{self, TraceView, Workspace};
use crate::sim::trace::Trace;

/// One task barrier's columns, one entry per sample of the trace.
#[derive(Clone, Debug, Serialize)]
pub struct ConjunctSeries {
    /// The clause the barrier came from, as written (an until's two barriers share it).
    pub clause: String,
    /// `G` or `F` (an until is a `G` then an `F`).
    pub kind: TaskKind,
    /// The STL window \[a, b\].
    pub window: (f64, f64),
    /// t*: when the funnel γ reaches γ∞.
    pub t_star: f64,
    /// The barrier `b_i(x_k, g_k, t_k)` ([`TaskBarrier::barrier`]) at the samples where it was active, NaN
    /// where it was not (after its window, or once an `F` was met); empty without a governor.
    pub barrier: Vec<f64>,
    /// The space robustness of the task's state formula ψ on the agent at each sample,
    /// `ρ_ψ(y(t_k))` (the monitor's value of ψ's node; `F[a,b] ψ` holds iff it is ≥ 0 somewhere
    /// in the window, `G[a,b] ψ` iff it is ≥ 0 all through it).
    pub robustness: Vec<f64>,
}

/// The clause of `task` in `source` (empty if its span is not in `source`).
fn clause(source: &str, task: &TaskBarrier) -> String {
    source.get(task.origin.range()).unwrap_or("").to_string()
}

/// Every task barrier of `program` over `trace`, in the program's order.
///
/// The activity follows the ERG loop's rule, [`TaskSwitch`] (docs/method.md#task-barriers), on
/// `switching` (the output the controller switched on: the agent's y, or for a quadrotor its
/// reference model x_d). With `governor` false (a run without one)
/// no barrier is computed. Robustness is evaluated on `trace.y`.
pub fn conjunct_series(
    mission: &Mission,
    program: &Program,
    source: &str,
    trace: &Trace,
    switching: &[Vec<f64>],
) -> Result<Vec<ConjunctSeries>, monitor::EvalError> {
    let n = trace.t.len();
    let cols: Vec<&[f64]> = trace.y.iter().map(Vec::as_slice).collect();
    let position: Vec<usize> = (0..cols.len()).collect();
    let bodies: Vec<usize> = program.tasks.iter().map(|t| t.body).collect();
    let mut workspace = Workspace::new();
    if n > 0 {
        let view = TraceView { times: &trace.t, columns: &cols, position: Some(&position) };
        monitor::evaluate_nodes(&mission.formulas, &mission.regions, view, mission.spec, &bodies, &mut workspace)?;
    }
    let governor = !trace.g.is_empty() && trace.g.iter().all(|c| c.len() == n) && trace.v.len() == n;
    let p = trace.g.len();
    let kappa = program.plant.kappa;
    let mut g = vec![0.0; p];
    let mut barriers: Vec<Vec<f64>> = vec![Vec::new(); program.tasks.len()];
    if governor {
        TaskSwitch::replay(&program.tasks, &trace.t, switching, |k, active| {
            for (v, c) in g.iter_mut().zip(&trace.g) {
                *v = c[k];
            }
            for (i, task) in program.tasks.iter().enumerate() {
                barriers[i].push(if active[i] { task.barrier(trace.t[k], &g, kappa, trace.v[k]) } else { f64::NAN });
            }
        });
    }
    let mut out = Vec::with_capacity(program.tasks.len());
    for (task, barrier) in program.tasks.iter().zip(barriers) {
        let robustness = (0..n).map(|k| workspace.value(task.body, k).map_or(f64::NAN, |v| v.robustness)).collect();
        out.push(ConjunctSeries {
            clause: clause(source, task),
            kind: task.kind,
            window: task.window,
            t_star: task.funnel.t_star,
            barrier,
            robustness,
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::CheckOptions;
    use crate::smooth::SmoothMin;

    fn run(source: &str) -> (Mission, Program, Trace) {
        let fe = crate::pipeline::front_end(0, source, &CheckOptions::default());
        let mission = fe.mission.expect("checks");
        let (program, _) = crate::compile::compile(&mission).expect("compiles");
        let trace = crate::sim::erg::simulate(&program);
        (mission, program, trace)
    }

    const PAPER: &str = include_str!("../../../../specs/paper/double_integrator.stl");

    #[test]
    fn the_barriers_are_the_ones_the_governor_saw() {
        // The smooth minimum of the active barriers is the trace's task barrier at every sample.
        let (mission, program, trace) = run(PAPER);
        let series = conjunct_series(&mission, &program, PAPER, &trace, &trace.y).unwrap();
        assert_eq!(series.len(), program.tasks.len());
        for k in 0..trace.len() {
            let active = series.iter().map(|s| s.barrier[k]).filter(|b| !b.is_nan());
            let b = SmoothMin::of(active, program.eta).value();
            let recorded = trace.task_barrier[k];
            if recorded.is_infinite() {
                assert!(b.is_infinite(), "sample {k}: {b} vs {recorded}");
            } else {
                assert!((b - recorded).abs() <= 1e-12 * recorded.abs().max(1.0), "sample {k}: {b} vs {recorded}");
            }
        }
        // Goal 1's barrier stops once the agent is in goal 1 (first at 23.85 s, the report's
        // completion time), goal 2's at 30 s.
        let goal1 = &series[0];
        assert!(goal1.clause.contains("goal1"), "{}", goal1.clause);
        let last = goal1.barrier.iter().rposition(|b| !b.is_nan()).unwrap();
        assert!((trace.t[last] - 23.84).abs() < 0.011, "{}", trace.t[last]);
    }

    #[test]
    fn robustness_is_the_monitors_value_of_the_state_formula() {
        let (mission, program, trace) = run(PAPER);
        let series = conjunct_series(&mission, &program, PAPER, &trace, &trace.y).unwrap();
        // F[5, 30] in(goal1): ρ = max over the window of ρ_ψ, the report's conjunct robustness.
        let report = crate::report::spec_result(&mission, PAPER, &trace.t, &trace.y).unwrap();
        for (s, c) in series.iter().zip(&report.conjuncts) {
            let (a, b) = s.window;
            let window = trace.t.iter().zip(&s.robustness).filter(|(t, _)| crate::time::within(**t, a, b)).map(|(_, r)| *r);
            let expected = match s.kind {
                TaskKind::Eventually => window.fold(f64::NEG_INFINITY, f64::max),
                TaskKind::Always => window.fold(f64::INFINITY, f64::min),
            };
            assert!((expected - c.robustness).abs() < 1e-12, "{}: {expected} vs {}", s.clause, c.robustness);
        }
    }

    #[test]
    fn without_a_governor_there_is_no_barrier() {
        let (mission, program, mut trace) = run(PAPER);
        trace.g.clear();
        let series = conjunct_series(&mission, &program, PAPER, &trace, &trace.y).unwrap();
        assert!(series.iter().all(|s| s.barrier.is_empty() && s.robustness.len() == trace.len()));
    }
}
