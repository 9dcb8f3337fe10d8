//! Rendering diagnostics: rustc-style (human), one line each (short), or JSON for editors.

use codespan_reporting::diagnostic as cs;
use codespan_reporting::files::{Files as _, SimpleFiles};
use codespan_reporting::term;
use serde::Serialize;

use super::{Diagnostic, Severity};
use crate::span::{FileId, Span};

/// The version of the JSON diagnostic schema (`docs/schema/diagnostic.schema.json`).
pub const DIAGNOSTIC_SCHEMA: u32 = 1;

/// How to print diagnostics (`--message-format`).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MessageFormat {
    /// rustc-style with source excerpts.
    Human,
    /// `file:line:col: error[CODE]: message`.
    Short,
    /// One JSON object per line (schema in `docs/schema/diagnostic.schema.json`).
    Json,
}

/// The source files diagnostics point into.
#[derive(Default)]
pub struct Files {
    inner: Numbered,
}

/// The files with, for each, the number of its first line (1 for a whole file; a line of a
/// longer file given alone, as `monitor --follow` does, keeps its own number).
#[derive(Default)]
struct Numbered {
    files: SimpleFiles<String, String>,
    first_line: Vec<usize>,
}

impl<'a> codespan_reporting::files::Files<'a> for Numbered {
    type FileId = usize;
    type Name = String;
    type Source = &'a str;

    fn name(&'a self, id: usize) -> Result<String, codespan_reporting::files::Error> {
        self.files.name(id)
    }

    fn source(&'a self, id: usize) -> Result<&'a str, codespan_reporting::files::Error> {
        self.files.source(id)
    }

    fn line_index(&'a self, id: usize, byte_index: usize) -> Result<usize, codespan_reporting::files::Error> {
        self.files.line_index(id, byte_index)
    }

    fn line_number(&'a self, id: usize, line_index: usize) -> Result<usize, codespan_reporting::files::Error> {
        Ok(line_index + self.first_line.get(id).copied().unwrap_or(1))
    }

    fn line_range(&'a self, id: usize, line_index: usize) -> Result<std::ops::Range<usize>, codespan_reporting::files::Error> {
        self.files.line_range(id, line_index)
    }
}

/// A 1-based line and column (column counted in Unicode scalar values).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct Position {
    /// 1-based line.
    pub line: usize,
    /// 1-based column.
    pub column: usize,
}

impl Files {
    /// Adds a file and returns its id.
    pub fn add(&mut self, name: impl Into<String>, text: impl Into<String>) -> FileId {
        self.add_from_line(name, text, 1)
    }

    /// Adds `text` as lines `first_line`, `first_line + 1`, … of the file `name` (a part of a
    /// file too large or too live to hold whole: a followed trace's line); diagnostics in it
    /// give those line numbers, in the label and in the excerpt.
    pub fn add_from_line(&mut self, name: impl Into<String>, text: impl Into<String>, first_line: usize) -> FileId {
        let id = self.inner.files.add(name.into(), text.into());
        self.inner.first_line.resize(id, 1);
        self.inner.first_line.push(first_line.max(1));
        id as FileId
    }

    /// The file's name.
    pub fn name(&self, file: FileId) -> &str {
        self.inner.files.get(file as usize).map_or("<unknown>", |f| f.name().as_str())
    }

    /// The file's text.
    pub fn text(&self, file: FileId) -> &str {
        self.inner.files.get(file as usize).map_or("", |f| f.source().as_str())
    }

    /// The line and column of a byte offset.
    pub fn position(&self, file: FileId, offset: u32) -> Position {
        match self.inner.location(file as usize, offset as usize) {
            Ok(loc) => Position { line: loc.line_number, column: loc.column_number },
            Err(_) => Position { line: 1, column: 1 },
        }
    }

    /// Renders diagnostics in `format`; `color` adds ANSI colours to the human format.
    pub fn render(&self, diagnostics: &[Diagnostic], format: MessageFormat, color: bool) -> String {
        let mut out = String::new();
        for d in diagnostics {
            match format {
                MessageFormat::Human => out.push_str(&self.human(d, color)),
                MessageFormat::Short => out.push_str(&self.short(d)),
                MessageFormat::Json => {
                    out.push_str(&self.json(d));
                    out.push('\n');
                }
            }
        }
        out
    }

    fn to_codespan(&self, d: &Diagnostic) -> cs::Diagnostic<usize> {
        let severity = match d.severity {
            Severity::Error => cs::Severity::Error,
            Severity::Warning => cs::Severity::Warning,
        };
        let labels = d
            .labels
            .iter()
            .map(|l| {
                let style = if l.primary { cs::LabelStyle::Primary } else { cs::LabelStyle::Secondary };
                cs::Label::new(style, l.span.file as usize, self.clamp(l.span)).with_message(l.message.clone())
            })
            .collect();
        let mut notes: Vec<String> = d.notes.iter().map(|n| format!("note: {n}")).collect();
        if let Some(h) = &d.help {
            notes.push(format!("help: {h}"));
        }
        cs::Diagnostic::new(severity).with_code(d.code.as_str()).with_message(d.message.clone()).with_labels(labels).with_notes(notes)
    }

    /// A span cut to the file's text and to character boundaries (so rendering never fails).
    fn clamp(&self, span: Span) -> std::ops::Range<usize> {
        let text = self.text(span.file);
        let mut start = (span.start as usize).min(text.len());
        let mut end = (span.end as usize).clamp(start, text.len());
        while !text.is_char_boundary(start) {
            start -= 1;
        }
        while !text.is_char_boundary(end) {
            end += 1;
        }
        start..end
    }

    fn human(&self, d: &Diagnostic, color: bool) -> String {
        let config = term::Config::default();
        let diag = self.to_codespan(d);
        if color {
            let mut buffer = term::termcolor::Buffer::ansi();
            if term::emit_to_write_style(&mut buffer, &config, &self.inner, &diag).is_ok() {
                return String::from_utf8_lossy(buffer.as_slice()).into_owned();
            }
        }
        term::emit_into_string(&config, &self.inner, &diag)
            .unwrap_or_else(|_| format!("{}[{}]: {}\n", severity_word(d.severity), d.code, d.message))
    }

    fn short(&self, d: &Diagnostic) -> String {
        let location = match d.span() {
            Some(span) => {
                let p = self.position(span.file, span.start);
                format!("{}:{}:{}: ", self.name(span.file), p.line, p.column)
            }
            None => String::new(),
        };
        format!("{location}{}[{}]: {}\n", severity_word(d.severity), d.code, d.message)
    }

    /// One diagnostic as a JSON object (one line).
    pub fn json(&self, d: &Diagnostic) -> String {
        #[derive(Serialize)]
        struct JsonLabel<'a> {
            primary: bool,
            message: &'a str,
            file: &'a str,
            start: Position,
            end: Position,
            byte_start: u32,
            byte_end: u32,
        }
        #[derive(Serialize)]
        struct JsonDiagnostic<'a> {
            schema: u32,
            code: &'a str,
            severity: Severity,
            message: &'a str,
            file: Option<&'a str>,
            start: Option<Position>,
            end: Option<Position>,
            labels: Vec<JsonLabel<'a>>,
            notes: &'a [String],
            help: Option<&'a str>,
        }
        let labels: Vec<JsonLabel> = d
            .labels
            .iter()
            .map(|l| JsonLabel {
                primary: l.primary,
                message: &l.message,
                file: self.name(l.span.file),
                start: self.position(l.span.file, l.span.start),
                end: self.position(l.span.file, l.span.end),
                byte_start: l.span.start,
                byte_end: l.span.end,
            })
            .collect();
        let primary = d.span();
        let j = JsonDiagnostic {
            schema: DIAGNOSTIC_SCHEMA,
            code: d.code.as_str(),
            severity: d.severity,
            message: &d.message,
            file: primary.map(|s| self.name(s.file)),
            start: primary.map(|s| self.position(s.file, s.start)),
            end: primary.map(|s| self.position(s.file, s.end)),
            labels,
            notes: &d.notes,
            help: d.help.as_deref(),
        };
        serde_json::to_string(&j).unwrap_or_default()
    }
}

fn severity_word(s: Severity) -> &'static str {
    match s {
        Severity::Error => "error",
        Severity::Warning => "warning",
    }
}
