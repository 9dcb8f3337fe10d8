//! A spec on a recorded trace: CSV text → robustness and satisfaction (`ergc monitor`).

use crate::check::Mission;
use crate::diagnostics::Diagnostic;
use crate::monitor::{self, EvalError, EvalOptions, Evaluation};
use crate::report::monitored::MonitorReport;
use crate::span::FileId;

/// A monitored trace.
#[derive(Clone, Debug)]
pub struct Monitored {
    /// The evaluation (with the spec's robustness signal when asked for).
    pub evaluation: Evaluation,
    /// The trace's sample times.
    pub times: Vec<f64>,
}

impl Monitored {
    /// `ergc monitor --format json`, with the clauses' text from `source`.
    pub fn report(&self, source: &str) -> MonitorReport {
        MonitorReport::new(&self.evaluation, source, &self.times)
    }
}

/// Why a trace could not be monitored.
#[derive(Clone, Debug, PartialEq)]
pub enum MonitorError {
    /// The CSV is not a usable trace (E06xx, labelled in the trace file).
    Trace(Diagnostic),
    /// The spec cannot be evaluated on it.
    Eval(EvalError),
}

impl std::fmt::Display for MonitorError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            MonitorError::Trace(d) => write!(f, "{}", d.message),
            MonitorError::Eval(e) => write!(f, "cannot evaluate the spec on this trace: {e:?}"),
        }
    }
}

/// The columns a mission's signal may be read from besides its own name: a plant's outputs
/// `x`, `y`, `z` are also `y0`, `y1`, `y2`, the columns `ergc simulate` writes.
pub fn aliases(mission: &Mission, signal: &str) -> &'static [&'static str] {
    match (mission.plant.is_some(), signal) {
        (true, "x") => &["y0"],
        (true, "y") => &["y1"],
        (true, "z") => &["y2"],
        _ => &[],
    }
}

/// Evaluates `mission.spec` on the CSV `trace` (file `trace_file`, for the diagnostics' labels):
/// a header row with `t` or `time` and one column per signal (or its [`aliases`]). With
/// `signal`, the spec's robustness at every sample is computed too.
pub fn monitor(mission: &Mission, trace_file: FileId, trace: &str, signal: bool) -> Result<Monitored, MonitorError> {
    let wanted: Vec<(&str, &[&str])> = mission.signals.iter().map(|s| (s.name.as_str(), aliases(mission, &s.name))).collect();
    let columns = monitor::parse_trace(trace, &wanted)
        .map_err(|e| MonitorError::Trace(crate::diagnostics::messages::trace_diagnostic(&e, trace_file)))?;
    let options = EvalOptions { signals: if signal { vec![mission.spec] } else { vec![] } };
    let evaluation = monitor::evaluate(mission, &columns, &options).map_err(MonitorError::Eval)?;
    Ok(Monitored { evaluation, times: columns.times })
}
