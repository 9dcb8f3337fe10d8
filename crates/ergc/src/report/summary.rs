//! One run in one row: the figures `ergc compare` tabulates, `compare.json` lists per run and
//! `sweep.csv` writes per grid point — computed in one place, from the report and the trace.

use serde::Serialize;

use crate::check::typed::Controller;
use crate::report::Report;
use crate::sim::trace::{EventKind, Trace};

/// The summary of one run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Summary {
    /// The controller that ran (`erg`, `hocbf`).
    pub controller: Controller,
    /// The report's safety verdict.
    pub safe: bool,
    /// The report's satisfaction verdict.
    pub satisfied: bool,
    /// The agent's robustness at t = 0.
    #[serde(serialize_with = "crate::number::json::f64")]
    pub robustness: f64,
    /// The agent's completion time t_a, for a satisfied run only (`None`: the spec is violated,
    /// or some reach task is never met; the report keeps the reach tasks' time either way).
    #[serde(serialize_with = "crate::number::json::opt_f64")]
    pub t_a: Option<f64>,
    /// Smallest agent clearance over every obstacle and sample (+∞ without obstacles).
    #[serde(serialize_with = "crate::number::json::f64")]
    pub min_clearance: f64,
    /// Smallest Δ (`None` for a run without a governor, or with Δ unbounded).
    #[serde(serialize_with = "crate::number::json::opt_f64")]
    pub min_dsm: Option<f64>,
    /// Samples with Δ < 0 (E0501).
    pub dsm_negative_samples: usize,
    /// Largest task slack.
    #[serde(serialize_with = "crate::number::json::f64")]
    pub max_slack: f64,
    /// Samples that used slack (`sim::trace::slack_used`).
    pub slack_samples: usize,
    /// The largest agent input component |u_i| (0 without samples).
    #[serde(serialize_with = "crate::number::json::f64")]
    pub max_input: f64,
    /// The largest agent output speed ‖C(Ax + Bu)‖₂ (0 without samples).
    #[serde(serialize_with = "crate::number::json::f64")]
    pub max_speed: f64,
    /// The run stopped early (non-finite or diverged, E0504/E0508): a failed run.
    pub failed: bool,
    /// QP steps reported `Infeasible`.
    pub qp_infeasible: usize,
    /// QP steps with solver trouble (`AlmostSolved`, `MaxIterations`, `NumericalError`,
    /// `InvalidData`: answers that do not count, docs/method.md#qp-answers).
    pub qp_solver_trouble: usize,
    /// Simulation wall time, ms (the only figure that differs between identical runs).
    #[serde(serialize_with = "crate::number::json::f64")]
    pub wall_ms: f64,
}

impl Summary {
    /// The summary of a run of `controller` with this report and trace. Every figure is read
    /// from them (no verdict is recomputed): `min_clearance = min_j min_k clearance_j(t_k)`
    /// over the report's obstacles, the QP counts from the trace's statuses.
    pub fn of(controller: Controller, report: &Report, trace: &Trace) -> Summary {
        let (qp_infeasible, qp_solver_trouble) = crate::sim::hocbf::qp_failures(trace);
        Summary {
            controller,
            safe: report.verdict.safe,
            satisfied: report.verdict.satisfied,
            robustness: report.agent.robustness,
            t_a: report.completion.t_a.filter(|_| report.verdict.satisfied),
            min_clearance: report.clearance.iter().map(|c| c.extremum.min).fold(f64::INFINITY, f64::min),
            min_dsm: report.dsm.as_ref().map(|d| d.min),
            dsm_negative_samples: trace.find(EventKind::DsmNegative).map_or(0, |e| e.count),
            max_slack: report.slack.max,
            slack_samples: report.slack.samples,
            max_input: report.max_input.as_ref().map_or(0.0, |p| p.max),
            max_speed: report.max_speed.as_ref().map_or(0.0, |p| p.max),
            failed: trace.stopped_early,
            qp_infeasible,
            qp_solver_trouble,
            wall_ms: report.timing.simulate_ms,
        }
    }

    /// Safe and satisfied.
    pub fn success(&self) -> bool {
        self.safe && self.satisfied
    }

    /// The same summary without its wall time (for comparing two runs of one mission).
    pub fn without_timing(&self) -> Summary {
        Summary { wall_ms: 0.0, ..self.clone() }
    }
}
