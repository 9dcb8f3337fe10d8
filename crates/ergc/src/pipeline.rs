//! The front of the pipeline as one call: text → parse → check, with problems as diagnostics.
//! No IO: callers read files and pass text.

use crate::check::{self, CheckOptions, Mission};
use crate::diagnostics::{Diagnostic, Severity};
use crate::span::FileId;
use crate::syntax::{self, ast::SourceFile};

/// The result of the front end on one file.
#[derive(Debug)]
pub struct FrontEnd {
    /// The AST, if the file parsed.
    pub ast: Option<SourceFile>,
    /// The checked mission, if there were no errors.
    pub mission: Option<Mission>,
    /// Every diagnostic, sorted by position.
    pub diagnostics: Vec<Diagnostic>,
}

impl FrontEnd {
    /// Whether any diagnostic is an error.
    pub fn has_errors(&self) -> bool {
        self.diagnostics.iter().any(|d| d.severity == Severity::Error)
    }
}

/// Parses and checks `text` (file `file`).
pub fn front_end(file: FileId, text: &str, options: &CheckOptions) -> FrontEnd {
    let ast = match syntax::parse(file, text) {
        Ok(ast) => ast,
        Err(e) => return FrontEnd { ast: None, mission: None, diagnostics: vec![Diagnostic::from(&e)] },
    };
    let checked = check::check(&ast, options);
    let diagnostics = checked.problems.iter().map(Diagnostic::from).collect();
    FrontEnd { ast: Some(ast), mission: checked.mission, diagnostics }
}

/// [`front_end`] on raw bytes: reports non-text input (E0104) instead of parsing it.
pub fn front_end_bytes(file: FileId, bytes: &[u8], options: &CheckOptions) -> FrontEnd {
    match syntax::decode(file, bytes) {
        Ok(text) => front_end(file, text, options),
        Err(e) => FrontEnd { ast: None, mission: None, diagnostics: vec![Diagnostic::from(&e)] },
    }
}

/// The outcome of [`front_end_and_compile`]: the front end, and the compiler's diagnostics when
/// the file checked cleanly.
#[derive(Debug)]
pub struct Compiled {
    /// Parse + check.
    pub front_end: FrontEnd,
    /// The compiled program, when the front end gave a mission and the compiler accepted it.
    pub program: Option<crate::compile::Program>,
    /// The compiler's errors and warnings as diagnostics (empty when it did not run).
    pub compile_diagnostics: Vec<Diagnostic>,
}

/// Parse → check → compile on raw bytes: the path the fuzz target (`fuzz/`) drives and
/// `tests/fuzz_corpus.rs` replays. Guarantees: returns on every input (no panic), and a file that
/// is rejected carries at least one error diagnostic.
pub fn front_end_and_compile(file: FileId, bytes: &[u8], options: &CheckOptions) -> Compiled {
    let front_end = front_end_bytes(file, bytes, options);
    let mut compile_diagnostics = Vec::new();
    let mut program = None;
    if let Some(mission) = &front_end.mission {
        match crate::compile::compile(mission) {
            Ok((p, warnings)) => {
                compile_diagnostics.extend(warnings.iter().map(Diagnostic::from));
                program = Some(p);
            }
            Err(errors) => compile_diagnostics.extend(errors.iter().map(Diagnostic::from)),
        }
    }
    Compiled { front_end, program, compile_diagnostics }
}
