//! `ergc check`, `ergc debug` and `ergc explain`: the front end's verdict, its intermediate
//! forms, and the long text of a diagnostic code.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use ergc::diagnostics::{Code, MessageFormat};

use super::session::Session;
use super::DebugWhat;

/// `ergc check FILE…`: every file's diagnostics — the front end's and, for a mission, the
/// compiler's (one front door: a file `check` passes compiles) — and `FILE: ok` for each clean one.
pub(crate) fn check(session: &mut Session, files: &[PathBuf], params: &[(String, f64)]) -> ExitCode {
    for path in files {
        if session.check(path, params) == Some(true) && session.format == MessageFormat::Human {
            outln!("{}: ok", path.display());
        }
    }
    session.status()
}

/// `ergc debug ast|typed FILE`: the parsed or checked form as JSON.
pub(crate) fn debug(session: &mut Session, what: DebugWhat, file: &Path) -> ExitCode {
    let Some((fe, _)) = session.front_end(file, &[]) else {
        return session.status();
    };
    let json = match what {
        DebugWhat::Ast => fe.ast.as_ref().map(serde_json::to_string_pretty),
        DebugWhat::Typed => fe.mission.as_ref().map(serde_json::to_string_pretty),
    };
    if let Some(Ok(text)) = json {
        outln!("{text}");
    }
    session.status()
}

/// `ergc explain CODE`.
pub(crate) fn explain(code: &str) -> ExitCode {
    match Code::lookup(code) {
        Some((c, renamed)) => {
            if renamed {
                outln!("`{}` was renamed {c} (a W-code is a warning, an E-code an error).\n", code.trim().to_ascii_uppercase());
            }
            // The pages' `<!-- ergc-output: … -->` markers are for tests/docs_output.rs.
            let text: String = c.explanation().split_inclusive('\n').filter(|l| !l.starts_with("<!-- ergc-output:")).collect();
            out!("{text}");
            ExitCode::SUCCESS
        }
        None => {
            errln!("error: `{code}` is not an ergc diagnostic code (see docs/errors/README.md)");
            ExitCode::from(2)
        }
    }
}
