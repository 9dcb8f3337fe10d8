//! Time tolerances: the one rule by which the monitor, the simulator and the compiler decide
//! whether a sample time lies in a time window (docs/semantics.md#time).
//!
//! Every window end is measured on the trace's own clock: as an *offset* `τ = t − t₀` from the
//! trace's first sample `t₀`, in the trace's time unit. The tolerance at a window end at offset
//! `x` is
//!
//! ```text
//! ε(x) = 1e-9 · max(1, |x|)  +  r,      r = 2⁻⁵⁰ · |t₀|
//! ```
//!
//! The first term makes a window written in decimals keep both of its ends on a decimal grid
//! (`0.1 + 0.2 > 0.3`); it is relative to the offset, not to the absolute time, so it does not
//! grow with `|t₀|`. The second, `r` (between 4 and 8 units in the last place of `t₀`), is the
//! resolution of the time column itself: at `t₀ ≈ 1.7e9` s the doubles are 2.4e-7 s apart, so a
//! time written `1700000000.3` is known only to that. Neither term depends on where in the trace
//! a window lies beyond its offset, so the windows of a trace and of the same trace shifted by
//! an exactly representable offset are the same sets, except for sample times within `r` of a
//! window end (docs/reliability.md#time-windows-at-any-scale).
//!
//! The simulator's and the compiler's traces start at `t = 0`, where `r = 0` and offsets are
//! times: [`tolerance`] and [`within`] are the rule on that clock, [`Clock::ZERO`].

/// The relative part of the tolerance at a window end (see the module documentation).
pub const RELATIVE: f64 = 1e-9;

/// `r / |t₀|`: 2⁻⁵⁰, between 4 and 8 units in the last place of `t₀`.
pub const RESOLUTION: f64 = 1.0 / (1u64 << 50) as f64;

/// The relative part of the tolerance, `1e-9 · max(1, |x|)`, at a window end at offset `x`
/// (the whole tolerance on a clock starting at 0).
#[inline(always)]
pub fn tolerance(x: f64) -> f64 {
    RELATIVE * x.abs().max(1.0)
}

/// Whether time `t` lies in `[lo, hi]` on a clock starting at 0 (the simulator's and the
/// compiler's): `lo − ε(lo) ≤ t ≤ hi + ε(hi)`, with `ε` the [`tolerance`].
#[inline(always)]
pub fn within(t: f64, lo: f64, hi: f64) -> bool {
    Clock::ZERO.within(t, lo, hi)
}

/// The tolerance at a window end or time mark `x` on a clock starting at 0, [`tolerance`], and
/// 0 at an infinite `x` (an open window end is compared as it is).
#[inline(always)]
fn at(x: f64) -> f64 {
    if x.is_finite() {
        tolerance(x)
    } else {
        0.0
    }
}

/// `t` is not after `x` on a clock starting at 0: `t ≤ x + ε(x)`.
#[inline(always)]
pub fn not_after(t: f64, x: f64) -> bool {
    t <= x + at(x)
}

/// `t` is not before `x`: `t ≥ x − ε(x)`.
#[inline(always)]
pub fn not_before(t: f64, x: f64) -> bool {
    t >= x - at(x)
}

/// `t` is before `x` beyond the tolerance: `t < x − ε(x)`.
#[inline(always)]
pub fn before(t: f64, x: f64) -> bool {
    t < x - at(x)
}

/// `t` is after `x` beyond the tolerance: `t > x + ε(x)`.
#[inline(always)]
pub fn after(t: f64, x: f64) -> bool {
    t > x + at(x)
}

/// `t` and `x` are the same time within the tolerance at `x`.
#[inline(always)]
pub fn coincide(t: f64, x: f64) -> bool {
    not_before(t, x) && not_after(t, x)
}

/// A trace's clock: its first sample time `t₀` and the resolution `r = 2⁻⁵⁰ · |t₀|` of its time
/// column.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clock {
    origin: f64,
    resolution: f64,
}

impl Clock {
    /// The clock of a trace starting at `t = 0` (`r = 0`).
    pub const ZERO: Clock = Clock { origin: 0.0, resolution: 0.0 };

    /// The clock of a trace whose first sample is at `origin` (a non-finite origin, which no
    /// validated trace has, gives [`Clock::ZERO`]).
    pub fn new(origin: f64) -> Clock {
        if origin.is_finite() {
            Clock { origin, resolution: origin.abs() * RESOLUTION }
        } else {
            Clock::ZERO
        }
    }

    /// The clock of a trace whose sample times are `times` (its first; [`Clock::ZERO`] when
    /// empty).
    pub fn of(times: &[f64]) -> Clock {
        times.first().map_or(Clock::ZERO, |&t| Clock::new(t))
    }

    /// `t₀`.
    pub fn origin(self) -> f64 {
        self.origin
    }

    /// `r`, in the trace's time unit.
    pub fn resolution(self) -> f64 {
        self.resolution
    }

    /// The offset `t − t₀` of time `t`, rounded once: non-decreasing in `t`, and for `t` within
    /// a factor 2 of `t₀` exact (Sterbenz).
    #[inline(always)]
    pub fn offset(self, t: f64) -> f64 {
        t - self.origin
    }

    /// The smallest offset inside a window that opens at offset `x`: `(x − 1e-9·max(1, |x|)) − r`,
    /// rounded in that order, which makes it non-decreasing in `x` (the window cursors rely on
    /// it).
    #[inline(always)]
    pub fn lowest(self, x: f64) -> f64 {
        (x - tolerance(x)) - self.resolution
    }

    /// The largest offset inside a window that closes at offset `x`: `(x + 1e-9·max(1, |x|)) + r`
    /// (`+∞` for `x = +∞`), non-decreasing in `x`.
    #[inline(always)]
    pub fn highest(self, x: f64) -> f64 {
        (x + tolerance(x)) + self.resolution
    }

    /// Whether time `t` lies in the window `[lo, hi]` of absolute times:
    /// `lowest(lo − t₀) ≤ t − t₀ ≤ highest(hi − t₀)`.
    #[inline(always)]
    pub fn within(self, t: f64, lo: f64, hi: f64) -> bool {
        let x = self.offset(t);
        x >= self.lowest(self.offset(lo)) && x <= self.highest(self.offset(hi))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn resolution_covers_the_spacing_of_the_time_column() {
        for t0 in [1.7e9, 1.7e18, -3.5e12, 1.0, 1e-300] {
            let clock = Clock::new(t0);
            let ulp = t0.abs().next_up() - t0.abs();
            assert!(clock.resolution() >= 4.0 * ulp && clock.resolution() < 8.0 * ulp, "t0 = {t0:e}");
        }
        assert_eq!(Clock::new(0.0), Clock::ZERO);
        assert_eq!(Clock::new(f64::NAN), Clock::ZERO);
        assert_eq!(Clock::of(&[]), Clock::ZERO);
    }

    #[test]
    fn the_zero_clock_is_the_relative_rule() {
        assert!(within(0.3, 0.1 + 0.2, 0.5));
        assert!(within(1000.0 + 1e-7, 0.0, 1000.0));
        assert!(!within(1000.0 + 2e-6, 0.0, 1000.0));
        assert!(!within(0.1 - 2e-9, 0.1, 0.2));
        assert_eq!(tolerance(0.5), 1e-9);
        assert_eq!(tolerance(-2000.0), 1e-9 * 2000.0);
    }

    #[test]
    fn epoch_windows_are_as_wide_as_at_zero() {
        // F[0, 0.1] at t0 = 1.7e9 s: a sample 1.5 s later is outside (the relative rule on
        // absolute times allowed 1.7 s), one written 0.1 s later is inside.
        let clock = Clock::new(1.7e9);
        assert!(!clock.within(1.7e9 + 1.5, 1.7e9, 1.7e9 + 0.1));
        let written: f64 = "1700000000.1".parse().unwrap();
        assert!(clock.within(written, 1.7e9, 1.7e9 + 0.1));
        let clock = Clock::new(1.7e18);
        assert!(!clock.within(1.7e18 + 1.5e9, 1.7e18, 1.7e18 + 1e8));
        assert!(clock.within(1.7e18 + 1e8, 1.7e18, 1.7e18 + 1e8));
    }

    #[test]
    fn window_ends_are_monotone_across_binades() {
        // lowest/highest never decrease, even where the relative term's rounding steps.
        for clock in [Clock::ZERO, Clock::new(1.7e9), Clock::new(-1e15)] {
            for centre in [1.0f64, 2.0, 1024.0, 4.0e6, -1.0, -4096.0] {
                let mut x = centre;
                for _ in 0..64 {
                    x = x.next_down();
                }
                let (mut lo, mut hi) = (clock.lowest(x), clock.highest(x));
                for _ in 0..128 {
                    x = x.next_up();
                    assert!(clock.lowest(x) >= lo && clock.highest(x) >= hi, "{clock:?} at {x:e}");
                    (lo, hi) = (clock.lowest(x), clock.highest(x));
                }
            }
        }
    }
}
