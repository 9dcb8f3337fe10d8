//! The output of `ergc monitor --format json` ([`MonitorReport`], schema
//! `docs/schema/monitor.schema.json`).

use serde::Serialize;

use crate::monitor::Evaluation;

/// The schema version of `ergc monitor --format json` (`docs/schema/monitor.schema.json`).
pub const MONITOR_SCHEMA: u32 = 1;

/// A spec evaluated on a recorded trace.
#[derive(Clone, Debug, Serialize)]
pub struct MonitorReport {
    /// [`MONITOR_SCHEMA`].
    pub schema: u32,
    /// The spec's robustness at the first sample.
    #[serde(serialize_with = "crate::number::json::f64")]
    pub robustness: f64,
    /// Its Boolean satisfaction there.
    pub satisfied: bool,
    /// Per top-level conjunct.
    pub conjuncts: Vec<MonitorConjunct>,
    /// With `--signal`: the spec's robustness at every sample.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub signal: Option<MonitorSignal>,
}

/// One top-level conjunct.
#[derive(Clone, Debug, Serialize)]
pub struct MonitorConjunct {
    /// The clause as written.
    pub clause: String,
    /// Robustness at the first sample.
    #[serde(serialize_with = "crate::number::json::f64")]
    pub robustness: f64,
    /// Satisfaction there.
    pub satisfied: bool,
    /// For `F`/`U`: the first witness time (`None`: none, or another operator).
    #[serde(serialize_with = "crate::number::json::opt_f64")]
    pub first_time: Option<f64>,
}

/// The spec's robustness signal.
#[derive(Clone, Debug, Serialize)]
pub struct MonitorSignal {
    /// Sample times.
    #[serde(serialize_with = "crate::number::json::f64s")]
    pub t: Vec<f64>,
    /// Robustness at each sample.
    #[serde(serialize_with = "crate::number::json::f64s")]
    pub robustness: Vec<f64>,
    /// Satisfaction at each sample.
    pub satisfied: Vec<bool>,
}

impl MonitorReport {
    /// The report of `evaluation` on a trace sampled at `times`, with the clauses' text taken
    /// from `source`; `signal` is the first of the evaluation's signals, when it has one.
    pub fn new(evaluation: &Evaluation, source: &str, times: &[f64]) -> MonitorReport {
        let conjuncts = evaluation
            .conjuncts
            .iter()
            .map(|c| MonitorConjunct {
                clause: source.get(c.span.range()).unwrap_or("").to_string(),
                robustness: c.robustness,
                satisfied: c.satisfied,
                first_time: c.witness_time,
            })
            .collect();
        let signal = evaluation.signals.first().map(|s| MonitorSignal {
            t: times.to_vec(),
            robustness: s.robustness.clone(),
            satisfied: s.satisfied.clone(),
        });
        MonitorReport { schema: MONITOR_SCHEMA, robustness: evaluation.robustness, satisfied: evaluation.satisfied, conjuncts, signal }
    }
}
