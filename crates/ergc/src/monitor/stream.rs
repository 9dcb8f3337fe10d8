//! Building blocks that consume a node's operands one sample at a time, in increasing sample
//! order, holding only what later samples still need: a monotone deque over a ring buffer, the
//! past-time window cursor, `since` in O(1) amortised per sample, and the sliding-window
//! aggregate of the until monoid. The online monitor ([`super::online`]) is built from them,
//! and the offline evaluator uses the past-time ones too (`docs/semantics.md#algorithms-and-complexity`).

use std::collections::VecDeque;

use crate::check::typed::Interval;

use super::value::{Key, BOTTOM, TOP};
use crate::time::Clock;

/// The past window of the sample at time `t`: sample offsets in
/// `[lowest(τ − b), highest(τ − a)]` with `τ = t − t₀`, as `(earliest, latest)` (`earliest = −∞`
/// when `b = ∞`), widened by the tolerance of [`crate::time`] (docs/semantics.md#time).
#[inline(always)]
pub(crate) fn past_bounds(clock: Clock, t: f64, interval: Interval) -> (f64, f64) {
    let tau = clock.offset(t);
    let earliest = if interval.hi == f64::INFINITY { f64::NEG_INFINITY } else { clock.lowest(tau - interval.hi) };
    (earliest, clock.highest(tau - interval.lo))
}

/// Two pointers yielding the past windows `[start, end)` of samples `k, k+1, …` (`end ≤ k + 1`);
/// both ends are non-decreasing in `k`. `time(j)` must be valid for every `j` from the cursor's
/// start up to `k`.
#[derive(Clone, Debug)]
pub(crate) struct PastCursor {
    interval: Interval,
    start: usize,
    end: usize,
}

impl PastCursor {
    /// A cursor whose windows start no earlier than `first`.
    pub(crate) fn new(interval: Interval, first: usize) -> Self {
        PastCursor { interval, start: first, end: first }
    }

    /// The window of sample `k`; `k` must not decrease between calls.
    #[inline(always)]
    pub(crate) fn window(&mut self, k: usize, clock: Clock, time: impl Fn(usize) -> f64) -> (usize, usize) {
        let (earliest, latest) = past_bounds(clock, time(k), self.interval);
        // An unbounded window never drops a sample: its start reads no time.
        while earliest > f64::NEG_INFINITY && self.start <= k && clock.offset(time(self.start)) < earliest {
            self.start += 1;
        }
        self.end = self.end.max(self.start);
        while self.end <= k && clock.offset(time(self.end)) <= latest {
            self.end += 1;
        }
        (self.start, self.end.max(self.start))
    }

    /// The earliest sample a later window can start at.
    pub(crate) fn start(&self) -> usize {
        self.start
    }

    /// The earliest sample whose time a later window reads: the start, or for an unbounded
    /// window (whose start never moves) the end.
    pub(crate) fn oldest_time(&self) -> usize {
        if self.interval.hi == f64::INFINITY {
            self.end.max(self.start)
        } else {
            self.start
        }
    }
}

/// A monotone deque of `(index, key)` over a ring buffer: the running maximum (`MAX = true`)
/// or minimum of a window whose two ends only move forward. Each index is pushed and popped at
/// most once (O(1) amortised), and the memory is the number of entries, at most the window.
#[derive(Clone, Debug, Default)]
pub(crate) struct MonoDeque<const MAX: bool> {
    items: VecDeque<(usize, Key)>,
}

impl<const MAX: bool> MonoDeque<MAX> {
    /// Appends `index` with value `key`, dropping the entries it dominates.
    #[inline(always)]
    pub(crate) fn push(&mut self, index: usize, key: Key) {
        while let Some(&(_, back)) = self.items.back() {
            if if MAX { back <= key } else { back >= key } {
                self.items.pop_back();
            } else {
                break;
            }
        }
        self.items.push_back((index, key));
    }

    /// Drops the entries whose index is below `start`.
    #[inline(always)]
    pub(crate) fn evict_before(&mut self, start: usize) {
        while self.items.front().is_some_and(|&(i, _)| i < start) {
            self.items.pop_front();
        }
    }

    /// Keeps only the extremum: for a window that never loses its oldest samples (an unbounded
    /// past window), the entries behind the head can never become the extremum.
    #[inline(always)]
    pub(crate) fn keep_head(&mut self) {
        self.items.truncate(1);
    }

    /// The extremum, or `empty` when there are no entries.
    #[inline(always)]
    pub(crate) fn extremum_or(&self, empty: Key) -> Key {
        self.items.front().map_or(empty, |&(_, k)| k)
    }

    /// Moves the window to `[start, end)` (both ends only move forward) and returns its
    /// extremum (`empty` for an empty window): pushes `value(j)` for the indices from `*next`
    /// (raised to `start`) up to `end`, advancing `*next`, then drops the entries before `start`;
    /// `keep_head` (an unbounded past window) then keeps only the extremum ([`Self::keep_head`]).
    #[inline(always)]
    pub(crate) fn slide(
        &mut self,
        next: &mut usize,
        start: usize,
        end: usize,
        value: impl Fn(usize) -> Key,
        keep_head: bool,
        empty: Key,
    ) -> Key {
        *next = (*next).max(start);
        while *next < end {
            self.push(*next, value(*next));
            *next += 1;
        }
        self.evict_before(start);
        if keep_head {
            self.keep_head();
        }
        self.extremum_or(empty)
    }
}

/// `φ S[a,b] ψ` (or `O`/`H` without φ) one output sample at a time.
///
/// With `[s_k, e_k)` the past window of sample `k` (docs/semantics.md#algorithms-and-complexity):
///
/// ```text
/// ρ(k) = min( min_{e_k ≤ i ≤ k} φ_i,        — sliding min (deque)
///             max_{s_k ≤ j < e_k} ψ_j,      — sliding max (deque)
///             C(e_k − 1) )                  — the untimed since up to e_k − 1
/// C(e) = min(φ_e, max(ψ_e, C(e − 1)))       closed:    φ on [t_j, t_k]
/// C(e) = max(ψ_e, min(φ_e, C(e − 1)))       half-open: φ on (t_j, t_k] (rtamt)
/// ```
///
/// and `ρ(k) = −∞` for an empty window. `C` starts at `−∞` before the first sample the cursor
/// sees, which is at or before every window start, so the identity holds exactly (only min
/// and max are involved).
#[derive(Clone, Debug)]
pub(crate) struct SinceOp {
    cursor: PastCursor,
    half_open: bool,
    unbounded: bool,
    /// `C(e)` for `e` in `[c_first, c_first + c.len())`.
    c: VecDeque<Key>,
    c_first: usize,
    /// `C` of the last computed index (`C(c_first + c.len() − 1)`), or `−∞` before any.
    c_last: Key,
    /// `min φ` over `[e_k, k]`.
    after: MonoDeque<false>,
    /// `max ψ` over `[s_k, e_k)`.
    reach: MonoDeque<true>,
    /// The next index to push into `reach` (and to compute `C` at).
    next_reach: usize,
    /// The next index to push into `after`.
    next_after: usize,
}

impl SinceOp {
    /// A since whose first output sample is `first` and whose windows start no earlier than
    /// `from` (`from ≤` the window start of `first`; `0` for a whole trace).
    pub(crate) fn new(interval: Interval, half_open: bool, from: usize) -> Self {
        SinceOp {
            cursor: PastCursor::new(interval, from),
            half_open,
            unbounded: interval.hi == f64::INFINITY,
            c: VecDeque::new(),
            c_first: from,
            c_last: BOTTOM,
            after: MonoDeque::default(),
            reach: MonoDeque::default(),
            next_reach: from,
            next_after: from,
        }
    }

    /// The value at sample `k` (called for increasing `k`), reading `φ_i` and `ψ_j` for `i, j`
    /// in the window's span up to `k` and times from the cursor's start up to `k`.
    #[inline]
    pub(crate) fn value(
        &mut self,
        k: usize,
        clock: Clock,
        time: impl Fn(usize) -> f64,
        phi: impl Fn(usize) -> Key,
        psi: impl Fn(usize) -> Key,
    ) -> Key {
        let (start, end) = self.cursor.window(k, clock, time);
        // ψ and C up to the window's end.
        while self.next_reach < end {
            let j = self.next_reach;
            let (p, q) = (phi(j), psi(j));
            self.reach.push(j, q);
            if self.unbounded {
                self.reach.keep_head();
            }
            self.c_last = if self.half_open { q.max(p.min(self.c_last)) } else { p.min(q.max(self.c_last)) };
            self.c.push_back(self.c_last);
            self.next_reach += 1;
        }
        // φ over [end, k].
        self.next_after = self.next_after.max(end);
        while self.next_after <= k {
            self.after.push(self.next_after, phi(self.next_after));
            self.next_after += 1;
        }
        self.after.evict_before(end);
        self.reach.evict_before(start);
        // C is needed from e − 1 on.
        let keep = end.saturating_sub(1).max(self.c_first);
        while self.c_first < keep && self.c.len() > 1 {
            self.c.pop_front();
            self.c_first += 1;
        }
        if start >= end {
            return BOTTOM;
        }
        let c = self.c.get(end - 1 - self.c_first).copied().unwrap_or(BOTTOM);
        self.after.extremum_or(TOP).min(self.reach.extremum_or(BOTTOM)).min(c)
    }

    /// For an unbounded window, `(m, C(m − 1))`: the samples `j < m` are summed up in `C`
    /// (`−∞` for `m = 0`), and a later window covers them all.
    pub(crate) fn unbounded_prefix(&self) -> Option<(usize, Key)> {
        self.unbounded.then_some((self.next_reach, self.c_last))
    }

    /// The earliest operand sample a later output can read.
    pub(crate) fn oldest_needed(&self) -> usize {
        self.next_reach.min(self.next_after)
    }

    /// The earliest sample time a later output can read.
    pub(crate) fn oldest_time(&self) -> usize {
        self.cursor.oldest_time()
    }

    /// The window cursor, which has answered for the samples computed so far.
    pub(crate) fn cursor(&self) -> &PastCursor {
        &self.cursor
    }
}

/// The until monoid over a segment `[s, e)` of samples: `(Φ, V)` with `Φ = min φ` over the
/// segment and `V = max_j min(ψ'_j, min_{s ≤ i < j} φ_i)`, where `ψ'_j = min(ψ_j, φ_j)` for the
/// closed until and `ψ_j` for rtamt's half-open one. Segments compose associatively:
/// `(Φ₁, V₁) ⊗ (Φ₂, V₂) = (min(Φ₁, Φ₂), max(V₁, min(Φ₁, V₂)))`, identity `(+∞, −∞)`.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct UntilSegment {
    /// `min φ` over the segment.
    pub phi: Key,
    /// The until value of the segment from its first sample.
    pub value: Key,
}

impl UntilSegment {
    /// The empty segment.
    pub(crate) const EMPTY: UntilSegment = UntilSegment { phi: TOP, value: BOTTOM };

    /// One sample.
    #[inline(always)]
    pub(crate) fn sample(phi: Key, psi: Key, half_open: bool) -> UntilSegment {
        UntilSegment { phi, value: if half_open { psi } else { psi.min(phi) } }
    }

    /// `self` followed by `later`.
    #[inline(always)]
    pub(crate) fn then(self, later: UntilSegment) -> UntilSegment {
        UntilSegment { phi: self.phi.min(later.phi), value: self.value.max(self.phi.min(later.value)) }
    }
}

/// A FIFO of until segments with the aggregate of its contents (the two-stack queue): push at
/// the back, pop at the front, both O(1) amortised; the aggregate is `front ⊗ back`.
#[derive(Clone, Debug, Default)]
pub(crate) struct UntilQueue {
    /// Popped first: `(index, aggregate of this element and every later one in `front`)`, the
    /// last element being the oldest.
    front: Vec<(usize, UntilSegment)>,
    /// Pushed elements, oldest first, with the aggregate of all of them.
    back: Vec<(usize, UntilSegment)>,
    back_all: Option<UntilSegment>,
}

impl UntilQueue {
    /// Appends sample `index`.
    #[inline]
    pub(crate) fn push(&mut self, index: usize, segment: UntilSegment) {
        self.back.push((index, segment));
        self.back_all = Some(self.back_all.map_or(segment, |all| all.then(segment)));
    }

    /// Drops the samples whose index is below `start`.
    #[inline]
    pub(crate) fn evict_before(&mut self, start: usize) {
        loop {
            if self.front.is_empty() {
                if self.back.first().is_none_or(|&(i, _)| i >= start) {
                    return;
                }
                // Move the back into the front, aggregating from the newest down.
                let mut acc = UntilSegment::EMPTY;
                while let Some((i, s)) = self.back.pop() {
                    acc = s.then(acc);
                    self.front.push((i, acc));
                }
                self.back_all = None;
            }
            match self.front.last() {
                Some(&(i, _)) if i < start => {
                    self.front.pop();
                }
                _ => return,
            }
        }
    }

    /// The aggregate of every held sample, oldest first.
    #[inline]
    pub(crate) fn aggregate(&self) -> UntilSegment {
        let front = self.front.last().map_or(UntilSegment::EMPTY, |&(_, s)| s);
        match self.back_all {
            Some(back) => front.then(back),
            None => front,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn until_queue_aggregates_a_sliding_window() {
        let phi = [3i64, -1, 4, 1, -5, 9, 2, 6, 5, -3];
        let psi = [1i64, 5, -2, 7, 1, -8, 2, 8, -1, 4];
        for half_open in [false, true] {
            for width in 1..6 {
                let mut q = UntilQueue::default();
                for e in 0..phi.len() {
                    q.push(e, UntilSegment::sample(phi[e], psi[e], half_open));
                    let s = (e + 1).saturating_sub(width);
                    q.evict_before(s);
                    // By definition over [s, e].
                    let mut best = BOTTOM;
                    for j in s..=e {
                        let before = (s..j).map(|i| phi[i]).fold(TOP, i64::min);
                        let at = if half_open { psi[j] } else { psi[j].min(phi[j]) };
                        best = best.max(at.min(before));
                    }
                    assert_eq!(q.aggregate().value, best, "half_open {half_open}, width {width}, e {e}");
                    assert_eq!(q.aggregate().phi, (s..=e).map(|i| phi[i]).fold(TOP, i64::min));
                }
            }
        }
    }

    #[test]
    fn past_cursor_windows() {
        let times = [0.0, 0.5, 1.0, 1.5, 2.0, 3.0];
        let mut c = PastCursor::new(Interval { lo: 0.5, hi: 1.0 }, 0);
        let windows: Vec<(usize, usize)> = (0..times.len()).map(|k| c.window(k, Clock::ZERO, |j| times[j])).collect();
        // k=2 (t=1): [0, 0.5] → {0, 1}; k=5 (t=3): [2, 2.5] → {4}; k=0: [−1, −0.5] → empty.
        assert_eq!(windows[0].0, windows[0].1);
        assert_eq!(windows[2], (0, 2));
        assert_eq!(windows[5], (4, 5));
    }
}
