//! The `syntax` stage: source text → spanned [`ast::SourceFile`].
//!
//! pest (grammar in `grammar/ergc.pest`) recognises the text; `lower` turns its pairs into the
//! AST, doing the operator-precedence parse of formulas iteratively. Nothing here recurses in
//! proportion to the input: bracket nesting is bounded by a pre-scan ([`MAX_NESTING`]) before
//! pest runs, prefix-operator chains by [`MAX_FORMULA_DEPTH`].

#![warn(missing_docs)]

pub mod ast;
pub mod fmt;
mod lower;
pub mod print;
pub mod span;

use crate::span::{FileId, Span};

/// The deepest bracket nesting (`(`, `[`, `{`) accepted; deeper input gets [`SyntaxError::TooDeep`].
pub const MAX_NESTING: usize = 128;
/// The deepest formula nesting (prefix operators, `->` and `U` chains, parentheses) accepted.
pub const MAX_FORMULA_DEPTH: usize = 512;

/// The pest parser generated from `grammar/ergc.pest`.
#[allow(missing_docs)]
mod grammar {
    #[derive(pest_derive::Parser)]
    #[grammar = "../grammar/ergc.pest"]
    pub struct ErgcParser;
}
pub(crate) use grammar::{ErgcParser, Rule};

/// A syntax error. Wording lives in the library's diagnostics (`ergc::diagnostics`).
#[derive(Clone, Debug, PartialEq)]
pub enum SyntaxError {
    /// The text does not match the grammar at `span` (E0101).
    Unexpected {
        /// Where the parser stopped.
        span: Span,
        /// What it would have accepted there, as readable descriptions, sorted and deduplicated.
        expected: Vec<String>,
        /// What it found instead (`None` at the end of the file).
        found: Option<String>,
        /// The innermost `{` still open at `span`, when `}` is among what the parser would have
        /// accepted there (a missing `}` is reported where the parser noticed it, often items
        /// later; this points back at the brace it belongs to).
        unclosed: Option<Span>,
    },
    /// A numeric literal that is not a finite `f64` (E0102).
    InvalidNumber {
        /// The literal.
        span: Span,
    },
    /// Nesting beyond [`MAX_NESTING`] brackets or [`MAX_FORMULA_DEPTH`] formula levels (E0103).
    TooDeep {
        /// The token at which the limit was exceeded.
        span: Span,
        /// The limit.
        limit: usize,
    },
    /// The input is not text: invalid UTF-8 or NUL bytes (E0104).
    NotText {
        /// The first offending byte.
        span: Span,
        /// `true` for invalid UTF-8, `false` for a NUL byte.
        invalid_utf8: bool,
    },
}

/// Checks that `bytes` are UTF-8 text without NUL bytes, returning the text.
///
/// The library takes `&str` everywhere; front ends call this on file contents first.
pub fn decode(file: FileId, bytes: &[u8]) -> Result<&str, SyntaxError> {
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let at = e.valid_up_to();
        SyntaxError::NotText { span: Span::new(file, at, at + 1), invalid_utf8: true }
    })?;
    if let Some(at) = text.find('\0') {
        return Err(SyntaxError::NotText { span: Span::new(file, at, at + 1), invalid_utf8: false });
    }
    Ok(text)
}

/// Parses a mission or monitor file.
///
/// Guarantees: never panics and never overflows the stack on any input; on success the AST's
/// spans all lie inside `text`.
pub fn parse(file: FileId, text: &str) -> Result<ast::SourceFile, SyntaxError> {
    prescan_nesting(file, text)?;
    lower::parse_file(file, text)
}

/// Parses a formula on its own (no items), with the same guarantees as [`parse`].
pub fn parse_formula(file: FileId, text: &str) -> Result<ast::Formula, SyntaxError> {
    prescan_nesting(file, text)?;
    lower::parse_formula_text(file, text)
}

/// Rejects bracket nesting deeper than [`MAX_NESTING`] before pest sees the text, since pest's
/// recursive descent would overflow the stack on e.g. 100,000 open parentheses.
fn prescan_nesting(file: FileId, text: &str) -> Result<(), SyntaxError> {
    let bytes = text.as_bytes();
    let mut depth = 0usize;
    let mut i = 0;
    while i < bytes.len() {
        match bytes[i] {
            b'/' if bytes.get(i + 1) == Some(&b'/') => {
                while i < bytes.len() && bytes[i] != b'\n' {
                    i += 1;
                }
                continue;
            }
            b'(' | b'[' | b'{' => {
                depth += 1;
                if depth > MAX_NESTING {
                    return Err(SyntaxError::TooDeep { span: Span::new(file, i, i + 1), limit: MAX_NESTING });
                }
            }
            b')' | b']' | b'}' => depth = depth.saturating_sub(1),
            _ => {}
        }
        i += 1;
    }
    Ok(())
}

/// The `// …` comments of `text`, in order (the language has no string literals, so every
/// `//` starts a comment).
pub fn comments(file: FileId, text: &str) -> Vec<ast::Comment> {
    let mut out = Vec::new();
    let mut rest = 0;
    while let Some(pos) = text[rest..].find("//") {
        let start = rest + pos;
        let end = text[start..].find('\n').map_or(text.len(), |n| start + n);
        let body = text[start + 2..end].trim_end_matches('\r');
        out.push(ast::Comment { text: body.to_string(), span: Span::new(file, start, start + 2 + body.len()) });
        rest = end;
    }
    out
}

#[cfg(test)]
mod tests;
