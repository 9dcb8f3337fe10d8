//! Pretty-printing the AST back to canonical source text (`ergc fmt` uses [`format_file`]).
//!
//! The printer writes the canonical spellings (`!`, `&`, `|`, `->`, `<->`, `xor`, `G`, `F`, `U`,
//! `O`, `H`, `S`, `prev`, `next`, `rise`, `fall`, `!=`, windows
//! `[a, b]`), one item per line and one block entry per line (4-space indent), and adds
//! parentheses only where precedence requires them. The user's own parentheses
//! ([`Formula::Paren`], [`Expr::Paren`]) are kept, so for every AST the parser produces,
//! `parse(print(ast))` is `ast` again (up to spans).
//!
//! Precedence, loosest first: `xor`, `<->` (both left-associative), `->` (right-associative),
//! `|`, `&`, `U` and `S` (right-associative), prefix operators (`!`, `G`, `F`, `O`, `H`, `prev`,
//! `next`, `rise`, `fall`), atoms. Arithmetic: `+ -`, then `* /` (both
//! left-associative), then unary `-`.
//!
//! Numbers are printed so that they re-parse to the same `f64`: Rust's shortest round-trip
//! formatting (`80`, `0.5`, `1e-7`), a negative literal as a unary minus.
//!
//! [`print_file`] prints no comments; [`format_file`] is the layout of `ergc fmt`: the same
//! canonical text, with the `=` of a block's entries aligned and the file's comments kept
//! (see its documentation for where each comment goes).

use super::ast::*;

/// Prints a whole file: items in order, blocks expanded one entry per line.
pub fn print_file(file: &SourceFile) -> String {
    let mut p = Printer::default();
    let mut previous: Option<&Item> = None;
    for item in &file.items {
        if let Some(prev) = previous {
            if group(prev) != group(item) || is_block(prev) || is_block(item) {
                p.out.push('\n');
            }
        }
        p.item(item);
        p.out.push('\n');
        previous = Some(item);
    }
    p.out
}

/// Prints a formula on one line.
pub fn print_formula(formula: &Formula) -> String {
    let mut p = Printer::default();
    p.formula(formula, Precedence::Xor);
    p.out
}

/// Prints an arithmetic expression.
pub fn print_expr(expr: &Expr) -> String {
    let mut p = Printer::default();
    p.expr(expr, ArithLevel::Sum);
    p.out
}

/// Prints a setting value (a number, tuple, list, block or shape call).
pub fn print_value(value: &Value) -> String {
    let mut p = Printer::default();
    p.value(value);
    p.out
}

/// Prints a number so that it parses back to the same `f64`: the shortest round-trip digits
/// (`80`, `0.25`), in exponent form when that is much shorter (`1e-7`, `2.5e300`).
///
/// A negative number is printed with a leading `-`, which the parser reads as a unary minus
/// ([`Expr::Neg`]) on the literal.
pub fn print_number(v: f64) -> String {
    let plain = format!("{v}");
    let exp = format!("{v:e}");
    if exp.len() + 3 < plain.len() {
        exp
    } else {
        plain
    }
}

/// Prints a whole file in the layout of `ergc fmt`, keeping its comments.
///
/// `text` is the source `file` was parsed from (its spans and comments point into it). The
/// layout is [`print_file`]'s, with the keys of a block padded so that their `=` line up, and:
///
/// - a comment on its own line stays on its own line, before the item or entry that follows
///   it (or before the closing `}` / at the end of the file when nothing follows);
/// - a comment after an item or entry on the same line stays at the end of that line (in a
///   block, these trailing comments are aligned two columns past the longest such entry);
/// - a comment inside an item or entry that is printed on one line (a multi-line formula, a
///   matrix written one row per line) is moved to its own line just before that item or entry;
/// - one blank line of the source is kept between items, entries and comments; more blank
///   lines become one, and none is kept right after `{`.
///
/// Formatting the output again gives the same text.
pub fn format_file(file: &SourceFile, text: &str) -> String {
    let mut p = Printer {
        align: true,
        source: Some(Source { text, comments: &file.comments, used: vec![false; file.comments.len()] }),
        ..Printer::default()
    };
    let pads = aligned_runs(&file.items, &file.comments, text);
    let mut previous: Option<&Item> = None;
    let mut last_end = 0u32;
    for (i, item) in file.items.iter().enumerate() {
        p.pad_name = pads[i];
        let forced = previous.is_some_and(|prev| group(prev) != group(item) || is_block(prev) || is_block(item));
        let mut first = true;
        for c in p.take_comments(0, item.span.start) {
            let comment = &file.comments[c];
            if !p.out.is_empty() && ((first && forced) || p.blank_between(last_end, comment.span.start)) {
                p.out.push('\n');
            }
            p.comment_line(c);
            p.out.push('\n');
            last_end = comment.span.end;
            first = false;
        }
        if !p.out.is_empty() && ((first && forced) || p.blank_between(last_end, item.span.start)) {
            p.out.push('\n');
        }
        let printed = p.detached(|p| p.item(item));
        for c in p.take_comments(item.span.start, item.span.end) {
            p.comment_line(c);
            p.out.push('\n');
        }
        p.out.push_str(&printed);
        let limit = file.items.get(i + 1).map_or(text.len() as u32, |next| next.span.start);
        last_end = item.span.end;
        if let Some(c) = p.trailing_comment(item.span.end, limit) {
            p.out.push_str("  ");
            p.comment_line(c);
            last_end = file.comments[c].span.end;
        }
        p.out.push('\n');
        previous = Some(item);
    }
    for c in p.take_comments(0, u32::MAX) {
        if !p.out.is_empty() && p.blank_between(last_end, file.comments[c].span.start) {
            p.out.push('\n');
        }
        p.comment_line(c);
        p.out.push('\n');
        last_end = file.comments[c].span.end;
    }
    p.out
}

/// For each item, the width to pad its `keyword name` to (0: none): the widest of its run when
/// it belongs to a run of two or more `region`/`obstacle` items (or `param` items) on
/// consecutive lines (a comment may end a line) whose `=` the user wrote in one column. An item
/// counts only when it starts its line and holds no comment (the printer puts such a comment on
/// its own line before the item, which would split the run and undo the alignment on the next
/// format: the output must format to itself).
fn aligned_runs(items: &[Item], comments: &[Comment], text: &str) -> Vec<usize> {
    // (kind, width of `keyword name`, column of the source's `=`)
    let key = |item: &Item| -> Option<(u8, usize, usize)> {
        // Items of one group only: the layout separates groups by a blank line.
        let (keyword, name) = match &item.kind {
            ItemKind::Region { obstacle, name, .. } => (if *obstacle { "obstacle" } else { "region" }, name),
            ItemKind::Param { name, .. } => ("param", name),
            _ => return None,
        };
        let kind = group(item);
        let after = name.span.end as usize;
        let eq = after + text.get(after..)?.find('=')?;
        let line_start = text.get(..eq)?.rfind('\n').map_or(0, |k| k + 1);
        let starts_line = text.get(line_start..item.span.start as usize)?.trim().is_empty();
        let holds_comment = comments.iter().any(|c| c.span.start >= item.span.start && c.span.start < item.span.end);
        if !starts_line || holds_comment {
            return None;
        }
        Some((kind, keyword.len() + 1 + name.name.chars().count(), text.get(line_start..eq)?.chars().count()))
    };
    let keys: Vec<Option<(u8, usize, usize)>> = items.iter().map(key).collect();
    let mut pads = vec![0; items.len()];
    let mut i = 0;
    while i < items.len() {
        let Some((kind, _, column)) = keys[i] else {
            i += 1;
            continue;
        };
        let mut j = i + 1;
        while j < items.len()
            && keys[j].is_some_and(|(k, _, c)| k == kind && c == column)
            && text.get(items[j - 1].span.end as usize..items[j].span.start as usize).is_some_and(next_line)
        {
            j += 1;
        }
        if j - i >= 2 {
            let width = keys[i..j].iter().flatten().map(|k| k.1).max().unwrap_or(0);
            pads[i..j].iter_mut().for_each(|p| *p = width);
        }
        i = j;
    }
    pads
}

/// Whether the text between two items puts the second on the line after the first: one line
/// break, with at most a comment at the end of the first item's line.
fn next_line(gap: &str) -> bool {
    let Some((rest_of_line, before_next)) = gap.split_once('\n') else { return false };
    let rest = rest_of_line.trim();
    before_next.trim().is_empty() && !before_next.contains('\n') && (rest.is_empty() || rest.starts_with("//"))
}

/// The source text and comments that [`format_file`] places, and which are placed already.
struct Source<'a> {
    text: &'a str,
    comments: &'a [Comment],
    used: Vec<bool>,
}

/// One line of a block being formatted with comments.
enum BlockLine {
    /// An empty line.
    Blank,
    /// A comment on its own line (index into the comments).
    Comment(usize),
    /// An entry (possibly several lines) and the comment at the end of its last line.
    Entry(String, Option<usize>),
}

/// Items of one group are printed without blank lines between them.
fn group(item: &Item) -> u8 {
    match &item.kind {
        ItemKind::Plant { .. } => 0,
        ItemKind::Setting { .. } => 1,
        ItemKind::Param { .. } => 2,
        ItemKind::Signal { .. } => 3,
        ItemKind::Region { obstacle: false, .. } => 4,
        ItemKind::Region { obstacle: true, .. } => 5,
        ItemKind::Let { .. } => 6,
        ItemKind::Spec { .. } => 7,
    }
}

fn is_block(item: &Item) -> bool {
    matches!(item.kind, ItemKind::Plant { .. } | ItemKind::Setting { .. })
}

/// Arithmetic precedence levels, loosest first.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum ArithLevel {
    /// `+`, `-`.
    Sum,
    /// `*`, `/`.
    Product,
    /// Unary minus.
    Factor,
    /// Numbers, names, parentheses.
    Atom,
}

fn arith_level(e: &Expr) -> ArithLevel {
    match e {
        Expr::Number(v, _) if v.is_sign_negative() => ArithLevel::Factor,
        Expr::Number(..) | Expr::Name(_) | Expr::Paren(..) | Expr::Call { .. } => ArithLevel::Atom,
        Expr::Neg(..) => ArithLevel::Factor,
        Expr::Chain { rest, .. } => {
            if rest.iter().all(|(op, _)| op.is_product()) {
                ArithLevel::Product
            } else {
                ArithLevel::Sum
            }
        }
    }
}

/// The printer's state: the text so far and the current indentation.
#[derive(Default)]
struct Printer<'a> {
    out: String,
    indent: usize,
    /// Pad block keys so that the `=` of a block's entries line up.
    align: bool,
    /// The source text and its comments, when comments are kept.
    source: Option<Source<'a>>,
    /// Pad the next `region`/`obstacle`/`param` item's `keyword name` to this width, so that
    /// the `=` of a run of items the user aligned stays aligned (0: no padding).
    pad_name: usize,
}

/// The widest a `spec` or `let` is printed on one line: past it, its top-level conjuncts (or
/// disjuncts) go one per line, as rustfmt breaks a long expression.
pub const MAX_WIDTH: usize = 100;

impl Printer<'_> {
    fn newline(&mut self) {
        self.out.push('\n');
        for _ in 0..self.indent {
            self.out.push_str("    ");
        }
    }

    fn ident(&mut self, id: &Ident) {
        self.out.push_str(&id.name);
    }

    /// One top-level item (without the final line break).
    fn item(&mut self, item: &Item) {
        match &item.kind {
            ItemKind::Plant { kind, body } => {
                self.out.push_str("plant ");
                self.ident(kind);
                self.out.push(' ');
                self.block(body);
            }
            ItemKind::Setting { keyword, body } => {
                self.ident(keyword);
                self.out.push(' ');
                self.block(body);
            }
            ItemKind::Region { obstacle, name, shape } => {
                let start = self.out.len();
                self.out.push_str(if *obstacle { "obstacle " } else { "region " });
                self.ident(name);
                self.pad_to(start);
                self.out.push_str(" = ");
                self.call(shape);
            }
            ItemKind::Signal { names } => {
                self.out.push_str("signal ");
                for (i, n) in names.iter().enumerate() {
                    if i > 0 {
                        self.out.push_str(", ");
                    }
                    self.ident(n);
                }
            }
            ItemKind::Param { name, value } => {
                let start = self.out.len();
                self.out.push_str("param ");
                self.ident(name);
                self.pad_to(start);
                self.out.push_str(" = ");
                self.expr(value, ArithLevel::Sum);
            }
            ItemKind::Let { name, formula } => {
                let start = self.out.len();
                self.out.push_str("let ");
                self.ident(name);
                self.out.push_str(" = ");
                let width = self.out[start..].chars().count();
                self.top_formula(formula, width);
            }
            ItemKind::Spec { formula } => {
                self.out.push_str("spec ");
                self.top_formula(formula, 5);
            }
        }
    }

    /// Pads what was printed since byte `start` to [`Printer::pad_name`] characters.
    fn pad_to(&mut self, start: usize) {
        let written = self.out[start..].chars().count();
        for _ in written..self.pad_name {
            self.out.push(' ');
        }
    }

    /// The formula of a `spec` or `let` whose first operand starts `width` characters into its
    /// line. A top-level `&` (or `|`) keeps the user's line breaks: an operand the source starts
    /// on a new line starts a new line here, `& ` under the first operand's start; written on one
    /// line longer than [`MAX_WIDTH`], every operand gets its own line. Anything else, and
    /// printing without the source, is [`Printer::formula`]'s one line.
    fn top_formula(&mut self, f: &Formula, width: usize) {
        let (operands, op, min) = match f {
            Formula::And { operands, .. } => (operands, '&', Precedence::Until),
            Formula::Or { operands, .. } => (operands, '|', Precedence::And),
            _ => return self.formula(f, Precedence::Xor),
        };
        let Some(text) = self.source.as_ref().map(|s| s.text) else {
            return self.formula(f, Precedence::Xor);
        };
        let mut breaks: Vec<bool> = operands
            .windows(2)
            .map(|w| text.get(w[0].span().end as usize..w[1].span().start as usize).is_some_and(|gap| gap.contains('\n')))
            .collect();
        if !breaks.iter().any(|b| *b) {
            let line = self.detached(|p| p.nary(operands, if op == '&' { " & " } else { " | " }, min));
            if width + line.chars().count() > MAX_WIDTH {
                breaks.iter_mut().for_each(|b| *b = true);
            }
        }
        for (i, o) in operands.iter().enumerate() {
            if i > 0 {
                if breaks[i - 1] {
                    self.out.push('\n');
                    for _ in 0..width.saturating_sub(2) {
                        self.out.push(' ');
                    }
                    self.out.push(op);
                    self.out.push(' ');
                } else {
                    self.out.push(' ');
                    self.out.push(op);
                    self.out.push(' ');
                }
            }
            self.formula(o, min);
        }
    }

    fn block(&mut self, block: &Block) {
        if self.source.is_some() {
            self.block_with_comments(block);
            return;
        }
        if block.entries.is_empty() {
            self.out.push_str("{}");
            return;
        }
        self.out.push('{');
        self.indent += 1;
        let width = self.key_width(block);
        for entry in &block.entries {
            self.newline();
            self.entry(entry, width);
        }
        self.indent -= 1;
        self.newline();
        self.out.push('}');
    }

    /// The width to pad `key = value` keys to (0: no padding).
    fn key_width(&self, block: &Block) -> usize {
        if !self.align {
            return 0;
        }
        block.entries.iter().filter(|e| !matches!(e.value, Value::Block(_))).map(|e| e.key.name.chars().count()).max().unwrap_or(0)
    }

    /// One entry, its key padded to `width` characters when it is followed by `=`.
    fn entry(&mut self, entry: &Entry, width: usize) {
        self.ident(&entry.key);
        match &entry.value {
            Value::Block(b) => {
                self.out.push(' ');
                self.block(b);
            }
            other => {
                for _ in entry.key.name.chars().count()..width {
                    self.out.push(' ');
                }
                self.out.push_str(" = ");
                self.value(other);
            }
        }
    }

    fn value(&mut self, value: &Value) {
        match value {
            Value::Expr(e) => self.expr(e, ArithLevel::Sum),
            Value::Time(b) => self.bound(b),
            Value::Tuple(items, _) => self.sequence('(', items, ')'),
            Value::List(items, _) => self.sequence('[', items, ']'),
            Value::Block(b) => self.block(b),
            Value::Call(c) => self.call(c),
        }
    }

    fn sequence(&mut self, open: char, items: &[Value], close: char) {
        self.out.push(open);
        for (i, v) in items.iter().enumerate() {
            if i > 0 {
                self.out.push_str(", ");
            }
            self.value(v);
        }
        self.out.push(close);
    }

    /// A call, each argument with its label when it was written with one.
    fn call(&mut self, call: &Call) {
        self.ident(&call.name);
        self.out.push('(');
        for (i, a) in call.args.iter().enumerate() {
            if i > 0 {
                self.out.push_str(", ");
            }
            if let Some(label) = &a.label {
                self.ident(label);
                self.out.push_str(" = ");
            }
            self.value(&a.value);
        }
        self.out.push(')');
    }

    // ---- comments (format_file only) -------------------------------------------------------

    /// Prints into a fresh buffer (at the current indentation) and returns what was printed.
    fn detached(&mut self, print: impl FnOnce(&mut Self)) -> String {
        let saved = std::mem::take(&mut self.out);
        print(self);
        std::mem::replace(&mut self.out, saved)
    }

    /// The comments not placed yet that start in `from..to`, now marked as placed.
    fn take_comments(&mut self, from: u32, to: u32) -> Vec<usize> {
        let Some(src) = &mut self.source else {
            return Vec::new();
        };
        let mut taken = Vec::new();
        for (i, c) in src.comments.iter().enumerate() {
            if !src.used[i] && c.span.start >= from && c.span.start < to {
                src.used[i] = true;
                taken.push(i);
            }
        }
        taken
    }

    /// The first comment not placed yet that starts on the line where `end` is, before `limit`.
    fn trailing_comment(&mut self, end: u32, limit: u32) -> Option<usize> {
        let src = self.source.as_mut()?;
        let i = src.comments.iter().enumerate().position(|(i, c)| !src.used[i] && c.span.start >= end && c.span.start < limit)?;
        let start = src.comments[i].span.start as usize;
        if src.text.get(end as usize..start).is_some_and(|between| !between.contains('\n')) {
            src.used[i] = true;
            Some(i)
        } else {
            None
        }
    }

    /// Whether the source has an empty line between offsets `from` and `to`.
    fn blank_between(&self, from: u32, to: u32) -> bool {
        let Some(src) = &self.source else {
            return false;
        };
        let (from, to) = (from as usize, (to as usize).min(src.text.len()));
        from < to && src.text.get(from..to).is_some_and(|between| between.matches('\n').count() >= 2)
    }

    /// `// text` of comment `i`, without trailing blanks.
    fn comment_line(&mut self, i: usize) {
        if let Some(src) = &self.source {
            self.out.push_str("//");
            self.out.push_str(src.comments[i].text.trim_end());
        }
    }

    /// A block with the comments between, inside and after its entries.
    fn block_with_comments(&mut self, block: &Block) {
        let inner_start = block.span.start + 1;
        let inner_end = block.span.end.saturating_sub(1).max(inner_start);
        let width = self.key_width(block);
        self.indent += 1;
        let mut lines = Vec::new();
        let mut last_end = inner_start;
        for (i, entry) in block.entries.iter().enumerate() {
            for c in self.take_comments(inner_start, entry.span.start) {
                if !lines.is_empty() && self.blank_between(last_end, self.comment_span(c).start) {
                    lines.push(BlockLine::Blank);
                }
                lines.push(BlockLine::Comment(c));
                last_end = self.comment_span(c).end;
            }
            if !lines.is_empty() && self.blank_between(last_end, entry.span.start) {
                lines.push(BlockLine::Blank);
            }
            let printed = self.detached(|p| p.entry(entry, width));
            for c in self.take_comments(entry.span.start, entry.span.end) {
                lines.push(BlockLine::Comment(c));
            }
            let limit = block.entries.get(i + 1).map_or(inner_end, |next| next.span.start);
            let trailing = self.trailing_comment(entry.span.end, limit);
            last_end = trailing.map_or(entry.span.end, |c| self.comment_span(c).end);
            lines.push(BlockLine::Entry(printed, trailing));
        }
        for c in self.take_comments(inner_start, inner_end) {
            if !lines.is_empty() && self.blank_between(last_end, self.comment_span(c).start) {
                lines.push(BlockLine::Blank);
            }
            lines.push(BlockLine::Comment(c));
            last_end = self.comment_span(c).end;
        }
        if lines.is_empty() {
            self.indent -= 1;
            self.out.push_str("{}");
            return;
        }
        let comment_column = lines
            .iter()
            .filter_map(|l| match l {
                BlockLine::Entry(text, Some(_)) if !text.contains('\n') => Some(text.chars().count()),
                _ => None,
            })
            .max()
            .unwrap_or(0);
        self.out.push('{');
        for line in lines {
            match line {
                BlockLine::Blank => self.out.push('\n'),
                BlockLine::Comment(c) => {
                    self.newline();
                    self.comment_line(c);
                }
                BlockLine::Entry(text, trailing) => {
                    self.newline();
                    self.out.push_str(&text);
                    if let Some(c) = trailing {
                        let pad = if text.contains('\n') { 1 } else { comment_column - text.chars().count() + 2 };
                        for _ in 0..pad {
                            self.out.push(' ');
                        }
                        self.comment_line(c);
                    }
                }
            }
        }
        self.indent -= 1;
        self.newline();
        self.out.push('}');
    }

    fn comment_span(&self, i: usize) -> crate::span::Span {
        self.source.as_ref().map_or_else(Default::default, |src| src.comments[i].span)
    }

    // ---- arithmetic ------------------------------------------------------------------------

    /// Prints `e` where an expression of at least `min` precedence is needed.
    fn expr(&mut self, e: &Expr, min: ArithLevel) {
        if arith_level(e) < min {
            self.out.push('(');
            self.expr(e, ArithLevel::Sum);
            self.out.push(')');
            return;
        }
        match e {
            Expr::Number(v, _) => {
                if v.is_sign_negative() {
                    // `-3` is a unary minus on `3`; `--3` would cancel, so nest in parentheses.
                    self.out.push('-');
                    self.out.push_str(&print_number(-v));
                } else {
                    self.out.push_str(&print_number(*v));
                }
            }
            Expr::Name(id) => self.ident(id),
            Expr::Neg(inner, _) => {
                self.out.push('-');
                self.expr(inner, ArithLevel::Atom);
            }
            Expr::Paren(inner, _) => {
                self.out.push('(');
                self.expr(inner, ArithLevel::Sum);
                self.out.push(')');
            }
            Expr::Chain { first, rest, .. } => self.chain(first, rest),
            Expr::Call { name, arg, .. } => {
                self.ident(name);
                self.out.push('(');
                self.expr(arg, ArithLevel::Sum);
                self.out.push(')');
            }
        }
    }

    /// `e₀ op₁ e₁ …`, evaluated left to right. The parser's chains have operators of one
    /// level; a mixed chain (built by hand) is printed with the parentheses that keep its
    /// left-to-right meaning: `(a + b) * c`.
    fn chain(&mut self, first: &Expr, rest: &[(ArithOp, Expr)]) {
        let product = |op: &ArithOp| op.is_product();
        // Operands must be tighter than the chain's own level so that nested chains of the
        // same level keep their structure (the parser flattens `a + b + c` into one chain).
        let first_level = match rest.first() {
            Some((op, _)) if product(op) => ArithLevel::Factor,
            _ => ArithLevel::Product,
        };
        // Where a sum is followed by a product, everything so far is wrapped: remember where
        // the text of the chain starts.
        let start = self.out.len();
        self.expr(first, first_level);
        let mut so_far_sum = false;
        for (op, operand) in rest {
            if product(op) && so_far_sum {
                self.out.insert(start, '(');
                self.out.push(')');
                so_far_sum = false;
            }
            if !product(op) {
                so_far_sum = true;
            }
            self.out.push_str(match op {
                ArithOp::Add => " + ",
                ArithOp::Sub => " - ",
                ArithOp::Mul => " * ",
                ArithOp::Div => " / ",
            });
            self.expr(operand, if product(op) { ArithLevel::Factor } else { ArithLevel::Product });
        }
    }

    // ---- formulas --------------------------------------------------------------------------

    /// Prints `f` where a formula of at least `min` precedence is needed.
    fn formula(&mut self, f: &Formula, min: Precedence) {
        if f.precedence() < min {
            self.out.push('(');
            self.formula(f, Precedence::Xor);
            self.out.push(')');
            return;
        }
        match f {
            Formula::True(_) => self.out.push_str("true"),
            Formula::False(_) => self.out.push_str("false"),
            Formula::Region { negated, region, .. } => {
                self.out.push_str(if *negated { "out(" } else { "in(" });
                self.ident(region);
                self.out.push(')');
            }
            Formula::Compare { lhs, op, rhs, .. } => {
                self.expr(lhs, ArithLevel::Sum);
                self.out.push_str(match op {
                    Comparison::Lt => " < ",
                    Comparison::Le => " <= ",
                    Comparison::Gt => " > ",
                    Comparison::Ge => " >= ",
                    Comparison::Eq => " == ",
                    Comparison::Ne => " != ",
                });
                self.expr(rhs, ArithLevel::Sum);
            }
            Formula::Ref(id) => self.ident(id),
            Formula::Paren(inner, _) => {
                self.out.push('(');
                self.formula(inner, Precedence::Xor);
                self.out.push(')');
            }
            Formula::Not { body, .. } => {
                self.out.push('!');
                self.formula(body, Precedence::Prefix);
            }
            Formula::Always { temporal, body, .. } => {
                self.out.push('G');
                self.temporal(temporal, false);
                self.prefix_body(body, false);
            }
            Formula::Eventually { temporal, body, .. } => {
                self.out.push('F');
                self.temporal(temporal, true);
                self.prefix_body(body, temporal.deadline.is_some());
            }
            Formula::Once { temporal, body, .. } | Formula::Historically { temporal, body, .. } => {
                self.out.push(if matches!(f, Formula::Once { .. }) { 'O' } else { 'H' });
                self.temporal(temporal, false);
                self.prefix_body(body, false);
            }
            Formula::Step { op, body, .. } => {
                self.out.push_str(op.as_str());
                self.prefix_body(body, false);
            }
            Formula::Iff { lhs, rhs, .. } => {
                self.formula(lhs, Precedence::Iff);
                self.out.push_str(" <-> ");
                self.formula(rhs, Precedence::Implies);
            }
            Formula::Xor { lhs, rhs, .. } => {
                self.formula(lhs, Precedence::Xor);
                self.out.push_str(" xor ");
                self.formula(rhs, Precedence::Iff);
            }
            Formula::Since { temporal, lhs, rhs, .. } => {
                self.formula(lhs, Precedence::Prefix);
                self.out.push_str(" S");
                self.temporal(temporal, false);
                self.out.push(' ');
                self.formula(rhs, Precedence::Until);
            }
            Formula::And { operands, .. } => self.nary(operands, " & ", Precedence::Until),
            Formula::Or { operands, .. } => self.nary(operands, " | ", Precedence::And),
            Formula::Implies { lhs, rhs, .. } => {
                self.formula(lhs, Precedence::Or);
                self.out.push_str(" -> ");
                self.formula(rhs, Precedence::Implies);
            }
            Formula::Until { temporal, lhs, rhs, .. } => {
                self.formula(lhs, Precedence::Prefix);
                self.out.push_str(" U");
                self.temporal(temporal, true);
                if temporal.deadline.is_some() && starts_ambiguously(rhs, Precedence::Until) {
                    self.parenthesised(rhs);
                } else {
                    self.out.push(' ');
                    self.formula(rhs, Precedence::Until);
                }
            }
        }
    }

    /// Operands of a flattened `&` or `|`; each must be tighter than the operator itself, so
    /// a nested conjunction keeps its parentheses.
    fn nary(&mut self, operands: &[Formula], op: &str, min: Precedence) {
        for (i, o) in operands.iter().enumerate() {
            if i > 0 {
                self.out.push_str(op);
            }
            self.formula(o, min);
        }
    }

    /// The body of `G` or `F`, after the operator header.
    fn prefix_body(&mut self, body: &Formula, after_deadline: bool) {
        if after_deadline && starts_ambiguously(body, Precedence::Prefix) {
            self.parenthesised(body);
        } else {
            self.out.push(' ');
            self.formula(body, Precedence::Prefix);
        }
    }

    fn parenthesised(&mut self, f: &Formula) {
        self.out.push_str(" (");
        self.formula(f, Precedence::Xor);
        self.out.push(')');
    }

    /// `[lo, hi]` and, when allowed, `@ t`.
    fn temporal(&mut self, t: &Temporal, deadline_allowed: bool) {
        if let Some(i) = &t.interval {
            self.out.push('[');
            self.bound(&i.lo);
            self.out.push_str(", ");
            self.bound(&i.hi);
            self.out.push(']');
        }
        if let (Some(d), true) = (&t.deadline, deadline_allowed) {
            self.out.push_str(" @ ");
            self.bound(d);
        }
    }

    fn bound(&mut self, b: &Bound) {
        self.expr(&b.value, ArithLevel::Sum);
        if let Some(unit) = b.unit {
            // `5ms`, but `t1 ms`: a name would swallow the unit.
            if ends_with_name(&b.value) {
                self.out.push(' ');
            }
            self.out.push_str(unit.as_str());
        }
    }
}

/// Whether `f`, printed at level `min` right after a deadline `@ t`, would be read as part of
/// `t`: a leading `-` continues the expression (`@ 2 -x > 0`) and a leading `s` or `ms` reads
/// as its unit (`@ 2 s > 0`).
fn starts_ambiguously(f: &Formula, min: Precedence) -> bool {
    // Walk down the leftmost spine (iteratively: the spine can be long).
    let mut f = f;
    let mut min = min;
    let mut e = loop {
        if f.precedence() < min {
            return false; // printed in parentheses
        }
        match f {
            Formula::Compare { lhs, .. } => break lhs,
            Formula::Ref(id) => return is_unit_word(&id.name),
            Formula::And { operands, .. } | Formula::Or { operands, .. } => match operands.first() {
                Some(first) => {
                    min = if matches!(f, Formula::And { .. }) { Precedence::Until } else { Precedence::And };
                    f = first;
                }
                None => return false,
            },
            Formula::Implies { lhs, .. } => {
                min = Precedence::Or;
                f = lhs;
            }
            Formula::Iff { lhs, .. } => {
                min = Precedence::Iff;
                f = lhs;
            }
            Formula::Xor { lhs, .. } => {
                min = Precedence::Xor;
                f = lhs;
            }
            Formula::Until { lhs, .. } | Formula::Since { lhs, .. } => {
                min = Precedence::Prefix;
                f = lhs;
            }
            _ => return false,
        }
    };
    loop {
        match e {
            Expr::Number(v, _) => return v.is_sign_negative(),
            Expr::Neg(..) => return true,
            Expr::Name(id) | Expr::Call { name: id, .. } => return is_unit_word(&id.name),
            Expr::Paren(..) => return false,
            Expr::Chain { first, rest, .. } => {
                let mut seen_sum = false;
                for (op, _) in rest {
                    if op.is_product() && seen_sum {
                        return false; // printed as `(a + b) * c`
                    }
                    seen_sum |= !op.is_product();
                }
                e = first;
            }
        }
    }
}

/// Whether the printed `e` ends with a name (so a unit after it needs a space).
fn ends_with_name(e: &Expr) -> bool {
    let mut e = e;
    loop {
        match e {
            Expr::Name(_) => return true,
            Expr::Number(..) | Expr::Paren(..) | Expr::Call { .. } => return false,
            Expr::Neg(inner, _) => e = inner,
            Expr::Chain { first, rest, .. } => e = rest.last().map_or(&**first, |(_, last)| last),
        }
    }
}

fn is_unit_word(name: &str) -> bool {
    matches!(name, "s" | "ms" | "us" | "ns")
}
