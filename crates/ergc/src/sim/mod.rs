//! The `sim` stage: a compiled [`crate::compile::Program`] → a [`Trace`]: the ERG-guided CBF
//! controller a loop steps ([`controller`]), the closed loop of ergc's own runs ([`erg`]), its QP layer ([`qp`]), the rigid-body quadrotor on that loop ([`quadrotor`], [`se3`]) and the recorded run ([`trace`]).

pub mod controller;
pub mod erg;
pub mod hocbf;
pub mod qp;
pub mod quadrotor;
pub mod se3;
pub mod trace;

pub use controller::admit::{Admission, Refusal, ADMIT_SUBSAMPLES};
pub use controller::{Controller, StepError, StepStatus};
pub use trace::{Event, EventKind, Trace};

/// The sample times `t_k = k·dt` of a run, computed so that they print as a user writes them.
///
/// When `dt` is a decimal `m·10⁻ᵈ` (m a positive integer, d ≤ 9 — every step written in a
/// mission file), `t_k = (k·m)/10ᵈ`: one correctly rounded division of two exact integers, so
/// `t_k` is the `f64` nearest the decimal `k·dt` and prints as it (`0.35`, where
/// `35.0 * 0.01` gives `0.35000000000000003`). Otherwise, or past 2⁵³, `t_k = k·dt` in floating
/// point. Either way `|t_k − k·dt| ≤` one rounding of `k·dt`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clock {
    dt: f64,
    /// `(m, 10ᵈ)` when `dt = m/10ᵈ` exactly in `f64`.
    decimal: Option<(f64, f64)>,
}

impl Clock {
    /// The clock of step `dt`.
    pub fn new(dt: f64) -> Clock {
        let decimal = (0..=9).find_map(|d| {
            let scale = 10f64.powi(d);
            let m = (dt * scale).round();
            ((1.0..9.0e15).contains(&m) && m / scale == dt).then_some((m, scale))
        });
        Clock { dt, decimal }
    }

    /// `t_k`.
    #[inline]
    pub fn at(&self, k: usize) -> f64 {
        match self.decimal {
            Some((m, scale)) if (k as f64) * m < 9.007_199_254_740_992e15 => (k as f64 * m) / scale,
            _ => k as f64 * self.dt,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Clock;

    #[test]
    fn sample_times_print_as_written() {
        let c = Clock::new(0.01);
        assert_eq!(c.at(35).to_string(), "0.35");
        assert_eq!(c.at(4723).to_string(), "47.23");
        assert_eq!(Clock::new(0.05).at(7).to_string(), "0.35");
        assert_eq!(Clock::new(0.1).at(3).to_string(), "0.3");
        assert_eq!(Clock::new(2.5).at(3), 7.5);
        // Every sample of a long run is the nearest f64 to the decimal k·dt, within one
        // rounding of the floating-point product.
        for k in 0..200_000usize {
            let t = c.at(k);
            let exact: f64 = format!("{}.{:02}", k / 100, k % 100).parse().unwrap();
            assert_eq!(t, exact, "k = {k}");
            assert!((t - k as f64 * 0.01).abs() <= f64::EPSILON * (k as f64 * 0.01));
        }
        // A step that is no short decimal falls back to k·dt.
        let third = Clock::new(1.0 / 3.0);
        assert_eq!(third.at(3), 3.0 * (1.0 / 3.0));
    }
}
