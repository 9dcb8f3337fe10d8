//! The sizes ergc accepts, in one place, and the one check each goes through
//! (docs/reliability.md#8-limits).
//!
//! A run's size is fixed before it starts: `steps = round(horizon / dt)` governor steps, and
//! the memory its trace, its `trace.csv` and the report's monitor need, `samples × (columns ×
//! bytes per cell + signals × 8)` ([`run_bytes`]). Both are checked by [`steps`] and [`run_bytes`], from `ergc check` (an
//! explicit `simulate { horizon }` and the horizon implied by the spec's last deadline) and
//! again by the compiler on the mission as it will run (after `--param`, `--horizon` and the
//! other overrides), so no path reaches the simulator with a run that cannot fit.

/// The most governor steps one run takes: `round(horizon / dt) ≤ 10⁸`.
pub const MAX_STEPS: f64 = 1e8;

/// The most memory one run's recorded trace and its `trace.csv` may need, by [`run_bytes`]:
/// 1 GiB. Past it, the mission is refused before running (E0414).
pub const MAX_RUN_BYTES: u64 = 1 << 30;

/// Bytes one recorded number needs in memory: the `f64` in the trace (8), and its `trace.csv`
/// cell, at most 25 characters with the separator (`-1.2345678901234567e-100,`), counted
/// twice for the writer's buffer growing by doubling.
pub const BYTES_PER_CELL: u64 = 8 + 2 * 25;

/// The most obstacles whose clearances a run records one column each (in the trace and
/// `trace.csv`): a larger map records, per sample, the agent's smallest clearance and its
/// obstacle (two columns, `clearance_min` and `clearance_nearest`), so that a sample costs
/// `O(1)` numbers and a step `O(log N)` work, not `O(N)` (docs/performance.md#obstacles-in-a-spatial-index).
pub const CLEARANCE_COLUMNS: usize = 64;

/// Whether a map of `obstacles` obstacles records one clearance column per obstacle
/// ([`CLEARANCE_COLUMNS`]).
pub fn clearance_columns(obstacles: usize) -> bool {
    obstacles <= CLEARANCE_COLUMNS
}

/// The most runs one sweep makes (grid points × controllers × HOCBF gain pairs).
pub const MAX_SWEEP_RUNS: u64 = 1_000_000;

/// The most worker threads `sweep --jobs` starts.
pub const MAX_JOBS: usize = 1024;

/// The most steps one of the compiler's own reachability runs takes (docs/method.md#funnel-construction,
/// step 2): a run needing more stops there, and its stage counts as not reached within it.
pub const COMPILE_RUN_STEPS: usize = 2_000_000;

/// The steps of a compiler run covering `limit` seconds at step `dt`: `ceil(limit / dt)`, at
/// least 1 and at most [`COMPILE_RUN_STEPS`] (a non-finite count is the maximum).
pub fn compile_run_steps(limit: f64, dt: f64) -> usize {
    let steps = (limit / dt).ceil();
    if steps.is_finite() && steps >= 1.0 {
        (steps as usize).min(COMPILE_RUN_STEPS)
    } else if steps.is_finite() {
        1
    } else {
        COMPILE_RUN_STEPS
    }
}

/// The longest line `ergc monitor --follow` reads (1 MiB, some 40,000 numeric cells): a longer
/// one is E0611 after reading at most this much of it (docs/reliability.md#bounded-work-in-the-plots-and-the-cli).
pub const MAX_FOLLOW_LINE: usize = 1 << 20;

/// Why a `dt`/`horizon` pair is refused.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum StepsError {
    /// `horizon < dt`: the run would take no step (or one past the horizon).
    ShorterThanStep,
    /// More than [`MAX_STEPS`] steps (the count, possibly `∞`).
    TooMany(f64),
}

/// The number of governor steps of a run, `round(horizon / dt)`, when `dt ≤ horizon` and the
/// count is at most [`MAX_STEPS`]. `dt` and `horizon` are positive finite numbers (checked
/// before); a non-finite count is [`StepsError::TooMany`].
pub fn steps(dt: f64, horizon: f64) -> Result<usize, StepsError> {
    let count = (horizon / dt).round();
    if count.is_nan() || count > MAX_STEPS {
        return Err(StepsError::TooMany(count));
    }
    if horizon < dt || count < 1.0 {
        return Err(StepsError::ShorterThanStep);
    }
    Ok(count as usize)
}

/// The numbers a run records per sample: the trace's columns (`t`, y, g, x, u_g, u, Δ, V, the
/// task barrier, the governor's clearance, one clearance per obstacle — or the smallest
/// clearance and its obstacle past [`CLEARANCE_COLUMNS`] obstacles, except for a quadrotor —
/// slack, QP status, active tasks) and, for a quadrotor, the rigid body's (reference position
/// and clearances, velocity, thrust, moment, tilt, tracking and attitude errors, written to
/// `vehicle.csv`).
pub fn columns(n: usize, m: usize, p: usize, obstacles: usize, quadrotor: bool) -> u64 {
    let clearances = if quadrotor || clearance_columns(obstacles) { obstacles } else { 2 };
    let trace = 1 + 3 * p + n + m + 4 + clearances + 3;
    let vehicle = if quadrotor { 3 + obstacles + 3 + 1 + 3 + 3 } else { 0 };
    (trace + vehicle) as u64
}

/// The memory a run of `steps` steps needs: `(steps + 1) · (columns · BYTES_PER_CELL +
/// signals · 8)`, saturating — `columns` recorded numbers per sample ([`columns`]) and
/// `signals` robustness signals of the report's monitor (one per formula node, for the agent
/// and for the governor, an `f64` per sample each).
pub fn run_bytes(steps: usize, columns: u64, signals: u64) -> u64 {
    let per_sample = columns.saturating_mul(BYTES_PER_CELL).saturating_add(signals.saturating_mul(8));
    (steps as u64).saturating_add(1).saturating_mul(per_sample)
}

/// The most steps a run of `columns` recorded numbers and `signals` monitored signals may
/// take: the smaller of [`MAX_STEPS`] and the [`MAX_RUN_BYTES`] budget of [`run_bytes`].
pub fn max_steps(columns: u64, signals: u64) -> u64 {
    let per_sample = run_bytes(0, columns, signals).max(1);
    (MAX_RUN_BYTES / per_sample).saturating_sub(1).min(MAX_STEPS as u64)
}

/// `a × b × …` of the sizes, `None` when the product exceeds `u64`.
pub fn product(sizes: impl IntoIterator<Item = u64>) -> Option<u64> {
    sizes.into_iter().try_fold(1u64, |acc, s| acc.checked_mul(s))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_are_counted_once_and_bounded() {
        assert_eq!(steps(0.01, 20.0), Ok(2000));
        assert_eq!(steps(1e-6, 100.0), Ok(100_000_000));
        assert_eq!(steps(0.01, 1e9), Err(StepsError::TooMany(1e11)));
        assert_eq!(steps(f64::MIN_POSITIVE, 1e300), Err(StepsError::TooMany(f64::INFINITY)));
        // dt = 100, horizon = 20 used to take 0 steps and report "safe"; dt = 30 ran to t = 30.
        assert_eq!(steps(100.0, 20.0), Err(StepsError::ShorterThanStep));
        assert_eq!(steps(30.0, 20.0), Err(StepsError::ShorterThanStep));
        assert_eq!(steps(20.0, 20.0), Ok(1));
    }

    #[test]
    fn the_memory_budget_bounds_the_steps() {
        // The double integrator with one obstacle records 21 numbers per sample.
        let c = columns(4, 2, 2, 1, false);
        assert_eq!(c, 21);
        let most = max_steps(c, 6);
        assert!(run_bytes(most as usize, c, 6) <= MAX_RUN_BYTES);
        assert!(run_bytes(most as usize + 1, c, 6) > MAX_RUN_BYTES);
        // 10⁸ steps of it would need ~122 GB: refused, not attempted.
        assert!(run_bytes(100_000_000, c, 6) > 100 * MAX_RUN_BYTES);
        // 100,000 obstacles: two clearance columns, as many steps as with 66 (a quadrotor,
        // which records every obstacle's clearance, a few steps only).
        assert_eq!(columns(4, 2, 2, 100_000, false), columns(4, 2, 2, 66, false));
        assert_eq!(columns(4, 2, 2, 64, false), 21 + 63);
        assert!(max_steps(columns(4, 2, 2, 100_000, true), 6) < 200);
        assert_eq!(run_bytes(usize::MAX, u64::MAX, 0), u64::MAX);
        assert_eq!(product([100_000, 100_000, 2]), Some(20_000_000_000));
        assert_eq!(product([u64::MAX, 2]), None);
    }
}
