//! The spanned abstract syntax tree: what the file says, before any name is resolved.
//!
//! Produced by [`crate::parse`], consumed by the checker (`ergc::check`) and by the formatter.
//! Conjunctions, disjunctions, sums and products are n-ary, so a file with 200,000 conjuncts
//! is a shallow tree; nesting depth is bounded by the parser.

use serde::Serialize;

use crate::span::Span;

/// A name and where it is written.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Ident {
    /// The name's text.
    pub name: String,
    /// Where it appears.
    pub span: Span,
}

/// A parsed source file.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct SourceFile {
    /// Items in source order.
    pub items: Vec<Item>,
    /// Comments (`// …`), in source order, kept for the formatter.
    pub comments: Vec<Comment>,
}

/// A line comment.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Comment {
    /// The text after `//`, without the line break.
    pub text: String,
    /// The comment, `//` included.
    pub span: Span,
}

/// A top-level item.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Item {
    /// What the item is.
    pub kind: ItemKind,
    /// The whole item.
    pub span: Span,
}

/// The kinds of top-level item.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ItemKind {
    /// `plant KIND { … }`.
    Plant {
        /// The plant kind (`double_integrator`, …).
        kind: Ident,
        /// Its parameters.
        body: Block,
    },
    /// `governor { … }`, `hocbf { … }`, `simulate { … }` or `tune { … }`.
    Setting {
        /// The block keyword.
        keyword: Ident,
        /// Its entries.
        body: Block,
    },
    /// `region NAME = SHAPE` or `obstacle NAME = SHAPE`.
    Region {
        /// `true` for `obstacle`.
        obstacle: bool,
        /// The declared name.
        name: Ident,
        /// The shape constructor.
        shape: Call,
    },
    /// `signal a, b, …`.
    Signal {
        /// The declared signals.
        names: Vec<Ident>,
    },
    /// `param NAME = EXPR`.
    Param {
        /// The declared name.
        name: Ident,
        /// Its value.
        value: Expr,
    },
    /// `let NAME = FORMULA`.
    Let {
        /// The declared name.
        name: Ident,
        /// The formula it stands for.
        formula: Formula,
    },
    /// `spec FORMULA`.
    Spec {
        /// The specification.
        formula: Formula,
    },
}

/// `{ key = value, … }`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Block {
    /// Entries in source order.
    pub entries: Vec<Entry>,
    /// The braces and everything between.
    pub span: Span,
}

/// `key = value` (or `key { … }`, whose value is a [`Value::Block`]).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Entry {
    /// The key.
    pub key: Ident,
    /// The value.
    pub value: Value,
    /// The whole entry.
    pub span: Span,
}

/// A setting value.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Value {
    /// A number expression, or a bare word such as `exact` (an [`Expr::Name`]).
    Expr(Expr),
    /// A number with a time unit (`10ms`, `20 s`): allowed where the setting is a time.
    Time(Bound),
    /// `(v, v, …)`, two or more elements.
    Tuple(Vec<Value>, Span),
    /// `[v, …]`.
    List(Vec<Value>, Span),
    /// `{ … }`.
    Block(Block),
    /// `name(args…)`.
    Call(Call),
}

impl Value {
    /// Where the value is written.
    pub fn span(&self) -> Span {
        match self {
            Value::Expr(e) => e.span(),
            Value::Time(b) => b.span,
            Value::Tuple(_, s) | Value::List(_, s) => *s,
            Value::Block(b) => b.span,
            Value::Call(c) => c.span,
        }
    }
}

/// `name(arg, …)`: a shape constructor.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Call {
    /// The constructor's name (`circle`, `ball`, `box`, `polygon`).
    pub name: Ident,
    /// Its arguments, in the order written.
    pub args: Vec<Arg>,
    /// The whole call.
    pub span: Span,
}

/// One argument of a [`Call`]: `value`, or `label = value` (`radius = 0.6`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Arg {
    /// The name written before `=`, if any (the checker knows which names a shape takes).
    pub label: Option<Ident>,
    /// The value.
    pub value: Value,
}

impl Arg {
    /// Where the argument is written (its label included).
    pub fn span(&self) -> Span {
        match &self.label {
            Some(l) => l.span.to(self.value.span()),
            None => self.value.span(),
        }
    }
}

/// Binary arithmetic operators.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum ArithOp {
    /// `+`
    #[serde(rename = "+")]
    Add,
    /// `-`
    #[serde(rename = "-")]
    Sub,
    /// `*`
    #[serde(rename = "*")]
    Mul,
    /// `/`
    #[serde(rename = "/")]
    Div,
}

impl ArithOp {
    /// Whether the operator binds tighter than `+`/`-` (`*`, `/`): the one rule of arithmetic
    /// precedence, used by the parser to group chains and by the printer to parenthesise.
    pub fn is_product(self) -> bool {
        matches!(self, ArithOp::Mul | ArithOp::Div)
    }
}

/// An arithmetic expression over numbers, params and signals.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Expr {
    /// A finite literal.
    Number(f64, Span),
    /// A name: a param, a signal, or a bare word.
    Name(Ident),
    /// `-e`.
    Neg(Box<Expr>, Span),
    /// `e₀ op₁ e₁ op₂ e₂ …`, all operators of one precedence level (`+ -` or `* /`),
    /// evaluated left to right.
    Chain {
        /// The first operand.
        first: Box<Expr>,
        /// The following operators and operands.
        rest: Vec<(ArithOp, Expr)>,
        /// The whole chain.
        span: Span,
    },
    /// `( e )`, kept so spans and the formatter see the parentheses.
    Paren(Box<Expr>, Span),
    /// `name(e)`: a function of one expression (`abs`); the checker resolves the name.
    Call {
        /// The function's name.
        name: Ident,
        /// Its argument.
        arg: Box<Expr>,
        /// The whole call.
        span: Span,
    },
}

impl Expr {
    /// Where the expression is written.
    pub fn span(&self) -> Span {
        match self {
            Expr::Number(_, s) | Expr::Neg(_, s) | Expr::Paren(_, s) => *s,
            Expr::Name(i) => i.span,
            Expr::Chain { span, .. } | Expr::Call { span, .. } => *span,
        }
    }
}

/// Comparison operators.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Comparison {
    /// `<`
    #[serde(rename = "<")]
    Lt,
    /// `<=`
    #[serde(rename = "<=")]
    Le,
    /// `>`
    #[serde(rename = ">")]
    Gt,
    /// `>=`
    #[serde(rename = ">=")]
    Ge,
    /// `==`
    #[serde(rename = "==")]
    Eq,
    /// `!=` (also written `!==`, rtamt's spelling)
    #[serde(rename = "!=")]
    Ne,
}

/// A time unit on an interval bound or a time setting.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Unit {
    /// Seconds (the default).
    S,
    /// Milliseconds.
    Ms,
    /// Microseconds (`us`).
    Us,
    /// Nanoseconds.
    Ns,
}

impl Unit {
    /// Seconds per unit.
    pub fn seconds(self) -> f64 {
        match self {
            Unit::S => 1.0,
            Unit::Ms => 1e-3,
            Unit::Us => 1e-6,
            Unit::Ns => 1e-9,
        }
    }

    /// The unit as written.
    pub fn as_str(self) -> &'static str {
        match self {
            Unit::S => "s",
            Unit::Ms => "ms",
            Unit::Us => "us",
            Unit::Ns => "ns",
        }
    }
}

/// An interval bound or deadline: a number expression and an optional unit.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Bound {
    /// The number.
    pub value: Expr,
    /// The unit, if written.
    pub unit: Option<Unit>,
    /// The whole bound.
    pub span: Span,
}

/// A time window `[lo, hi]`.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Interval {
    /// Lower bound.
    pub lo: Bound,
    /// Upper bound.
    pub hi: Bound,
    /// The brackets and everything between.
    pub span: Span,
}

/// A temporal operator's header: the operator token, its window and deadline.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Temporal {
    /// The window; `None` for an unbounded operator.
    pub interval: Option<Interval>,
    /// The deadline t* (`@ t`), for `F` and `U` only.
    pub deadline: Option<Bound>,
    /// The operator token (`G`, `always`, …).
    pub op_span: Span,
}

/// An STL formula as written.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Formula {
    /// `true`.
    True(Span),
    /// `false`.
    False(Span),
    /// `in(R)` or, when `negated`, `out(R)`.
    Region {
        /// `true` for `out`.
        negated: bool,
        /// The region's name.
        region: Ident,
        /// The whole predicate.
        span: Span,
    },
    /// `lhs op rhs`.
    Compare {
        /// Left side.
        lhs: Expr,
        /// The comparison.
        op: Comparison,
        /// Right side.
        rhs: Expr,
        /// The operator token.
        op_span: Span,
        /// The whole comparison.
        span: Span,
    },
    /// A reference to a `let`.
    Ref(Ident),
    /// `!φ`.
    Not {
        /// φ.
        body: Box<Formula>,
        /// The `!` token.
        op_span: Span,
        /// The whole formula.
        span: Span,
    },
    /// `φ₁ & φ₂ & …` (flattened, ≥ 2 operands).
    And {
        /// The operands.
        operands: Vec<Formula>,
        /// The operator tokens, one fewer than the operands.
        op_spans: Vec<Span>,
        /// The whole formula.
        span: Span,
    },
    /// `φ₁ | φ₂ | …` (flattened, ≥ 2 operands).
    Or {
        /// The operands.
        operands: Vec<Formula>,
        /// The operator tokens.
        op_spans: Vec<Span>,
        /// The whole formula.
        span: Span,
    },
    /// `φ -> ψ`.
    Implies {
        /// φ.
        lhs: Box<Formula>,
        /// ψ.
        rhs: Box<Formula>,
        /// The `->` token.
        op_span: Span,
        /// The whole formula.
        span: Span,
    },
    /// `G[a,b] φ`.
    Always {
        /// Operator, window.
        temporal: Temporal,
        /// φ.
        body: Box<Formula>,
        /// The whole formula.
        span: Span,
    },
    /// `F[a,b] φ`.
    Eventually {
        /// Operator, window, deadline.
        temporal: Temporal,
        /// φ.
        body: Box<Formula>,
        /// The whole formula.
        span: Span,
    },
    /// `φ U[a,b] ψ`.
    Until {
        /// Operator, window, deadline.
        temporal: Temporal,
        /// φ.
        lhs: Box<Formula>,
        /// ψ.
        rhs: Box<Formula>,
        /// The whole formula.
        span: Span,
    },
    /// `O[a,b] φ` (`once`, past time).
    Once {
        /// Operator and window.
        temporal: Temporal,
        /// φ.
        body: Box<Formula>,
        /// The whole formula.
        span: Span,
    },
    /// `H[a,b] φ` (`historically`, past time).
    Historically {
        /// Operator and window.
        temporal: Temporal,
        /// φ.
        body: Box<Formula>,
        /// The whole formula.
        span: Span,
    },
    /// `φ S[a,b] ψ` (`since`, past time).
    Since {
        /// Operator and window.
        temporal: Temporal,
        /// φ.
        lhs: Box<Formula>,
        /// ψ.
        rhs: Box<Formula>,
        /// The whole formula.
        span: Span,
    },
    /// `prev φ`, `next φ`, `rise φ`, `fall φ`: operators over neighbouring samples.
    Step {
        /// Which one.
        op: StepOp,
        /// φ.
        body: Box<Formula>,
        /// The operator token.
        op_span: Span,
        /// The whole formula.
        span: Span,
    },
    /// `φ <-> ψ` (`iff`).
    Iff {
        /// φ.
        lhs: Box<Formula>,
        /// ψ.
        rhs: Box<Formula>,
        /// The operator token.
        op_span: Span,
        /// The whole formula.
        span: Span,
    },
    /// `φ xor ψ`.
    Xor {
        /// φ.
        lhs: Box<Formula>,
        /// ψ.
        rhs: Box<Formula>,
        /// The operator token.
        op_span: Span,
        /// The whole formula.
        span: Span,
    },
    /// `( φ )`, kept so the formatter can keep the user's grouping.
    Paren(Box<Formula>, Span),
}

/// The operators over neighbouring samples.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StepOp {
    /// `prev φ`: φ at the previous sample.
    Prev,
    /// `next φ`: φ at the next sample.
    Next,
    /// `s_prev φ` (rtamt's strong previous): φ at the previous sample, false (`−∞`) at the first.
    StrongPrev,
    /// `s_next φ` (rtamt's strong next): φ at the next sample, false (`−∞`) at the last.
    StrongNext,
    /// `rise φ`: φ now and not at the previous sample.
    Rise,
    /// `fall φ`: not φ now and φ at the previous sample.
    Fall,
}

impl StepOp {
    /// The keyword.
    pub fn as_str(self) -> &'static str {
        match self {
            StepOp::Prev => "prev",
            StepOp::Next => "next",
            StepOp::StrongPrev => "s_prev",
            StepOp::StrongNext => "s_next",
            StepOp::Rise => "rise",
            StepOp::Fall => "fall",
        }
    }
}

/// How tightly a formula binds, loosest first: the one precedence table of the language
/// (docs/language.md §8.2). The parser groups infix operators by it and the printer puts
/// parentheses exactly where a sub-formula is looser than its place needs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
pub enum Precedence {
    /// `xor` (left-associative).
    Xor,
    /// `<->` (left-associative).
    Iff,
    /// `->` (right-associative).
    Implies,
    /// `|`.
    Or,
    /// `&`.
    And,
    /// `U`, `S` (right-associative).
    Until,
    /// `!`, `G`, `F`, `O`, `H`, `prev`, `next`, `rise`, `fall`.
    Prefix,
    /// Predicates, references, parentheses.
    Atom,
}

/// The infix formula operators.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum InfixOp {
    /// `xor`.
    Xor,
    /// `<->`.
    Iff,
    /// `->`.
    Implies,
    /// `|`.
    Or,
    /// `&`.
    And,
    /// `U`.
    Until,
    /// `S`.
    Since,
}

impl InfixOp {
    /// The operator's level in [`Precedence`].
    pub fn precedence(self) -> Precedence {
        match self {
            InfixOp::Xor => Precedence::Xor,
            InfixOp::Iff => Precedence::Iff,
            InfixOp::Implies => Precedence::Implies,
            InfixOp::Or => Precedence::Or,
            InfixOp::And => Precedence::And,
            InfixOp::Until | InfixOp::Since => Precedence::Until,
        }
    }

    /// `a op b op c` groups as `a op (b op c)` (`->`, `U`, `S`) rather than `(a op b) op c`.
    pub fn right_assoc(self) -> bool {
        matches!(self, InfixOp::Implies | InfixOp::Until | InfixOp::Since)
    }
}

impl Formula {
    /// How tightly the formula binds where it is written.
    pub fn precedence(&self) -> Precedence {
        match self {
            Formula::Implies { .. } => InfixOp::Implies.precedence(),
            Formula::Or { .. } => InfixOp::Or.precedence(),
            Formula::And { .. } => InfixOp::And.precedence(),
            Formula::Until { .. } | Formula::Since { .. } => InfixOp::Until.precedence(),
            Formula::Iff { .. } => InfixOp::Iff.precedence(),
            Formula::Xor { .. } => InfixOp::Xor.precedence(),
            Formula::Not { .. }
            | Formula::Always { .. }
            | Formula::Eventually { .. }
            | Formula::Once { .. }
            | Formula::Historically { .. }
            | Formula::Step { .. } => Precedence::Prefix,
            Formula::True(_)
            | Formula::False(_)
            | Formula::Region { .. }
            | Formula::Compare { .. }
            | Formula::Ref(_)
            | Formula::Paren(..) => Precedence::Atom,
        }
    }

    /// Where the formula is written.
    pub fn span(&self) -> Span {
        match self {
            Formula::True(s) | Formula::False(s) | Formula::Paren(_, s) => *s,
            Formula::Ref(i) => i.span,
            Formula::Region { span, .. }
            | Formula::Compare { span, .. }
            | Formula::Not { span, .. }
            | Formula::And { span, .. }
            | Formula::Or { span, .. }
            | Formula::Implies { span, .. }
            | Formula::Always { span, .. }
            | Formula::Eventually { span, .. }
            | Formula::Until { span, .. }
            | Formula::Once { span, .. }
            | Formula::Historically { span, .. }
            | Formula::Since { span, .. }
            | Formula::Step { span, .. }
            | Formula::Iff { span, .. }
            | Formula::Xor { span, .. } => *span,
        }
    }

    /// The formula with any enclosing parentheses removed.
    pub fn unparen(&self) -> &Formula {
        let mut f = self;
        while let Formula::Paren(inner, _) = f {
            f = inner;
        }
        f
    }
}
