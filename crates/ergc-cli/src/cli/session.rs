//! What every command shares: the files read, how diagnostics are printed, the exit status.

use std::path::Path;
use std::process::ExitCode;

use ergc::check::CheckOptions;
use ergc::diagnostics::{Code, Diagnostic, Files, MessageFormat, Severity};
use ergc::pipeline::{front_end_bytes, load_bytes, FrontEnd, LoadOptions, Loaded, RunError};

/// Largest input file accepted (bytes).
pub const MAX_INPUT_BYTES: u64 = 64 * 1024 * 1024;

/// Exit status of a completed run that is unsafe or violates its spec (and of `ergc monitor` on
/// a trace that violates the spec).
pub const EXIT_RUN_FAILED: u8 = 3;

/// Shared state of a command: the files read and how to print.
pub(crate) struct Session {
    pub(crate) files: Files,
    pub(crate) format: MessageFormat,
    pub(crate) color: bool,
    pub(crate) errors: usize,
}

/// Reads an input file (size limit, regular file) without adding it to the session's files: a
/// trace is added ([`Session::add_file`]) only when a diagnostic points into it, so a 50 MB
/// trace is not copied, validated and line-indexed once more on the way to a verdict.
pub(crate) fn read_bytes(path: &Path) -> Result<Vec<u8>, Diagnostic> {
    input_len(path)?;
    std::fs::read(path).map_err(|e| cannot_use(path, &e))
}

/// The length of an input file, after checking that it is a regular file within the size limit.
pub(crate) fn input_len(path: &Path) -> Result<u64, Diagnostic> {
    let problem = |what: String| Diagnostic::error(Code::E0105, format!("cannot use `{}`: {what}", path.display()));
    let meta = std::fs::metadata(path).map_err(|e| problem(e.to_string()))?;
    if !meta.is_file() {
        return Err(problem("not a regular file".into()));
    }
    if meta.len() > MAX_INPUT_BYTES {
        return Err(problem(format!("{} bytes is over the {} MiB input limit", meta.len(), MAX_INPUT_BYTES >> 20)));
    }
    Ok(meta.len())
}

/// E0105 for an input file that cannot be read.
pub(crate) fn cannot_use(path: &Path, e: &std::io::Error) -> Diagnostic {
    Diagnostic::error(Code::E0105, format!("cannot use `{}`: {e}", path.display()))
}

/// The mission name of a file: its stem (`mission` when it has none).
pub(crate) fn mission_name(path: &Path) -> String {
    path.file_stem().map_or_else(|| "mission".to_string(), |s| s.to_string_lossy().into_owned())
}

impl Session {
    pub(crate) fn emit(&mut self, diagnostics: &[Diagnostic]) {
        self.errors += diagnostics.iter().filter(|d| d.severity == Severity::Error).count();
        let text = self.files.render(diagnostics, self.format, self.color);
        err!("{text}");
    }

    /// Reads a mission file (size limit, regular file), adding it to `files`.
    pub(crate) fn read(&mut self, path: &Path) -> Result<(u32, Vec<u8>), Diagnostic> {
        let bytes = read_bytes(path)?;
        let id = self.add_file(path, &bytes);
        Ok((id, bytes))
    }

    /// Adds a file read by [`read_bytes`] to `files` (for the labels of its diagnostics).
    pub(crate) fn add_file(&mut self, path: &Path, bytes: &[u8]) -> u32 {
        // Valid UTF-8 (the common case) is checked by the fast validator and copied once; the
        // lossy decoder, several times slower on a 50 MB trace, only runs on invalid input.
        let text = match std::str::from_utf8(bytes) {
            Ok(text) => text.to_owned(),
            Err(_) => String::from_utf8_lossy(bytes).into_owned(),
        };
        self.files.add(path.display().to_string(), text)
    }

    /// Reads and checks one file, printing its diagnostics.
    pub(crate) fn front_end(&mut self, path: &Path, overrides: &[(String, f64)]) -> Option<(FrontEnd, u32)> {
        let (id, bytes) = match self.read(path) {
            Ok(x) => x,
            Err(d) => {
                self.emit(&[d]);
                return None;
            }
        };
        let fe = front_end_bytes(id, &bytes, &CheckOptions { name: mission_name(path), overrides: overrides.to_vec() });
        self.emit(&fe.diagnostics);
        Some((fe, id))
    }

    /// `ergc check`'s front door: the front end, then — for a mission with a plant and no error —
    /// the compiler's checks (funnel construction: E0311, E0312, W0311), so that a file `check`
    /// passes also compiles. Prints every diagnostic; `Some(true)` when there is no error.
    pub(crate) fn check(&mut self, path: &Path, overrides: &[(String, f64)]) -> Option<bool> {
        let (id, bytes) = match self.read(path) {
            Ok(x) => x,
            Err(d) => {
                self.emit(&[d]);
                return None;
            }
        };
        let options = CheckOptions { name: mission_name(path), overrides: overrides.to_vec() };
        let compiled = ergc::pipeline::front_end_and_compile(id, &bytes, &options);
        let fe = &compiled.front_end;
        let mut diagnostics = fe.diagnostics.clone();
        if !fe.has_errors() && fe.mission.as_ref().is_some_and(|m| m.plant.is_some()) {
            diagnostics.extend(compiled.compile_diagnostics.iter().cloned());
        }
        self.emit(&diagnostics);
        Some(!diagnostics.iter().any(|d| d.severity == ergc::diagnostics::Severity::Error))
    }

    /// Reads, checks and compiles one file ([`ergc::pipeline::load`], named after the file),
    /// printing every diagnostic; `None` on any error.
    pub(crate) fn load(&mut self, path: &Path, options: LoadOptions) -> Option<Loaded> {
        let (id, bytes) = match self.read(path) {
            Ok(x) => x,
            Err(d) => {
                self.emit(&[d]);
                return None;
            }
        };
        match load_bytes(id, &bytes, &LoadOptions { name: mission_name(path), ..options }) {
            Ok(loaded) => {
                self.emit(&loaded.warnings);
                Some(loaded)
            }
            Err(diagnostics) => {
                self.emit(&diagnostics);
                None
            }
        }
    }

    /// Prints why a run failed: its diagnostic when it has a code, else the message.
    pub(crate) fn run_error(&mut self, e: &RunError) {
        match e.diagnostic() {
            Some(d) => self.emit(&[d]),
            None => errln!("error: {e}"),
        }
    }

    pub(crate) fn status(&self) -> ExitCode {
        if self.errors > 0 {
            ExitCode::from(1)
        } else {
            ExitCode::SUCCESS
        }
    }
}

/// 0 when every run succeeded (safe and satisfied), else [`EXIT_RUN_FAILED`].
pub(crate) fn verdict(success: bool) -> ExitCode {
    if success {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(EXIT_RUN_FAILED)
    }
}
