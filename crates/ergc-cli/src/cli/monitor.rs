//! `ergc monitor`: a spec's robustness and satisfaction on a recorded trace
//! ([`ergc::pipeline::monitor`]), or on a trace as it arrives (`--follow`,
//! [`ergc::pipeline::monitor::Follow`]).

use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use ergc::check::Mission;
use ergc::diagnostics::Diagnostic;
use ergc::monitor::{Monitor, MonitorOptions, Semantics};
use ergc::pipeline::monitor::{aliases, formula_mission, header_signals, Follow, FollowError, VerdictLine};
use ergc::pipeline::{self, MonitorError};
use ergc::report::csv::signal_csv;

use super::session::{verdict, Session};

/// What `ergc monitor` was asked.
pub(crate) struct MonitorArgs {
    pub(crate) file: Option<PathBuf>,
    pub(crate) formula: Option<String>,
    pub(crate) trace: Option<PathBuf>,
    pub(crate) json: bool,
    pub(crate) signal: bool,
    pub(crate) semantics: Semantics,
    pub(crate) follow: bool,
    pub(crate) idle_timeout: Option<f64>,
}

/// The spec to monitor: a checked mission and the file id of its source.
fn spec(session: &mut Session, args: &MonitorArgs, header: Option<&str>) -> Option<(Mission, u32)> {
    if let Some(text) = &args.formula {
        let id = session.files.add("--formula".to_string(), text.clone());
        let signals = header.map(header_signals).unwrap_or_default();
        let names: Vec<&str> = signals.iter().map(String::as_str).collect();
        return match formula_mission(id, text, &names) {
            Ok((mission, warnings)) => {
                session.emit(&warnings);
                Some((mission, id))
            }
            Err(problems) => {
                session.emit(&problems);
                None
            }
        };
    }
    let file = args.file.as_deref()?;
    let (fe, id) = session.front_end(file, &[])?;
    Some((fe.mission?, id))
}

pub(crate) fn monitor(session: &mut Session, args: &MonitorArgs) -> ExitCode {
    if args.follow {
        return follow(session, args);
    }
    let Some(trace_path) = args.trace.as_deref() else {
        return ExitCode::from(2);
    };
    let (trace_id, bytes) = match session.read(trace_path) {
        Ok(x) => x,
        Err(d) => {
            session.emit(&[d]);
            return ExitCode::from(1);
        }
    };
    let header = args.formula.as_ref().map(|_| first_line(&bytes));
    let Some((mission, spec_id)) = spec(session, args, header.as_deref()) else {
        return ExitCode::from(1);
    };
    let monitored = match pipeline::monitor(&mission, trace_id, &bytes, args.signal, args.semantics) {
        Ok(m) => m,
        Err(MonitorError::Trace(d)) => {
            session.emit(&[d]);
            return ExitCode::from(1);
        }
        Err(e) => {
            errln!("error: {e}");
            return ExitCode::from(1);
        }
    };
    let source = session.files.text(spec_id).to_string();
    let ev = &monitored.evaluation;
    if args.json {
        match serde_json::to_string(&monitored.report(&source)) {
            Ok(j) => outln!("{j}"),
            Err(e) => {
                errln!("error: cannot serialise the result: {e}");
                return ExitCode::from(1);
            }
        }
    } else {
        let label = args.file.as_ref().map_or_else(|| "formula".to_string(), |f| f.display().to_string());
        out!("{}", ev.summary(&label, &source));
        if let Some(s) = ev.signals.first() {
            out!("{}", signal_csv(&monitored.times, &s.robustness, &s.satisfied));
        }
    }
    // Like a test runner: a violated spec is a result, not an input error, but scripts need it.
    verdict(ev.satisfied)
}

/// The first non-blank line of a CSV's bytes (the header), lossily decoded.
fn first_line(bytes: &[u8]) -> String {
    let text = String::from_utf8_lossy(&bytes[..bytes.len().min(1 << 16)]);
    text.lines().find(|l| !l.trim().trim_start_matches('\u{feff}').is_empty()).unwrap_or("").to_string()
}

/// Lines of the followed trace: standard input, or a file read as it grows.
struct Lines {
    input: Box<dyn BufRead>,
    /// For a file: poll at its end, for at most this long without data (`None`: for ever).
    poll: Option<Option<std::time::Duration>>,
    name: String,
    buffer: String,
}

impl Lines {
    /// The next complete line (without its `\n`), `Ok(None)` at the end of the trace.
    fn next(&mut self) -> std::io::Result<Option<&str>> {
        self.buffer.clear();
        let mut idle = std::time::Instant::now();
        loop {
            let read = self.input.read_line(&mut self.buffer)?;
            if self.buffer.ends_with('\n') {
                self.buffer.pop();
                return Ok(Some(&self.buffer));
            }
            match self.poll {
                // Standard input: the end of the stream ends the trace (a last line may lack `\n`).
                None => return Ok(if self.buffer.is_empty() { None } else { Some(&self.buffer) }),
                Some(limit) => {
                    if read > 0 {
                        idle = std::time::Instant::now();
                    }
                    if limit.is_some_and(|l| idle.elapsed() >= l) {
                        return Ok(if self.buffer.is_empty() { None } else { Some(&self.buffer) });
                    }
                    std::thread::sleep(std::time::Duration::from_millis(20));
                }
            }
        }
    }
}

fn follow(session: &mut Session, args: &MonitorArgs) -> ExitCode {
    let stdin = args.trace.as_deref().is_none_or(|p| p == Path::new("-"));
    let mut lines = if stdin {
        Lines { input: Box::new(std::io::stdin().lock()), poll: None, name: "<stdin>".into(), buffer: String::new() }
    } else {
        let path = args.trace.as_deref().unwrap_or(Path::new("-"));
        let file = match std::fs::File::open(path) {
            Ok(f) => f,
            Err(e) => {
                session.emit(&[Diagnostic::error(ergc::diagnostics::Code::E0105, format!("cannot use `{}`: {e}", path.display()))]);
                return ExitCode::from(1);
            }
        };
        let limit = args.idle_timeout.map(|s| std::time::Duration::from_secs_f64(s.max(0.0)));
        Lines { input: Box::new(std::io::BufReader::new(file)), poll: Some(limit), name: path.display().to_string(), buffer: String::new() }
    };
    let name = lines.name.clone();
    // A line as its own file, so a trace diagnostic points into it.
    let fail = |session: &mut Session, e: &FollowError, text: &str, line: usize| -> ExitCode {
        match e {
            FollowError::Trace(t) => {
                let id = session.files.add(format!("{name}, line {line}"), text.to_string());
                session.emit(&[ergc::diagnostics::messages::trace_diagnostic(t, id)]);
            }
            FollowError::Sample(_) => errln!("error: {name}, line {line}: {e}"),
        }
        ExitCode::from(1)
    };
    let io_error = |e: std::io::Error| {
        errln!("error: cannot read `{name}`: {e}");
        ExitCode::from(1)
    };
    // The header: the first line that is not blank.
    let mut number = 0;
    let header = loop {
        match lines.next() {
            Ok(Some(l)) => {
                number += 1;
                if !l.trim().trim_start_matches('\u{feff}').is_empty() {
                    break l.to_string();
                }
            }
            Ok(None) => {
                let id = session.files.add(name.clone(), String::new());
                session.emit(&[ergc::diagnostics::messages::trace_diagnostic(&ergc::monitor::TraceError::Empty, id)]);
                return ExitCode::from(1);
            }
            Err(e) => return io_error(e),
        }
    };
    let Some((mission, _)) = spec(session, args, Some(&header)) else {
        return ExitCode::from(1);
    };
    let options = MonitorOptions { semantics: args.semantics, ..Default::default() };
    let monitor = match Monitor::from_mission(&mission, &options) {
        Ok(m) => m,
        Err(e) => {
            errln!("error: cannot monitor this spec online: {e:?}");
            return ExitCode::from(1);
        }
    };
    let wanted: Vec<(&str, &[&str])> = mission.signals.iter().map(|s| (s.name.as_str(), aliases(&mission, &s.name))).collect();
    let mut follow = match Follow::new(monitor, &header, number, &wanted) {
        Ok(f) => f,
        Err(e) => return fail(session, &FollowError::Trace(e), &header, number),
    };
    let stdout = std::io::stdout();
    let mut out: Vec<VerdictLine> = Vec::new();
    let mut text = String::new();
    let print = |out: &mut Vec<VerdictLine>| -> std::io::Result<()> {
        if out.is_empty() {
            return Ok(());
        }
        let mut lock = stdout.lock();
        for v in out.drain(..) {
            serde_json::to_writer(&mut lock, &v).map_err(std::io::Error::other)?;
            lock.write_all(b"\n")?;
        }
        lock.flush()
    };
    loop {
        match lines.next() {
            Ok(Some(l)) => {
                number += 1;
                if let Err(e) = follow.line(l, number, &mut out) {
                    text.clear();
                    text.push_str(l);
                    let _ = print(&mut out);
                    return fail(session, &e, &text, number);
                }
                if let Err(e) = print(&mut out) {
                    // A closed pipe ends the run quietly, like `head` closing it.
                    return if e.kind() == std::io::ErrorKind::BrokenPipe { ExitCode::SUCCESS } else { io_error(e) };
                }
            }
            Ok(None) => break,
            Err(e) => return io_error(e),
        }
    }
    if let Err(e) = follow.finish(&mut out) {
        return fail(session, &e, &header, 1);
    }
    if let Err(e) = print(&mut out) {
        return if e.kind() == std::io::ErrorKind::BrokenPipe { ExitCode::SUCCESS } else { io_error(e) };
    }
    verdict(follow.first_verdict().unwrap_or(false))
}
