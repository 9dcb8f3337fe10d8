//! pest pairs → AST. One function per grammar rule; the grammar guarantees each pair's shape,
//! so a mismatch is a bug (`unreachable!`), never an input error.

use pest::iterators::Pair;
use pest::Parser;

use super::ast::*;
use super::{ErgcParser, Rule, SyntaxError, MAX_FORMULA_DEPTH};
use crate::span::{FileId, Span};

type Result<T> = std::result::Result<T, SyntaxError>;

/// Upper bound on pest rule calls per byte of input: a guard against pathological backtracking
/// (none is known after the nesting pre-scan; this turns a hang into a diagnostic).
const CALLS_PER_BYTE: usize = 2_000;

pub(super) fn parse_file(file: FileId, text: &str) -> Result<SourceFile> {
    let items = parse_items(file, text, 0..text.len(), None)?;
    Ok(SourceFile { items, comments: super::comments(file, text) })
}

/// Parses `text[range]` as a sequence of items (the `file` rule), with spans and errors in
/// `text`'s offsets. `junk` is [`junk_map`] of the whole `text` when the caller parses it piece
/// by piece (computed here otherwise). A syntax error is reported with what follows it in
/// `text`, so an item cut off at `range.end` says what it ran into (`found \`region\``).
pub(super) fn parse_items(file: FileId, text: &str, range: std::ops::Range<usize>, junk: Option<&[bool]>) -> Result<Vec<Item>> {
    let piece = &text[range.clone()];
    let limit = CALLS_PER_BYTE.saturating_mul(piece.len()).saturating_add(if range.start == 0 { 1_000_000 } else { 100_000 });
    pest::set_call_limit(std::num::NonZeroUsize::new(limit));
    let parsed = ErgcParser::parse(Rule::file, piece);
    pest::set_call_limit(None);
    let mut pairs = parsed.map_err(|e| convert_error(file, text, range.start, e))?;
    let owned;
    let junk = match junk {
        Some(j) => j,
        None => {
            owned = junk_map(text, &super::comments(file, text));
            &owned
        }
    };
    let lower = Lower { file, junk, base: range.start };
    let mut items = Vec::new();
    let root = pairs.next().unwrap_or_else(|| unreachable!("grammar guarantees a `file` pair"));
    for pair in root.into_inner() {
        if pair.as_rule() == Rule::EOI {
            continue;
        }
        items.push(lower.item(pair)?);
    }
    Ok(items)
}

pub(super) fn parse_formula_text(file: FileId, text: &str) -> Result<Formula> {
    let limit = CALLS_PER_BYTE.saturating_mul(text.len()).saturating_add(1_000_000);
    pest::set_call_limit(std::num::NonZeroUsize::new(limit));
    let parsed = ErgcParser::parse(Rule::formula_text, text);
    pest::set_call_limit(None);
    let mut pairs = parsed.map_err(|e| convert_error(file, text, 0, e))?;
    let junk = junk_map(text, &super::comments(file, text));
    let lower = Lower { file, junk: &junk, base: 0 };
    let root = pairs.next().unwrap_or_else(|| unreachable!("grammar guarantees a `formula_text` pair"));
    let formula = next(&mut root.into_inner(), "a formula");
    Ok(lower.formula(formula)?.0)
}

/// Punctuation pairs carry no information once the shape of a rule is known.
fn is_punctuation(rule: Rule) -> bool {
    is_delimiter(rule) || matches!(rule, Rule::equals | Rule::lparen | Rule::rparen | Rule::lbrace | Rule::rbrace)
}

/// Punctuation around and between bounds (`[`, `,`, `:`, `]`, `@`); parentheses are not, as a
/// bound's expression may hold some.
fn is_delimiter(rule: Rule) -> bool {
    matches!(rule, Rule::lbracket | Rule::rbracket | Rule::comma | Rule::colon | Rule::at)
}

/// The bounds' pairs of an `interval` or `deadline` pair, for [`Lower::bound`].
fn bound_pairs(pair: Pair<'_, Rule>) -> std::iter::Peekable<impl Iterator<Item = Pair<'_, Rule>>> {
    pair.into_inner().filter(|p| !is_delimiter(p.as_rule())).peekable()
}

/// The pair's children without punctuation.
fn inner(pair: Pair<'_, Rule>) -> impl Iterator<Item = Pair<'_, Rule>> {
    pair.into_inner().filter(|p| !is_punctuation(p.as_rule()))
}

fn next<'a>(it: &mut impl Iterator<Item = Pair<'a, Rule>>, what: &str) -> Pair<'a, Rule> {
    it.next().unwrap_or_else(|| unreachable!("grammar guarantees {what}"))
}

struct Lower<'j> {
    file: FileId,
    /// `junk[i]`: byte `i` of the whole text is something pest's implicit skip consumes (see
    /// [`junk_map`]).
    junk: &'j [bool],
    /// Where the parsed piece starts in the whole text (pest's positions are the piece's).
    base: usize,
}

impl Lower<'_> {
    /// The pair's span without trailing whitespace or comments: pest extends a rule that ends in
    /// a repetition over the blanks it skipped. O(length of the trailing junk), by [`junk_map`].
    fn span(&self, pair: &Pair<'_, Rule>) -> Span {
        let (start, mut end) = (self.base + pair.as_span().start(), self.base + pair.as_span().end());
        while end > start && self.junk[end - 1] {
            end -= 1;
        }
        Span::new(self.file, start, end)
    }

    fn ident(&self, pair: Pair<'_, Rule>) -> Ident {
        debug_assert!(matches!(pair.as_rule(), Rule::ident | Rule::formula_ref));
        let pair = if pair.as_rule() == Rule::ident { pair } else { next(&mut pair.into_inner(), "an ident") };
        Ident { name: pair.as_str().to_string(), span: self.span(&pair) }
    }

    fn item(&self, pair: Pair<'_, Rule>) -> Result<Item> {
        let span = self.span(&pair);
        let rule = pair.as_rule();
        let mut it = inner(pair);
        let kind = match rule {
            Rule::plant => {
                let _kw = next(&mut it, "`plant`");
                let kind = self.ident(next(&mut it, "a plant kind"));
                ItemKind::Plant { kind, body: self.block(next(&mut it, "a block"))? }
            }
            Rule::setting => {
                let kw = next(&mut it, "a setting keyword");
                let keyword = Ident { name: kw.as_str().to_string(), span: self.span(&kw) };
                ItemKind::Setting { keyword, body: self.block(next(&mut it, "a block"))? }
            }
            Rule::region | Rule::obstacle => {
                let _kw = next(&mut it, "a keyword");
                let name = self.ident(next(&mut it, "a name"));
                let shape = self.call(next(&mut it, "a shape"))?;
                ItemKind::Region { obstacle: rule == Rule::obstacle, name, shape }
            }
            Rule::signal_decl => {
                let names = it.filter(|p| p.as_rule() == Rule::ident).map(|p| self.ident(p)).collect();
                ItemKind::Signal { names }
            }
            Rule::param_decl => {
                let _kw = next(&mut it, "`param`");
                let name = self.ident(next(&mut it, "a name"));
                ItemKind::Param { name, value: self.expr(next(&mut it, "an expression"))? }
            }
            Rule::let_decl => {
                let _kw = next(&mut it, "`let`");
                let name = self.ident(next(&mut it, "a name"));
                ItemKind::Let { name, formula: self.formula(next(&mut it, "a formula"))?.0 }
            }
            Rule::spec_decl => {
                let _kw = next(&mut it, "`spec`");
                ItemKind::Spec { formula: self.formula(next(&mut it, "a formula"))?.0 }
            }
            other => unreachable!("grammar guarantees an item, found {other:?}"),
        };
        Ok(Item { kind, span })
    }

    fn block(&self, pair: Pair<'_, Rule>) -> Result<Block> {
        debug_assert_eq!(pair.as_rule(), Rule::block);
        let span = self.span(&pair);
        let entries = inner(pair).map(|p| self.entry(p)).collect::<Result<_>>()?;
        Ok(Block { entries, span })
    }

    fn entry(&self, pair: Pair<'_, Rule>) -> Result<Entry> {
        let span = self.span(&pair);
        let mut it = inner(pair);
        let key = self.ident(next(&mut it, "a key"));
        let value = self.value(next(&mut it, "a value"))?;
        Ok(Entry { key, value, span })
    }

    fn value(&self, pair: Pair<'_, Rule>) -> Result<Value> {
        let span = self.span(&pair);
        Ok(match pair.as_rule() {
            Rule::call => Value::Call(self.call(pair)?),
            Rule::tuple => Value::Tuple(inner(pair).map(|p| self.value(p)).collect::<Result<_>>()?, span),
            Rule::list => Value::List(inner(pair).map(|p| self.value(p)).collect::<Result<_>>()?, span),
            Rule::block => Value::Block(self.block(pair)?),
            Rule::expr => Value::Expr(self.expr(pair)?),
            Rule::time => Value::Time(self.bound(&mut bound_pairs(pair))?),
            other => unreachable!("grammar guarantees a value, found {other:?}"),
        })
    }

    fn call(&self, pair: Pair<'_, Rule>) -> Result<Call> {
        let span = self.span(&pair);
        let mut it = inner(pair);
        let name = self.ident(next(&mut it, "a constructor name"));
        let mut args = Vec::new();
        let mut label = None;
        for p in it {
            if p.as_rule() == Rule::label {
                label = Some(self.ident(next(&mut p.into_inner(), "a label's name")));
            } else {
                args.push(Arg { label: label.take(), value: self.value(p)? });
            }
        }
        Ok(Call { name, args, span })
    }

    // ---- arithmetic ------------------------------------------------------------------------

    /// Lowers an `expr` pair (see [`Lower::arith`]).
    fn expr(&self, pair: Pair<'_, Rule>) -> Result<Expr> {
        debug_assert_eq!(pair.as_rule(), Rule::expr);
        self.arith(&mut pair.into_inner().peekable())
    }

    /// Lowers one `arith` from the front of `it`: a flat sequence `factor ((+|-|*|/) factor)*`
    /// grouped by precedence into chains of one level each — `a + b * c / d` is
    /// `Chain[a, + Chain[b, * c, / d]]`, and a chain of one operand is that operand. It ends at
    /// the first pair after a factor that is not an operator.
    fn arith<'i, I: Iterator<Item = Pair<'i, Rule>>>(&self, it: &mut std::iter::Peekable<I>) -> Result<Expr> {
        // The `+`/`-` level: each term with the operator before it (`Add` for the first).
        let mut terms: Vec<(ArithOp, Expr)> = Vec::new();
        let mut term_op = ArithOp::Add;
        // The `*`/`/` level of the term being read.
        let mut first = self.factor(it)?;
        let mut rest: Vec<(ArithOp, Expr)> = Vec::new();
        while let Some(op_pair) = it.next_if(|p| p.as_rule() == Rule::arith_op) {
            let op = match op_pair.as_str() {
                "+" => ArithOp::Add,
                "-" => ArithOp::Sub,
                "*" => ArithOp::Mul,
                "/" => ArithOp::Div,
                other => unreachable!("grammar guarantees an arithmetic operator, found {other}"),
            };
            let factor = self.factor(it)?;
            if op.is_product() {
                rest.push((op, factor));
            } else {
                let term = chain(first, std::mem::take(&mut rest));
                terms.push((std::mem::replace(&mut term_op, op), term));
                first = factor;
            }
        }
        if terms.is_empty() {
            // One term (the common case, a plain number or name): no `terms` buffer is allocated.
            return Ok(chain(first, rest));
        }
        terms.push((term_op, chain(first, rest)));
        let mut terms = terms.into_iter();
        let (_, first) = terms.next().unwrap_or_else(|| unreachable!("a first term"));
        Ok(chain(first, terms.collect()))
    }

    /// Lowers one `neg* atom` factor from the front of an `expr`'s pairs.
    fn factor<'i>(&self, it: &mut impl Iterator<Item = Pair<'i, Rule>>) -> Result<Expr> {
        let mut negs = 0usize;
        let mut neg_start = None;
        let mut p = next(it, "a factor");
        while p.as_rule() == Rule::neg {
            negs += 1;
            neg_start.get_or_insert(self.base + p.as_span().start());
            p = next(it, "an atom after `-`");
        }
        let (value, end) = match p.as_rule() {
            Rule::number => {
                let span = self.span(&p);
                let v: f64 = p.as_str().parse().map_err(|_| SyntaxError::InvalidNumber { span })?;
                if !v.is_finite() {
                    return Err(SyntaxError::InvalidNumber { span });
                }
                (Expr::Number(v, span), span.end)
            }
            Rule::ident => {
                let name = self.ident(p);
                let end = name.span.end;
                (Expr::Name(name), end)
            }
            Rule::call_expr => {
                let span = self.span(&p);
                let mut parts = inner(p);
                let callee = next(&mut parts, "a function name");
                let name = Ident { name: callee.as_str().to_string(), span: self.span(&callee) };
                let arg = self.expr(next(&mut parts, "an argument"))?;
                (Expr::Call { name, arg: Box::new(arg), span }, span.end)
            }
            Rule::lparen => {
                let start = self.base + p.as_span().start();
                let inner_expr = self.expr(next(it, "an expression in parentheses"))?;
                let close = next(it, "`)`");
                debug_assert_eq!(close.as_rule(), Rule::rparen);
                let end = (self.base + close.as_span().end()) as u32;
                (Expr::Paren(Box::new(inner_expr), Span::new(self.file, start, end as usize)), end)
            }
            other => unreachable!("grammar guarantees an atom, found {other:?}"),
        };
        // `--x` is `x`: an even number of minus signs cancels, so chains of any length stay flat.
        Ok(match neg_start {
            Some(start) if negs % 2 == 1 => Expr::Neg(Box::new(value), Span::new(self.file, start, end as usize)),
            _ => value,
        })
    }

    // ---- formulas --------------------------------------------------------------------------

    /// Lowers a `formula` pair, returning it with its nesting depth.
    fn formula(&self, pair: Pair<'_, Rule>) -> Result<(Formula, usize)> {
        debug_assert_eq!(pair.as_rule(), Rule::formula);
        let mut operands: Vec<(Formula, usize)> = Vec::new();
        let mut operators: Vec<(InfixOp, Temporal)> = Vec::new();
        let mut it = pair.into_inner();
        // The prefix operators of the operand being read; one buffer for the whole formula.
        let mut prefixes = Vec::new();
        operands.push(self.operand(&mut it, &mut prefixes)?);
        while let Some(op_pair) = it.next() {
            let op_span = self.span(&op_pair);
            let (op, temporal) = match op_pair.as_rule() {
                Rule::and_op => (InfixOp::And, Temporal { interval: None, deadline: None, op_span }),
                Rule::or_op => (InfixOp::Or, Temporal { interval: None, deadline: None, op_span }),
                Rule::implies_op => (InfixOp::Implies, Temporal { interval: None, deadline: None, op_span }),
                Rule::iff_op => (InfixOp::Iff, Temporal { interval: None, deadline: None, op_span }),
                Rule::xor_op => (InfixOp::Xor, Temporal { interval: None, deadline: None, op_span }),
                Rule::until_op => (InfixOp::Until, self.temporal(op_pair)?),
                Rule::since_op => (InfixOp::Since, self.temporal(op_pair)?),
                other => unreachable!("grammar guarantees an infix operator, found {other:?}"),
            };
            while let Some((top, _)) = operators.last() {
                let top = *top;
                if top.precedence() > op.precedence() || (top.precedence() == op.precedence() && !op.right_assoc()) {
                    self.reduce(&mut operands, &mut operators)?;
                } else {
                    break;
                }
            }
            operators.push((op, temporal));
            operands.push(self.operand(&mut it, &mut prefixes)?);
        }
        while !operators.is_empty() {
            self.reduce(&mut operands, &mut operators)?;
        }
        Ok(operands.pop().unwrap_or_else(|| unreachable!("one operand remains")))
    }

    fn reduce(&self, operands: &mut Vec<(Formula, usize)>, operators: &mut Vec<(InfixOp, Temporal)>) -> Result<()> {
        let (op, temporal) = operators.pop().unwrap_or_else(|| unreachable!("an operator to reduce"));
        let (rhs, rd) = operands.pop().unwrap_or_else(|| unreachable!("a right operand"));
        let (lhs, ld) = operands.pop().unwrap_or_else(|| unreachable!("a left operand"));
        let span = lhs.span().to(rhs.span());
        let depth = ld.max(rd) + 1;
        let op_span = temporal.op_span;
        let combined = match op {
            InfixOp::And | InfixOp::Or => {
                // Flatten an unparenthesised chain `a & b & c` into one n-ary node.
                let (mut list, mut spans, depth) = match (op, lhs) {
                    (InfixOp::And, Formula::And { operands, op_spans, .. }) => (operands, op_spans, ld.max(rd)),
                    (InfixOp::Or, Formula::Or { operands, op_spans, .. }) => (operands, op_spans, ld.max(rd)),
                    (_, lhs) => (vec![lhs], vec![], depth),
                };
                list.push(rhs);
                spans.push(op_span);
                let f = if op == InfixOp::And {
                    Formula::And { operands: list, op_spans: spans, span }
                } else {
                    Formula::Or { operands: list, op_spans: spans, span }
                };
                operands.push((f, depth));
                return Ok(());
            }
            InfixOp::Implies => Formula::Implies { lhs: Box::new(lhs), rhs: Box::new(rhs), op_span, span },
            InfixOp::Iff => Formula::Iff { lhs: Box::new(lhs), rhs: Box::new(rhs), op_span, span },
            InfixOp::Xor => Formula::Xor { lhs: Box::new(lhs), rhs: Box::new(rhs), op_span, span },
            InfixOp::Until => Formula::Until { temporal, lhs: Box::new(lhs), rhs: Box::new(rhs), span },
            InfixOp::Since => Formula::Since { temporal, lhs: Box::new(lhs), rhs: Box::new(rhs), span },
        };
        if depth > MAX_FORMULA_DEPTH {
            return Err(SyntaxError::TooDeep { span: op_span, limit: MAX_FORMULA_DEPTH });
        }
        operands.push((combined, depth));
        Ok(())
    }

    /// Lowers one operand, `prefix_op* primary`, from the front of a `formula`'s pairs, using
    /// `prefixes` as scratch space.
    fn operand<'i>(&self, it: &mut impl Iterator<Item = Pair<'i, Rule>>, prefixes: &mut Vec<Pair<'i, Rule>>) -> Result<(Formula, usize)> {
        prefixes.clear();
        let primary = loop {
            let p = next(it, "a primary formula");
            match p.as_rule() {
                Rule::not_op
                | Rule::always_op
                | Rule::eventually_op
                | Rule::once_op
                | Rule::historically_op
                | Rule::prev_op
                | Rule::next_op
                | Rule::s_prev_op
                | Rule::s_next_op
                | Rule::rise_op
                | Rule::fall_op => prefixes.push(p),
                _ => break p,
            }
        };
        if prefixes.len() > MAX_FORMULA_DEPTH {
            return Err(SyntaxError::TooDeep { span: self.span(&prefixes[MAX_FORMULA_DEPTH]), limit: MAX_FORMULA_DEPTH });
        }
        let (mut f, mut depth) = self.primary(primary)?;
        for prefix in prefixes.drain(..).rev() {
            let start = self.span(&prefix);
            let span = start.to(f.span());
            depth += 1;
            if depth > MAX_FORMULA_DEPTH {
                return Err(SyntaxError::TooDeep { span: start, limit: MAX_FORMULA_DEPTH });
            }
            f = match prefix.as_rule() {
                Rule::not_op => Formula::Not { body: Box::new(f), op_span: start, span },
                Rule::always_op => Formula::Always { temporal: self.temporal(prefix)?, body: Box::new(f), span },
                Rule::eventually_op => Formula::Eventually { temporal: self.temporal(prefix)?, body: Box::new(f), span },
                Rule::once_op => Formula::Once { temporal: self.temporal(prefix)?, body: Box::new(f), span },
                Rule::historically_op => Formula::Historically { temporal: self.temporal(prefix)?, body: Box::new(f), span },
                Rule::prev_op | Rule::next_op | Rule::s_prev_op | Rule::s_next_op | Rule::rise_op | Rule::fall_op => {
                    let op = match prefix.as_rule() {
                        Rule::prev_op => StepOp::Prev,
                        Rule::next_op => StepOp::Next,
                        Rule::s_prev_op => StepOp::StrongPrev,
                        Rule::s_next_op => StepOp::StrongNext,
                        Rule::rise_op => StepOp::Rise,
                        _ => StepOp::Fall,
                    };
                    Formula::Step { op, body: Box::new(f), op_span: start, span }
                }
                other => unreachable!("grammar guarantees a prefix operator, found {other:?}"),
            };
        }
        Ok((f, depth))
    }

    /// `G`/`F`/`U` header: keyword, optional interval, optional deadline.
    fn temporal(&self, pair: Pair<'_, Rule>) -> Result<Temporal> {
        let mut temporal = Temporal { interval: None, deadline: None, op_span: self.span(&pair) };
        for p in inner(pair) {
            match p.as_rule() {
                Rule::interval => {
                    let span = self.span(&p);
                    let mut it = bound_pairs(p);
                    let lo = self.bound(&mut it)?;
                    let hi = self.bound(&mut it)?;
                    temporal.interval = Some(Interval { lo, hi, span });
                }
                Rule::deadline => temporal.deadline = Some(self.bound(&mut bound_pairs(p))?),
                _ => temporal.op_span = self.span(&p),
            }
        }
        Ok(temporal)
    }

    /// Lowers one bound, `expr unit?`, from the front of an interval's or deadline's pairs.
    fn bound<'i, I: Iterator<Item = Pair<'i, Rule>>>(&self, it: &mut std::iter::Peekable<I>) -> Result<Bound> {
        let value = self.arith(it)?;
        let mut span = value.span();
        let unit = it.next_if(|p| p.as_rule() == Rule::unit).map(|u| {
            span = span.to(self.span(&u));
            match u.as_str() {
                "ms" => Unit::Ms,
                "us" => Unit::Us,
                "ns" => Unit::Ns,
                _ => Unit::S,
            }
        });
        Ok(Bound { value, unit, span })
    }

    fn primary(&self, pair: Pair<'_, Rule>) -> Result<(Formula, usize)> {
        let span = self.span(&pair);
        Ok(match pair.as_rule() {
            Rule::kw_true => (Formula::True(span), 1),
            Rule::kw_false => (Formula::False(span), 1),
            Rule::region_pred => {
                let mut it = inner(pair);
                let negated = next(&mut it, "`in` or `out`").as_rule() == Rule::kw_out;
                let region = self.ident(next(&mut it, "a region name"));
                (Formula::Region { negated, region, span }, 1)
            }
            Rule::comparison => {
                let mut it = pair.into_inner().peekable();
                let lhs = self.arith(&mut it)?;
                let op_pair = next(&mut it, "a comparison operator");
                let op_span = self.span(&op_pair);
                let op = match op_pair.as_str() {
                    "<" => Comparison::Lt,
                    "<=" => Comparison::Le,
                    ">" => Comparison::Gt,
                    ">=" => Comparison::Ge,
                    "==" => Comparison::Eq,
                    "!=" | "!==" => Comparison::Ne,
                    other => unreachable!("grammar guarantees a comparison, found {other}"),
                };
                let rhs = self.arith(&mut it)?;
                (Formula::Compare { lhs, op, rhs, op_span, span }, 1)
            }
            Rule::paren_formula => {
                let (f, depth) = self.formula(next(&mut inner(pair), "a formula"))?;
                (Formula::Paren(Box::new(f), span), depth)
            }
            Rule::formula_ref => (Formula::Ref(self.ident(pair)), 1),
            other => unreachable!("grammar guarantees a primary formula, found {other:?}"),
        })
    }
}

/// `first op₁ e₁ op₂ e₂ …` as one chain, spanning its operands; `first` itself if `rest` is empty.
fn chain(first: Expr, rest: Vec<(ArithOp, Expr)>) -> Expr {
    match rest.last() {
        None => first,
        Some((_, last)) => {
            let span = first.span().to(last.span());
            Expr::Chain { first: Box::new(first), rest, span }
        }
    }
}

/// Which bytes of `text` the grammar's implicit skip can consume: `WHITESPACE` (blank, tab, CR,
/// LF, the three bytes of a BOM) and the file's `comments` (as found by [`super::comments`]).
pub(super) fn junk_map(text: &str, comments: &[Comment]) -> Vec<bool> {
    let mut junk: Vec<bool> = text.bytes().map(|b| matches!(b, b' ' | b'\t' | b'\r' | b'\n')).collect();
    for (at, _) in text.match_indices('\u{FEFF}') {
        junk[at..at + '\u{FEFF}'.len_utf8()].fill(true);
    }
    for comment in comments {
        junk[comment.span.range()].fill(true);
    }
    junk
}

// ---- pest errors → SyntaxError ---------------------------------------------------------------

/// pest's error on the piece of `text` that starts at `base`, in `text`'s offsets.
fn convert_error(file: FileId, text: &str, base: usize, error: pest::error::Error<Rule>) -> SyntaxError {
    use pest::error::{ErrorVariant, InputLocation};
    let at = match error.location {
        InputLocation::Pos(p) => p,
        InputLocation::Span((s, _)) => s,
    };
    let at = (base + at).min(text.len());
    let found = found_token(&text[at..]);
    let end = at + found.as_ref().map_or(0, |f| f.len());
    let span = Span::new(file, at, end);
    match error.variant {
        ErrorVariant::ParsingError { positives, .. } => {
            // An attempt at `true` means a formula could start here, one at a unary minus that an
            // expression could: the other ways to start one (`(`, a name, `in(…)`, …) are said
            // as that, not listed one by one — `operand` and `factor` are silent rules, so pest
            // reports their alternatives.
            let operand_start = positives.contains(&Rule::kw_true);
            let factor_start = positives.contains(&Rule::neg);
            let mut expected: Vec<String> = positives
                .iter()
                .map(|&r| match r {
                    r if operand_start && starts_operand(r) => FORMULA,
                    r if factor_start && starts_factor(r) => EXPRESSION,
                    r => describe(r),
                })
                .map(str::to_string)
                .collect();
            if expected.iter().any(|e| e == ITEM) {
                expected.retain(|e| e != END_OF_FILE);
            }
            expected.sort();
            expected.dedup();
            let unclosed = if expected.iter().any(|e| e == "`}`") { unclosed_brace(file, text, base, at) } else { None };
            SyntaxError::Unexpected { span, expected, found, unclosed }
        }
        // The only custom error pest raises is the call limit.
        ErrorVariant::CustomError { .. } => SyntaxError::TooDeep { span: Span::new(file, base, base), limit: 0 },
    }
}

/// The innermost `{` of `text[base..at]` without its `}` (comments skipped; the language has no
/// string literals; `base` is never inside a comment).
fn unclosed_brace(file: FileId, text: &str, base: usize, at: usize) -> Option<Span> {
    let piece = &text[base..at];
    let comments = super::comments(file, piece);
    let mut in_comment = vec![false; piece.len()];
    for c in &comments {
        in_comment[c.span.range()].fill(true);
    }
    let mut open = Vec::new();
    for (i, b) in piece.bytes().enumerate() {
        if in_comment[i] {
            continue;
        }
        match b {
            b'{' => open.push(i),
            b'}' => {
                open.pop();
            }
            _ => {}
        }
    }
    open.last().map(|&i| Span::new(file, base + i, base + i + 1))
}

/// The token-like text at the start of `rest`, for "found …" (None at end of file).
fn found_token(rest: &str) -> Option<String> {
    let mut chars = rest.char_indices();
    let (_, first) = chars.next()?;
    let len = if first.is_alphanumeric() || first == '_' || first == '.' {
        rest.find(|c: char| !(c.is_alphanumeric() || c == '_' || c == '.')).unwrap_or(rest.len())
    } else {
        first.len_utf8()
    };
    let len = len.min(40);
    let mut end = len;
    while !rest.is_char_boundary(end) {
        end -= 1;
    }
    Some(rest[..end].to_string())
}

/// Rules attempted where an expression starts (the alternatives of the silent `factor`).
fn starts_factor(rule: Rule) -> bool {
    matches!(rule, Rule::neg | Rule::number | Rule::ident | Rule::lparen | Rule::expr | Rule::call_expr | Rule::callee)
}

/// Rules attempted where a formula's operand starts (the alternatives of the silent `operand`).
fn starts_operand(rule: Rule) -> bool {
    starts_factor(rule)
        || matches!(
            rule,
            Rule::not_op
                | Rule::always_op
                | Rule::eventually_op
                | Rule::once_op
                | Rule::historically_op
                | Rule::prev_op
                | Rule::next_op
                | Rule::s_prev_op
                | Rule::s_next_op
                | Rule::rise_op
                | Rule::fall_op
                | Rule::kw_once
                | Rule::kw_historically
                | Rule::kw_o
                | Rule::kw_h
                | Rule::kw_prev
                | Rule::kw_next
                | Rule::kw_s_prev
                | Rule::kw_s_next
                | Rule::kw_rise
                | Rule::kw_fall
                | Rule::kw_not
                | Rule::kw_g
                | Rule::kw_always
                | Rule::kw_f
                | Rule::kw_eventually
                | Rule::kw_true
                | Rule::kw_false
                | Rule::region_pred
                | Rule::kw_in
                | Rule::kw_out
                | Rule::comparison
                | Rule::paren_formula
                | Rule::formula_ref
        )
}

const FORMULA: &str = "a formula";
const EXPRESSION: &str = "an expression";
const ITEM: &str = "an item (`plant`, `region`, `obstacle`, `signal`, `param`, `let`, `spec`, or a settings block)";
const END_OF_FILE: &str = "end of file";

/// How a grammar rule reads in an "expected …" message.
fn describe(rule: Rule) -> &'static str {
    match rule {
        Rule::EOI => END_OF_FILE,
        Rule::plant
        | Rule::setting
        | Rule::setting_kw
        | Rule::region
        | Rule::obstacle
        | Rule::signal_decl
        | Rule::param_decl
        | Rule::let_decl
        | Rule::spec_decl
        | Rule::kw_plant
        | Rule::kw_region
        | Rule::kw_obstacle
        | Rule::kw_signal
        | Rule::kw_param
        | Rule::kw_let
        | Rule::kw_spec => ITEM,
        Rule::block | Rule::lbrace => "`{`",
        Rule::rbrace => "`}`",
        Rule::entry => "a `key = value` entry",
        Rule::value | Rule::tuple | Rule::list | Rule::call | Rule::arg => "a value",
        Rule::item => ITEM,
        Rule::prefix_op | Rule::primary => "a formula",
        Rule::infix_op => "a binary operator (`&`, `|`, `->`, `<->`, `xor`, `U`, `S`)",
        Rule::atom => "an expression",
        Rule::ident_char => "a name",
        Rule::equals => "`=`",
        Rule::comma => "`,`",
        Rule::colon => "`:`",
        Rule::at => "`@`",
        Rule::lparen | Rule::paren_formula => "`(`",
        Rule::rparen => "`)`",
        Rule::lbracket | Rule::interval => "`[`",
        Rule::rbracket => "`]`",
        Rule::ident | Rule::formula_ref | Rule::label => "a name",
        Rule::number => "a number",
        Rule::expr | Rule::arith | Rule::factor | Rule::neg | Rule::bound | Rule::time | Rule::call_expr | Rule::callee => "an expression",
        Rule::arith_op => "an arithmetic operator",
        Rule::formula
        | Rule::operand
        | Rule::not_op
        | Rule::always_op
        | Rule::eventually_op
        | Rule::kw_true
        | Rule::kw_false
        | Rule::kw_not
        | Rule::kw_always
        | Rule::kw_eventually
        | Rule::kw_g
        | Rule::kw_f
        | Rule::once_op
        | Rule::historically_op
        | Rule::prev_op
        | Rule::next_op
        | Rule::s_prev_op
        | Rule::s_next_op
        | Rule::rise_op
        | Rule::fall_op
        | Rule::kw_once
        | Rule::kw_historically
        | Rule::kw_o
        | Rule::kw_h
        | Rule::kw_prev
        | Rule::kw_next
        | Rule::kw_s_prev
        | Rule::kw_s_next
        | Rule::kw_rise
        | Rule::kw_fall => "a formula",
        Rule::region_pred | Rule::kw_in | Rule::kw_out => "`in(…)` or `out(…)`",
        Rule::comparison => "a comparison",
        Rule::cmp_op => "a comparison operator (`<`, `<=`, `>`, `>=`, `==`, `!=`)",
        Rule::and_op | Rule::kw_and => "`&`",
        Rule::or_op | Rule::kw_or => "`|`",
        Rule::implies_op | Rule::kw_implies => "`->`",
        Rule::until_op | Rule::kw_until | Rule::kw_u => "`U`",
        Rule::since_op | Rule::kw_since | Rule::kw_s => "`S`",
        Rule::iff_op | Rule::kw_iff => "`<->`",
        Rule::xor_op | Rule::kw_xor => "`xor`",
        Rule::deadline => "`@`",
        Rule::unit => "a unit (`s`, `ms`, `us` or `ns`)",
        Rule::file | Rule::formula_text | Rule::keyword | Rule::WHITESPACE | Rule::COMMENT => "a token",
    }
}
