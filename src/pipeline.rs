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
