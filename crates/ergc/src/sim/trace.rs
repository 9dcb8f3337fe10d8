//! The recorded run: one row per sample, stored by column.

use serde::Serialize;

use crate::sim::qp::QpStatus;

/// The slack above which a sample counts as using it (absolute, in the task barrier's units):
/// the one threshold of "the task was relaxed" (W0502, W0311, the report's slack samples, the
/// plots' slack intervals, the controller's event).
pub const SLACK_USED: f64 = 1e-9;

/// Whether slack `s` counts as used, `s > SLACK_USED`. A NaN slack is not counted here: a
/// non-finite step is its own event (E0504), which fails the run.
#[inline]
pub fn slack_used(s: f64) -> bool {
    s > SLACK_USED
}

/// A state or input component larger than this in magnitude (in the mission's units) ends the
/// run as diverged (E0508): far beyond any scene, speed or input bound a mission can state, and
/// far below where the arithmetic loses every digit.
pub const DIVERGED: f64 = 1e6;

/// The first output component that has left the scene `(centre, bound)`
/// ([`crate::compile::Program::scene_bound`]): its distance from the centre, or `None`.
pub fn left_scene(y: &[f64], scene: &(Vec<f64>, f64)) -> Option<f64> {
    y.iter().zip(&scene.0).map(|(v, c)| (v - c).abs()).find(|d| *d > scene.1)
}

/// The event detail of an output that left `scene`: "output, farther than B from the scene's
/// centre" (the report words E0508 with it).
pub fn scene_detail(scene: &(Vec<f64>, f64)) -> String {
    format!(
        "output, farther than {} from the scene's centre ({}× its extent)",
        crate::number::Plain(scene.1),
        crate::number::Plain(crate::compile::SCENE_FACTOR)
    )
}

/// Whether any of `values` is non-finite or beyond [`DIVERGED`].
pub fn diverged(values: &[f64]) -> Option<f64> {
    let beyond = values.iter().copied().filter(|v| v.abs().partial_cmp(&DIVERGED).is_none_or(|o| o.is_gt()));
    beyond.reduce(|a, b| if b.is_nan() || b.abs() > a.abs() { b } else { a })
}

/// A run-time problem, aggregated over the run (E05xx). Recorded, never absorbed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, PartialOrd, Ord)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    /// Δ < 0 at a sample (E0501): the dynamic safety margin was lost.
    DsmNegative,
    /// The task constraint needed slack (W0502): the task was relaxed.
    SlackUsed,
    /// The governor QP was not solved (E0503); g was held.
    QpFailed,
    /// A non-finite number in the state or the QP data (E0504); the run stopped.
    NonFinite,
    /// The agent's clearance to an obstacle was negative (E0505).
    Collision,
    /// The governor was inside an obstacle (E0506).
    GovernorInObstacle,
    /// The agent input exceeded the declared bound `u_max` (E0507).
    InputBoundExceeded,
    /// The state or the input grew beyond [`DIVERGED`] (E0508); the run stopped and failed.
    Diverged,
    /// The line search shortened the governor's step (W0503) to keep `Δ(x_{k+1}, g_{k+1}) ≥ 0`
    /// (docs/method.md#the-safe-step); the worst value is the smallest accepted λ.
    StepShortened,
    /// The governor stalled outside an open reach task's region (W0504, found after the run by
    /// [`crate::report::stall::stall`]); the worst value is the distance left to the region.
    Stalled,
}

/// One kind of event: when it first and last happened, how often, and its worst value.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Event {
    /// What happened.
    pub kind: EventKind,
    /// Time of the first occurrence.
    #[serde(serialize_with = "crate::number::json::f64")]
    pub first_time: f64,
    /// Time of the last occurrence.
    #[serde(serialize_with = "crate::number::json::f64")]
    pub last_time: f64,
    /// Number of samples at which it happened.
    pub count: usize,
    /// The worst value (most negative Δ or clearance, largest slack, largest |u|, …); NaN for a
    /// non-finite number, written to JSON as `"nan"` (never `null`).
    #[serde(serialize_with = "crate::number::json::f64")]
    pub worst: f64,
    /// Time of the worst value.
    #[serde(serialize_with = "crate::number::json::f64")]
    pub worst_time: f64,
    /// A detail (the QP status, the obstacle's name, …).
    pub detail: String,
}

/// The trace of a run. Every column has one entry per sample; sample k is at `t[k]`.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Trace {
    /// Sample times.
    pub t: Vec<f64>,
    /// Agent output y = Cx, one column per component.
    pub y: Vec<Vec<f64>>,
    /// Governor g, one column per component.
    pub g: Vec<Vec<f64>>,
    /// Plant state x, one column per component.
    pub x: Vec<Vec<f64>>,
    /// Governor direction u_g from the QP, one column per component.
    pub u_g: Vec<Vec<f64>>,
    /// Agent input u = K(x − x̄_g) + ū_g, one column per input.
    pub u: Vec<Vec<f64>>,
    /// Dynamic safety margin Δ.
    pub dsm: Vec<f64>,
    /// Lyapunov energy V = (x − x̄_g)ᵀ P (x − x̄_g).
    pub v: Vec<f64>,
    /// Smooth-min task barrier b(g, t) over the active tasks (+∞ when none is active).
    pub task_barrier: Vec<f64>,
    /// Distance d_s of the governor to the nearest (inflated) obstacle.
    pub governor_clearance: Vec<f64>,
    /// Agent clearance to each obstacle (signed distance minus inflation), one column each — for
    /// a map of at most [`crate::limits::CLEARANCE_COLUMNS`] obstacles (and every quadrotor run);
    /// empty for a larger one, which records [`Trace::clearance_min`] instead.
    pub clearance: Vec<Vec<f64>>,
    /// Without per-obstacle columns (a map of more than [`crate::limits::CLEARANCE_COLUMNS`]
    /// obstacles): the agent's smallest clearance `min_j sd_j(y) − inflation_j` at each sample
    /// (NaN distances passed over; `+∞` if every one is); empty otherwise.
    pub clearance_min: Vec<f64>,
    /// The obstacle of [`Trace::clearance_min`] at each sample (the first of equal ones;
    /// `u32::MAX` when none has a number); empty when the trace has per-obstacle columns.
    pub clearance_nearest: Vec<u32>,
    /// Task slack s (a sample uses slack when [`slack_used`]).
    pub slack: Vec<f64>,
    /// Governor QP status.
    pub qp_status: Vec<QpStatus>,
    /// Number of active task barriers.
    pub active_tasks: Vec<u32>,
    /// Aggregated run-time events.
    pub events: Vec<Event>,
    /// Whether the run stopped early (a non-finite number).
    pub stopped_early: bool,
    /// The input disturbance w_k held over each step, per input (a perturbed run's; empty
    /// otherwise): the plant received u_k + w_k ([`crate::sim::erg::Truth`]).
    pub w: Vec<Vec<f64>>,
}

impl Trace {
    /// An empty trace with room for every sample of `program`'s run: with a clearance column per
    /// obstacle for a map of at most [`crate::limits::CLEARANCE_COLUMNS`] obstacles, else with
    /// [`Trace::clearance_min`] and [`Trace::clearance_nearest`].
    pub fn with_capacity(program: &crate::compile::Program) -> Trace {
        Trace::with_clearances(program, crate::limits::clearance_columns(program.obstacles.len()))
    }

    /// [`Trace::with_capacity`] with a clearance column per obstacle whatever their number
    /// (the quadrotor's run, whose vehicle re-checks each obstacle).
    pub fn with_every_clearance(program: &crate::compile::Program) -> Trace {
        Trace::with_clearances(program, true)
    }

    fn with_clearances(program: &crate::compile::Program, every_clearance: bool) -> Trace {
        let pl = &program.plant;
        let samples = program.simulate.steps + 1;
        // Not `vec![Vec::with_capacity(samples); k]`: a clone does not keep the capacity.
        let columns = |k: usize| (0..k).map(|_| Vec::with_capacity(samples)).collect::<Vec<Vec<f64>>>();
        Trace {
            t: Vec::with_capacity(samples),
            y: columns(pl.p),
            g: columns(pl.p),
            x: columns(pl.n),
            u_g: columns(pl.p),
            u: columns(pl.m),
            dsm: Vec::with_capacity(samples),
            v: Vec::with_capacity(samples),
            task_barrier: Vec::with_capacity(samples),
            governor_clearance: Vec::with_capacity(samples),
            clearance: columns(if every_clearance { program.obstacles.len() } else { 0 }),
            clearance_min: Vec::with_capacity(if every_clearance { 0 } else { samples }),
            clearance_nearest: Vec::with_capacity(if every_clearance { 0 } else { samples }),
            slack: Vec::with_capacity(samples),
            qp_status: Vec::with_capacity(samples),
            active_tasks: Vec::with_capacity(samples),
            events: Vec::new(),
            stopped_early: false,
            w: Vec::new(),
        }
    }

    /// Records the agent's clearances of one sample: `each` (one per obstacle) into the columns
    /// when the trace has them, else their smallest and its obstacle (`nearest`, as
    /// [`crate::sim::erg::nearest_obstacle`] gives it).
    pub(crate) fn push_clearance(&mut self, obstacles: usize, each: &[f64], nearest: Option<(usize, f64)>) {
        if obstacles == 0 {
            return;
        }
        if !self.clearance.is_empty() {
            for (column, c) in self.clearance.iter_mut().zip(each) {
                column.push(*c);
            }
        } else if let Some((j, c)) = nearest {
            self.clearance_min.push(c);
            self.clearance_nearest.push(j as u32);
        } else {
            self.clearance_min.push(f64::INFINITY);
            self.clearance_nearest.push(u32::MAX);
        }
    }

    /// The agent's smallest clearance at sample `k` over every obstacle and the obstacle (the
    /// first of equal ones), from the columns or [`Trace::clearance_min`]; `None` without
    /// obstacles or when no distance is a number.
    pub fn nearest_clearance(&self, k: usize) -> Option<(usize, f64)> {
        if !self.clearance.is_empty() {
            let (mut best, mut nearest) = (f64::INFINITY, None);
            for (j, c) in self.clearance.iter().enumerate() {
                if let Some(&d) = c.get(k) {
                    if d < best {
                        (best, nearest) = (d, Some(j));
                    }
                }
            }
            return nearest.map(|j| (j, best));
        }
        let (&c, &j) = (self.clearance_min.get(k)?, self.clearance_nearest.get(k)?);
        (j != u32::MAX).then_some((j as usize, c))
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether the trace has no samples.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Records an occurrence of `kind` at `time` with `value`; `worse(a, b)` says whether `a`
    /// is worse than `b`.
    pub(crate) fn event(&mut self, kind: EventKind, time: f64, value: f64, worse: fn(f64, f64) -> bool, detail: &str) {
        record_event(&mut self.events, kind, time, value, worse, detail);
    }

    /// The event of `kind`, if it happened.
    pub fn find(&self, kind: EventKind) -> Option<&Event> {
        self.events.iter().find(|e| e.kind == kind)
    }
}

/// Records an occurrence of `kind` at `time` with `value` into `events`, aggregated by kind;
/// `worse(a, b)` says whether `a` is worse than `b`. Allocates only for a kind's first record.
pub(crate) fn record_event(events: &mut Vec<Event>, kind: EventKind, time: f64, value: f64, worse: fn(f64, f64) -> bool, detail: &str) {
    match events.iter_mut().find(|e| e.kind == kind) {
        Some(e) => {
            e.count += 1;
            e.last_time = time;
            if worse(value, e.worst) {
                e.worst = value;
                e.worst_time = time;
            }
        }
        None => events.push(Event {
            kind,
            first_time: time,
            last_time: time,
            count: 1,
            worst: value,
            worst_time: time,
            detail: detail.to_string(),
        }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_non_finite_worst_value_is_spelled_out_in_json() {
        let mut trace = Trace::default();
        trace.event(EventKind::NonFinite, 1.5, f64::NAN, |_, _| false, "state");
        trace.event(EventKind::DsmNegative, 2.0, f64::NEG_INFINITY, |a, b| a < b, "");
        let json = serde_json::to_string(&trace.events).unwrap();
        assert!(!json.contains("null"), "{json}");
        assert!(json.contains(r#""worst":"nan""#) && json.contains(r#""worst":"-inf""#), "{json}");
    }
}
