//! The streaming monitor: samples arrive one at a time (or in batches); each node's value at a
//! sample is emitted as soon as it is final, and for the samples still pending the monitor
//! gives the interval the value is known to lie in (docs/semantics.md#online-monitoring).
//!
//! Every node keeps a ring of its final values that its parents still need, and an operator
//! state built from [`super::stream`]: a monotone deque for `G`/`F`/`O`/`H`, the two-stack until
//! queue for `U`, [`SinceOp`] for `S`. A node's value at sample `k` is final when every sample
//! its definition reads exists and is final, and, for a future window, when a later sample
//! shows where the window ends (or [`Monitor::finish`] says there is none). Memory is the
//! samples inside the formula's windows, independent of the trace's length; an unbounded future
//! operator (`G φ`, `F φ`, `φ U ψ` without a bound) is final only at the end of the trace and
//! keeps its operand's samples from its first pending window on.

use std::collections::VecDeque;

use serde::Serialize;

use crate::check::typed::{FormulaId, Formulas, Interval, Mission, Op, Region, SignalId};

use super::eval::{fall, iff, predicate_key, rise, xor, Semantics, Verdict};
use super::stream::{MonoDeque, PastCursor, SinceOp, UntilQueue, UntilSegment};
use super::value::{self, Key, BOTTOM, TOP};
use super::window::{end_bound, start_bound};
use crate::time::Clock;

/// Values at consecutive sample indices `[base, base + items.len())`.
#[derive(Clone, Debug, Default)]
struct Ring<T> {
    base: usize,
    items: VecDeque<T>,
}

impl<T: Copy> Ring<T> {
    /// One past the last index held (the number of values produced so far).
    #[inline(always)]
    fn end(&self) -> usize {
        self.base + self.items.len()
    }

    #[inline(always)]
    fn at(&self, index: usize) -> T {
        self.items[index - self.base]
    }

    #[inline(always)]
    fn get(&self, index: usize) -> Option<T> {
        index.checked_sub(self.base).and_then(|i| self.items.get(i).copied())
    }

    #[inline(always)]
    fn push(&mut self, value: T) {
        self.items.push_back(value);
    }

    /// Drops the values before `index`.
    fn trim(&mut self, index: usize) {
        while self.base < index && !self.items.is_empty() {
            self.items.pop_front();
            self.base += 1;
        }
    }

    fn clear(&mut self) {
        self.items.clear();
        self.base = 0;
    }
}

/// The window pointers of a future-time operator: `[start, end)` of the next output sample.
#[derive(Clone, Debug, Default)]
struct FutureCursor {
    start: usize,
    end: usize,
}

impl FutureCursor {
    /// The window of sample `k` if it is known: `None` while no arrived sample lies past its end
    /// and the trace may go on.
    #[inline(always)]
    fn window(
        &mut self,
        k: usize,
        interval: Interval,
        (times, clock): (&Ring<f64>, Clock),
        arrived: usize,
        finished: bool,
    ) -> Option<(usize, usize)> {
        let t = times.at(k);
        let (lo, hi) = (start_bound(clock, t, interval.lo), end_bound(clock, t, interval.hi));
        self.end = self.end.max(k);
        while self.end < arrived && clock.offset(times.at(self.end)) <= hi {
            self.end += 1;
        }
        if self.end == arrived && !finished {
            return None;
        }
        self.start = self.start.max(k);
        while self.start < self.end && clock.offset(times.at(self.start)) < lo {
            self.start += 1;
        }
        Some((self.start, self.end))
    }
}

/// Operator state beyond the node's own output ring.
#[derive(Clone, Debug)]
enum State {
    /// Predicates, constants and the operators of one sample or its neighbours.
    Stateless,
    /// `F` (max) or `G` (min) over a future window.
    Future { cursor: FutureCursor, max: MonoDeque<true>, min: MonoDeque<false>, next: usize },
    /// `U`: `min φ` over `[k, s_k)` and the until queue over `[s_k, e_k)`.
    Until { cursor: FutureCursor, prefix: MonoDeque<false>, queue: UntilQueue, next_prefix: usize, next_queue: usize },
    /// `O` (max) or `H` (min) over a past window.
    Past { cursor: PastCursor, max: MonoDeque<true>, min: MonoDeque<false>, next: usize },
    /// `S`.
    Since(Box<SinceOp>),
}

#[derive(Clone, Debug)]
struct Node {
    /// Final values not yet dropped.
    out: Ring<Key>,
    state: State,
    /// Reachable from an output.
    live: bool,
}

/// A node's value at one sample that became final.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Final {
    /// Which output (index into [`Monitor::outputs`]).
    pub output: usize,
    /// The sample index.
    pub sample: usize,
    /// The sample's time.
    pub time: f64,
    /// Robustness and verdict.
    #[serde(flatten)]
    pub verdict: Verdict,
}

/// What is known of a value not final yet: `lower ≤ ρ ≤ upper`, whatever samples come (or do
/// not), with the verdicts at the two ends.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Bounds {
    /// The sample index.
    pub sample: usize,
    /// The sample's time.
    pub time: f64,
    /// The lowest value the robustness can still take, and its verdict.
    pub lower: Verdict,
    /// The highest, and its verdict.
    pub upper: Verdict,
}

impl Bounds {
    /// `Some(verdict)` when both ends agree on it: the verdict is decided before the value is.
    pub fn decided(&self) -> Option<bool> {
        (self.lower.satisfied == self.upper.satisfied).then_some(self.lower.satisfied)
    }
}

/// Why a sample was refused. The monitor is unchanged by a refused sample.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "error", rename_all = "snake_case")]
pub enum SampleError {
    /// The sample has `found` values, the monitor reads `expected` signals.
    WrongCount {
        /// The number of signals.
        expected: usize,
        /// The number of values given.
        found: usize,
    },
    /// A time that is NaN or infinite.
    NonFiniteTime {
        /// The time.
        time: f64,
    },
    /// A time not after the previous sample's.
    TimeNotIncreasing {
        /// The time.
        time: f64,
        /// The previous sample's time.
        previous: f64,
    },
    /// A value that is NaN or infinite.
    NonFiniteValue {
        /// Which signal (index into the monitor's signals).
        signal: usize,
        /// The value.
        value: f64,
    },
    /// A predicate evaluated to NaN (`∞ − ∞` in an affine expression).
    NotANumber {
        /// The predicate's node.
        node: FormulaId,
    },
    /// A sample after [`Monitor::finish`] (call [`Monitor::reset`] first).
    Finished,
    /// A batch's columns differ in length from its times.
    ColumnLength {
        /// The column.
        column: usize,
        /// The number of times.
        expected: usize,
        /// The column's length.
        found: usize,
    },
}

impl std::fmt::Display for SampleError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SampleError::WrongCount { expected, found } => write!(f, "the sample has {found} values, the monitor reads {expected} signals"),
            SampleError::NonFiniteTime { time } => write!(f, "the sample's time {time} is not finite"),
            SampleError::TimeNotIncreasing { time, previous } => {
                write!(f, "the sample's time {time} is not after the previous sample's {previous}: times must increase strictly")
            }
            SampleError::NonFiniteValue { signal, value } => {
                write!(f, "signal {signal}'s value {value} is not finite: robustness is undefined on it")
            }
            SampleError::NotANumber { node } => {
                write!(f, "E0609: the predicate at formula node {node} has no value within reach on this sample (its products exceed the range of f64 and cancel)")
            }
            SampleError::Finished => write!(f, "the trace was finished: reset the monitor before giving it new samples"),
            SampleError::ColumnLength { column, expected, found } => {
                write!(f, "column {column} has {found} values, the batch has {expected} times")
            }
        }
    }
}

/// Options of a [`Monitor`].
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct MonitorOptions {
    /// The semantics to compute.
    pub semantics: Semantics,
    /// Sub-formulas whose per-sample verdicts to emit besides the root's (node ids).
    pub subformulas: Vec<FormulaId>,
}

/// Why a monitor could not be built from a checked formula arena.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "error", rename_all = "snake_case")]
pub enum BuildError {
    /// A node id beyond the arena.
    UnknownNode {
        /// The id.
        node: FormulaId,
    },
    /// A node whose child does not precede it.
    MalformedArena {
        /// The node.
        node: FormulaId,
    },
    /// A predicate reads a signal beyond the monitor's.
    MissingSignal {
        /// The node.
        node: FormulaId,
        /// The signal.
        signal: SignalId,
    },
    /// A region predicate without a usable position.
    NoPosition {
        /// The node.
        node: FormulaId,
    },
}

/// The streaming monitor of one formula (and any sub-formulas asked for).
///
/// Guarantees (property-tested against the reference evaluator, docs/semantics.md#online-monitoring):
/// every value it emits equals the offline monitor's on every trace that extends the samples
/// given so far; after [`Monitor::finish`] it has emitted every sample's value, equal to the
/// offline monitor's on the whole trace; [`Monitor::bounds`] contains the offline value on every
/// extension, the samples so far included. No input panics.
#[derive(Clone, Debug)]
pub struct Monitor {
    formulas: Formulas,
    regions: Vec<Region>,
    position: Option<Vec<SignalId>>,
    signal_names: Vec<String>,
    semantics: Semantics,
    /// Which `↔`/`⊕` the nodes compute: `semantics`, except in the Boolean shadow.
    connectives: Semantics,
    /// In the rtamt semantics with `↔`/`⊕` (whose numbers' signs are not their verdicts): the
    /// same monitor computing the Boolean semantics, fed the same samples; the verdicts of
    /// every final and bound come from it (docs/semantics.md#the-rtamt-semantics).
    boolean: Option<Box<Monitor>>,
    outputs: Vec<FormulaId>,
    /// Index into `outputs` of each node, if it is one (the first such).
    output_of: Vec<Option<usize>>,
    /// The number of samples emitted per node (outputs only).
    emitted: Vec<usize>,
    nodes: Vec<Node>,
    times: Ring<f64>,
    /// The clock of the trace (its first sample's time; docs/semantics.md#time).
    clock: Clock,
    arrived: usize,
    finished: bool,
    pending: Vec<Final>,
    /// Scratch: oldest index each node must keep.
    keep: Vec<usize>,
}

impl Monitor {
    /// A monitor of `mission.spec` (and `options.subformulas`) reading `mission.signals` in order.
    pub fn from_mission(mission: &Mission, options: &MonitorOptions) -> Result<Monitor, BuildError> {
        let names = mission.signals.iter().map(|s| s.name.clone()).collect();
        Monitor::new(&mission.formulas, &mission.regions, mission.position.clone(), names, mission.spec, options)
    }

    /// A monitor of `root` over an arena, reading one value per signal in `signals` per sample.
    pub fn new(
        formulas: &Formulas,
        regions: &[Region],
        position: Option<Vec<SignalId>>,
        signals: Vec<String>,
        root: FormulaId,
        options: &MonitorOptions,
    ) -> Result<Monitor, BuildError> {
        let count = formulas.nodes.len();
        let mut outputs = vec![root];
        outputs.extend(options.subformulas.iter().copied().filter(|&n| n != root));
        let mut live = vec![false; count];
        for &o in &outputs {
            *live.get_mut(o).ok_or(BuildError::UnknownNode { node: o })? = true;
        }
        for id in (0..count).rev() {
            if !live[id] {
                continue;
            }
            for child in formulas.nodes[id].op.children() {
                if child >= id {
                    return Err(BuildError::MalformedArena { node: id });
                }
                live[child] = true;
            }
            match &formulas.nodes[id].op {
                Op::Compare { diff, .. } => {
                    if let Some(signal) = diff.signals().into_iter().find(|&s| s >= signals.len()) {
                        return Err(BuildError::MissingSignal { node: id, signal });
                    }
                }
                Op::Region { region, .. } => {
                    let dim = regions.get(*region).map(|r| r.shape.dim());
                    let ok = match (&position, dim) {
                        (Some(p), Some(d)) => p.len() == d && d <= 3 && p.iter().all(|&s| s < signals.len()),
                        _ => false,
                    };
                    if !ok {
                        return Err(BuildError::NoPosition { node: id });
                    }
                }
                _ => {}
            }
        }
        let mut output_of = vec![None; count];
        for (i, &o) in outputs.iter().enumerate() {
            output_of[o].get_or_insert(i);
        }
        let nodes = (0..count)
            .map(|id| Node { out: Ring::default(), state: initial_state(&formulas.nodes[id].op, options.semantics), live: live[id] })
            .collect();
        let mut monitor = Monitor {
            formulas: formulas.clone(),
            regions: regions.to_vec(),
            position,
            signal_names: signals,
            semantics: options.semantics,
            connectives: options.semantics,
            boolean: None,
            outputs,
            output_of,
            emitted: vec![0; count],
            nodes,
            times: Ring::default(),
            clock: Clock::ZERO,
            arrived: 0,
            finished: false,
            pending: Vec::new(),
            keep: vec![0; count],
        };
        let has_connectives = (0..count).any(|id| live[id] && matches!(formulas.nodes[id].op, Op::Iff(..) | Op::Xor(..)));
        if options.semantics == Semantics::Rtamt && has_connectives {
            let mut shadow = monitor.clone();
            shadow.connectives = Semantics::Ergc;
            monitor.boolean = Some(Box::new(shadow));
        }
        Ok(monitor)
    }

    /// The signals each sample gives values for, in order.
    pub fn signals(&self) -> &[String] {
        &self.signal_names
    }

    /// The nodes whose verdicts are emitted: the root first, then the sub-formulas asked for.
    pub fn outputs(&self) -> &[FormulaId] {
        &self.outputs
    }

    /// The formula arena.
    pub fn formulas(&self) -> &Formulas {
        &self.formulas
    }

    /// The number of samples given so far.
    pub fn samples(&self) -> usize {
        self.arrived
    }

    /// Whether [`Monitor::finish`] was called.
    pub fn is_finished(&self) -> bool {
        self.finished
    }

    /// Forgets every sample: the monitor is as new (its buffers keep their capacity).
    pub fn reset(&mut self) {
        for (id, node) in self.nodes.iter_mut().enumerate() {
            node.out.clear();
            node.state = initial_state(&self.formulas.nodes[id].op, self.semantics);
        }
        self.times.clear();
        self.clock = Clock::ZERO;
        self.emitted.iter_mut().for_each(|e| *e = 0);
        self.arrived = 0;
        self.finished = false;
        self.pending.clear();
        if let Some(b) = self.boolean.as_deref_mut() {
            b.reset();
        }
    }

    /// Feeds the Boolean shadow (if any) with `feed` and takes the verdicts of the finals added
    /// since `before` from it: both monitors emit the same samples in the same order.
    fn sync_boolean(&mut self, before: usize, feed: impl FnOnce(&mut Monitor)) {
        if let Some(b) = self.boolean.as_deref_mut() {
            feed(b);
            for (f, g) in self.pending[before..].iter_mut().zip(b.pending.drain(..)) {
                debug_assert_eq!((f.output, f.sample), (g.output, g.sample));
                f.verdict.satisfied = g.verdict.satisfied;
            }
        }
    }

    /// Adds the sample `(t, values)`, `values[i]` being signal `i`, and computes every value that
    /// became final. Returns the number of new final verdicts (read them with
    /// [`Monitor::drain_finalized`]). A refused sample leaves the monitor unchanged.
    pub fn update(&mut self, t: f64, values: &[f64]) -> Result<usize, SampleError> {
        let before = self.pending.len();
        self.push_sample(t, values)?;
        self.advance();
        self.trim();
        self.sync_boolean(before, |b| {
            let _ = b.update(t, values);
        });
        Ok(self.pending.len() - before)
    }

    /// Adds samples `times[k]` with `columns[i][k]` for signal `i`, then computes what became
    /// final (once for the whole batch). On a refused sample, the samples before it are kept and
    /// processed, and the error says which one failed through its position in the batch.
    pub fn update_batch(&mut self, times: &[f64], columns: &[&[f64]]) -> Result<usize, (usize, SampleError)> {
        if columns.len() != self.signal_names.len() {
            return Err((0, SampleError::WrongCount { expected: self.signal_names.len(), found: columns.len() }));
        }
        for (column, values) in columns.iter().enumerate() {
            if values.len() != times.len() {
                return Err((0, SampleError::ColumnLength { column, expected: times.len(), found: values.len() }));
            }
        }
        let before = self.pending.len();
        let mut row = vec![0.0; columns.len()];
        let mut failed = None;
        for (k, &t) in times.iter().enumerate() {
            for (value, column) in row.iter_mut().zip(columns) {
                *value = column[k];
            }
            if let Err(e) = self.push_sample(t, &row) {
                failed = Some((k, e));
                break;
            }
            // Keep the buffers of a long batch bounded too.
            if k % 4096 == 4095 {
                self.advance();
                self.trim();
            }
        }
        self.advance();
        self.trim();
        self.sync_boolean(before, |b| {
            let _ = b.update_batch(times, columns);
        });
        match failed {
            Some(e) => Err(e),
            None => Ok(self.pending.len() - before),
        }
    }

    /// Ends the trace: the windows that reach past the last sample are cut there (the
    /// end-of-trace rule), so every remaining value becomes final. Returns the number of new
    /// final verdicts.
    pub fn finish(&mut self) -> usize {
        let before = self.pending.len();
        self.finished = true;
        self.advance();
        self.trim();
        self.sync_boolean(before, |b| {
            b.finish();
        });
        self.pending.len() - before
    }

    /// The final verdicts not read yet, in the order they became final (per output, by sample).
    pub fn drain_finalized(&mut self) -> std::vec::Drain<'_, Final> {
        self.pending.drain(..)
    }

    /// Moves the final verdicts not read yet into `out` (reusing its allocation).
    pub fn take_finalized(&mut self, out: &mut Vec<Final>) {
        out.clear();
        out.append(&mut self.pending);
    }

    /// The number of samples whose value is final for output `output`.
    pub fn finalized_samples(&self, output: usize) -> usize {
        self.outputs.get(output).map_or(0, |&id| self.nodes[id].out.end())
    }

    fn push_sample(&mut self, t: f64, values: &[f64]) -> Result<(), SampleError> {
        if self.finished {
            return Err(SampleError::Finished);
        }
        if values.len() != self.signal_names.len() {
            return Err(SampleError::WrongCount { expected: self.signal_names.len(), found: values.len() });
        }
        if !t.is_finite() {
            return Err(SampleError::NonFiniteTime { time: t });
        }
        if let Some(previous) = self.arrived.checked_sub(1).and_then(|k| self.times.get(k)) {
            if t <= previous {
                return Err(SampleError::TimeNotIncreasing { time: t, previous });
            }
        }
        if let Some((signal, &value)) = values.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(SampleError::NonFiniteValue { signal, value });
        }
        // The leaves first (they may fail), then commit.
        let k = self.arrived;
        for id in 0..self.nodes.len() {
            if !self.nodes[id].live {
                continue;
            }
            let key = match &self.formulas.nodes[id].op {
                Op::True => TOP,
                Op::False => BOTTOM,
                Op::Compare { diff, op } => {
                    let e = diff.eval(&|s| values[s]);
                    if e.is_nan() {
                        self.rollback_leaves(id, k);
                        return Err(SampleError::NotANumber { node: id });
                    }
                    predicate_key(*op, e)
                }
                Op::Region { region, negated } => {
                    let mut p = [0.0; 3];
                    let axes = self.position.as_deref().unwrap_or(&[]);
                    for (coordinate, &s) in p.iter_mut().zip(axes) {
                        *coordinate = values[s];
                    }
                    let sd = self.regions[*region].shape.signed_distance(&p[..axes.len().min(3)]);
                    if sd.is_nan() {
                        self.rollback_leaves(id, k);
                        return Err(SampleError::NotANumber { node: id });
                    }
                    value::leaf_key(if *negated { sd } else { -sd }, !*negated)
                }
                _ => continue,
            };
            self.nodes[id].out.push(key);
        }
        if self.arrived == 0 {
            self.clock = Clock::new(t);
        }
        self.times.push(t);
        self.arrived += 1;
        Ok(())
    }

    /// Undoes the leaf values pushed for sample `k` before node `failed`.
    fn rollback_leaves(&mut self, failed: FormulaId, k: usize) {
        // Only leaves can hold a value at the sample being added.
        for node in &mut self.nodes[..failed] {
            if node.live && node.out.end() == k + 1 {
                node.out.items.pop_back();
            }
        }
    }

    /// Computes every value that can be final now, children before parents.
    fn advance(&mut self) {
        let (arrived, finished) = (self.arrived, self.finished);
        for id in 0..self.nodes.len() {
            if !self.nodes[id].live {
                continue;
            }
            let (done, rest) = self.nodes.split_at_mut(id);
            let node = &mut rest[0];
            step(&self.formulas.nodes[id].op, node, done, (&self.times, self.clock), arrived, finished, (self.semantics, self.connectives));
            if let Some(output) = self.output_of[id] {
                let before = std::mem::replace(&mut self.emitted[id], node.out.end());
                for sample in before..node.out.end() {
                    let verdict =
                        Verdict { robustness: value::robustness(node.out.at(sample)), satisfied: value::is_satisfied(node.out.at(sample)) };
                    self.pending.push(Final { output, sample, time: self.times.at(sample), verdict });
                }
            }
        }
    }

    /// Drops the values and times no later computation (and no [`Monitor::bounds`]) reads.
    fn trim(&mut self) {
        let count = self.nodes.len();
        let keep = &mut self.keep;
        keep.clear();
        keep.resize(count, usize::MAX);
        let mut oldest_time = self.arrived;
        for id in (0..count).rev() {
            let node = &self.nodes[id];
            if !node.live {
                continue;
            }
            let k = node.out.end();
            oldest_time = oldest_time.min(k);
            let mut need = |child: FormulaId, from: usize| keep[child] = keep[child].min(from);
            match (&self.formulas.nodes[id].op, &node.state) {
                (Op::Prev(c) | Op::Rise(c) | Op::Fall(c), _) => need(*c, k.saturating_sub(1)),
                (Op::Next(c), _) => need(*c, k + 1),
                (Op::Always { body, .. } | Op::Eventually { body, .. }, State::Future { cursor, next, .. }) => {
                    need(*body, cursor.start.max(k).min(*next));
                }
                (Op::Until { lhs, rhs, .. }, State::Until { cursor, next_queue, .. }) => {
                    need(*lhs, k);
                    need(*rhs, cursor.start.max(k).min(*next_queue));
                }
                (Op::Once { body, interval } | Op::Historically { body, interval }, State::Past { cursor, next, .. }) => {
                    // An unbounded window's values before `next` live on in the deque's head.
                    need(*body, if interval.hi == f64::INFINITY { *next } else { cursor.start().min(*next) });
                    oldest_time = oldest_time.min(cursor.oldest_time());
                }
                (Op::Since { lhs, rhs, .. }, State::Since(since)) => {
                    let from = since.oldest_time().min(since.oldest_needed());
                    need(*lhs, from);
                    need(*rhs, from);
                    oldest_time = oldest_time.min(since.oldest_time());
                }
                (op, _) => {
                    for c in op.operands() {
                        need(c, k);
                    }
                }
            }
        }
        for (id, node) in self.nodes.iter_mut().enumerate() {
            // A node nobody reads keeps nothing (outputs are emitted as they become final).
            let from = if keep[id] == usize::MAX { node.out.end() } else { keep[id] };
            node.out.trim(from);
        }
        self.times.trim(oldest_time);
    }

    /// What is known of output `output`'s value at every sample not final yet: the bounds
    /// `[lower, upper]` it lies in whatever samples come, or whether the trace ends here
    /// (docs/semantics.md#online-monitoring). Cost O(pending samples · window) per node.
    ///
    /// Guarantee (sound): for every pending sample `k` and every trace `w'` that extends the
    /// samples given so far (the trace ending now included), `lower ≤ ρ(w', k) ≤ upper` in the
    /// verdict-carrying order (robustness, the sign of zero being the verdict). Property-tested
    /// against the reference evaluator on every prefix, on the whole trace and on the prefix.
    ///
    /// How tight: a final operand value is its own interval `[v, v]`, an operand not known yet
    /// `[−∞, +∞]`, and each operator maps its operands' intervals to the range of its value
    /// over them, `¬[l, h] = [−h, −l]`, `min`/`max` end by end (`∧`, `∨`, `→`, the windows of
    /// `G`, `F`, `O`, `H`, and `U`, `S` as max–min of their operands), a future window that may
    /// still grow adding `+∞` to `F`'s (`U`'s) upper end and `−∞` to `G`'s lower end. Every
    /// operator but `↔` and `xor` is monotone in each operand (non-increasing in `¬`'s, `→`'s
    /// premise and the earlier sample of `rise`/`fall`, non-decreasing otherwise), so its
    /// interval is the exact range of its value over its operands' intervals; `↔`/`xor` read
    /// each operand with both signs and are bounded term by term (wider), and rtamt's
    /// (`∓|a − b|`) keep only the sign where an operand is open. Across operators, what is not tracked is
    /// that one sample (or whether the trace ends now) can feed two paths of opposite sign, as
    /// in `F φ ∧ ¬F φ`; there the bounds are sound but can be wider than the values possible.
    /// (Tightness is argued here, not tested; soundness is tested.)
    pub fn bounds(&self, output: usize) -> Vec<Bounds> {
        let Some(&root) = self.outputs.get(output) else {
            return Vec::new();
        };
        let pending = self.pending_intervals(root);
        let first = self.nodes[root].out.end();
        let mut bounds: Vec<Bounds> = pending[root]
            .iter()
            .enumerate()
            .map(|(i, &(lo, hi))| Bounds {
                sample: first + i,
                time: self.times.at(first + i),
                lower: Verdict { robustness: value::robustness(lo), satisfied: value::is_satisfied(lo) },
                upper: Verdict { robustness: value::robustness(hi), satisfied: value::is_satisfied(hi) },
            })
            .collect();
        // rtamt's ↔/⊕: the numbers' interval from here, the verdicts' from the Boolean shadow
        // (the value's robustness lies in [lower, upper], and its verdict is decided when both
        // ends agree).
        if let Some(b) = self.boolean.as_deref() {
            for (mine, theirs) in bounds.iter_mut().zip(b.bounds(output)) {
                mine.lower.satisfied = theirs.lower.satisfied;
                mine.upper.satisfied = theirs.upper.satisfied;
            }
        }
        bounds
    }

    /// Interval keys of every live node at its pending samples `[out.end(), arrived)`.
    fn pending_intervals(&self, upto: FormulaId) -> Vec<Vec<(Key, Key)>> {
        let arrived = self.arrived;
        let mut pend: Vec<Vec<(Key, Key)>> = vec![Vec::new(); upto + 1];
        for id in 0..=upto {
            let node = &self.nodes[id];
            if !node.live {
                continue;
            }
            let get = |child: FormulaId, j: usize| -> Option<(Key, Key)> {
                if j >= arrived {
                    return None;
                }
                let c = &self.nodes[child];
                if j < c.out.end() {
                    c.out.get(j).map(|v| (v, v))
                } else {
                    pend[child].get(j - c.out.end()).copied()
                }
            };
            let full = (BOTTOM, TOP);
            let at = |child: FormulaId, j: usize| get(child, j).unwrap_or(full);
            let mut out = Vec::with_capacity(arrived.saturating_sub(node.out.end()));
            for k in node.out.end()..arrived {
                let v = match &self.formulas.nodes[id].op {
                    Op::True | Op::False | Op::Compare { .. } | Op::Region { .. } => full,
                    Op::Not(c) => {
                        let (lo, hi) = at(*c, k);
                        (value::negate(hi), value::negate(lo))
                    }
                    Op::And(cs) => cs.iter().map(|&c| at(c, k)).fold((TOP, TOP), |(a, b), (lo, hi)| (a.min(lo), b.min(hi))),
                    Op::Or(cs) => cs.iter().map(|&c| at(c, k)).fold((BOTTOM, BOTTOM), |(a, b), (lo, hi)| (a.max(lo), b.max(hi))),
                    Op::Implies(a, b) => {
                        let ((alo, ahi), (blo, bhi)) = (at(*a, k), at(*b, k));
                        (value::negate(ahi).max(blo), value::negate(alo).max(bhi))
                    }
                    Op::Iff(a, b) | Op::Xor(a, b) => {
                        let ((alo, ahi), (blo, bhi)) = (at(*a, k), at(*b, k));
                        let is_iff = matches!(self.formulas.nodes[id].op, Op::Iff(..));
                        let f = |x, y| if is_iff { iff(x, y, self.connectives) } else { xor(x, y, self.connectives) };
                        match self.connectives {
                            Semantics::Ergc if is_iff => (
                                value::negate(ahi).max(blo).min(value::negate(bhi).max(alo)),
                                value::negate(alo).max(bhi).min(value::negate(blo).max(ahi)),
                            ),
                            Semantics::Ergc => (
                                alo.min(value::negate(bhi)).max(value::negate(ahi).min(blo)),
                                ahi.min(value::negate(blo)).max(value::negate(alo).min(bhi)),
                            ),
                            _ if alo == ahi && blo == bhi => (f(alo, blo), f(alo, blo)),
                            // −|a − b| ≤ 0 ≤ |a − b|, whatever the verdict at zero.
                            _ if is_iff => (BOTTOM, value::to_key(0.0)),
                            _ => (value::to_key(-0.0), TOP),
                        }
                    }
                    Op::Prev(c) => {
                        if k == 0 {
                            (TOP, TOP)
                        } else {
                            at(*c, k - 1)
                        }
                    }
                    // A next sample may come with any value, or the trace may end (`+∞`).
                    Op::Next(c) => get(*c, k + 1).unwrap_or(full),
                    Op::Rise(c) | Op::Fall(c) => {
                        let (lo, hi) = at(*c, k);
                        let before = (k > 0).then(|| at(*c, k - 1));
                        if matches!(self.formulas.nodes[id].op, Op::Rise(_)) {
                            (rise(lo, before.map(|b| b.1)), rise(hi, before.map(|b| b.0)))
                        } else {
                            (fall(hi, before.map(|b| b.0)), fall(lo, before.map(|b| b.1)))
                        }
                    }
                    Op::Always { interval, body } | Op::Eventually { interval, body, .. } => {
                        let (start, end, closed) = self.future_window(k, *interval);
                        let max = matches!(self.formulas.nodes[id].op, Op::Eventually { .. });
                        let (mut lo, mut hi) = if max { (BOTTOM, BOTTOM) } else { (TOP, TOP) };
                        for j in start..end {
                            let (l, h) = at(*body, j);
                            (lo, hi) = if max { (lo.max(l), hi.max(h)) } else { (lo.min(l), hi.min(h)) };
                        }
                        // Samples still to come may lie in the window, with any value.
                        if !closed {
                            if max {
                                hi = TOP;
                            } else {
                                lo = BOTTOM;
                            }
                        }
                        (lo, hi)
                    }
                    Op::Until { interval, lhs, rhs, .. } => {
                        let (start, end, closed) = self.future_window(k, *interval);
                        let half_open = self.semantics.half_open();
                        let (mut lo, mut hi) = (BOTTOM, BOTTOM);
                        let (mut prefix_lo, mut prefix_hi) = (TOP, TOP);
                        for j in k..end.max(k) {
                            let (plo, phi) = at(*lhs, j);
                            if half_open && j >= start {
                                let (qlo, qhi) = at(*rhs, j);
                                lo = lo.max(qlo.min(prefix_lo));
                                hi = hi.max(qhi.min(prefix_hi));
                            }
                            prefix_lo = prefix_lo.min(plo);
                            prefix_hi = prefix_hi.min(phi);
                            if !half_open && j >= start {
                                let (qlo, qhi) = at(*rhs, j);
                                lo = lo.max(qlo.min(prefix_lo));
                                hi = hi.max(qhi.min(prefix_hi));
                            }
                        }
                        if !closed {
                            // A later sample in the window with ψ = φ = +∞, after φ on [k, arrived).
                            for j in end.max(k)..arrived {
                                prefix_hi = prefix_hi.min(at(*lhs, j).1);
                            }
                            hi = hi.max(prefix_hi);
                        }
                        (lo, hi)
                    }
                    Op::Once { interval, body } | Op::Historically { interval, body } => {
                        // (`initial_state` gives a past operator this state; nothing is known otherwise.)
                        let State::Past { cursor, max: high, min: low, next } = &node.state else {
                            out.push(full);
                            continue;
                        };
                        let (mut start, end) = self.past_window(k, cursor);
                        let max = matches!(self.formulas.nodes[id].op, Op::Once { .. });
                        let mut init = if max { (BOTTOM, BOTTOM) } else { (TOP, TOP) };
                        if interval.hi == f64::INFINITY {
                            // The values before `next` are only in the deque's head (their extremum).
                            let head = if max { high.extremum_or(BOTTOM) } else { low.extremum_or(TOP) };
                            init = (head, head);
                            start = start.max(*next);
                        }
                        (start..end)
                            .map(|j| at(*body, j))
                            .fold(init, |(a, b), (l, h)| if max { (a.max(l), b.max(h)) } else { (a.min(l), b.min(h)) })
                    }
                    Op::Since { lhs, rhs, .. } => {
                        let State::Since(since) = &node.state else {
                            out.push(full);
                            continue;
                        };
                        let (mut start, end) = self.past_window(k, since.cursor());
                        let half_open = self.semantics.half_open();
                        let (mut lo, mut hi) = (BOTTOM, BOTTOM);
                        if let Some((pushed, c)) = since.unbounded_prefix() {
                            // The samples j < pushed are gone; their part is
                            // min(C(pushed − 1), min φ over [pushed, k]).
                            (lo, hi) = (c, c);
                            for i in pushed..=k {
                                let (l, h) = at(*lhs, i);
                                lo = lo.min(l);
                                hi = hi.min(h);
                            }
                            start = start.max(pushed);
                        }
                        for j in start..end {
                            let (qlo, qhi) = at(*rhs, j);
                            let from = if half_open { j + 1 } else { j };
                            let (mut plo, mut phi) = (TOP, TOP);
                            for i in from..=k {
                                let (l, h) = at(*lhs, i);
                                plo = plo.min(l);
                                phi = phi.min(h);
                            }
                            lo = lo.max(qlo.min(plo));
                            hi = hi.max(qhi.min(phi));
                        }
                        (lo, hi)
                    }
                };
                out.push(v);
            }
            pend[id] = out;
        }
        pend
    }

    /// The arrived part `[start, end)` of sample `k`'s future window, and whether the window is
    /// known to end there.
    fn future_window(&self, k: usize, interval: Interval) -> (usize, usize, bool) {
        let (t, clock) = (self.times.at(k), self.clock);
        let (lo, hi) = (start_bound(clock, t, interval.lo), end_bound(clock, t, interval.hi));
        let mut end = k;
        while end < self.arrived && clock.offset(self.times.at(end)) <= hi {
            end += 1;
        }
        let mut start = k;
        while start < end && clock.offset(self.times.at(start)) < lo {
            start += 1;
        }
        (start, end, end < self.arrived || self.finished)
    }

    /// The past window `[start, end)` of a pending sample `k ≥ out.end()` of a node whose
    /// window cursor is `cursor` (the node's own, which has answered for samples before `k`
    /// only). The window continues that cursor rather than starting at the oldest time held:
    /// an unbounded window starts at the cursor's first sample, whose time may be dropped
    /// already (the trim keeps the times from [`PastCursor::oldest_time`] on, which is all a
    /// later call of the cursor reads).
    fn past_window(&self, k: usize, cursor: &PastCursor) -> (usize, usize) {
        let mut cursor = cursor.clone();
        cursor.window(k, self.clock, |j| self.times.at(j))
    }
}

fn initial_state(op: &Op, semantics: Semantics) -> State {
    match op {
        Op::Always { .. } | Op::Eventually { .. } => {
            State::Future { cursor: FutureCursor::default(), max: MonoDeque::default(), min: MonoDeque::default(), next: 0 }
        }
        Op::Until { .. } => State::Until {
            cursor: FutureCursor::default(),
            prefix: MonoDeque::default(),
            queue: UntilQueue::default(),
            next_prefix: 0,
            next_queue: 0,
        },
        Op::Once { interval, .. } | Op::Historically { interval, .. } => {
            State::Past { cursor: PastCursor::new(*interval, 0), max: MonoDeque::default(), min: MonoDeque::default(), next: 0 }
        }
        Op::Since { interval, .. } => State::Since(Box::new(SinceOp::new(*interval, semantics.half_open(), 0))),
        _ => State::Stateless,
    }
}

/// Appends to `node.out` every value of `op` that is final given the samples so far.
#[allow(clippy::too_many_arguments)]
fn step(
    op: &Op,
    node: &mut Node,
    done: &[Node],
    clocked: (&Ring<f64>, Clock),
    arrived: usize,
    finished: bool,
    (semantics, connectives): (Semantics, Semantics),
) {
    let (times, clock) = clocked;
    let out = &mut node.out;
    let ready = |child: FormulaId, upto: usize| done[child].out.end() >= upto;
    let val = |child: FormulaId, j: usize| done[child].out.at(j);
    match (op, &mut node.state) {
        (Op::True | Op::False | Op::Compare { .. } | Op::Region { .. }, _) => {}
        (Op::Not(c), _) => {
            while out.end() < done[*c].out.end() {
                out.push(value::negate(val(*c, out.end())));
            }
        }
        (Op::And(cs) | Op::Or(cs), _) => {
            let upto = cs.iter().map(|&c| done[c].out.end()).min().unwrap_or(arrived);
            let and = matches!(op, Op::And(_));
            while out.end() < upto {
                let k = out.end();
                let v = cs.iter().map(|&c| val(c, k));
                out.push(if and { v.fold(TOP, Key::min) } else { v.fold(BOTTOM, Key::max) });
            }
        }
        (Op::Implies(a, b) | Op::Iff(a, b) | Op::Xor(a, b), _) => {
            let upto = done[*a].out.end().min(done[*b].out.end());
            while out.end() < upto {
                let k = out.end();
                let (x, y) = (val(*a, k), val(*b, k));
                out.push(match op {
                    Op::Implies(..) => value::negate(x).max(y),
                    Op::Iff(..) => iff(x, y, connectives),
                    _ => xor(x, y, connectives),
                });
            }
        }
        (Op::Prev(c), _) => {
            while out.end() < arrived && (out.end() == 0 || ready(*c, out.end())) {
                let k = out.end();
                out.push(if k == 0 { TOP } else { val(*c, k - 1) });
            }
        }
        (Op::Next(c), _) => loop {
            let k = out.end();
            if k + 1 < arrived && ready(*c, k + 2) {
                out.push(val(*c, k + 1));
            } else if finished && k + 1 == arrived {
                out.push(TOP);
            } else {
                break;
            }
        },
        (Op::Rise(c) | Op::Fall(c), _) => {
            let is_rise = matches!(op, Op::Rise(_));
            while out.end() < done[*c].out.end() {
                let k = out.end();
                let before = (k > 0).then(|| val(*c, k - 1));
                out.push(if is_rise { rise(val(*c, k), before) } else { fall(val(*c, k), before) });
            }
        }
        (Op::Always { interval, body } | Op::Eventually { interval, body, .. }, State::Future { cursor, max, min, next }) => {
            let is_max = matches!(op, Op::Eventually { .. });
            while out.end() < arrived {
                let k = out.end();
                let Some((start, end)) = cursor.window(k, *interval, clocked, arrived, finished) else { break };
                if !ready(*body, end) {
                    break;
                }
                let value = |j| val(*body, j);
                out.push(if is_max {
                    max.slide(next, start, end, value, false, BOTTOM)
                } else {
                    min.slide(next, start, end, value, false, TOP)
                });
            }
        }
        (Op::Until { interval, lhs, rhs, .. }, State::Until { cursor, prefix, queue, next_prefix, next_queue }) => {
            let half_open = semantics.half_open();
            while out.end() < arrived {
                let k = out.end();
                let Some((start, end)) = cursor.window(k, *interval, clocked, arrived, finished) else { break };
                if !(ready(*lhs, end) && ready(*rhs, end)) {
                    break;
                }
                if start >= end {
                    out.push(BOTTOM);
                    continue;
                }
                *next_prefix = (*next_prefix).max(k);
                while *next_prefix < start {
                    prefix.push(*next_prefix, val(*lhs, *next_prefix));
                    *next_prefix += 1;
                }
                prefix.evict_before(k);
                *next_queue = (*next_queue).max(start);
                while *next_queue < end {
                    let j = *next_queue;
                    queue.push(j, UntilSegment::sample(val(*lhs, j), val(*rhs, j), half_open));
                    *next_queue += 1;
                }
                queue.evict_before(start);
                out.push(prefix.extremum_or(TOP).min(queue.aggregate().value));
            }
        }
        (Op::Once { interval, body } | Op::Historically { interval, body }, State::Past { cursor, max, min, next }) => {
            let is_max = matches!(op, Op::Once { .. });
            let unbounded = interval.hi == f64::INFINITY;
            while out.end() < arrived {
                let k = out.end();
                let (start, end) = cursor.window(k, clock, |j| times.at(j));
                if !ready(*body, end) {
                    break;
                }
                let value = |j| val(*body, j);
                out.push(if is_max {
                    max.slide(next, start, end, value, unbounded, BOTTOM)
                } else {
                    min.slide(next, start, end, value, unbounded, TOP)
                });
            }
        }
        (Op::Since { interval, lhs, rhs }, State::Since(since)) => {
            while out.end() < arrived {
                let k = out.end();
                // The window is needed to know which ψ must be final; computing it twice for
                // the same k is idempotent.
                let (_, end) = PastCursor::new(*interval, since.oldest_time()).window(k, clock, |j| times.at(j));
                if !(ready(*lhs, k + 1) && ready(*rhs, end)) {
                    break;
                }
                out.push(since.value(k, clock, |j| times.at(j), |i| val(*lhs, i), |j| val(*rhs, j)));
            }
        }
        // Every operator has its state (built by `initial_state` from the same op).
        (_, _) => {}
    }
}
