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

/// A file parsed item by item: what [`parse_recovering`] returns.
#[derive(Clone, Debug, PartialEq)]
pub struct Recovered {
    /// The items that parse, in source order, and all of the file's comments.
    pub file: ast::SourceFile,
    /// One entry per piece of the file that does not parse, in source order (empty exactly
    /// when [`parse`] accepts the file).
    pub broken: Vec<BrokenItem>,
}

/// A piece of a file that does not parse: an item from its keyword to the next item keyword
/// (see [`parse_recovering`]), or text before the first item.
#[derive(Clone, Debug, PartialEq)]
pub struct BrokenItem {
    /// The first syntax error in the piece.
    pub error: SyntaxError,
    /// The piece's item keyword (`plant`, `region`, `spec`, `hocbf`, …); `None` for text before
    /// the first item keyword.
    pub keyword: Option<&'static str>,
    /// The names the item would declare, as far as they can be read: the name after `region`,
    /// `obstacle`, `param` or `let`, the names after `signal`. The checker uses them to tell a
    /// problem that only follows from the broken item (an unknown name) from a real one.
    pub names: Vec<String>,
    /// The piece.
    pub span: Span,
}

/// The words that start an item. Each is reserved (not a name) and appears nowhere else in
/// the grammar, so in a file that parses every occurrence outside a comment starts an item;
/// `hocbf` is not reserved (`controller = hocbf`), so it counts only at the start of a line
/// and before `{`.
const ITEM_KEYWORDS: [&str; 11] =
    ["plant", "governor", "hocbf", "simulate", "tune", "region", "obstacle", "signal", "param", "let", "spec"];

/// Parses a file, recovering from syntax errors item by item.
///
/// When [`parse`] accepts `text`, returns its AST and no broken item. Otherwise the text is cut
/// before every item keyword (`plant`, `region`, `spec`, …, and `hocbf {` at a line start:
/// exactly where items start, in a file that parses) and each piece is parsed on its own with
/// the same grammar: the items that parse are kept (with their spans and comments in `text`'s
/// offsets, as [`parse`] gives them), and each piece that does not is a [`BrokenItem`] with its
/// first error. So one typo costs one item, not the file, and a file with errors in three items
/// gets three errors.
///
/// `Err` only for what concerns the whole file: nesting beyond [`MAX_NESTING`] (checked before
/// any parsing). Never panics, on any input.
pub fn parse_recovering(file: FileId, text: &str) -> Result<Recovered, SyntaxError> {
    prescan_nesting(file, text)?;
    let first = match lower::parse_file(file, text) {
        Ok(ast) => return Ok(Recovered { file: ast, broken: Vec::new() }),
        Err(e) => e,
    };
    let comments = comments(file, text);
    let junk = lower::junk_map(text, &comments);
    let cuts = item_starts(text, &comments);
    let mut items = Vec::new();
    let mut broken = Vec::new();
    let bounds: Vec<usize> = std::iter::once(0).chain(cuts.iter().copied()).chain(std::iter::once(text.len())).collect();
    for w in bounds.windows(2) {
        let range = w[0]..w[1];
        if range.is_empty() {
            continue;
        }
        match lower::parse_items(file, text, range.clone(), Some(&junk)) {
            Ok(piece) => items.extend(piece),
            Err(error) => {
                let keyword = ITEM_KEYWORDS.iter().copied().find(|k| starts_word(&text[range.start..], k));
                let names = keyword.map_or_else(Vec::new, |k| declared_names(k, &text[range.start + k.len()..range.end]));
                let mut end = range.end;
                while end > range.start && junk[end - 1] {
                    end -= 1;
                }
                broken.push(BrokenItem { error, keyword, names, span: Span::new(file, range.start, end) });
            }
        }
    }
    if broken.is_empty() {
        // Not expected (the pieces of a file are its items), but an error must not be lost.
        broken.push(BrokenItem { span: error_span(&first), error: first, keyword: None, names: Vec::new() });
    }
    Ok(Recovered { file: ast::SourceFile { items, comments }, broken })
}

impl SyntaxError {
    /// Where the error is.
    pub fn span(&self) -> Span {
        error_span(self)
    }
}

fn error_span(e: &SyntaxError) -> Span {
    match e {
        SyntaxError::Unexpected { span, .. }
        | SyntaxError::InvalidNumber { span }
        | SyntaxError::TooDeep { span, .. }
        | SyntaxError::NotText { span, .. } => *span,
    }
}

/// Whether `rest` starts with the word `word` (not followed by a name's character).
fn starts_word(rest: &str, word: &str) -> bool {
    rest.starts_with(word) && !rest[word.len()..].starts_with(|c: char| c.is_ascii_alphanumeric() || c == '_')
}

/// The offsets in `text` where an item keyword starts (outside `comments`), in order; see
/// [`ITEM_KEYWORDS`].
fn item_starts(text: &str, comments: &[ast::Comment]) -> Vec<usize> {
    let bytes = text.as_bytes();
    let mut comment = comments.iter().peekable();
    let mut out = Vec::new();
    let mut i = 0;
    while i < bytes.len() {
        while comment.peek().is_some_and(|c| (c.span.end as usize) <= i) {
            comment.next();
        }
        if let Some(c) = comment.peek().filter(|c| (c.span.start as usize) <= i) {
            i = c.span.end as usize;
            continue;
        }
        let b = bytes[i];
        let word_start = (b.is_ascii_lowercase()) && (i == 0 || !(bytes[i - 1].is_ascii_alphanumeric() || bytes[i - 1] == b'_'));
        if word_start {
            let rest = &text[i..];
            let hit = ITEM_KEYWORDS.iter().find(|k| starts_word(rest, k));
            match hit {
                Some(&"hocbf") => {
                    let line_start = i == 0 || bytes[i - 1] == b'\n';
                    if line_start && rest["hocbf".len()..].trim_start().starts_with('{') {
                        out.push(i);
                    }
                }
                Some(_) => out.push(i),
                None => {}
            }
        }
        i += 1;
    }
    out
}

/// The names a broken item after `keyword` would declare, read from `rest` (the piece after
/// the keyword): the first word for `region`, `obstacle`, `param` and `let`; the
/// comma-separated words for `signal`; none for the others.
fn declared_names(keyword: &str, rest: &str) -> Vec<String> {
    let rest = rest.split("//").next().unwrap_or("");
    let is_name =
        |w: &str| w.starts_with(|c: char| c.is_ascii_alphabetic() || c == '_') && w.chars().all(|c| c.is_ascii_alphanumeric() || c == '_');
    match keyword {
        "region" | "obstacle" | "param" | "let" => {
            let word: String = rest.trim_start().chars().take_while(|c| c.is_ascii_alphanumeric() || *c == '_').collect();
            if is_name(&word) {
                vec![word]
            } else {
                vec![]
            }
        }
        "signal" => rest.split(|c: char| c == ',' || c.is_whitespace()).filter(|w| is_name(w)).map(str::to_string).collect(),
        _ => vec![],
    }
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
