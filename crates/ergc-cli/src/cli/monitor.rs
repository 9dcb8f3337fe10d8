//! `ergc monitor`: a spec's robustness and satisfaction on a recorded trace
//! ([`ergc::pipeline::monitor`]), or on a trace as it arrives (`--follow`,
//! [`ergc::pipeline::monitor::Follow`]).

use std::io::{BufRead, Read, Seek, SeekFrom, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use ergc::check::Mission;
use ergc::diagnostics::Diagnostic;
use ergc::monitor::{Monitor, MonitorOptions, Semantics};
use ergc::pipeline::monitor::{aliases, formula_mission, header_signals, Follow, FollowError, VerdictLine};
use ergc::pipeline::{self, MonitorError};
use ergc::report::csv::signal_csv;

use super::session::{cannot_use, input_len, read_bytes, verdict, Session};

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
    if trace_path == Path::new("-") {
        return monitor_stdin(session, args);
    }
    // The trace is read in chunks on the fast path; only a trace the fast reader cannot decide
    // is read whole, parsed precisely, and joins the session's files if a diagnostic points
    // into it.
    let opened =
        input_len(trace_path).and_then(|len| std::fs::File::open(trace_path).map(|f| (f, len)).map_err(|e| cannot_use(trace_path, &e)));
    let (file, len) = match opened {
        Ok(x) => x,
        Err(d) => {
            session.emit(&[d]);
            return ExitCode::from(1);
        }
    };
    let header = match &args.formula {
        Some(_) => {
            let mut prefix = Vec::new();
            if let Err(e) = (&file).take(1 << 16).read_to_end(&mut prefix).and_then(|_| (&file).seek(SeekFrom::Start(0))) {
                session.emit(&[cannot_use(trace_path, &e)]);
                return ExitCode::from(1);
            }
            Some(first_line(&prefix))
        }
        None => None,
    };
    let Some((mission, spec_id)) = spec(session, args, header.as_deref()) else {
        return ExitCode::from(1);
    };
    let fast = match pipeline::monitor::monitor_reader(&mission, file, len, args.signal, args.semantics) {
        Ok(fast) => fast,
        Err(e) => {
            session.emit(&[cannot_use(trace_path, &e)]);
            return ExitCode::from(1);
        }
    };
    let result = match fast {
        Some(result) => result,
        None => match read_bytes(trace_path) {
            Ok(bytes) => pipeline::monitor(&mission, u32::MAX, &bytes, args.signal, args.semantics).map_err(|e| match e {
                MonitorError::Trace(mut d) => {
                    let trace_id = session.add_file(trace_path, &bytes);
                    for label in &mut d.labels {
                        label.span.file = trace_id;
                    }
                    MonitorError::Trace(d)
                }
                e => e,
            }),
            Err(d) => {
                session.emit(&[d]);
                return ExitCode::from(1);
            }
        },
    };
    report(session, args, &mission, spec_id, result)
}

/// `ergc monitor --trace -` without `--follow`: standard input read whole (it cannot be read
/// twice), then the same evaluation and report as a file's; diagnostics point into `<stdin>`.
fn monitor_stdin(session: &mut Session, args: &MonitorArgs) -> ExitCode {
    let mut bytes = Vec::new();
    if let Err(e) = std::io::stdin().lock().read_to_end(&mut bytes) {
        session.emit(&[cannot_use(Path::new("<stdin>"), &e)]);
        return ExitCode::from(1);
    }
    let header = args.formula.as_ref().map(|_| first_line(&bytes));
    let Some((mission, spec_id)) = spec(session, args, header.as_deref()) else {
        return ExitCode::from(1);
    };
    let trace_id = session.add_file(Path::new("<stdin>"), &bytes);
    let result = pipeline::monitor(&mission, trace_id, &bytes, args.signal, args.semantics);
    report(session, args, &mission, spec_id, result)
}

/// Prints an offline evaluation (or its diagnostic) and gives the exit status: 0 satisfied,
/// 3 violated, 1 bad input.
fn report(
    session: &mut Session,
    args: &MonitorArgs,
    mission: &Mission,
    spec_id: u32,
    result: Result<pipeline::Monitored, MonitorError>,
) -> ExitCode {
    let monitored = match result {
        Ok(m) => m,
        Err(MonitorError::Trace(d)) => {
            session.emit(&[d]);
            return ExitCode::from(1);
        }
        Err(e) => {
            match e.diagnostic(mission, None) {
                Some(d) => session.emit(&[d]),
                None => errln!("error: {e}"),
            }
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
    /// For a file: its path and the file read, to see it truncated or replaced at its end.
    watched: Option<(std::path::PathBuf, std::fs::File)>,
    /// Bytes read so far.
    consumed: u64,
    name: String,
    buffer: String,
}

/// The followed file was truncated or replaced under the monitor (E0612): what follows is not
/// the continuation of the trace read so far.
#[derive(Debug)]
struct Rewritten(String);

impl std::fmt::Display for Rewritten {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Rewritten {}

/// A followed line longer than [`ergc::limits::MAX_FOLLOW_LINE`] (E0611).
#[derive(Debug)]
struct LineTooLong;

impl std::fmt::Display for LineTooLong {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "a line is longer than {} bytes", ergc::limits::MAX_FOLLOW_LINE)
    }
}

impl std::error::Error for LineTooLong {}

impl Lines {
    /// The next complete line (without its `\n`), `Ok(None)` at the end of the trace. Reads at
    /// most [`ergc::limits::MAX_FOLLOW_LINE`] bytes of a line: a longer one is an error holding
    /// [`LineTooLong`]; bytes that are not UTF-8 are `InvalidData`.
    fn next(&mut self) -> std::io::Result<Option<&str>> {
        const MAX: usize = ergc::limits::MAX_FOLLOW_LINE;
        self.buffer.clear();
        let mut idle = std::time::Instant::now();
        loop {
            let room = (MAX + 1).saturating_sub(self.buffer.len()) as u64;
            let read = (&mut self.input).take(room).read_line(&mut self.buffer)?;
            self.consumed += read as u64;
            if self.buffer.len() > MAX && !self.buffer.ends_with('\n') {
                return Err(std::io::Error::other(LineTooLong));
            }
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
                    } else {
                        self.check_watched()?;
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

impl Lines {
    /// At the end of a followed file: an error holding [`Rewritten`] when the file at the path
    /// is now shorter than what was read (truncated, perhaps rewritten) or is another file (an
    /// editor's or a logger's rename over it). Reading on would skip the new file's first bytes
    /// or wait on the old one, silently.
    fn check_watched(&self) -> std::io::Result<()> {
        let Some((path, file)) = &self.watched else { return Ok(()) };
        let rewritten = |why: String| Err(std::io::Error::other(Rewritten(why)));
        let now = match std::fs::metadata(path) {
            Ok(m) => m,
            Err(e) => return rewritten(format!("the followed file is gone ({e}) after {} bytes were read", self.consumed)),
        };
        #[cfg(unix)]
        {
            use std::os::unix::fs::MetadataExt;
            let open = file.metadata()?;
            if (now.dev(), now.ino()) != (open.dev(), open.ino()) {
                return rewritten(format!("another file was put at the followed path after {} bytes were read", self.consumed));
            }
        }
        #[cfg(not(unix))]
        let _ = file;
        if now.len() < self.consumed {
            return rewritten(format!("the followed file was truncated to {} bytes after {} were read", now.len(), self.consumed));
        }
        Ok(())
    }
}

fn follow(session: &mut Session, args: &MonitorArgs) -> ExitCode {
    let stdin = args.trace.as_deref().is_none_or(|p| p == Path::new("-"));
    let mut lines = if stdin {
        Lines {
            input: Box::new(std::io::stdin().lock()),
            poll: None,
            watched: None,
            consumed: 0,
            name: "<stdin>".into(),
            buffer: String::new(),
        }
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
        let watched = file.try_clone().ok().map(|f| (path.to_path_buf(), f));
        Lines {
            input: Box::new(std::io::BufReader::new(file)),
            poll: Some(limit),
            watched,
            consumed: 0,
            name: path.display().to_string(),
            buffer: String::new(),
        }
    };
    let name = lines.name.clone();
    // A line as its own file, so a trace diagnostic points into it.
    let fail = |session: &mut Session, e: &FollowError, text: &str, line: usize| -> ExitCode {
        match e {
            FollowError::Trace(t) => {
                let id = session.files.add_from_line(name.clone(), text.to_string(), line);
                session.emit(&[ergc::diagnostics::messages::trace_diagnostic(t, id)]);
            }
            FollowError::Sample(_) => errln!("error: {name}, line {line}: {e}"),
        }
        ExitCode::from(1)
    };
    let io_error = |session: &mut Session, e: std::io::Error, line: usize| {
        // Coded: a line past the cap (E0611), bytes that are not text (E0104), as for a file.
        let code = if e.get_ref().is_some_and(|inner| inner.is::<LineTooLong>()) {
            Some(ergc::diagnostics::Code::E0611)
        } else if e.get_ref().is_some_and(|inner| inner.is::<Rewritten>()) {
            Some(ergc::diagnostics::Code::E0612)
        } else if e.kind() == std::io::ErrorKind::InvalidData {
            Some(ergc::diagnostics::Code::E0104)
        } else {
            None
        };
        match code {
            Some(code) => session.emit(&[Diagnostic::error(code, format!("`{name}`, line {line}: {e}"))]),
            None => errln!("error: cannot read `{name}`: {e}"),
        }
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
            Err(e) => return io_error(session, e, number + 1),
        }
    };
    let Some((mission, _)) = spec(session, args, Some(&header)) else {
        return ExitCode::from(1);
    };
    // Bounded memory: a value final only at the end of the trace would hold every sample.
    if let Some(d) = pipeline::monitor::follow_bound(&mission) {
        session.emit(&[d]);
        return ExitCode::from(1);
    }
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
                    if let Some(d) = follow.sample_diagnostic(&e, number) {
                        session.emit(&[d]);
                        return ExitCode::from(1);
                    }
                    return fail(session, &e, &text, number);
                }
                if let Err(e) = print(&mut out) {
                    // A closed pipe ends the run quietly, like `head` closing it.
                    return if e.kind() == std::io::ErrorKind::BrokenPipe { ExitCode::SUCCESS } else { io_error(session, e, number) };
                }
            }
            Ok(None) => break,
            Err(e) => return io_error(session, e, number + 1),
        }
    }
    if let Err(e) = follow.finish(&mut out) {
        return fail(session, &e, &header, 1);
    }
    if let Err(e) = print(&mut out) {
        return if e.kind() == std::io::ErrorKind::BrokenPipe { ExitCode::SUCCESS } else { io_error(session, e, number) };
    }
    verdict(follow.first_verdict().unwrap_or(false))
}
