//! A spec on a recorded trace: CSV text → robustness and satisfaction (`ergc monitor`), and on
//! a trace as it arrives, one line at a time (`ergc monitor --follow`, [`Follow`]).

use serde::Serialize;

use crate::check::Mission;
use crate::diagnostics::Diagnostic;
use crate::monitor::{self, EvalError, EvalOptions, Evaluation, Final, Monitor, RowReader, SampleError, Semantics, TraceError};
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
            MonitorError::Eval(e) => write!(f, "cannot evaluate the spec on this trace: {e}"),
        }
    }
}

impl MonitorError {
    /// The error as a coded diagnostic labelled in the source of `mission` (or, for
    /// [`MonitorError::Trace`], in the trace): E0609 for a predicate out of reach. `times` are
    /// the trace's sample times, for the message. `None` only for the evaluation errors a checked
    /// mission on a parsed trace never produces.
    pub fn diagnostic(&self, mission: &Mission, times: Option<&[f64]>) -> Option<Diagnostic> {
        match self {
            MonitorError::Trace(d) => Some(d.clone()),
            MonitorError::Eval(EvalError::NotANumber { node, sample }) => {
                let span = mission.formulas.nodes.get(*node)?.span;
                let t = times.and_then(|t| t.get(*sample).copied());
                Some(crate::diagnostics::messages::predicate_out_of_reach(span, *sample, t, None))
            }
            MonitorError::Eval(_) => None,
        }
    }
}

/// The columns a mission's signal may be read from besides its own name: a plant's outputs
/// `x`, `y`, `z` are also `y0`, `y1`, `y2`, the columns `ergc simulate` writes, and so are the
/// position signals `x`, `y`, `z` of a monitor-only mission (`signal x, y`), so that it reads
/// simulate's trace.csv as the mission that ran does.
pub fn aliases(mission: &Mission, signal: &str) -> &'static [&'static str] {
    let in_position =
        || mission.position.as_ref().is_some_and(|p| p.iter().any(|&id| mission.signals.get(id).is_some_and(|s| s.name == signal)));
    if !(mission.plant.is_some() || in_position()) {
        return &[];
    }
    match signal {
        "x" => &["y0"],
        "y" => &["y1"],
        "z" => &["y2"],
        _ => &[],
    }
}

/// Evaluates `mission.spec` on the CSV `trace` (the bytes of file `trace_file`, for the
/// diagnostics' labels) in `semantics`: a header row with `t` or `time` and one column per
/// signal (or its [`aliases`]). With `signal`, the spec's robustness at every sample is computed
/// too. The CSV is read by [`monitor::parse_trace_bytes`] (no allocation per cell).
pub fn monitor(mission: &Mission, trace_file: FileId, trace: &[u8], signal: bool, semantics: Semantics) -> Result<Monitored, MonitorError> {
    let columns = monitor::parse_trace_bytes(trace, &wanted(mission))
        .map_err(|e| MonitorError::Trace(crate::diagnostics::messages::trace_diagnostic(&e, trace_file)))?;
    monitor_columns(mission, columns, signal, semantics)
}

/// [`monitor()`] reading the CSV from `reader` in chunks ([`crate::monitor::parse_trace_reader`]), for
/// a trace too large to want in memory whole: `Ok(None)` when the fast reader cannot decide
/// (the trace may be invalid); then [`monitor()`] on the whole bytes gives the result or the
/// diagnostic. `size_hint` (the file's length, or 0) only sizes the columns.
pub fn monitor_reader(
    mission: &Mission,
    reader: impl std::io::Read,
    size_hint: u64,
    signal: bool,
    semantics: Semantics,
) -> std::io::Result<Option<Result<Monitored, MonitorError>>> {
    let columns = monitor::parse_trace_reader(reader, size_hint, &wanted(mission))?;
    Ok(columns.map(|columns| monitor_columns(mission, columns, signal, semantics)))
}

/// The trace columns `mission`'s signals are read from: each signal's name, then its [`aliases`].
fn wanted(mission: &Mission) -> Vec<(&str, &'static [&'static str])> {
    mission.signals.iter().map(|s| (s.name.as_str(), aliases(mission, &s.name))).collect()
}

/// `mission.spec` on a parsed trace (see [`monitor()`]).
fn monitor_columns(
    mission: &Mission,
    columns: monitor::TraceColumns,
    signal: bool,
    semantics: Semantics,
) -> Result<Monitored, MonitorError> {
    let options = EvalOptions { signals: if signal { vec![mission.spec] } else { vec![] }, semantics };
    let evaluation = monitor::evaluate(mission, &columns, &options).map_err(MonitorError::Eval)?;
    Ok(Monitored { evaluation, times: columns.times })
}

/// E0610 for a spec `--follow` cannot monitor in bounded memory: the first node reachable from
/// `mission.spec` that is an unbounded future operator (`G φ`, `F φ`, `φ U ψ`, `[a, inf)`), whose
/// values are final only at the end of the trace (docs/semantics.md#online-monitoring).
pub fn follow_bound(mission: &Mission) -> Option<Diagnostic> {
    use crate::check::typed::Op;
    let mut stack = vec![mission.spec];
    let mut seen = vec![false; mission.formulas.nodes.len()];
    while let Some(id) = stack.pop() {
        if std::mem::replace(seen.get_mut(id)?, true) {
            continue;
        }
        let node = &mission.formulas.nodes[id];
        let unbounded = match &node.op {
            Op::Always { interval, .. } | Op::Eventually { interval, .. } | Op::Until { interval, .. } => interval.hi == f64::INFINITY,
            _ => false,
        };
        if unbounded {
            return Some(
                Diagnostic::error(crate::diagnostics::Code::E0610, "`--follow` cannot monitor an unbounded future operator")
                    .primary(node.span, "final only at the end of the trace")
                    .note("every sample's value waits for the end of the trace, so the monitor would hold every sample until then")
                    .help("bound it (`G[0, 3600] φ`), or monitor the recorded trace without `--follow`"),
            );
        }
        stack.extend(node.op.children());
    }
    None
}

/// A formula given on its own (`ergc monitor --formula`, file `file` holding `text`) as a
/// monitor mission over `signals`: `signal a, b, …` then `spec FORMULA`. Its problems are
/// diagnostics in `file`; warnings come back with the mission.
pub fn formula_mission(file: FileId, text: &str, signals: &[&str]) -> Result<(Mission, Vec<Diagnostic>), Vec<Diagnostic>> {
    let formula = crate::syntax::parse_formula(file, text).map_err(|e| vec![Diagnostic::from(&e)])?;
    let checked = crate::check::check_formula(&formula, signals, &crate::check::CheckOptions::default());
    let problems: Vec<Diagnostic> = checked.problems.iter().map(Diagnostic::from).collect();
    match checked.mission {
        Some(mission) => Ok((mission, problems)),
        None => Err(problems),
    }
}

/// A monitor of a formula given as text (file `file` for the diagnostics' spans) over the
/// signals `signals`, in that order: what a Python or ROS wrapper builds from
/// `Monitor("G[0, 5] (x > 0)", ["x"])`. Sub-formulas are named by node id
/// ([`Monitor::formulas`] gives their spans in `text`). Every problem of the formula is a
/// diagnostic with a code (E01xx syntax, E02xx names, E03xx windows).
pub fn formula_monitor(file: FileId, text: &str, signals: &[&str], options: &monitor::MonitorOptions) -> Result<Monitor, Vec<Diagnostic>> {
    let (mission, _warnings) = formula_mission(file, text, signals)?;
    Monitor::from_mission(&mission, options)
        .map_err(|e| vec![crate::diagnostics::messages::monitor_build_error(&e, mission.formulas.node(mission.spec).span)])
}

/// The signal columns of a CSV header line for `--formula`: every column but `t`/`time`, in
/// order (names unquoted and trimmed as the trace reader reads them).
pub fn header_signals(header: &str) -> Vec<String> {
    let header = header.strip_prefix('\u{feff}').unwrap_or(header);
    header
        .trim_end_matches(['\r', '\n'])
        .split(',')
        .map(|c| {
            let c = c.trim();
            if c.len() >= 2 && c.starts_with('"') && c.ends_with('"') {
                &c[1..c.len() - 1]
            } else {
                c
            }
        })
        .filter(|c| *c != "t" && *c != "time")
        .map(str::to_string)
        .collect()
}

/// The schema version of the JSON lines of `ergc monitor --follow`
/// (`docs/schema/monitor-follow.schema.json`).
pub const FOLLOW_SCHEMA: u32 = 1;

/// One line of `ergc monitor --follow`: the spec's verdict at one sample, printed when it is
/// final (it equals the offline monitor's on every trace that extends the lines read so far).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct VerdictLine {
    /// [`FOLLOW_SCHEMA`].
    pub schema: u32,
    /// The sample's index (0 for the first data row).
    pub sample: usize,
    /// Its time.
    #[serde(serialize_with = "crate::number::json::f64")]
    pub t: f64,
    /// The spec's robustness there (±∞ as `"inf"`/`"-inf"`).
    #[serde(serialize_with = "crate::number::json::f64")]
    pub robustness: f64,
    /// Its Boolean satisfaction there.
    pub satisfied: bool,
}

/// Why a followed trace stopped.
#[derive(Clone, Debug, PartialEq)]
pub enum FollowError {
    /// A line is not a usable trace row (byte ranges relative to the line's start).
    Trace(TraceError),
    /// The monitor refused a sample (a predicate that is NaN).
    Sample(SampleError),
}

impl std::fmt::Display for FollowError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FollowError::Trace(e) => write!(f, "{}", Diagnostic::from(e).message),
            FollowError::Sample(e) => write!(f, "cannot monitor this sample: {e}"),
        }
    }
}

/// A trace monitored line by line: the streaming [`Monitor`] behind a [`RowReader`]. Memory is
/// the formula's windows, not the trace (docs/semantics.md#online-monitoring).
#[derive(Clone, Debug)]
pub struct Follow {
    reader: RowReader,
    monitor: Monitor,
    finals: Vec<Final>,
    first: Option<bool>,
}

impl Follow {
    /// Follows a trace whose header row is `header` (line `line`), reading the columns of
    /// `wanted` (`wanted[i]` feeds the monitor's signal `i`).
    pub fn new(monitor: Monitor, header: &str, line: usize, wanted: &[(&str, &[&str])]) -> Result<Follow, TraceError> {
        let reader = RowReader::new(header, line, wanted)?;
        Ok(Follow { reader, monitor, finals: Vec::new(), first: None })
    }

    /// Reads data line `text` (line number `line`) and appends the verdicts it made final to
    /// `out`.
    pub fn line(&mut self, text: &str, line: usize, out: &mut Vec<VerdictLine>) -> Result<(), FollowError> {
        let Some((t, values)) = self.reader.row(text, line).map_err(FollowError::Trace)? else {
            return Ok(());
        };
        self.monitor.update(t, values).map_err(FollowError::Sample)?;
        self.collect(out);
        Ok(())
    }

    /// Ends the trace (the end-of-trace rule cuts the windows that reach past it) and appends
    /// the remaining verdicts to `out`. A trace without samples is [`TraceError::NoSamples`].
    pub fn finish(&mut self, out: &mut Vec<VerdictLine>) -> Result<(), FollowError> {
        if self.monitor.samples() == 0 {
            return Err(FollowError::Trace(TraceError::NoSamples {
                header: monitor::CsvLocation { line: 1, column: 1, start: 0, end: 0 },
            }));
        }
        self.monitor.finish();
        self.collect(out);
        Ok(())
    }

    /// The error as a coded diagnostic: for a refused sample, E0609 labelled at the predicate in
    /// the formula's source, naming the trace's line `line`; `None` for a trace error (rendered
    /// in the line itself with [`crate::diagnostics::messages::trace_diagnostic`]).
    pub fn sample_diagnostic(&self, e: &FollowError, line: usize) -> Option<Diagnostic> {
        match e {
            FollowError::Sample(SampleError::NotANumber { node }) => {
                let span = self.monitor.formulas().nodes.get(*node)?.span;
                Some(crate::diagnostics::messages::predicate_out_of_reach(span, 0, None, Some(line)))
            }
            _ => None,
        }
    }

    /// The verdict at the first sample, once it is final.
    pub fn first_verdict(&self) -> Option<bool> {
        self.first
    }

    fn collect(&mut self, out: &mut Vec<VerdictLine>) {
        self.monitor.take_finalized(&mut self.finals);
        for f in self.finals.iter().filter(|f| f.output == 0) {
            if f.sample == 0 {
                self.first = Some(f.verdict.satisfied);
            }
            out.push(VerdictLine {
                schema: FOLLOW_SCHEMA,
                sample: f.sample,
                t: f.time,
                robustness: f.verdict.robustness,
                satisfied: f.verdict.satisfied,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn following_line_by_line_gives_the_offline_signal() {
        let csv = "time,a,b\n0,1,-1\n0.5,-2,3\n1,0.5,0\n1.5,2,1\n2,-1,1\n";
        let text = "G[0, 1] (a > -1.5) | (a > 0 U[0, 1] b > 0.5)";
        let (mission, warnings) = formula_mission(0, text, &["a", "b"]).unwrap();
        assert!(warnings.is_empty());
        let offline = monitor(&mission, 1, csv.as_bytes(), true, Semantics::Ergc).unwrap();
        let wanted: Vec<(&str, &[&str])> = vec![("a", &[]), ("b", &[])];
        let mut follow = Follow::new(Monitor::from_mission(&mission, &Default::default()).unwrap(), "time,a,b", 1, &wanted).unwrap();
        let mut out = Vec::new();
        for (i, line) in csv.lines().enumerate().skip(1) {
            follow.line(line, i + 1, &mut out).unwrap();
        }
        // Verdicts come out before the end: the window of sample 0 closes at t = 1.5.
        assert!(!out.is_empty() && out.len() < 5, "{out:?}");
        follow.finish(&mut out).unwrap();
        let signal = &offline.evaluation.signals[0];
        assert_eq!(out.iter().map(|v| v.robustness).collect::<Vec<_>>(), signal.robustness);
        assert_eq!(out.iter().map(|v| v.satisfied).collect::<Vec<_>>(), signal.satisfied);
        assert_eq!(follow.first_verdict(), Some(offline.evaluation.satisfied));
        let json: serde_json::Value = serde_json::from_str(&serde_json::to_string(&out[4]).unwrap()).unwrap();
        assert_eq!(
            json,
            serde_json::json!({"schema": 1, "sample": 4, "t": 2.0, "robustness": out[4].robustness, "satisfied": out[4].satisfied})
        );
    }

    #[test]
    fn header_signals_are_the_columns_but_time() {
        assert_eq!(header_signals("\u{feff}\"x\", time , y\r\n"), ["x", "y"]);
    }
}
