//! Time windows over sample indices and the sliding-window extremum (monotone deque).
//!
//! The window of an operator with interval `[a, b]` at sample `k` is the set of samples `j ≥ k`
//! with `lowest(τ_k + a) ≤ τ_j ≤ highest(τ_k + b)`, where `τ = t − t₀` is the offset from the
//! trace's first sample and `lowest`/`highest` widen a window end by the tolerance of
//! [`crate::time`] (docs/semantics.md#time); `b = +∞` reaches the end of the trace. Because
//! sample times increase strictly and both ends are non-decreasing functions of `τ_k`, the
//! window is a contiguous index range `[start_k, end_k)` whose ends are non-decreasing in `k`,
//! so two pointers find all windows in O(n) total.

use crate::check::typed::Interval;
use crate::time::Clock;

use super::value::Key;

pub use crate::time::{tolerance, within};

/// The relative part of the tolerance at window ends ([`crate::time::RELATIVE`]).
pub const TIME_TOLERANCE: f64 = crate::time::RELATIVE;

/// The smallest offset inside the window that opens at `t + lo` (`t` a sample time).
#[inline(always)]
pub(crate) fn start_bound(clock: Clock, t: f64, lo: f64) -> f64 {
    clock.lowest(clock.offset(t) + lo)
}

/// The largest offset inside the window that closes at `t + hi` (`+∞` when unbounded).
#[inline(always)]
pub(crate) fn end_bound(clock: Clock, t: f64, hi: f64) -> f64 {
    if hi == f64::INFINITY {
        f64::INFINITY
    } else {
        clock.highest(clock.offset(t) + hi)
    }
}

/// Whether sample `j` lies in the window of sample `k` (the definition, used by the tests'
/// reference evaluator and by single look-ups).
#[cfg(test)]
pub(crate) fn in_window(times: &[f64], k: usize, j: usize, interval: Interval) -> bool {
    let clock = Clock::of(times);
    let tau = |i: usize| times[i] - times[0];
    let latest = if interval.hi == f64::INFINITY { f64::INFINITY } else { clock.highest(tau(k) + interval.hi) };
    j >= k && tau(j) >= clock.lowest(tau(k) + interval.lo) && tau(j) <= latest
}

/// Whether sample `j` lies in the past window of sample `k`: `j ≤ k` and
/// `lowest(τ_k − b) ≤ τ_j ≤ highest(τ_k − a)` (the definition, for the reference evaluator).
#[cfg(test)]
pub(crate) fn in_past_window(times: &[f64], k: usize, j: usize, interval: Interval) -> bool {
    let clock = Clock::of(times);
    let tau = |i: usize| times[i] - times[0];
    let earliest = if interval.hi == f64::INFINITY { f64::NEG_INFINITY } else { clock.lowest(tau(k) - interval.hi) };
    let latest = clock.highest(tau(k) - interval.lo);
    j <= k && tau(j) >= earliest && tau(j) <= latest
}

/// The window `[start, end)` of sample `k`, by binary search (O(log n)).
pub(crate) fn window_at(times: &[f64], k: usize, interval: Interval) -> (usize, usize) {
    let clock = Clock::of(times);
    let lo = start_bound(clock, times[k], interval.lo);
    let hi = end_bound(clock, times[k], interval.hi);
    let start = k + times[k..].partition_point(|&t| clock.offset(t) < lo);
    let end = k + times[k..].partition_point(|&t| clock.offset(t) <= hi);
    (start, end.max(start))
}

/// Two pointers yielding the windows of `k, k+1, …` in increasing order of `k`.
pub(crate) struct WindowCursor<'a> {
    times: &'a [f64],
    clock: Clock,
    interval: Interval,
    start: usize,
    end: usize,
}

impl<'a> WindowCursor<'a> {
    /// A cursor whose first query is for a sample `≥ first`.
    pub(crate) fn new(times: &'a [f64], interval: Interval, first: usize) -> Self {
        WindowCursor { times, clock: Clock::of(times), interval, start: first, end: first }
    }

    /// The window `[start, end)` of sample `k`; `k` must not decrease between calls.
    /// `start ≤ end` always (an empty window has `start == end`).
    #[inline(always)]
    pub(crate) fn window(&mut self, k: usize) -> (usize, usize) {
        let times = self.times;
        let n = times.len();
        let (clock, t) = (self.clock, times[k]);
        let lo = start_bound(clock, t, self.interval.lo);
        let hi = end_bound(clock, t, self.interval.hi);
        self.start = self.start.max(k);
        while self.start < n && clock.offset(times[self.start]) < lo {
            self.start += 1;
        }
        while self.end < n && clock.offset(times[self.end]) <= hi {
            self.end += 1;
        }
        (self.start, self.end.max(self.start))
    }
}

/// If the window of every sample `k` in `range` is `[min(k+p, n), min(k+q, n))` for constants
/// `p < q` (uniform sampling, cut at the end of the trace), returns `(p, q)`. Checks each
/// window against the definition (its ends are the partition points of the bounds); O(|range|).
pub(crate) fn constant_offsets(times: &[f64], interval: Interval, range: std::ops::Range<usize>) -> Option<(usize, usize)> {
    let n = times.len();
    let clock = Clock::of(times);
    let (s0, e0) = window_at(times, range.start, interval);
    if s0 >= e0 {
        return None;
    }
    let (p, q) = (s0 - range.start, e0 - range.start);
    // Interior samples (k + q < n): both window ends inside the trace, so the check is four
    // comparisons on shifted slices, branch-free within a chunk.
    let interior_end = range.end.min(n.saturating_sub(q)).max(range.start);
    let interior = range.start..interior_end;
    if !interior.is_empty() {
        let at = |shift: usize| &times[interior.start + shift..interior.end + shift];
        let (now, first_in, last_in, first_out) = (at(0), at(p), at(q - 1), at(q));
        // The sample before the window must be before its start; with p = 0 it is sample k − 1,
        // outside the window by definition (j ≥ k), so any time passes.
        let before = if p > 0 { at(p - 1) } else { now };
        let before_limit = if p > 0 { 0.0 } else { f64::INFINITY };
        const CHUNK: usize = 4096;
        for c in (0..now.len()).step_by(CHUNK) {
            let end = (c + CHUNK).min(now.len());
            let mut ok = true;
            for i in c..end {
                let (lo, hi) = (start_bound(clock, now[i], interval.lo), end_bound(clock, now[i], interval.hi));
                let offset = |t: f64| clock.offset(t);
                ok &= (offset(first_in[i]) >= lo)
                    & (offset(before[i]) < lo + before_limit)
                    & (offset(last_in[i]) <= hi)
                    & (offset(first_out[i]) > hi);
            }
            if !ok {
                return None;
            }
        }
    }
    // The rest (the window reaches the end of the trace): the definition, sample by sample.
    for k in interior_end..range.end {
        let t = times[k];
        let (lo, hi) = (start_bound(clock, t, interval.lo), end_bound(clock, t, interval.hi));
        let (s, e) = ((k + p).min(n), (k + q).min(n));
        let tau = |j: usize| clock.offset(times[j]);
        let start_ok = (s == n || tau(s) >= lo) && (s == k || tau(s - 1) < lo);
        let end_ok = tau(e - 1) <= hi && (e == n || tau(e) > hi);
        if !(start_ok && end_ok) {
            return None;
        }
    }
    Some((p, q))
}

/// Sliding max (`MAX = true`) or min of width `w` (van Herk 1992, Gil & Werman 1993) over the
/// virtual array `v` of length `len`, `v[j] = values[j]` for `j < values.len()` and `empty`
/// (the operator's identity) beyond: `out[i] = extremum(v[i ..= i + w − 1])` for
/// `i ≤ len − w`. In blocks of `w`: the window starting at `i` is a suffix of `i`'s block and a
/// prefix of the next, so `out[i] = op(suffix[i], prefix[i + w − 1])`. Branch-free, O(1) per
/// element, and streamed block by block so the scratch (`2w` keys) stays in cache.
pub(crate) fn van_herk_gil_werman<const MAX: bool>(
    values: &[Key],
    len: usize,
    w: usize,
    empty: Key,
    out: &mut Vec<Key>,
    (suffix, prefix): (&mut Vec<Key>, &mut Vec<Key>),
) {
    let op = |a: Key, b: Key| if MAX { a.max(b) } else { a.min(b) };
    let load = |block: &mut Vec<Key>, start: usize| {
        let end = (start + w).min(len);
        block.clear();
        block.extend_from_slice(&values[start.min(values.len())..end.min(values.len())]);
        block.resize(end.saturating_sub(start), empty);
    };
    let count = len + 1 - w;
    let mut start = 0;
    while start < count {
        load(suffix, start);
        let mut acc = suffix[suffix.len() - 1];
        for x in suffix.iter_mut().rev() {
            acc = op(acc, *x);
            *x = acc;
        }
        load(prefix, start + w);
        let mut acc = prefix.first().copied().unwrap_or(empty);
        for x in prefix.iter_mut() {
            acc = op(acc, *x);
            *x = acc;
        }
        let outputs = (count - start).min(w);
        out.push(suffix[0]);
        out.extend(suffix[1..outputs].iter().zip(&prefix[..outputs - 1]).map(|(&a, &b)| op(a, b)));
        start += w;
    }
}

/// A monotone deque over `(index, key)` pairs giving the running maximum (`MAX = true`) or
/// minimum of a window whose two ends only move forward. Each index is pushed and popped at
/// most once, so a whole sweep is O(n).
pub(crate) struct MonotoneDeque<'a, const MAX: bool> {
    items: &'a mut Vec<(usize, Key)>,
    head: usize,
}

impl<'a, const MAX: bool> MonotoneDeque<'a, MAX> {
    /// An empty deque reusing `items`' allocation.
    pub(crate) fn new(items: &'a mut Vec<(usize, Key)>) -> Self {
        items.clear();
        MonotoneDeque { items, head: 0 }
    }

    /// Appends sample `index` with value `key`, dropping the entries it dominates.
    #[inline(always)]
    pub(crate) fn push(&mut self, index: usize, key: Key) {
        while self.items.len() > self.head {
            let back = self.items[self.items.len() - 1].1;
            let dominated = if MAX { back <= key } else { back >= key };
            if !dominated {
                break;
            }
            self.items.pop();
        }
        self.items.push((index, key));
    }

    /// Drops the entries whose index is below `start`.
    #[inline(always)]
    pub(crate) fn evict_before(&mut self, start: usize) {
        while self.head < self.items.len() && self.items[self.head].0 < start {
            self.head += 1;
        }
    }

    /// The extremum of the current entries, or `empty` when there are none.
    #[inline(always)]
    pub(crate) fn extremum_or(&self, empty: Key) -> Key {
        if self.head < self.items.len() {
            self.items[self.head].1
        } else {
            empty
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tolerance_keeps_both_ends_of_a_decimal_window() {
        // 0.1 s grid written as decimals, and the same grid accumulated (0.1 + 0.1 + …).
        let decimal: Vec<f64> = (0..10).map(|k| format!("0.{k}").parse().unwrap()).collect();
        let mut accumulated = vec![0.0];
        for _ in 1..10 {
            let last = *accumulated.last().unwrap();
            accumulated.push(last + 0.1);
        }
        let interval = Interval { lo: 0.3, hi: 0.5 };
        for times in [&decimal, &accumulated] {
            assert_eq!(window_at(times, 0, interval), (3, 6));
            assert_eq!(window_at(times, 1, interval), (4, 7));
            let mut cursor = WindowCursor::new(times, interval, 0);
            for k in 0..times.len() {
                let expected: Vec<usize> = (0..times.len()).filter(|&j| in_window(times, k, j, interval)).collect();
                let (s, e) = cursor.window(k);
                assert_eq!((s..e).collect::<Vec<_>>(), expected, "k = {k}");
                assert_eq!(window_at(times, k, interval), (s, e));
            }
        }
    }

    #[test]
    fn windows_never_reach_before_the_current_sample() {
        // Samples closer than the tolerance: [0, 1] at k = 1 must not include sample 0.
        let times = [1.0, 1.0 + 1e-12, 2.0];
        let interval = Interval { lo: 0.0, hi: 1.0 };
        assert_eq!(window_at(&times, 1, interval), (1, 3));
        assert_eq!(WindowCursor::new(&times, interval, 1).window(1), (1, 3));
    }

    #[test]
    fn constant_offsets_on_uniform_and_non_uniform_grids() {
        let times: Vec<f64> = (0..10).map(|k| k as f64 * 0.1).collect();
        let interval = Interval { lo: 0.3, hi: 0.5 };
        assert_eq!(constant_offsets(&times, interval, 0..10), Some((3, 6)));
        let unbounded = Interval { lo: 0.2, hi: f64::INFINITY };
        assert_eq!(constant_offsets(&times, unbounded, 0..10), Some((2, 10)));
        let mut bumped = times.clone();
        bumped[7] = 0.75;
        assert_eq!(constant_offsets(&bumped, interval, 0..10), None);
        // Every window empty (a gap between samples): no offsets, the deque handles it.
        let sparse = [0.0, 1.0, 2.0];
        assert_eq!(constant_offsets(&sparse, Interval { lo: 0.2, hi: 0.5 }, 0..3), None);
    }

    #[test]
    fn van_herk_gil_werman_matches_a_direct_scan() {
        let values = [3i64, 1, 4, 1, 5, 9, 2, 6, 5, 3, 5];
        for padding in [0, 1, 4] {
            let mut padded = values.to_vec();
            padded.resize(values.len() + padding, i64::MIN);
            for w in 1..=padded.len() {
                let (mut out, mut a, mut b) = (Vec::new(), Vec::new(), Vec::new());
                let len = padded.len();
                van_herk_gil_werman::<true>(&values, len, w, i64::MIN, &mut out, (&mut a, &mut b));
                let expected: Vec<i64> = padded.windows(w).map(|x| *x.iter().max().unwrap()).collect();
                assert_eq!(out, expected, "max, w = {w}, padding = {padding}");
                let padded: Vec<i64> = padded.iter().map(|&x| if x == i64::MIN { i64::MAX } else { x }).collect();
                out.clear();
                van_herk_gil_werman::<false>(&values, len, w, i64::MAX, &mut out, (&mut a, &mut b));
                let expected: Vec<i64> = padded.windows(w).map(|x| *x.iter().min().unwrap()).collect();
                assert_eq!(out, expected, "min, w = {w}, padding = {padding}");
            }
        }
    }

    #[test]
    fn monotone_deque_gives_running_extrema() {
        let values = [3i64, 1, 4, 1, 5, 9, 2, 6];
        let mut buf = Vec::new();
        let mut max = MonotoneDeque::<true>::new(&mut buf);
        let mut out = Vec::new();
        for (i, &v) in values.iter().enumerate() {
            max.push(i, v);
            max.evict_before(i.saturating_sub(2));
            out.push(max.extremum_or(i64::MIN));
        }
        assert_eq!(out, [3, 3, 4, 4, 5, 9, 9, 9]);
        let mut buf = Vec::new();
        let mut min = MonotoneDeque::<false>::new(&mut buf);
        min.push(0, 5);
        min.push(1, 7);
        min.evict_before(1);
        assert_eq!(min.extremum_or(0), 7);
        min.evict_before(2);
        assert_eq!(min.extremum_or(0), 0);
    }
}
