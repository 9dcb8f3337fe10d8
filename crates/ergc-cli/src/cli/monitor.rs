//! `ergc monitor`: a spec's robustness and satisfaction on a recorded trace
//! ([`ergc::pipeline::monitor`]).

use std::path::Path;
use std::process::ExitCode;

use ergc::diagnostics::Diagnostic;
use ergc::pipeline::{self, MonitorError};
use ergc::report::csv::signal_csv;

use super::session::{verdict, Session};

pub(crate) fn monitor(session: &mut Session, file: &Path, trace_path: &Path, json: bool, signal: bool) -> ExitCode {
    let Some((fe, spec_id)) = session.front_end(file, &[]) else {
        return ExitCode::from(1);
    };
    let Some(mission) = fe.mission else {
        return ExitCode::from(1);
    };
    let (trace_id, bytes) = match session.read(trace_path) {
        Ok(x) => x,
        Err(d) => {
            session.emit(&[d]);
            return ExitCode::from(1);
        }
    };
    let text = match ergc::syntax::decode(trace_id, &bytes) {
        Ok(t) => t,
        Err(e) => {
            session.emit(&[Diagnostic::from(&e)]);
            return ExitCode::from(1);
        }
    };
    let monitored = match pipeline::monitor(&mission, trace_id, text, signal) {
        Ok(m) => m,
        Err(MonitorError::Trace(d)) => {
            session.emit(&[d]);
            return ExitCode::from(1);
        }
        Err(e) => {
            eprintln!("error: {e}");
            return ExitCode::from(1);
        }
    };
    let source = session.files.text(spec_id).to_string();
    let ev = &monitored.evaluation;
    if json {
        match serde_json::to_string(&monitored.report(&source)) {
            Ok(j) => println!("{j}"),
            Err(e) => {
                eprintln!("error: cannot serialise the result: {e}");
                return ExitCode::from(1);
            }
        }
    } else {
        print!("{}", ev.summary(&file.display().to_string(), &source));
        if let Some(s) = ev.signals.first() {
            print!("{}", signal_csv(&monitored.times, &s.robustness, &s.satisfied));
        }
    }
    // Like a test runner: a violated spec is a result, not an input error, but scripts need it.
    verdict(ev.satisfied)
}
