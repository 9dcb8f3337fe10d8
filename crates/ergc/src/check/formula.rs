//! Formulas: name resolution, affine predicates, intervals and the fragment kinds.

use std::collections::{BTreeMap, HashMap, HashSet};

use super::error::{CheckError, Sort};
use super::typed::{Affine, FormulaId, FormulaNode, Formulas, Interval, Kind, Op, RegionId, SignalId};
use super::values::{did_you_mean, Numbers};
use crate::span::Span;
use crate::syntax::ast::{self, ArithOp, Bound, Expr, Formula, Temporal, Unit};
use crate::time::tolerance;

/// A declared name.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Decl {
    pub sort: Sort,
    pub span: Span,
}

/// Lowers AST formulas into the typed arena.
pub(crate) struct Lowering<'a> {
    pub numbers: &'a Numbers<'a>,
    pub decls: &'a HashMap<String, Decl>,
    pub signals: &'a HashMap<String, SignalId>,
    pub regions: &'a HashMap<String, (RegionId, bool)>,
    pub has_position: bool,
    /// `let`s defined so far, with their node and definition span.
    pub lets: HashMap<String, (FormulaId, Span)>,
    /// `let`s declared anywhere (to tell "used before definition" from "unknown").
    pub all_lets: HashMap<String, Span>,
    /// `let`s whose own formula had errors (reported there); uses of them say nothing new.
    pub failed_lets: HashSet<String>,
    pub formulas: Formulas,
    pub used_regions: Vec<bool>,
}

impl Lowering<'_> {
    fn push(&mut self, op: Op, kind: Kind, span: Span) -> FormulaId {
        self.formulas.push(FormulaNode { op, kind, span })
    }

    fn kind(&self, id: FormulaId) -> Kind {
        self.formulas.node(id).kind
    }

    fn is_atomic(&self, id: FormulaId) -> bool {
        matches!(self.formulas.node(id).op, Op::True | Op::False | Op::Compare { .. } | Op::Region { .. })
    }

    /// Lowers `f`, reporting every problem; `None` if any part failed.
    pub fn lower(&mut self, f: &Formula, problems: &mut Vec<CheckError>) -> Option<FormulaId> {
        match f {
            Formula::True(s) => Some(self.push(Op::True, Kind::State, *s)),
            Formula::False(s) => Some(self.push(Op::False, Kind::State, *s)),
            Formula::Paren(inner, _) => self.lower(inner, problems),
            Formula::Ref(id) => {
                if let Some((node, _)) = self.lets.get(&id.name) {
                    return Some(*node);
                }
                if self.failed_lets.contains(&id.name) {
                    return None;
                }
                if let Some(def) = self.all_lets.get(&id.name) {
                    problems.push(CheckError::LetBeforeDefinition { span: id.span, name: id.name.clone(), definition: *def });
                    return None;
                }
                self.unknown_or_wrong(id, Sort::Let, problems);
                None
            }
            Formula::Region { negated, region, span } => {
                let Some(&(rid, _)) = self.regions.get(&region.name) else {
                    // A declared region whose shape had errors was reported already.
                    if !self.decls.get(&region.name).is_some_and(|d| d.sort == Sort::Region) {
                        self.unknown_or_wrong(region, Sort::Region, problems);
                    }
                    return None;
                };
                self.used_regions[rid] = true;
                if !self.has_position {
                    problems.push(CheckError::NoPosition { span: *span });
                    return None;
                }
                Some(self.push(Op::Region { region: rid, negated: *negated }, Kind::State, *span))
            }
            Formula::Compare { lhs, op, rhs, span, .. } => {
                let l = self.affine(lhs, problems);
                let r = self.affine(rhs, problems);
                let (l, r) = (l?, r?);
                let diff = l.sub(&r).into_affine();
                Some(self.push(Op::Compare { diff, op: *op }, Kind::State, *span))
            }
            Formula::Not { body, span, .. } => {
                let b = self.lower(body, problems)?;
                let kind = if self.is_atomic(b) { Kind::State } else { Kind::MonitorOnly };
                Some(self.push(Op::Not(b), kind, *span))
            }
            Formula::And { operands, span, .. } | Formula::Or { operands, span, .. } => {
                let is_and = matches!(f, Formula::And { .. });
                let mut ids = Vec::with_capacity(operands.len());
                let mut ok = true;
                for o in operands {
                    match self.lower(o, problems) {
                        Some(id) => ids.push(id),
                        None => ok = false,
                    }
                }
                if !ok {
                    return None;
                }
                // Flatten nested conjunctions (from parentheses or lets): ∧ is associative.
                let mut flat = Vec::with_capacity(ids.len());
                for id in ids {
                    match (&self.formulas.node(id).op, is_and) {
                        (Op::And(children), true) | (Op::Or(children), false) => flat.extend(children.iter().copied()),
                        _ => flat.push(id),
                    }
                }
                let kind = if !is_and {
                    Kind::MonitorOnly
                } else {
                    let kinds: Vec<Kind> = flat.iter().map(|&c| self.kind(c)).collect();
                    if kinds.iter().all(|k| *k == Kind::State) {
                        Kind::State
                    } else if kinds.iter().all(|k| *k == Kind::Task) {
                        Kind::Task
                    } else {
                        Kind::MonitorOnly
                    }
                };
                let op = if is_and { Op::And(flat) } else { Op::Or(flat) };
                Some(self.push(op, kind, *span))
            }
            Formula::Implies { lhs, rhs, span, .. } => {
                let l = self.lower(lhs, problems);
                let r = self.lower(rhs, problems);
                Some(self.push(Op::Implies(l?, r?), Kind::MonitorOnly, *span))
            }
            Formula::Always { temporal, body, span } => {
                let interval = self.interval(temporal, problems);
                let b = self.lower(body, problems)?;
                let interval = interval?;
                let kind = self.temporal_kind(&[b]);
                Some(self.push(Op::Always { interval, body: b }, kind, *span))
            }
            Formula::Eventually { temporal, body, span } => {
                let interval = self.interval(temporal, problems);
                let deadline = self.deadline(temporal, interval, problems);
                let b = self.lower(body, problems)?;
                let (interval, deadline) = (interval?, deadline?);
                let kind = self.temporal_kind(&[b]);
                Some(self.push(Op::Eventually { interval, body: b, deadline }, kind, *span))
            }
            Formula::Until { temporal, lhs, rhs, span } => {
                let interval = self.interval(temporal, problems);
                let deadline = self.deadline(temporal, interval, problems);
                let l = self.lower(lhs, problems);
                let r = self.lower(rhs, problems);
                let (l, r, interval, deadline) = (l?, r?, interval?, deadline?);
                let kind = self.temporal_kind(&[l, r]);
                Some(self.push(Op::Until { interval, lhs: l, rhs: r, deadline }, kind, *span))
            }
            // Past time, neighbouring samples, ↔ and ⊕: monitoring only (docs/language.md §9).
            Formula::Once { temporal, body, span } | Formula::Historically { temporal, body, span } => {
                let interval = self.interval(temporal, problems);
                let b = self.lower(body, problems)?;
                let interval = interval?;
                let op =
                    if matches!(f, Formula::Once { .. }) { Op::Once { interval, body: b } } else { Op::Historically { interval, body: b } };
                Some(self.push(op, Kind::MonitorOnly, *span))
            }
            Formula::Since { temporal, lhs, rhs, span } => {
                let interval = self.interval(temporal, problems);
                let l = self.lower(lhs, problems);
                let r = self.lower(rhs, problems);
                let (l, r, interval) = (l?, r?, interval?);
                Some(self.push(Op::Since { interval, lhs: l, rhs: r }, Kind::MonitorOnly, *span))
            }
            Formula::Step { op, body, span, .. } => {
                let b = self.lower(body, problems)?;
                let op = match op {
                    ast::StepOp::Prev => Op::Prev(b),
                    ast::StepOp::Next => Op::Next(b),
                    // rtamt's strong forms: `¬prev ¬φ` and `¬next ¬φ`, φ where the neighbour
                    // exists and −∞ (false) where it does not (docs/semantics.md).
                    ast::StepOp::StrongPrev | ast::StepOp::StrongNext => {
                        let not_b = self.push(Op::Not(b), Kind::MonitorOnly, *span);
                        let step = if *op == ast::StepOp::StrongPrev { Op::Prev(not_b) } else { Op::Next(not_b) };
                        let step = self.push(step, Kind::MonitorOnly, *span);
                        Op::Not(step)
                    }
                    ast::StepOp::Rise => Op::Rise(b),
                    ast::StepOp::Fall => Op::Fall(b),
                };
                Some(self.push(op, Kind::MonitorOnly, *span))
            }
            Formula::Iff { lhs, rhs, span, .. } | Formula::Xor { lhs, rhs, span, .. } => {
                let l = self.lower(lhs, problems);
                let r = self.lower(rhs, problems);
                let (l, r) = (l?, r?);
                let op = if matches!(f, Formula::Iff { .. }) { Op::Iff(l, r) } else { Op::Xor(l, r) };
                Some(self.push(op, Kind::MonitorOnly, *span))
            }
        }
    }

    fn temporal_kind(&self, bodies: &[FormulaId]) -> Kind {
        if bodies.iter().all(|b| self.kind(*b) == Kind::State) {
            Kind::Task
        } else {
            Kind::MonitorOnly
        }
    }

    fn unknown_or_wrong(&mut self, id: &ast::Ident, expected: Sort, problems: &mut Vec<CheckError>) {
        if let Some(decl) = self.decls.get(&id.name) {
            self.mark_region_used(&id.name);
            problems.push(CheckError::WrongSort { span: id.span, name: id.name.clone(), expected, found: decl.sort, declared: decl.span });
        } else {
            let candidates = did_you_mean(&id.name, self.decls.iter().filter(|(_, d)| d.sort == expected).map(|(k, _)| k.as_str()));
            problems.push(CheckError::UnknownName { span: id.span, name: id.name.clone(), expected, candidates });
        }
    }

    /// A region named in a formula, even with the wrong sort, is not "never used" (W0201): the
    /// error about the use says what is wrong.
    fn mark_region_used(&mut self, name: &str) {
        if let Some(&(rid, _)) = self.regions.get(name) {
            self.used_regions[rid] = true;
        }
    }

    /// A bound in seconds.
    pub fn seconds(&self, b: &Bound, problems: &mut Vec<CheckError>) -> Option<f64> {
        let v = self.numbers.eval(&b.value, problems)?;
        Some(match b.unit {
            Some(Unit::Ms) => v / 1000.0,
            Some(Unit::Us) => v / 1e6,
            Some(Unit::Ns) => v / 1e9,
            Some(Unit::S) | None => v,
        })
    }

    /// Whether the bound is the word `inf` (and no `param` of that name exists): an upper bound
    /// of `+∞`, so that `[a, inf]` reads as rtamt users write an unbounded window.
    fn is_inf(&self, b: &Bound) -> bool {
        let mut e = &b.value;
        while let Expr::Paren(inner, _) = e {
            e = inner;
        }
        matches!(e, Expr::Name(id) if id.name == "inf" && !self.numbers.params.contains_key("inf") && !self.decls.contains_key("inf"))
    }

    fn interval(&self, t: &Temporal, problems: &mut Vec<CheckError>) -> Option<Interval> {
        let Some(i) = &t.interval else {
            return Some(Interval { lo: 0.0, hi: f64::INFINITY });
        };
        if self.is_inf(&i.lo) {
            problems.push(CheckError::BadInterval { span: i.span, lo: f64::INFINITY, hi: f64::INFINITY });
            return None;
        }
        let lo = self.seconds(&i.lo, problems);
        let hi = if self.is_inf(&i.hi) { Some(f64::INFINITY) } else { self.seconds(&i.hi, problems) };
        let (lo, hi) = (lo?, hi?);
        if lo < 0.0 || lo > hi {
            problems.push(CheckError::BadInterval { span: i.span, lo, hi });
            return None;
        }
        Some(Interval { lo, hi })
    }

    fn deadline(&self, t: &Temporal, interval: Option<Interval>, problems: &mut Vec<CheckError>) -> Option<Option<f64>> {
        let Some(b) = &t.deadline else {
            return Some(None);
        };
        let d = self.seconds(b, problems)?;
        if let Some(i) = interval {
            let tol = tolerance(d);
            if d < i.lo - tol || d > i.hi + tol {
                problems.push(CheckError::BadDeadline { span: b.span, deadline: d, lo: i.lo, hi: i.hi });
                return None;
            }
        }
        Some(Some(d))
    }

    /// The expression as an affine function of signals.
    fn affine(&mut self, e: &Expr, problems: &mut Vec<CheckError>) -> Option<Lin> {
        Some(match e {
            Expr::Number(v, _) => Lin::constant(*v),
            Expr::Name(id) => {
                if let Some(v) = self.numbers.params.get(&id.name) {
                    Lin::constant(*v)
                } else if let Some(s) = self.signals.get(&id.name) {
                    let mut terms = BTreeMap::new();
                    terms.insert(*s, 1.0);
                    Lin { terms, abs: Vec::new(), constant: 0.0 }
                } else if let Some(decl) = self.decls.get(&id.name).copied() {
                    // A `signal` beside a plant (E0215) and a param whose value failed were
                    // reported where they are declared.
                    if !matches!(decl.sort, Sort::Signal | Sort::Param) {
                        self.mark_region_used(&id.name);
                        problems.push(CheckError::WrongSort {
                            span: id.span,
                            name: id.name.clone(),
                            expected: Sort::Signal,
                            found: decl.sort,
                            declared: decl.span,
                        });
                    }
                    return None;
                } else {
                    let known = self.signals.keys().map(String::as_str).chain(self.numbers.params.keys().map(String::as_str));
                    problems.push(CheckError::UnknownName {
                        span: id.span,
                        name: id.name.clone(),
                        expected: Sort::Signal,
                        candidates: did_you_mean(&id.name, known),
                    });
                    return None;
                }
            }
            Expr::Neg(inner, _) => self.affine(inner, problems)?.scale(-1.0),
            Expr::Call { name, arg, .. } => {
                let inner = self.affine(arg, problems);
                if !super::values::known_function(name, problems) {
                    return None;
                }
                let inner = inner?;
                if inner.terms.is_empty() && inner.abs.is_empty() {
                    Lin::constant(inner.constant.abs())
                } else {
                    Lin { terms: BTreeMap::new(), abs: vec![(inner.into_affine(), 1.0)], constant: 0.0 }
                }
            }
            Expr::Paren(inner, _) => self.affine(inner, problems)?,
            Expr::Chain { first, rest, .. } => {
                let mut acc = self.affine(first, problems);
                for (op, operand) in rest {
                    let rhs = self.affine(operand, problems);
                    acc = match (acc, rhs) {
                        (Some(a), Some(b)) => combine(*op, a, b, operand.span(), problems),
                        _ => None,
                    };
                }
                let lin = acc?;
                if !lin.constant.is_finite() || lin.terms.values().any(|c| !c.is_finite()) || lin.abs.iter().any(|(_, w)| !w.is_finite()) {
                    problems.push(CheckError::NonFinite { span: e.span() });
                    return None;
                }
                lin
            }
        })
    }
}

fn combine(op: ArithOp, a: Lin, b: Lin, rhs_span: Span, problems: &mut Vec<CheckError>) -> Option<Lin> {
    match op {
        ArithOp::Add => Some(a.add(&b)),
        ArithOp::Sub => Some(a.sub(&b)),
        ArithOp::Mul => {
            if b.is_constant() {
                Some(a.scale(b.constant))
            } else if a.is_constant() {
                Some(b.scale(a.constant))
            } else {
                problems.push(CheckError::NotAffine { span: rhs_span, reason: "a product of two signal expressions".into() });
                None
            }
        }
        ArithOp::Div => {
            if !b.is_constant() {
                problems.push(CheckError::NotAffine { span: rhs_span, reason: "a division by a signal expression".into() });
                None
            } else if b.constant == 0.0 {
                problems.push(CheckError::NonFinite { span: rhs_span });
                None
            } else {
                Some(a.scale(1.0 / b.constant))
            }
        }
    }
}

/// A predicate's function under construction: affine, plus weighted `abs` terms.
#[derive(Clone, Debug)]
struct Lin {
    terms: BTreeMap<SignalId, f64>,
    abs: Vec<(Affine, f64)>,
    constant: f64,
}

impl Lin {
    fn constant(c: f64) -> Self {
        Lin { terms: BTreeMap::new(), abs: Vec::new(), constant: c }
    }

    fn is_constant(&self) -> bool {
        self.terms.is_empty() && self.abs.is_empty()
    }

    fn scale(mut self, k: f64) -> Self {
        self.constant *= k;
        for v in self.terms.values_mut() {
            *v *= k;
        }
        for (_, w) in &mut self.abs {
            *w *= k;
        }
        self
    }

    fn add(mut self, other: &Lin) -> Self {
        self.constant += other.constant;
        for (s, c) in &other.terms {
            *self.terms.entry(*s).or_insert(0.0) += c;
        }
        self.abs.extend(other.abs.iter().cloned());
        self
    }

    fn sub(self, other: &Lin) -> Self {
        self.add(&other.clone().scale(-1.0))
    }

    fn into_affine(self) -> Affine {
        Affine {
            terms: self.terms.into_iter().filter(|(_, c)| *c != 0.0).collect(),
            abs: self.abs.into_iter().filter(|(_, w)| *w != 0.0).collect(),
            constant: self.constant,
        }
    }
}
