//! The fast evaluator: every operator in O(n) over the samples it is needed on.
//!
//! Nodes are evaluated in arena order (children have smaller ids), never recursively. Before
//! that, a backward sweep over the arena computes for each node reachable from the requested
//! ones the contiguous range of samples its parents need, so a root evaluated only at `t_0`
//! touches only the samples inside its windows. See `docs/semantics.md` for the algorithms.

use std::ops::Range;

use serde::Serialize;

use crate::check::typed::{CmpOp, FormulaId, Formulas, Interval, Op, Region, SignalId};
use crate::time::Clock;

use super::stream::{past_bounds, MonoDeque, PastCursor, SinceOp};
use super::value::{self, Key, BOTTOM, TOP};
use super::window::{constant_offsets, van_herk_gil_werman, window_at, MonotoneDeque, WindowCursor};

/// Which discrete-time semantics the monitor computes (docs/semantics.md#the-rtamt-semantics).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Semantics {
    /// ergc's: the until's φ holds on the closed interval `[t_k, t_j]` (the since's on
    /// `[t_j, t_k]`), `↔` and `⊕` are built from `→`, `∧` and `∨`, and every value's sign is its
    /// Boolean verdict.
    #[default]
    Ergc,
    /// rtamt 0.4's discrete-time semantics: the until's φ on `[t_k, t_j)`, the since's on
    /// `(t_j, t_k]`, `φ ↔ ψ` is `−|ρ(φ) − ρ(ψ)|` and `φ ⊕ ψ` is `|ρ(φ) − ρ(ψ)|`.
    Rtamt,
}

impl Semantics {
    /// Whether the until's and since's φ excludes the witness sample (rtamt).
    pub fn half_open(self) -> bool {
        self == Semantics::Rtamt
    }
}

/// A trace held in memory, borrowed column by column (no copy).
///
/// Invariant expected by [`evaluate_nodes`] (checked there): `times` is non-empty, finite and
/// strictly increasing, and every column has `times.len()` entries.
#[derive(Clone, Copy, Debug)]
pub struct TraceView<'a> {
    /// Sample times `t_0 < t_1 < …`, in seconds.
    pub times: &'a [f64],
    /// One column per signal: `columns[s][k]` is signal `s` (a [`SignalId`] of the formulas)
    /// at sample `k`.
    pub columns: &'a [&'a [f64]],
    /// The columns (indices into `columns`) that make up the position used by `in(R)` and
    /// `out(R)`, in axis order. The simulator may append the governor's columns to `columns`
    /// and point here at them to evaluate regions on g(t) instead of y(t).
    pub position: Option<&'a [SignalId]>,
}

/// Why a formula could not be evaluated on a trace. Inputs that went through `parse_trace` and
/// the checker never produce these except [`EvalError::NotANumber`] (floating-point overflow in
/// an affine predicate, `∞ − ∞`).
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "error", rename_all = "snake_case")]
pub enum EvalError {
    /// The trace has no samples.
    EmptyTrace,
    /// `times[sample]` is NaN or infinite.
    NonFiniteTime {
        /// The offending sample index.
        sample: usize,
    },
    /// `times[sample] ≤ times[sample − 1]`.
    TimeNotIncreasing {
        /// The offending sample index (≥ 1).
        sample: usize,
    },
    /// A column's length differs from the number of samples.
    ColumnLength {
        /// Index of the column in [`TraceView::columns`].
        column: usize,
        /// `times.len()`.
        expected: usize,
        /// The column's length.
        found: usize,
    },
    /// A predicate names a signal (or the position names a column) beyond `columns`.
    MissingColumn {
        /// The node that needs it.
        node: FormulaId,
        /// The missing signal id.
        signal: SignalId,
    },
    /// A region predicate is evaluated but no position columns were given.
    NoPosition {
        /// The region node.
        node: FormulaId,
    },
    /// A region predicate names a region beyond `regions`.
    UnknownRegion {
        /// The region node.
        node: FormulaId,
        /// The region id.
        region: usize,
    },
    /// The position has a different dimension from the region's shape.
    PositionDimension {
        /// The region node.
        node: FormulaId,
        /// The shape's dimension.
        expected: usize,
        /// The number of position columns.
        found: usize,
    },
    /// A predicate evaluated to NaN at a sample (NaN in the data, or `∞ − ∞`).
    NotANumber {
        /// The predicate node.
        node: FormulaId,
        /// The sample index.
        sample: usize,
    },
    /// A requested node id is not in the arena.
    UnknownNode {
        /// The id.
        node: FormulaId,
    },
    /// A node has a child whose id is not smaller than its own (the arena invariant).
    MalformedArena {
        /// The node.
        node: FormulaId,
        /// Its offending child.
        child: FormulaId,
    },
}

impl std::fmt::Display for EvalError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            EvalError::EmptyTrace => write!(f, "the trace has no samples"),
            EvalError::NonFiniteTime { sample } => write!(f, "the time of sample {sample} is not finite"),
            EvalError::TimeNotIncreasing { sample } => write!(f, "the time of sample {sample} is not after the previous sample's"),
            EvalError::ColumnLength { column, expected, found } => write!(f, "column {column} has {found} values, the trace has {expected} samples"),
            EvalError::MissingColumn { node, signal } => write!(f, "formula node {node} reads signal {signal}, which has no column"),
            EvalError::NoPosition { node } => write!(f, "the region predicate (formula node {node}) needs position columns"),
            EvalError::UnknownRegion { node, region } => write!(f, "formula node {node} names region {region}, which does not exist"),
            EvalError::PositionDimension { node, expected, found } => {
                write!(f, "the region of formula node {node} is {expected}-dimensional, the position has {found} columns")
            }
            EvalError::NotANumber { node, sample } => write!(
                f,
                "E0609: the predicate at formula node {node} has no value within reach at sample {sample} (its products exceed the range of f64 and cancel)"
            ),
            EvalError::UnknownNode { node } => write!(f, "formula node {node} does not exist"),
            EvalError::MalformedArena { node, child } => write!(f, "formula node {node} has child {child}, not an earlier node"),
        }
    }
}

/// A node's value at one sample: its robustness and its Boolean verdict.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Verdict {
    /// Space robustness ρ (±∞ for `true`/`false` and empty windows; never NaN; `0`, not `−0`).
    #[serde(serialize_with = "crate::number::json::f64")]
    pub robustness: f64,
    /// Boolean satisfaction; equals `robustness > 0` except at `robustness == 0`, where the
    /// strictness of the predicates decides, and in the rtamt semantics at and above `↔`/`⊕`,
    /// whose rtamt numbers do not carry the verdict in their sign
    /// (docs/semantics.md#the-rtamt-semantics).
    pub satisfied: bool,
}

impl Verdict {
    fn from_key(key: Key) -> Verdict {
        Verdict { robustness: value::robustness(key), satisfied: value::is_satisfied(key) }
    }
}

/// The values of one node on a contiguous range of samples.
#[derive(Clone, Debug, Default)]
struct NodeValues {
    /// The first sample held.
    start: usize,
    /// `keys[j − start]` is the node's value at sample `j`.
    keys: Vec<Key>,
    /// Whether the last evaluation computed this node.
    valid: bool,
}

impl NodeValues {
    #[inline(always)]
    fn slice(&self, range: Range<usize>) -> &[Key] {
        &self.keys[range.start - self.start..range.end - self.start]
    }

    #[inline(always)]
    fn at(&self, sample: usize) -> Key {
        self.keys[sample - self.start]
    }

    fn get(&self, sample: usize) -> Option<Key> {
        if !self.valid || sample < self.start {
            return None;
        }
        self.keys.get(sample - self.start).copied()
    }
}

/// Buffers reused across evaluations, and the results of the last one.
///
/// Evaluating again with the same workspace reuses every allocation (the simulator's tuning
/// loop evaluates the same formulas on many traces).
#[derive(Clone, Debug, Default)]
pub struct Workspace {
    nodes: Vec<NodeValues>,
    needed: Vec<Option<(usize, usize)>>,
    deque_min: Vec<(usize, Key)>,
    deque_max: Vec<(usize, Key)>,
    scratch: Vec<Key>,
    sliding: [Vec<Key>; 2],
    samples: usize,
    semantics: Semantics,
    /// rtamt's numbers when the last evaluation took two passes (rtamt semantics with `↔`/`⊕`,
    /// whose numbers' signs are not their verdicts): `nodes` then holds the Boolean pass.
    numbers: Vec<NodeValues>,
    two_pass: bool,
}

impl Workspace {
    /// An empty workspace.
    pub fn new() -> Self {
        Workspace::default()
    }

    /// The number of samples of the last evaluated trace.
    pub fn samples(&self) -> usize {
        self.samples
    }

    /// The samples on which the last evaluation computed `node` (`None` if it did not).
    pub fn evaluated(&self, node: FormulaId) -> Option<Range<usize>> {
        let values = self.nodes.get(node)?;
        values.valid.then(|| values.start..values.start + values.keys.len())
    }

    /// `node`'s robustness and verdict at `sample`, if the last evaluation computed it there.
    /// In the rtamt semantics with `↔` or `⊕` the robustness is rtamt's number and the verdict
    /// the Boolean semantics (docs/semantics.md#the-rtamt-semantics): their signs may differ.
    pub fn value(&self, node: FormulaId, sample: usize) -> Option<Verdict> {
        let key = self.key(node, sample)?;
        if self.two_pass {
            let number = self.numbers.get(node)?.get(sample)?;
            return Some(Verdict { robustness: value::robustness(number), satisfied: value::is_satisfied(key) });
        }
        Some(Verdict::from_key(key))
    }

    fn key(&self, node: FormulaId, sample: usize) -> Option<Key> {
        self.nodes.get(node)?.get(sample)
    }

    /// The first witness of an `F` or `U` node at `sample`: the first sample `j` of the window
    /// where the body holds (`F`), or where ψ holds and φ has held on every sample from `sample`
    /// to `j` inclusive (`U`). `None` when there is none, when `node` is another operator, or
    /// when the last evaluation (on the same `times`) did not compute `node` at `sample`.
    ///
    /// A witness exists iff the node is satisfied at `sample`. Cost O(window).
    pub fn first_witness(&self, formulas: &Formulas, times: &[f64], node: FormulaId, sample: usize) -> Option<usize> {
        self.key(node, sample)?;
        let holds = |id: FormulaId, j: usize| self.key(id, j).is_some_and(value::is_satisfied);
        match &formulas.nodes.get(node)?.op {
            Op::Eventually { interval, body, .. } => {
                let (start, end) = window_at(times, sample, *interval);
                (start..end).find(|&j| holds(*body, j))
            }
            Op::Until { interval, lhs, rhs, .. } => {
                let (start, end) = window_at(times, sample, *interval);
                let half_open = self.semantics.half_open();
                for j in sample..end {
                    if half_open && j >= start && holds(*rhs, j) {
                        return Some(j);
                    }
                    if !holds(*lhs, j) {
                        return None;
                    }
                    if !half_open && j >= start && holds(*rhs, j) {
                        return Some(j);
                    }
                }
                None
            }
            _ => None,
        }
    }
}

/// Evaluates `root` at the first sample and every node of `full` at every sample, on `trace`,
/// writing the results into `workspace` (read them with [`Workspace::value`]).
///
/// Only nodes reachable from `root` and `full` are evaluated, each only on the samples its
/// parents need. Every operator costs O(samples needed), independent of window lengths.
pub fn evaluate_nodes(
    formulas: &Formulas,
    regions: &[Region],
    trace: TraceView<'_>,
    root: FormulaId,
    full: &[FormulaId],
    workspace: &mut Workspace,
) -> Result<(), EvalError> {
    evaluate_nodes_with(formulas, regions, trace, root, full, Semantics::Ergc, workspace)
}

/// [`evaluate_nodes`] in the given [`Semantics`].
pub fn evaluate_nodes_with(
    formulas: &Formulas,
    regions: &[Region],
    trace: TraceView<'_>,
    root: FormulaId,
    full: &[FormulaId],
    semantics: Semantics,
    workspace: &mut Workspace,
) -> Result<(), EvalError> {
    workspace.semantics = semantics;
    workspace.two_pass = false;
    let pass = Pass { half_open: semantics.half_open(), connectives: semantics };
    run(formulas, regions, trace, root, full, pass, workspace)?;
    // rtamt's ↔ and ⊕ are numbers whose sign is not the verdict: keep them, and compute the
    // verdicts in a Boolean pass — the same windows and until/since, with the connectives whose
    // sign is the Boolean ↔/⊕ of the operands' verdicts.
    if semantics == Semantics::Rtamt && formulas.nodes.iter().any(|n| matches!(n.op, Op::Iff(..) | Op::Xor(..))) {
        std::mem::swap(&mut workspace.nodes, &mut workspace.numbers);
        run(formulas, regions, trace, root, full, Pass { half_open: true, connectives: Semantics::Ergc }, workspace)?;
        workspace.two_pass = true;
    }
    Ok(())
}

/// What one evaluation pass computes: the until's and since's form, and which `↔`/`⊕`.
#[derive(Clone, Copy)]
struct Pass {
    half_open: bool,
    connectives: Semantics,
}

fn run(
    formulas: &Formulas,
    regions: &[Region],
    trace: TraceView<'_>,
    root: FormulaId,
    full: &[FormulaId],
    pass: Pass,
    workspace: &mut Workspace,
) -> Result<(), EvalError> {
    let times = trace.times;
    check_trace(trace)?;
    let n = times.len();
    let count = formulas.nodes.len();
    for &id in std::iter::once(&root).chain(full) {
        if id >= count {
            return Err(EvalError::UnknownNode { node: id });
        }
    }

    workspace.samples = n;
    let needed = &mut workspace.needed;
    needed.clear();
    needed.resize(count, None);
    widen(&mut needed[root], 0, 1);
    for &id in full {
        widen(&mut needed[id], 0, n);
    }
    propagate_needs(formulas, times, needed)?;

    if workspace.nodes.len() < count {
        workspace.nodes.resize_with(count, NodeValues::default);
    }
    for values in &mut workspace.nodes {
        values.valid = false;
    }
    for id in 0..count {
        let Some((lo, hi)) = workspace.needed[id] else {
            continue;
        };
        let (done, rest) = workspace.nodes.split_at_mut(id);
        let out = &mut rest[0];
        out.start = lo;
        out.keys.clear();
        let keys = &mut out.keys;
        match &formulas.nodes[id].op {
            Op::True => keys.resize(hi - lo, TOP),
            Op::False => keys.resize(hi - lo, BOTTOM),
            Op::Compare { diff, op } if !diff.is_affine() || matches!(op, CmpOp::Eq | CmpOp::Ne) => {
                for signal in diff.signals() {
                    trace.columns.get(signal).ok_or(EvalError::MissingColumn { node: id, signal })?;
                }
                for k in lo..hi {
                    let e = diff.eval(&|signal| trace.columns[signal][k]);
                    if e.is_nan() {
                        return Err(EvalError::NotANumber { node: id, sample: k });
                    }
                    keys.push(predicate_key(*op, e));
                }
            }
            Op::Compare { diff, op } => {
                let mut terms = Vec::with_capacity(diff.terms.len());
                for &(signal, coefficient) in &diff.terms {
                    let column = trace.columns.get(signal).ok_or(EvalError::MissingColumn { node: id, signal })?;
                    terms.push((*column, coefficient));
                }
                let (negated, zero_satisfies) = compare_sense(*op);
                let sign = if negated { -1.0 } else { 1.0 };
                let constant = diff.constant;
                // Σ cᵢ·xᵢ + constant exactly, rounded once (`exact::dot`, as `Affine::eval`
                // for the reference evaluator); one term is `fma(c, x, constant)`, the same
                // correctly rounded value. `sign ·` negates exactly.
                let rho_at = |k: usize| sign * crate::exact::dot(terms.iter().map(|&(column, c)| (c, column[k])), constant);
                // Write into a sized buffer with every constant in a local, so the loop keeps
                // them in registers (extend with a closure capturing `nan` did not).
                keys.resize(hi - lo, 0);
                let mut nan = false;
                if let [(column, coefficient)] = terms[..] {
                    for (key, &x) in keys.iter_mut().zip(&column[lo..hi]) {
                        let rho = sign * coefficient.mul_add(x, constant);
                        nan |= rho.is_nan();
                        *key = value::leaf_key(rho, zero_satisfies);
                    }
                } else {
                    for (key, k) in keys.iter_mut().zip(lo..hi) {
                        let rho = rho_at(k);
                        nan |= rho.is_nan();
                        *key = value::leaf_key(rho, zero_satisfies);
                    }
                }
                if nan {
                    let sample = (lo..hi).find(|&k| rho_at(k).is_nan()).unwrap_or(lo);
                    return Err(EvalError::NotANumber { node: id, sample });
                }
            }
            Op::Region { region, negated } => {
                let position = trace.position.ok_or(EvalError::NoPosition { node: id })?;
                let shape = &regions.get(*region).ok_or(EvalError::UnknownRegion { node: id, region: *region })?.shape;
                let dim = shape.dim();
                if position.len() != dim || dim > 3 {
                    return Err(EvalError::PositionDimension { node: id, expected: dim, found: position.len() });
                }
                let mut axes: [&[f64]; 3] = [&[], &[], &[]];
                for (axis, &signal) in axes.iter_mut().zip(position) {
                    *axis = trace.columns.get(signal).ok_or(EvalError::MissingColumn { node: id, signal })?;
                }
                for k in lo..hi {
                    let mut p = [0.0; 3];
                    for (coordinate, axis) in p.iter_mut().zip(&axes[..dim]) {
                        *coordinate = axis[k];
                    }
                    let sd = shape.signed_distance(&p[..dim]);
                    if sd.is_nan() || p.iter().any(|x| x.is_nan()) {
                        return Err(EvalError::NotANumber { node: id, sample: k });
                    }
                    // in(R): −sd, closed (holds on the boundary); out(R): sd, open.
                    let rho = if *negated { sd } else { -sd };
                    keys.push(value::leaf_key(rho, !*negated));
                }
            }
            Op::Not(child) => {
                keys.extend(done[*child].slice(lo..hi).iter().map(|&k| value::negate(k)));
            }
            Op::And(children) => combine(keys, done, children, lo..hi, Key::min, TOP),
            Op::Or(children) => combine(keys, done, children, lo..hi, Key::max, BOTTOM),
            Op::Implies(a, b) => {
                let a = done[*a].slice(lo..hi);
                let b = done[*b].slice(lo..hi);
                keys.extend(a.iter().zip(b).map(|(&a, &b)| value::negate(a).max(b)));
            }
            Op::Always { interval, body } => {
                sliding::<false>(times, *interval, &done[*body], lo..hi, keys, &mut workspace.deque_min, &mut workspace.sliding, TOP)
            }
            Op::Eventually { interval, body, .. } => {
                sliding::<true>(times, *interval, &done[*body], lo..hi, keys, &mut workspace.deque_max, &mut workspace.sliding, BOTTOM)
            }
            Op::Until { interval, lhs, rhs, .. } => until(
                times,
                *interval,
                pass.half_open,
                (&done[*lhs], &done[*rhs]),
                lo..hi,
                keys,
                &mut workspace.deque_min,
                &mut workspace.deque_max,
                &mut workspace.scratch,
            ),
            Op::Once { interval, body } => past_sliding::<true>(times, *interval, &done[*body], lo..hi, keys, BOTTOM),
            Op::Historically { interval, body } => past_sliding::<false>(times, *interval, &done[*body], lo..hi, keys, TOP),
            Op::Since { interval, lhs, rhs } => {
                let (lhs, rhs) = (&done[*lhs], &done[*rhs]);
                let mut since = SinceOp::new(*interval, pass.half_open, past_window_at(times, lo, *interval).0);
                let clock = Clock::of(times);
                for k in lo..hi {
                    keys.push(since.value(k, clock, |j| times[j], |i| lhs.at(i), |j| rhs.at(j)));
                }
            }
            Op::Prev(body) => {
                let body = &done[*body];
                keys.extend((lo..hi).map(|k| if k == 0 { TOP } else { body.at(k - 1) }));
            }
            Op::Next(body) => {
                let body = &done[*body];
                keys.extend((lo..hi).map(|k| if k + 1 < n { body.at(k + 1) } else { TOP }));
            }
            Op::Rise(body) => {
                let body = &done[*body];
                keys.extend((lo..hi).map(|k| rise(body.at(k), (k > 0).then(|| body.at(k - 1)))));
            }
            Op::Fall(body) => {
                let body = &done[*body];
                keys.extend((lo..hi).map(|k| fall(body.at(k), (k > 0).then(|| body.at(k - 1)))));
            }
            Op::Iff(a, b) => {
                let (a, b) = (done[*a].slice(lo..hi), done[*b].slice(lo..hi));
                keys.extend(a.iter().zip(b).map(|(&a, &b)| iff(a, b, pass.connectives)));
            }
            Op::Xor(a, b) => {
                let (a, b) = (done[*a].slice(lo..hi), done[*b].slice(lo..hi));
                keys.extend(a.iter().zip(b).map(|(&a, &b)| xor(a, b, pass.connectives)));
            }
        }
        debug_assert_eq!(out.keys.len(), hi - lo);
        out.valid = true;
    }
    Ok(())
}

/// Checks the [`TraceView`] invariant.
fn check_trace(trace: TraceView<'_>) -> Result<(), EvalError> {
    let times = trace.times;
    if times.is_empty() {
        return Err(EvalError::EmptyTrace);
    }
    // One branch-free pass (it vectorises); locate the problem only if there is one.
    let valid = times[0].is_finite() & times.windows(2).fold(true, |ok, w| ok & (w[0] < w[1]) & (w[1] < f64::INFINITY));
    if !valid {
        for (sample, &t) in times.iter().enumerate() {
            if !t.is_finite() {
                return Err(EvalError::NonFiniteTime { sample });
            }
            if sample > 0 && t <= times[sample - 1] {
                return Err(EvalError::TimeNotIncreasing { sample });
            }
        }
    }
    for (column, values) in trace.columns.iter().enumerate() {
        if values.len() != times.len() {
            return Err(EvalError::ColumnLength { column, expected: times.len(), found: values.len() });
        }
    }
    Ok(())
}

/// `(negated, zero_satisfies)` of a comparison `diff op 0`: robustness `diff` for `>`/`>=`,
/// `−diff` for `<`/`<=`; strict comparisons fail at robustness 0, non-strict ones hold.
fn compare_sense(op: CmpOp) -> (bool, bool) {
    match op {
        CmpOp::Gt | CmpOp::Ne => (false, false),
        CmpOp::Ge | CmpOp::Eq => (false, true),
        CmpOp::Lt => (true, false),
        CmpOp::Le => (true, true),
    }
}

/// The key of a comparison `e op 0` (`e` not NaN): robustness `e` for `>`/`>=`, `−e` for
/// `<`/`<=`, `−|e|` for `==` (holds iff `e = 0`) and `|e|` for `!=` (holds iff `e ≠ 0`).
#[inline]
pub(crate) fn predicate_key(op: CmpOp, e: f64) -> Key {
    let (negated, zero_satisfies) = compare_sense(op);
    let rho = match op {
        CmpOp::Eq => -e.abs(),
        CmpOp::Ne => e.abs(),
        _ if negated => -e,
        _ => e,
    };
    value::leaf_key(rho, zero_satisfies)
}

/// `rise φ` from φ now and, after the first sample, before: `min(φ_k, −φ_{k−1})`, `φ_0` first.
#[inline]
pub(crate) fn rise(now: Key, before: Option<Key>) -> Key {
    before.map_or(now, |b| now.min(value::negate(b)))
}

/// `fall φ`: `min(−φ_k, φ_{k−1})`, `−φ_0` at the first sample.
#[inline]
pub(crate) fn fall(now: Key, before: Option<Key>) -> Key {
    before.map_or(value::negate(now), |b| value::negate(now).min(b))
}

/// `φ ↔ ψ`: `min(max(−a, b), max(−b, a))` (ergc; its sign is the Boolean equivalence of the
/// operands' verdicts), or rtamt's number `−|a − b|` (a key whose sign is not the verdict; the
/// evaluators take the verdict from a Boolean pass with the ergc form).
#[inline]
pub(crate) fn iff(a: Key, b: Key, semantics: Semantics) -> Key {
    match semantics {
        Semantics::Ergc => value::negate(a).max(b).min(value::negate(b).max(a)),
        Semantics::Rtamt => value::leaf_key(-distance(a, b), value::is_satisfied(a) == value::is_satisfied(b)),
    }
}

/// `φ ⊕ ψ`: `max(min(a, −b), min(−a, b))` (ergc), or rtamt's `|a − b|`.
#[inline]
pub(crate) fn xor(a: Key, b: Key, semantics: Semantics) -> Key {
    match semantics {
        Semantics::Ergc => a.min(value::negate(b)).max(value::negate(a).min(b)),
        Semantics::Rtamt => value::leaf_key(distance(a, b), value::is_satisfied(a) != value::is_satisfied(b)),
    }
}

/// `|ρ(a) − ρ(b)|`, 0 for two equal infinities (where rtamt's arithmetic gives NaN).
#[inline]
fn distance(a: Key, b: Key) -> f64 {
    let (x, y) = (value::robustness(a), value::robustness(b));
    if x == y {
        0.0
    } else {
        (x - y).abs()
    }
}

/// The past window `[start, end)` of sample `k` (`end ≤ k + 1`), by binary search.
pub(crate) fn past_window_at(times: &[f64], k: usize, interval: Interval) -> (usize, usize) {
    let clock = Clock::of(times);
    let (earliest, latest) = past_bounds(clock, times[k], interval);
    let before = &times[..=k];
    let start = before.partition_point(|&t| clock.offset(t) < earliest);
    let end = before.partition_point(|&t| clock.offset(t) <= latest);
    (start, end.max(start))
}

/// `O` (`MAX = true`, `empty = −∞`) or `H` (min, `+∞`) over the past window of each sample in
/// `range`: two pointers and a monotone deque, O(|range| + window).
fn past_sliding<const MAX: bool>(
    times: &[f64],
    interval: Interval,
    body: &NodeValues,
    range: Range<usize>,
    out: &mut Vec<Key>,
    empty: Key,
) {
    let first = past_window_at(times, range.start, interval).0;
    let mut cursor = PastCursor::new(interval, first);
    let mut deque = MonoDeque::<MAX>::default();
    let mut next = first;
    let clock = Clock::of(times);
    for k in range {
        let (start, end) = cursor.window(k, clock, |j| times[j]);
        while next < end {
            deque.push(next, body.at(next));
            next += 1;
        }
        deque.evict_before(start);
        out.push(deque.extremum_or(empty));
    }
}

/// Grows `slot` to cover `lo..hi` (nothing when empty).
fn widen(slot: &mut Option<(usize, usize)>, lo: usize, hi: usize) {
    if lo >= hi {
        return;
    }
    *slot = Some(match *slot {
        None => (lo, hi),
        Some((a, b)) => (a.min(lo), b.max(hi)),
    });
}

/// Backward sweep: each needed node widens its children's needed ranges.
fn propagate_needs(formulas: &Formulas, times: &[f64], needed: &mut [Option<(usize, usize)>]) -> Result<(), EvalError> {
    for id in (0..formulas.nodes.len()).rev() {
        let Some((lo, hi)) = needed[id] else { continue };
        let op = &formulas.nodes[id].op;
        let mut need = |child: FormulaId, lo: usize, hi: usize| {
            if child >= id {
                return Err(EvalError::MalformedArena { node: id, child });
            }
            widen(&mut needed[child], lo, hi);
            Ok(())
        };
        match op {
            Op::True | Op::False | Op::Compare { .. } | Op::Region { .. } => {}
            Op::Not(child) => need(*child, lo, hi)?,
            Op::And(children) | Op::Or(children) => {
                for &child in children {
                    need(child, lo, hi)?;
                }
            }
            Op::Implies(a, b) => {
                need(*a, lo, hi)?;
                need(*b, lo, hi)?;
            }
            Op::Always { interval, body } | Op::Eventually { interval, body, .. } => {
                let first = window_at(times, lo, *interval).0;
                let last = window_at(times, hi - 1, *interval).1;
                need(*body, first, last)?;
            }
            Op::Until { interval, lhs, rhs, .. } => {
                let first = window_at(times, lo, *interval).0;
                let last = window_at(times, hi - 1, *interval).1;
                need(*lhs, lo, last)?;
                need(*rhs, first, last)?;
            }
            Op::Once { interval, body } | Op::Historically { interval, body } => {
                let first = past_window_at(times, lo, *interval).0;
                let last = past_window_at(times, hi - 1, *interval).1;
                need(*body, first, last)?;
            }
            Op::Since { interval, lhs, rhs } => {
                let first = past_window_at(times, lo, *interval).0;
                let last = past_window_at(times, hi - 1, *interval).1;
                need(*lhs, first, hi)?;
                need(*rhs, first, last)?;
            }
            Op::Prev(body) | Op::Rise(body) | Op::Fall(body) => need(*body, lo.saturating_sub(1), hi)?,
            Op::Next(body) => need(*body, lo, (hi + 1).min(times.len()))?,
            Op::Iff(a, b) | Op::Xor(a, b) => {
                need(*a, lo, hi)?;
                need(*b, lo, hi)?;
            }
        }
    }
    Ok(())
}

/// Element-wise min (∧, `empty = +∞`) or max (∨, `empty = −∞`) of the children over `range`.
fn combine(out: &mut Vec<Key>, done: &[NodeValues], children: &[FormulaId], range: Range<usize>, op: fn(Key, Key) -> Key, empty: Key) {
    let Some((first, rest)) = children.split_first() else {
        // Not produced by the checker (n ≥ 2): the empty ∧ is ⊤, the empty ∨ is ⊥.
        out.resize(range.len(), empty);
        return;
    };
    out.extend_from_slice(done[*first].slice(range.clone()));
    for child in rest {
        for (o, &c) in out.iter_mut().zip(done[*child].slice(range.clone())) {
            *o = op(*o, c);
        }
    }
}

/// `G` (`MAX = false`, min, `empty = +∞`) or `F` (`MAX = true`, max, `empty = −∞`) over the
/// time window of each sample in `range`: O(|range| + window) either way. Windows of constant
/// index offsets (uniform sampling) use van Herk–Gil–Werman, any others a monotone deque.
#[allow(clippy::too_many_arguments)]
fn sliding<const MAX: bool>(
    times: &[f64],
    interval: Interval,
    body: &NodeValues,
    range: Range<usize>,
    out: &mut Vec<Key>,
    deque: &mut Vec<(usize, Key)>,
    scratch: &mut [Vec<Key>; 2],
    empty: Key,
) {
    if let Some((p, q)) = constant_offsets(times, interval, range.clone()) {
        // Window of sample k: virtual indices [k+p, k+q), the samples past the end of the
        // trace read as `empty` (the identity), so cut windows come out right.
        let n = times.len();
        let first = range.start + p;
        let width = q - p;
        let len = range.len() + width - 1;
        let available = (first + len).min(n);
        let values = if first < available { body.slice(first..available) } else { &[] };
        let [suffix, prefix] = scratch;
        van_herk_gil_werman::<MAX>(values, len, width, empty, out, (suffix, prefix));
        return;
    }
    let mut cursor = WindowCursor::new(times, interval, range.start);
    let mut deque = MonotoneDeque::<MAX>::new(deque);
    let mut next = 0;
    for k in range {
        let (start, end) = cursor.window(k);
        next = next.max(start);
        while next < end {
            deque.push(next, body.at(next));
            next += 1;
        }
        deque.evict_before(start);
        out.push(deque.extremum_or(empty));
    }
}

/// `φ U[a,b] ψ` at every sample of `range`, in O(|range| + window).
///
/// With `[s_k, e_k)` the window of sample k and `N ≥ e_k` for every k in the range:
///
/// ```text
/// ρ(k) = min( min_{i ∈ [k, s_k)} φ_i,            — sliding min (deque)
///             max_{j ∈ [s_k, e_k)} ψ_j,          — sliding max (deque)
///             C(s_k) )                           — untimed until from s_k, truncated at N
/// C(N) = −∞,  C(s) = min(φ_s, max(ψ_s, C(s+1)))  — one backward pass
///              C(s) = max(ψ_s, min(φ_s, C(s+1)))  — rtamt's half-open until (`half_open`)
/// ```
///
/// and `ρ(k) = −∞` when the window is empty. The identity holds exactly in any chain (see
/// `docs/semantics.md`), so the result is bit-identical to the definition.
#[allow(clippy::too_many_arguments)]
fn until(
    times: &[f64],
    interval: Interval,
    half_open: bool,
    (lhs, rhs): (&NodeValues, &NodeValues),
    range: Range<usize>,
    out: &mut Vec<Key>,
    deque_min: &mut Vec<(usize, Key)>,
    deque_max: &mut Vec<(usize, Key)>,
    untimed: &mut Vec<Key>,
) {
    let first = window_at(times, range.start, interval).0;
    let last = window_at(times, range.end - 1, interval).1;
    // untimed[s − first] = C(s) for s in [first, last].
    untimed.clear();
    untimed.resize(last.saturating_sub(first) + 1, BOTTOM);
    for s in (first..last).rev() {
        let after = untimed[s + 1 - first];
        untimed[s - first] = if half_open { rhs.at(s).max(lhs.at(s).min(after)) } else { lhs.at(s).min(rhs.at(s).max(after)) };
    }
    let mut cursor = WindowCursor::new(times, interval, range.start);
    let mut prefix = MonotoneDeque::<false>::new(deque_min);
    let mut reach = MonotoneDeque::<true>::new(deque_max);
    let (mut next_prefix, mut next_reach) = (range.start, 0);
    for k in range {
        let (start, end) = cursor.window(k);
        if start >= end {
            out.push(BOTTOM);
            continue;
        }
        while next_prefix < start {
            prefix.push(next_prefix, lhs.at(next_prefix));
            next_prefix += 1;
        }
        prefix.evict_before(k);
        next_reach = next_reach.max(start);
        while next_reach < end {
            reach.push(next_reach, rhs.at(next_reach));
            next_reach += 1;
        }
        reach.evict_before(start);
        let value = prefix.extremum_or(TOP).min(reach.extremum_or(BOTTOM)).min(untimed[start - first]);
        out.push(value);
    }
}
