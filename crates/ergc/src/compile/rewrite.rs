//! Choices and nested shapes, lowered into the fragment the funnel construction takes
//! (docs/method.md#choices, docs/method.md#dwell-and-patrol-rewrites).
//!
//! The checker accepts a disjunction of tasks, a disjunction of state formulas under a `G` or an
//! `F`, `F[a, b] G[c, d] ψ` (reach and stay) and `G[a, b] F[c, d] ψ` with `c < d` (a patrol).
//! `alternatives` lists the conjunctions of plain tasks (`G`, `F`, `U` over state formulas)
//! that each *imply* the spec as written: one disjunct per choice, `G[t* + c, t* + d] ψ` for a
//! dwell, and a conjunction of `F` windows for a patrol. The compiler orders them by
//! their travel (the planned route through their reach tasks in window order) and
//! takes the first whose verification run needs no slack. The monitor still checks the spec as
//! written: satisfying the alternative satisfies it.

use serde::Serialize;

use super::program::Program;
use crate::check::top_conjuncts;
use crate::check::typed::{CmpOp, FormulaId, FormulaNode, Interval, Kind, Mission, Op};
use crate::span::Span;

/// At most this many alternatives are listed (the product of the conjuncts' options is cut
/// there, in the order the conjuncts and their disjuncts are written).
pub const MAX_ALTERNATIVES: usize = 64;
/// At most this many alternatives are compiled before the compiler settles for the best one
/// found.
pub const MAX_COMPILED: usize = 6;

/// The rule stated in every program with a choice or a rewrite.
pub const RESOLUTION_RULE: &str = "Each alternative implies the spec as written (a chosen disjunct implies its disjunction; \
F[a,b] G[c,d] ψ ⇐ G[t*+c, t*+d] ψ for t* in [a,b]; G[a,b] F[c,d] ψ ⇐ F windows of length (d−c)/2 spaced by (d−c)/2 \
from a+c+(d−c)/2 to the first window start ≥ b+c; docs/method.md#choices). Alternatives are ordered by infeasibility \
(the governor's least travel time over the planned route misses a window end), then by the planned route's length \
through their reach tasks in window order, then by t*; the first whose verification run needs no slack is compiled. \
The monitor checks the spec as written.";

/// What was done to a conjunct of the spec as written.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RewriteKind {
    /// One disjunct of a disjunction was chosen.
    Choice,
    /// `F[a, b] G[c, d] ψ` became `G[t* + c, t* + d] ψ`.
    Dwell,
    /// `G[a, b] F[c, d] ψ` became a conjunction of `F` windows.
    Patrol,
}

impl std::fmt::Display for RewriteKind {
    /// `choice`, `dwell`, `patrol`, as the JSON spells them.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            RewriteKind::Choice => "choice",
            RewriteKind::Dwell => "dwell",
            RewriteKind::Patrol => "patrol",
        })
    }
}

/// One conjunct of the spec as written and the tasks that replace it in an alternative.
#[derive(Clone, Debug, Serialize)]
pub struct Rewrite {
    /// The conjunct as written.
    pub origin: Span,
    /// What was done (a choice and a dwell may both apply).
    pub kinds: Vec<RewriteKind>,
    /// The tasks compiled in its place, in words (`F[0, 25] in(dock_b)`).
    pub tasks: Vec<String>,
    /// Why these: the disjunct chosen, t* and where it came from, the patrol's spacing.
    pub reason: String,
}

/// One alternative the compiler considered.
#[derive(Clone, Debug, Serialize)]
pub struct AlternativeRecord {
    /// Its tasks, in words.
    pub tasks: Vec<String>,
    /// The planned route's length through its reach tasks in window order, m (∞: a stage has
    /// no route).
    #[serde(serialize_with = "serialize_length")]
    pub travel: f64,
    /// Whether the governor's least travel time along that route misses a window end.
    pub too_slow: bool,
    /// What became of it: `verified`, a warning or an error code with its message, or
    /// `not compiled`.
    pub outcome: String,
}

fn serialize_length<S: serde::Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    if v.is_finite() {
        s.serialize_f64(*v)
    } else {
        s.serialize_none()
    }
}

/// How the spec as written was lowered: the program's tasks come from `alternatives[chosen]`.
#[derive(Clone, Debug, Serialize)]
pub struct Resolution {
    /// [`RESOLUTION_RULE`].
    pub rule: String,
    /// The conjuncts rewritten in the chosen alternative.
    pub rewrites: Vec<Rewrite>,
    /// Every alternative, in the order tried.
    pub alternatives: Vec<AlternativeRecord>,
    /// The index of the compiled one in `alternatives`.
    pub chosen: usize,
    /// Why that one: verified, or the best that compiled.
    pub reason: String,
}

/// A plain task of an alternative.
#[derive(Clone, Debug)]
pub(crate) enum Term {
    /// A conjunct of the spec as written, unchanged.
    Keep(FormulaId),
    /// `G[interval] body`.
    Always { interval: Interval, body: FormulaId },
    /// `F[interval] body`.
    Eventually { interval: Interval, body: FormulaId, deadline: Option<f64> },
    /// `F[window] G[dwell] body` before its t* is chosen.
    Dwell { window: Interval, dwell: Interval, body: FormulaId },
}

/// One conjunct's option: its terms and what was done.
#[derive(Clone, Debug)]
struct Option_ {
    terms: Vec<(Term, Span)>,
    notes: Vec<(Span, RewriteKind, String)>,
}

/// A conjunction of plain tasks that implies the spec as written.
#[derive(Clone, Debug)]
pub(crate) struct Alternative {
    pub terms: Vec<(Term, Span)>,
    notes: Vec<(Span, RewriteKind, String)>,
    /// Per dwell term, its t* and where it came from.
    pub dwell_t_star: Vec<(usize, f64, String)>,
    /// See [`AlternativeRecord::travel`].
    pub travel: f64,
    /// See [`AlternativeRecord::too_slow`].
    pub too_slow: bool,
}

/// Whether the spec needs [`alternatives`]: a disjunction or a nested operator anywhere in it.
pub(crate) fn needed(mission: &Mission) -> bool {
    let f = &mission.formulas;
    let mut stack = vec![mission.spec];
    while let Some(id) = stack.pop() {
        let node = f.node(id);
        match &node.op {
            Op::Or(_) => return true,
            Op::Always { body, .. } | Op::Eventually { body, .. } => {
                if matches!(f.node(*body).op, Op::Always { .. } | Op::Eventually { .. } | Op::Or(_)) {
                    return true;
                }
            }
            Op::And(children) if node.kind != Kind::State => stack.extend(children.iter().copied()),
            _ => {}
        }
    }
    false
}

/// The spec's alternatives (each implies it), in the order written, at most [`MAX_ALTERNATIVES`].
/// Their dwells have no t* yet ([`time_alternatives`] chooses it).
fn expand(mission: &Mission) -> Vec<Alternative> {
    let f = &mission.formulas;
    let mut product: Vec<Option_> = vec![Option_ { terms: vec![], notes: vec![] }];
    for c in top_conjuncts(f, mission.spec) {
        let options = conjunct_options(mission, c, f.node(c).span);
        let mut next = Vec::new();
        'outer: for p in &product {
            for o in &options {
                let mut q = p.clone();
                q.terms.extend(o.terms.iter().cloned());
                q.notes.extend(o.notes.iter().cloned());
                next.push(q);
                if next.len() >= MAX_ALTERNATIVES {
                    break 'outer;
                }
            }
        }
        product = next;
    }
    product
        .into_iter()
        .map(|o| Alternative { terms: o.terms, notes: o.notes, dwell_t_star: vec![], travel: 0.0, too_slow: false })
        .collect()
}

/// The disjuncts of a state body (itself when it is not a disjunction).
fn disjuncts(mission: &Mission, body: FormulaId) -> Vec<FormulaId> {
    match &mission.formulas.node(body).op {
        Op::Or(ds) => ds.clone(),
        _ => vec![body],
    }
}

fn conjunct_options(mission: &Mission, id: FormulaId, origin: Span) -> Vec<Option_> {
    let f = &mission.formulas;
    let node = f.node(id);
    let single = |term: Term| vec![Option_ { terms: vec![(term, origin)], notes: vec![] }];
    let choice_note =
        |d: FormulaId, of: usize| (origin, RewriteKind::Choice, format!("chose `{}` of {of} disjuncts", describe(mission, d)));
    match &node.op {
        Op::Or(children) => {
            let n = children.len();
            children
                .iter()
                .flat_map(|c| {
                    conjunct_options(mission, *c, origin).into_iter().map(move |mut o| {
                        let chosen: Vec<String> = o.terms.iter().map(|(t, _)| term_text(mission, t, None)).collect();
                        o.notes.insert(0, (origin, RewriteKind::Choice, format!("chose `{}` of {n} disjuncts", chosen.join(" & "))));
                        o
                    })
                })
                .collect()
        }
        Op::And(children) if node.kind != Kind::State => {
            let mut product = vec![Option_ { terms: vec![], notes: vec![] }];
            for c in children {
                let options = conjunct_options(mission, *c, origin);
                product = product
                    .iter()
                    .flat_map(|p| {
                        options.iter().map(move |o| {
                            let mut q = p.clone();
                            q.terms.extend(o.terms.iter().cloned());
                            q.notes.extend(o.notes.iter().cloned());
                            q
                        })
                    })
                    .take(MAX_ALTERNATIVES)
                    .collect();
            }
            product
        }
        Op::Always { interval, body } => match &f.node(*body).op {
            Op::Or(ds) => ds
                .iter()
                .map(|d| Option_ {
                    terms: vec![(Term::Always { interval: *interval, body: *d }, origin)],
                    notes: vec![choice_note(*d, ds.len())],
                })
                .collect(),
            Op::Eventually { interval: inner, body: psi, .. } => {
                let ds = disjuncts(mission, *psi);
                let n = ds.len();
                ds.into_iter()
                    .map(|d| {
                        let windows = patrol_windows(*interval, *inner);
                        let mut notes = vec![(
                            origin,
                            RewriteKind::Patrol,
                            format!(
                                "G[{a}, {b}] F[{c}, {e}] ψ ⇐ {k} windows F[l_k, l_k + {h}] ψ, l_k = {l0} + {h}·k, the last starting at {last} ≥ {bc} (every window of length {p} in [{ac}, {pe}] holds a visit)",
                                a = num(interval.lo),
                                b = num(interval.hi),
                                c = num(inner.lo),
                                e = num(inner.hi),
                                k = windows.len(),
                                h = num(0.5 * (inner.hi - inner.lo)),
                                l0 = num(windows[0].lo),
                                last = num(windows[windows.len() - 1].lo),
                                bc = num(interval.hi + inner.lo),
                                p = num(inner.hi - inner.lo),
                                ac = num(interval.lo + inner.lo),
                                pe = num(interval.hi + inner.hi),
                            ),
                        )];
                        if n > 1 {
                            notes.insert(0, choice_note(d, n));
                        }
                        let terms = windows.into_iter().map(|w| (Term::Eventually { interval: w, body: d, deadline: None }, origin)).collect();
                        Option_ { terms, notes }
                    })
                    .collect()
            }
            _ => single(Term::Keep(id)),
        },
        Op::Eventually { interval, body, deadline } => match &f.node(*body).op {
            Op::Or(ds) => ds
                .iter()
                .map(|d| Option_ {
                    terms: vec![(Term::Eventually { interval: *interval, body: *d, deadline: *deadline }, origin)],
                    notes: vec![choice_note(*d, ds.len())],
                })
                .collect(),
            Op::Always { interval: dwell, body: psi } => {
                let ds = disjuncts(mission, *psi);
                let n = ds.len();
                ds.into_iter()
                    .map(|d| Option_ {
                        terms: vec![(Term::Dwell { window: *interval, dwell: *dwell, body: d }, origin)],
                        notes: if n > 1 { vec![choice_note(d, n)] } else { vec![] },
                    })
                    .collect()
            }
            _ => single(Term::Keep(id)),
        },
        _ => single(Term::Keep(id)),
    }
}

/// The patrol's windows (docs/method.md#dwell-and-patrol-rewrites): `G[a, b] F[c, d] ψ` is
/// `G[a + c, b + c] F[0, p] ψ` with `p = d − c`; with `h = p/2` the windows are
/// `[l_k, l_k + h]`, `l_k = a + c + h + k·h`, k = 0 … K, K the first with `l_K ≥ b + c`.
///
/// Guarantees (proof in the docs): a trace with ψ at some sample of every window satisfies
/// `G[a, b] F[c, d] ψ`; every window lies in `[a + c, b + d]`.
pub fn patrol_windows(outer: Interval, inner: Interval) -> Vec<Interval> {
    let (a, b) = (outer.lo + inner.lo, outer.hi + inner.lo);
    let h = 0.5 * (inner.hi - inner.lo);
    let k_last = ((b - a) / h - 1.0 - 1e-9).ceil().max(0.0) as usize;
    (0..=k_last)
        .map(|k| {
            let lo = clean(a + h * (k + 1) as f64);
            Interval { lo, hi: clean(lo + h) }
        })
        .collect()
}

fn num(v: f64) -> String {
    crate::number::Plain(v).to_string()
}

/// A state formula in words, in the language's spelling.
pub(crate) fn describe(mission: &Mission, id: FormulaId) -> String {
    let f = &mission.formulas;
    match &f.node(id).op {
        Op::True => "true".into(),
        Op::False => "false".into(),
        Op::Region { region, negated } => format!("{}({})", if *negated { "out" } else { "in" }, mission.regions[*region].name),
        Op::Not(inner) => format!("!{}", describe(mission, *inner)),
        Op::And(children) => children.iter().map(|c| describe(mission, *c)).collect::<Vec<_>>().join(" & "),
        Op::Or(children) => children.iter().map(|c| describe(mission, *c)).collect::<Vec<_>>().join(" | "),
        Op::Compare { diff, op } => {
            let mut s = String::new();
            for (signal, c) in &diff.terms {
                let name = &mission.signals[*signal].name;
                let sign = if *c < 0.0 {
                    " - "
                } else if s.is_empty() {
                    ""
                } else {
                    " + "
                };
                let mag = c.abs();
                s.push_str(sign);
                if s.is_empty() && *c < 0.0 {
                    s = "-".into();
                }
                if (mag - 1.0).abs() > 0.0 {
                    s.push_str(&format!("{}*", num(mag)));
                }
                s.push_str(name);
            }
            let op = match op {
                CmpOp::Gt => ">",
                CmpOp::Ge => ">=",
                CmpOp::Lt => "<",
                CmpOp::Le => "<=",
                CmpOp::Eq => "==",
                CmpOp::Ne => "!=",
            };
            format!("{} {op} {}", if s.is_empty() { "0".to_string() } else { s }, num(-diff.constant))
        }
        _ => format!("<formula at {:?}>", f.node(id).span.range()),
    }
}

fn window(i: Interval) -> String {
    format!("[{}, {}]", num(i.lo), num(i.hi))
}

/// A term in words (a dwell with its t*).
fn term_text(mission: &Mission, term: &Term, t_star: Option<f64>) -> String {
    let f = &mission.formulas;
    let paren = |id: FormulaId| {
        let s = describe(mission, id);
        if matches!(f.node(id).op, Op::And(_) | Op::Or(_)) {
            format!("({s})")
        } else {
            s
        }
    };
    match term {
        Term::Keep(id) => match &f.node(*id).op {
            Op::Always { interval, body } => format!("G{} {}", window(*interval), paren(*body)),
            Op::Eventually { interval, body, .. } => format!("F{} {}", window(*interval), paren(*body)),
            Op::Until { interval, lhs, rhs, .. } => format!("{} U{} {}", paren(*lhs), window(*interval), paren(*rhs)),
            _ => describe(mission, *id),
        },
        Term::Always { interval, body } => format!("G{} {}", window(*interval), paren(*body)),
        Term::Eventually { interval, body, .. } => format!("F{} {}", window(*interval), paren(*body)),
        Term::Dwell { window: w, dwell, body } => match t_star {
            Some(t) => format!("G{} {}", window(Interval { lo: clean(t + dwell.lo), hi: clean(t + dwell.hi) }), paren(*body)),
            None => format!("F{} G{} {}", window(*w), window(*dwell), paren(*body)),
        },
    }
}

impl Alternative {
    /// The t* of dwell term `i`, when chosen.
    fn t_star(&self, i: usize) -> Option<f64> {
        self.dwell_t_star.iter().find(|(j, ..)| *j == i).map(|(_, t, _)| *t)
    }

    /// Its tasks, in words.
    pub fn texts(&self, mission: &Mission) -> Vec<String> {
        self.terms.iter().enumerate().map(|(i, (t, _))| term_text(mission, t, self.t_star(i))).collect()
    }

    /// The mission with this alternative as its spec: the written formulas with the
    /// alternative's task nodes appended (their state formulas are the written nodes, so a
    /// task's `body` names a node of the spec as written) and a conjunction of them as the root.
    pub fn mission(&self, mission: &Mission) -> Mission {
        let mut m = mission.clone();
        let mut roots = Vec::new();
        for (i, (term, origin)) in self.terms.iter().enumerate() {
            let op = match term {
                Term::Keep(id) => {
                    roots.push(*id);
                    continue;
                }
                Term::Always { interval, body } => Op::Always { interval: *interval, body: *body },
                Term::Eventually { interval, body, deadline } => Op::Eventually { interval: *interval, body: *body, deadline: *deadline },
                Term::Dwell { dwell, body, window } => {
                    let t = self.t_star(i).unwrap_or(window.hi);
                    Op::Always { interval: Interval { lo: clean(t + dwell.lo), hi: clean(t + dwell.hi) }, body: *body }
                }
            };
            roots.push(m.formulas.push(FormulaNode { op, kind: Kind::Task, span: *origin }));
        }
        let spec_span = mission.formulas.node(mission.spec).span;
        m.spec = match roots.as_slice() {
            [one] => *one,
            _ => m.formulas.push(FormulaNode { op: Op::And(roots), kind: Kind::Task, span: spec_span }),
        };
        m
    }

    /// The rewrites of the written conjuncts, for the program.
    pub fn rewrites(&self, mission: &Mission) -> Vec<Rewrite> {
        let mut out: Vec<Rewrite> = Vec::new();
        let texts = self.texts(mission);
        let mut origins: Vec<Span> = self.notes.iter().map(|n| n.0).collect();
        origins.extend(self.terms.iter().filter(|(t, _)| matches!(t, Term::Dwell { .. })).map(|(_, o)| *o));
        let mut seen = Vec::new();
        for origin in origins {
            if seen.contains(&origin) {
                continue;
            }
            seen.push(origin);
            let mut kinds = Vec::new();
            let mut reasons = Vec::new();
            for (_, k, r) in self.notes.iter().filter(|n| n.0 == origin) {
                if !kinds.contains(k) {
                    kinds.push(*k);
                }
                reasons.push(r.clone());
            }
            for (i, (term, o)) in self.terms.iter().enumerate() {
                if *o == origin && matches!(term, Term::Dwell { .. }) {
                    kinds.push(RewriteKind::Dwell);
                    if let Some((_, _, why)) = self.dwell_t_star.iter().find(|(j, ..)| *j == i) {
                        reasons.push(why.clone());
                    }
                }
            }
            let tasks = self.terms.iter().zip(&texts).filter(|((_, o), _)| *o == origin).map(|(_, t)| t.clone()).collect();
            out.push(Rewrite { origin, kinds, tasks, reason: reasons.join("; ") });
        }
        out
    }
}

/// A reach stage's earliest arrival by the least-travel-time bound: (its task's origin, window, time).
type Arrival = (Span, (f64, f64), f64);

/// The reach stages of `m` in window order (as step 1 of the construction orders them) and the
/// route through their targets from g₀: (its length, whether the governor's least travel time
/// along it misses a window end, the arrival lower bound at each stage by task index).
fn travel(program: &Program, m: &Mission) -> (f64, bool, Vec<Arrival>) {
    let pending = super::pending_tasks(m, super::funnel::ETA_RANGE[0]);
    let g0 = program.plant.g0.clone();
    let mut order: Vec<usize> = (0..pending.len())
        .filter(|&i| match pending[i].kind {
            super::TaskKind::Eventually => true,
            super::TaskKind::Always => pending[i].window.0 > 0.0 && pending[i].until_of.is_none() && pending[i].h.eval_value(&g0) <= 0.0,
        })
        .collect();
    order.sort_by(|&a, &b| {
        let (pa, pb) = (&pending[a], &pending[b]);
        (pa.deadline.unwrap_or(pa.window.0), pa.window.1)
            .partial_cmp(&(pb.deadline.unwrap_or(pb.window.0), pb.window.1))
            .unwrap_or(std::cmp::Ordering::Equal)
    });
    let obstacles: Vec<crate::plan::Obstacle> =
        program.obstacles.iter().map(|o| crate::plan::Obstacle { shape: &o.shape, inflation: o.inflation }).collect();
    let mut from = g0.clone();
    let (mut length, mut time, mut too_slow) = (0.0, 0.0, false);
    let mut arrivals = Vec::new();
    for i in order {
        let p = &pending[i];
        let mut starts = vec![from.clone()];
        starts.extend(p.h.anchor_points());
        let (best, target) = starts
            .into_iter()
            .map(|s| super::funnel::argmax(&|x: &[f64]| p.h.eval_value(x), s))
            .fold((f64::NEG_INFINITY, from.clone()), |a, b| if b.0 > a.0 { b } else { a });
        if best.is_nan() || best <= 0.0 {
            return (f64::INFINITY, true, arrivals);
        }
        let leg = route_length(&obstacles, &from, &target);
        if !leg.is_finite() {
            return (f64::INFINITY, true, arrivals);
        }
        length += leg;
        let start = crate::geometry::Shape::point(from.clone());
        time = (time + super::least_travel_time(program, &start, leg)).max(p.window.0);
        too_slow |= crate::time::after(time, p.window.1);
        arrivals.push((p.origin, p.window, time));
        from = target;
    }
    (length, too_slow, arrivals)
}

/// The planned route's length from `a` to `b` (the straight distance without obstacles, or in a
/// dimension the planner does not plan in); ∞ when no route keeps any clearance.
pub(crate) fn route_length(obstacles: &[crate::plan::Obstacle], a: &[f64], b: &[f64]) -> f64 {
    if obstacles.is_empty() || !(2..=3).contains(&a.len()) {
        return crate::plan::distance(a, b);
    }
    for c in [super::funnel::PLAN_CLEARANCES[super::funnel::PLAN_CLEARANCES.len() - 1], super::NO_ROUTE_CLEARANCE] {
        if let Ok(r) = crate::plan::route(obstacles, a, b, c) {
            return r.length;
        }
    }
    f64::INFINITY
}

/// Rounds `t` up to the sample grid of step `dt`, within `[lo, hi]`.
fn on_grid(t: f64, dt: f64, lo: f64, hi: f64) -> f64 {
    let up = clean((t / dt - 1e-9).ceil() * dt);
    if up <= hi + 1e-12 {
        up.max(lo)
    } else {
        clean((hi / dt + 1e-9).floor() * dt).max(lo)
    }
}

/// `t` without the last bits of a product's rounding (t* + d printed as 8.61, not 8.610000000000001).
fn clean(t: f64) -> f64 {
    (t * 1e9).round() / 1e9
}

/// The alternatives of `mission` with their dwells timed and their travel measured, in the
/// order the compiler tries them (docs/method.md#choices).
///
/// A dwell's t* is the earliest sample time in its window not before the governor's least
/// travel time along the planned route to its region (through the reach tasks before it);
/// [`retimed`] moves it later when the compiler's own reachability run says so.
pub(crate) fn alternatives(program: &Program, mission: &Mission) -> Vec<Alternative> {
    let dt = program.simulate.dt;
    let mut out: Vec<Alternative> = expand(mission);
    for alt in &mut out {
        // Time the dwells one by one: each as a reach task of its window first, then fixed.
        let dwells: Vec<usize> =
            alt.terms.iter().enumerate().filter(|(_, (t, _))| matches!(t, Term::Dwell { .. })).map(|(i, _)| i).collect();
        for &i in &dwells {
            let (Term::Dwell { window: w, body, .. }, origin) = alt.terms[i].clone() else { continue };
            let mut probe = alt.clone();
            probe.terms[i] = (Term::Eventually { interval: w, body, deadline: None }, origin);
            // Later dwells not timed yet count as reach tasks of their windows.
            for &j in &dwells {
                if j != i && probe.t_star(j).is_none() {
                    if let (Term::Dwell { window, body, .. }, o) = probe.terms[j].clone() {
                        probe.terms[j] = (Term::Eventually { interval: window, body, deadline: None }, o);
                    }
                }
            }
            let m = probe.mission(mission);
            let (_, _, arrivals) = travel(program, &m);
            let bound = arrivals.iter().find(|(o, win, _)| *o == origin && *win == (w.lo, w.hi)).map_or(w.lo, |a| a.2);
            let t = on_grid(bound.max(w.lo), dt, w.lo, w.hi);
            alt.dwell_t_star.push((
                i,
                t,
                format!(
                    "t* = {} s: the earliest sample in [{}, {}] not before the governor's least travel time along the planned route ({} s)",
                    num(t),
                    num(w.lo),
                    num(w.hi),
                    num(bound)
                ),
            ));
        }
        let m = alt.mission(mission);
        let (length, too_slow, _) = travel(program, &m);
        alt.travel = length;
        alt.too_slow = too_slow;
    }
    let key = |a: &Alternative| (a.too_slow, a.travel, a.dwell_t_star.iter().map(|d| d.1).sum::<f64>());
    out.sort_by(|a, b| key(a).partial_cmp(&key(b)).unwrap_or(std::cmp::Ordering::Equal));
    out
}

/// The alternative with dwell term `term`'s t* moved to `earliest` (the compiler's reachability
/// run's earliest completion, rounded up to a sample), or `None` when that leaves its window or
/// does not move it later.
pub(crate) fn retimed(alt: &Alternative, term: usize, earliest: f64, dt: f64) -> Option<Alternative> {
    let Term::Dwell { window: w, .. } = alt.terms.get(term)?.0 else { return None };
    let old = alt.t_star(term)?;
    if crate::time::after(earliest, w.hi) {
        return None;
    }
    let t = on_grid(earliest, dt, w.lo, w.hi);
    if crate::time::not_after(t, old) {
        return None;
    }
    let mut next = alt.clone();
    for d in &mut next.dwell_t_star {
        if d.0 == term {
            d.1 = t;
            d.2 = format!(
                "t* = {} s: the earliest sample in [{}, {}] not before the compiler's full-authority reachability run completes it ({} s; the least-travel-time bound gave {} s, too early)",
                num(t),
                num(w.lo),
                num(w.hi),
                num(earliest),
                num(old)
            );
        }
    }
    Some(next)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::monitor::{evaluate_view, EvalOptions, TraceView, Workspace};

    fn mission(spec: &str) -> Mission {
        let text = format!(
            "plant double_integrator {{ kp = -4, kd = -4, start = (0, 0) }}\n\
             region a = circle((3, 0), 1)\nregion b = circle((0, 3), 1)\nregion c = box((-4, -4), (-2, -2))\n\
             simulate {{ dt = 0.1 }}\nspec {spec}\n"
        );
        let fe = crate::pipeline::front_end(0, &text, &Default::default());
        fe.mission.unwrap_or_else(|| panic!("{spec}: {:?}", fe.diagnostics))
    }

    fn satisfied(m: &Mission, times: &[f64], x: &[f64], y: &[f64]) -> bool {
        let columns: Vec<&[f64]> = vec![x, y];
        let view = TraceView { times, columns: &columns, position: Some(&[0, 1]) };
        evaluate_view(&m.formulas, &m.regions, view, m.spec, &EvalOptions::default(), &mut Workspace::new()).expect("evaluates").satisfied
    }

    /// A small deterministic generator (xorshift).
    struct Rng(u64);
    impl Rng {
        fn unit(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
    }

    /// A trace that jumps between the regions' centres and other points, holding each for 0.3–6 s.
    fn trace(rng: &mut Rng, horizon: f64, dt: f64) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
        let spots = [(3.0, 0.0), (0.0, 3.0), (-3.0, -3.0), (6.0, 6.0), (0.0, 0.0)];
        let n = (horizon / dt).round() as usize + 1;
        let (mut t, mut x, mut y) = (Vec::with_capacity(n), Vec::with_capacity(n), Vec::with_capacity(n));
        let (mut left, mut at) = (0.0, spots[4]);
        for k in 0..n {
            if left <= 0.0 {
                // `a` (the first spot) four times in ten, so that patrols of it are met now and then.
                let r = rng.unit();
                at = if r < 0.4 { spots[0] } else { spots[1 + ((r - 0.4) / 0.6 * 4.0) as usize % 4] };
                left = 0.3 + 5.7 * rng.unit();
            }
            left -= dt;
            t.push(k as f64 * dt);
            x.push(at.0);
            y.push(at.1);
        }
        (t, x, y)
    }

    /// Every alternative implies the spec as written (docs/method.md#choices): on random traces,
    /// whenever the monitor finds an alternative satisfied, it finds the spec satisfied too; and
    /// the alternatives are satisfied often enough for that to say something.
    #[test]
    fn every_alternative_implies_the_spec_on_random_traces() {
        let specs = [
            "F[0, 15] G[0, 5] in(a)",
            "F[2, 15] G[1, 4] (in(a) | in(c))",
            "G[0, 30] F[0, 8] in(a)",
            "G[2, 30] F[1, 11] (in(a) | in(b))",
            "F[0, 20] (in(a) | in(b)) & (F[0, 10] in(c) | G[0, 5] in(a))",
            "G[0, 10] (in(a) | in(b)) & F[10, 20] in(c)",
        ];
        let mut rng = Rng(0x2545_f491_4f6c_dd1d);
        for spec in specs {
            let m = mission(spec);
            let dt = m.simulate.dt;
            let horizon = crate::check::horizon(&m.formulas, m.spec);
            let mut alts = expand(&m);
            assert!(!alts.is_empty(), "{spec}");
            // Dwells: every t* on the grid of the window, a few of them.
            let mut timed = Vec::new();
            for alt in alts.drain(..) {
                let dwells: Vec<(usize, Interval)> = alt
                    .terms
                    .iter()
                    .enumerate()
                    .filter_map(|(i, (t, _))| match t {
                        Term::Dwell { window, .. } => Some((i, *window)),
                        _ => None,
                    })
                    .collect();
                if dwells.is_empty() {
                    timed.push(alt);
                    continue;
                }
                for j in 0..5 {
                    let mut a = alt.clone();
                    for (i, w) in &dwells {
                        let t = on_grid(w.lo + (w.hi - w.lo) * j as f64 / 4.0, dt, w.lo, w.hi);
                        a.dwell_t_star.push((*i, t, String::new()));
                    }
                    timed.push(a);
                }
            }
            let mut hits = 0;
            for case in 0..600 {
                let (t, x, y) = trace(&mut rng, horizon + 1.0, dt);
                let original = satisfied(&m, &t, &x, &y);
                for alt in &timed {
                    let rewritten = alt.mission(&m);
                    if satisfied(&rewritten, &t, &x, &y) {
                        hits += 1;
                        assert!(original, "{spec}, case {case}: `{}` holds on the trace and the spec does not", alt.texts(&m).join(" & "));
                    }
                }
            }
            assert!(hits >= 5, "{spec}: only {hits} traces satisfy an alternative");
        }
    }

    #[test]
    fn the_patrol_windows_follow_the_spacing_rule() {
        let w = patrol_windows(Interval { lo: 0.0, hi: 200.0 }, Interval { lo: 0.0, hi: 40.0 });
        assert_eq!(w.len(), 10);
        assert_eq!((w[0].lo, w[0].hi), (20.0, 40.0));
        assert_eq!((w[9].lo, w[9].hi), (200.0, 220.0));
        // An inner window not at 0 shifts the patrol: G[5, 12] F[1, 5] is G[6, 13] F[0, 4]; the
        // last window starts at 14 ≥ 13 and ends at 16 ≤ 12 + 5.
        let w = patrol_windows(Interval { lo: 5.0, hi: 12.0 }, Interval { lo: 1.0, hi: 5.0 });
        assert_eq!(w.iter().map(|i| (i.lo, i.hi)).collect::<Vec<_>>(), vec![(8.0, 10.0), (10.0, 12.0), (12.0, 14.0), (14.0, 16.0)]);
        // The patrol's length shorter than half its period: one window, ending at a + p.
        let w = patrol_windows(Interval { lo: 0.0, hi: 1.0 }, Interval { lo: 0.0, hi: 10.0 });
        assert_eq!(w.iter().map(|i| (i.lo, i.hi)).collect::<Vec<_>>(), vec![(5.0, 10.0)]);
    }

    #[test]
    fn a_dwell_time_is_a_sample_time_in_its_window() {
        assert_eq!(on_grid(1.061, 0.01, 0.0, 15.0), 1.07);
        assert_eq!(on_grid(-1.0, 0.01, 2.0, 15.0), 2.0);
        assert_eq!(on_grid(20.0, 0.01, 0.0, 15.0), 15.0);
    }
}
