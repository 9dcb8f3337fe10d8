//! A stalled governor (W0504, docs/method.md#stalls): the ERG is a local method, and its
//! governor can come to rest in front of an obstacle with a reach task still open. This finds
//! such a stall in a finished run and says where, since when, and which constraint holds the
//! governor there.
//!
//! The rule, stated once: let T be the reach task (`F[a, b] ψ`) with the earliest deadline that
//! the governor never satisfies in its window. At sample k (with t_k ≤ b), the governor is
//! *stalled* when g_k is outside ψ (h_T(g_k) < 0) and its speed over the last
//! [`STALL_WINDOW`] seconds, `v_k = |g_k − g_j| / (t_k − t_j)`, is both below
//! [`STALL_FRACTION`] of the fastest it has moved so far (it has stopped, on its own scale) and
//! too slow to cover its distance to ψ, `−h_T(g_k)`, in the mission's whole horizon. A stall is reported when the stalled
//! stretch lasts to T's deadline (or to the end of the run, if that comes first): a governor
//! that slows down and then moves on, or one that is still moving at the deadline (late, not
//! stuck), is not a stall. The report gives where the stretch began (its first sample's g),
//! since when, the distance left at its end, and the term of Δ that is smallest there
//! ([`crate::sim::erg::dsm_binding`]) with the governor direction's size |u_g|: the governor
//! moves at `k_g·Δ·u_g`, so one of the two is what holds it.

use crate::compile::{Program, TaskKind};
use crate::number::fixed;
use crate::sim::erg::{dsm_binding, DsmTerm};
use crate::sim::trace::{Event, EventKind, Trace};
use crate::time::within;

/// The window over which the governor's speed is measured, in seconds.
pub const STALL_WINDOW: f64 = 1.0;

/// A governor moving slower than this fraction of its own fastest speed so far is not moving.
pub const STALL_FRACTION: f64 = 0.05;

/// The stalled stretch of a run, if there is one (see the module docs for the rule).
pub fn stall(program: &Program, trace: &Trace, source: &str) -> Option<Event> {
    let n = trace.len();
    let p = trace.g.len();
    if n < 2 || p == 0 || trace.g.iter().any(|c| c.len() < n) || trace.x.iter().any(|c| c.len() < n) {
        return None;
    }
    // g by sample, row-major, once: the scans below read whole governor positions.
    let rows: Vec<f64> = (0..n).flat_map(|k| trace.g.iter().map(move |c| c[k])).collect();
    let g_at = |k: usize| -> &[f64] { &rows[k * p..(k + 1) * p] };
    let t = &trace.t;
    // The earliest-deadline reach task the governor never satisfies in its window.
    let task = program
        .tasks
        .iter()
        .filter(|task| task.kind == TaskKind::Eventually)
        .filter(|task| !(0..n).any(|k| within(t[k], task.window.0, task.window.1) && task.h.holds(g_at(k))))
        .min_by(|a, b| a.window.1.total_cmp(&b.window.1))?;
    let deadline = task.window.1;
    // The last sample at or before the deadline.
    let last = (0..n).rev().find(|&k| t[k] <= deadline || within(t[k], deadline, deadline))?;
    let horizon = program.simulate.horizon;
    // The governor's speed over the window ending at each sample (NaN before a whole window),
    // and the fastest it has been up to each sample.
    let mut speed = vec![f64::NAN; n];
    let mut j = 0;
    for k in 1..n {
        let from = t[k] - STALL_WINDOW;
        while j + 1 < k && t[j + 1] <= from {
            j += 1;
        }
        if t[k] - t[j] >= 0.5 * STALL_WINDOW {
            let moved: f64 = trace.g.iter().map(|c| (c[k] - c[j]) * (c[k] - c[j])).sum::<f64>().sqrt();
            speed[k] = moved / (t[k] - t[j]);
        }
    }
    let mut peak = vec![0.0f64; n];
    for k in 1..n {
        peak[k] = if speed[k].is_nan() { peak[k - 1] } else { peak[k - 1].max(speed[k]) };
    }
    let stalled = |k: usize| -> bool {
        let h = task.h.eval_value(g_at(k));
        h < 0.0 && speed[k] < STALL_FRACTION * peak[k] && speed[k] * horizon < -h
    };
    if !stalled(last) {
        return None;
    }
    let mut start = last;
    while start > 0 && stalled(start - 1) {
        start -= 1;
    }
    let since = t[start];
    let where_ = g_at(start);
    let g_end = g_at(last);
    let x_end: Vec<f64> = trace.x.iter().map(|c| c[last]).collect();
    let distance = -task.h.eval_value(g_end);
    let (dsm, term) = dsm_binding(program, &x_end, g_end);
    let u_g = trace.u_g.iter().map(|c| c.get(last).copied().unwrap_or(f64::NAN).powi(2)).sum::<f64>().sqrt();
    let point = where_.iter().map(|v| fixed(*v, 2).to_string()).collect::<Vec<_>>().join(", ");
    let blocked = match term {
        DsmTerm::Obstacle { obstacle } => {
            let ob = &program.obstacles[obstacle];
            let d = ob.shape.signed_distance(g_end) - ob.inflation;
            format!("`{}`'s obstacle term (the governor's clearance to it is {})", ob.name, fixed(d, 3))
        }
        DsmTerm::Input { input } => format!("the input term of u{input} (the bound u_max = {})", program.plant.u_max.unwrap_or(f64::NAN)),
        DsmTerm::None => "none (no obstacle, no input bound: Δ = 1)".to_string(),
    };
    let detail = format!(
        "at ({point}), `{}` still {} from its region when due at t = {} s; at the end of the stall Δ = {}, its smallest term {blocked}, and |u_g| = {}",
        source.get(task.origin.start as usize..task.origin.end as usize).unwrap_or("the reach task"),
        fixed(distance, 3),
        fixed(deadline, 2),
        fixed(dsm, 4),
        fixed(u_g, 4),
    );
    Some(Event {
        kind: EventKind::Stalled,
        first_time: since,
        last_time: t[last],
        count: last - start + 1,
        worst: distance,
        worst_time: t[last],
        detail,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn run(text: &str) -> (Program, Trace) {
        let loaded = crate::pipeline::load(0, text, &Default::default()).expect("the mission compiles");
        let run = crate::pipeline::simulate(&loaded, crate::check::typed::Controller::Erg).expect("it runs");
        (loaded.program, run.trace)
    }

    /// The goal in a pen whose only opening, a 0.1 m slit, faces the start: no planned route
    /// (docs/method.md#planning) helps, so the governor stalls in front of the wall
    /// (specs/examples/stalled_governor.stl).
    const PEN: &str = "
plant double_integrator { dim = 2, kp = -6.0, kd = -4.0, start = (0.0, 0.0) }
simulate { dt = 0.01, horizon = 30 }
obstacle wall_low  = box((1.5, -2.0), (2.0, -0.05))
obstacle wall_high = box((1.5, 0.05), (2.0, 2.0))
obstacle pen_low   = box((2.0, -2.0), (6.0, -1.5))
obstacle pen_high  = box((2.0, 1.5), (6.0, 2.0))
obstacle pen_back  = box((6.0, -2.0), (6.5, 2.0))
region goal = circle((4.0, 0.0), 0.4)
spec F[5, 30] in(goal)
";

    #[test]
    fn a_governor_in_front_of_a_walled_pen_is_stalled() {
        let (program, trace) = run(PEN);
        let e = stall(&program, &trace, PEN).expect("a stall");
        assert_eq!(e.kind, EventKind::Stalled);
        // It comes to rest early, in front of the wall's face at x = 1.5, and stays.
        assert!(e.first_time > 1.0 && e.first_time < 10.0, "{e:?}");
        assert_eq!(e.last_time, 30.0);
        assert!(e.worst > 2.0 && e.worst < 3.0, "{e:?}");
        assert!(e.detail.contains("`wall_high`'s obstacle term") || e.detail.contains("`wall_low`'s obstacle term"), "{}", e.detail);
        // Cross-check the rule on the trace itself: at the stall's end the governor moved less
        // in the last second than horizon·speed would need.
        let k = trace.len() - 1;
        let j = trace.t.iter().position(|&t| t >= trace.t[k] - STALL_WINDOW).unwrap();
        let moved = (trace.g[0][k] - trace.g[0][j]).hypot(trace.g[1][k] - trace.g[1][j]);
        assert!(moved / (trace.t[k] - trace.t[j]) * 30.0 < e.worst);
    }

    #[test]
    fn a_mission_that_reaches_its_goal_has_no_stall() {
        // The pen opened by a 1 m gap.
        let text = PEN.replace("(2.0, -0.05)", "(2.0, -0.5)").replace("box((1.5, 0.05)", "box((1.5, 0.5)");
        let (program, trace) = run(&text);
        assert!(stall(&program, &trace, &text).is_none());
    }

    #[test]
    fn a_governor_still_moving_at_its_deadline_is_late_not_stalled() {
        // Nothing in the way, but 40 m in 12 s: the governor (at most 3 m/s along x) is on its way
        // when the deadline comes (12 s is above the least travel time, 9.31 s, so E0312 does
        // not refuse it before the run).
        let text = "
plant double_integrator { dim = 2, kp = -6.0, kd = -4.0, start = (0.0, 0.0) }
simulate { dt = 0.01, horizon = 12 }
region goal = circle((40.0, 0.0), 0.5)
spec F[5, 12] in(goal)
";
        let loaded = crate::pipeline::load(0, text, &Default::default()).expect("the mission compiles");
        let run = crate::pipeline::simulate(&loaded, crate::check::typed::Controller::Erg).expect("it runs");
        assert!(!run.report.verdict.satisfied);
        assert!(stall(&loaded.program, &run.trace, text).is_none());
    }
}
