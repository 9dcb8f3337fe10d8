//! Funnel construction (docs/method.md#funnel-construction): t*, γ₀, γ∞ and η chosen so that
//! the smooth minimum of the *active* barriers is non-negative along a nominal governor
//! trajectory, which is measured on the compiled closed loop itself.
//!
//! The steps:
//! 1. **Stages.** Reach tasks (`F`, the `F` part of an until, and `G[a,b]` with a > 0 whose ψ
//!    does not hold at g₀) are ordered by window; each is a stage with a target ξ_s, the point
//!    that maximises min(h_s, h_G) over the `G` tasks whose window meets the stage's.
//! 2. **Reachability.** From rest at the previous stage's end point, the governor and plant
//!    are simulated with the task row pulled at full authority (a constant funnel far above
//!    h, so u_g saturates its box and Δ alone limits the speed). The stage's duration L_s is
//!    the first time the governor is at depth `PULL_DEPTH · h_s(ξ_s)` and the agent satisfies
//!    ψ_s. Earliest completion: `E_s = max(a_s, E_{s−1} + L_s)`; a window end below it is
//!    unreachable: no construction, the default funnels (W0311).
//! 3. **t\*.** `t*_s = clamp(t*_{s−1} + σ L_s, a_s, b_s)` with σ the largest of
//!    [`SAFETY_FACTORS`] for which every stage fits its window (the user's `@ t` wins).
//! 4. **Nominal trajectory.** g_nom follows each stage's measured path from t*_{s−1} at the
//!    measured (full-authority) speed, and rests at its end point until t*_s. The funnels are
//!    built below it, so a governor that is on the funnel's boundary at any time can still get
//!    ahead of it at full authority; a path stretched over [t*_{s−1}, t*_s] instead makes the
//!    linear γ as steep as the path's fastest part and leaves the QP's governor, which does not
//!    move while the task row is slack, too little time once it binds.
//! 5. **Funnels.** Each barrier keeps a margin d_j along g_nom: `h_j(g_nom(t)) − γ_j(t) ≥ d_j`
//!    on its active interval, which fixes γ∞ (≤ the default `min(½ h_max, 0.5)`) and the
//!    largest γ₀ (the covering rule: a later task's γ₀ lies below h on the whole way to the
//!    earlier goals). The margins start at [`super::GAMMA_MARGIN`] and are raised until the
//!    exact smooth minimum `−(1/η) ln Σ_active exp(−η b_j)` is ≥ the margin at every sample
//!    of g_nom; a γ∞ pushed below [`GAMMA_FLOOR`] of its default means no construction at this η.
//! 6. **η.** The file's η, or the smallest of [`ETA_RANGE`] for which step 5 succeeds and the
//!    verification run (the compiled closed loop, simulated once) uses no slack.
//! 7. **Profile funnels** (`Rise::Profile`, when no linear construction verifies without
//!    slack): stages end at [`PROFILE_DEPTH`], g_nom is each path stretched over
//!    [t*_{s−1}, t*_s], a staged task's γ follows `min_{t' ≥ t} h(g_nom(t')) − d` through knots,
//!    and the program carries g_nom as the governor's guide ([`super::program::Guide`]).
//! 8. **Planned routes** (`build(…, plan = true)`, docs/method.md#planning): the stages are
//!    ordered by their planned route (`planned_order`) and each is measured along its route —
//!    straight, or round the obstacles (`stage_route`) — by a route-following run (`follow`)
//!    instead of step 2's pull; the rest is step 7.

use super::program::{Atom, Funnel, StateFunction, TaskBarrier, TaskKind};
use super::Program;
use crate::geometry::Shape;
use crate::sim::erg::Simulator;
use crate::sim::trace::Trace;
use crate::span::Span;

/// The η tried, smallest first, when the file does not set `governor { eta }`.
pub const ETA_RANGE: [f64; 9] = [1.0, 1.5, 2.0, 3.0, 4.0, 6.0, 8.0, 12.0, 16.0];
/// Time-stretch factors σ of the nominal trajectory against the full-authority reachability
/// run, largest (most conservative) first.
pub const SAFETY_FACTORS: [f64; 3] = [1.5, 1.25, 1.0];
/// The smallest γ∞ accepted, as a fraction of the default `min(½ h_max, 0.5)`.
pub const GAMMA_FLOOR: f64 = 0.2;
/// A stage ends when the governor is at this fraction of the target's depth h_s(ξ_s).
pub const PULL_DEPTH: f64 = 0.8;
/// Profile funnels: a stage ends when the governor is at this fraction of the target's depth
/// (its funnel ends at γ∞ ≤ h − d there, so a deeper end leaves more room for the margin).
pub const PROFILE_DEPTH: f64 = 0.95;
/// Profile funnels: about this many samples of g_nom are kept as the governor's guide.
pub const GUIDE_SAMPLES: usize = 400;
/// Profile funnels: the share of the smooth-min budget e^{−η·margin} left to the tasks still
/// waiting for their stage when the tasks in theirs already use it all.
const WAITING_SHARE: f64 = 0.05;
/// The constant level of the pull funnel: far above any h, so the task row saturates.
const PULL_LEVEL: f64 = 100.0;
/// The construction's tolerance on barrier and funnel values, absolute (in the barriers'
/// units): a margin or a γ∞ within it of its bound counts as meeting it. Times are compared
/// with the rule of [`crate::time`] instead.
const VALUE_ABSOLUTE: f64 = 1e-9;
/// The same, relative to the value compared against.
const VALUE_RELATIVE: f64 = 1e-9;

/// A governor path: (time, g) samples.
pub(crate) type GovernorPath = Vec<(f64, Vec<f64>)>;

/// One reach stage of the nominal trajectory.
#[derive(Clone, Debug)]
pub(crate) struct Stage {
    /// Index into the task list.
    pub task: usize,
    /// The target ξ_s.
    pub target: Vec<f64>,
    /// The measured path: (time since the stage's start, g).
    pub path: Vec<(f64, Vec<f64>)>,
    /// L_s: the full-authority duration, s.
    pub duration: f64,
    /// The earliest completion E_s.
    pub earliest: f64,
    /// Start of the stage on the nominal timeline (= previous t*).
    pub start: f64,
    /// t*_s.
    pub t_star: f64,
    /// The planned route followed instead of the straight pull, with its sustained speed.
    pub route: Option<super::program::PlannedRoute>,
}

/// A task before its funnel: kind, window, the user's deadline, h.
#[derive(Clone, Debug)]
pub(crate) struct Pending {
    pub kind: TaskKind,
    pub window: (f64, f64),
    /// The deadline t*: the file's `@ t`, or one the compiler moved later in the window.
    pub deadline: Option<f64>,
    /// The file's `@ t` alone, never moved: with the window it orders the stages (step 1), so a
    /// t* the compiler moves later never reorders them.
    pub given: Option<f64>,
    pub body: usize,
    pub h: StateFunction,
    pub origin: Span,
    /// For the `G` part of an until: the index of its `F` part (its window ends at that t*).
    pub until_of: Option<usize>,
}

/// Why a construction fails at one η.
#[derive(Clone, Debug)]
pub(crate) enum Failure {
    /// A stage cannot complete within its window: `earliest` (None: the governor never gets there
    /// within the horizon; `stall` is where it stopped).
    /// `first_entry`: the agent's first sample inside the region in the same runs (W0311's "at the
    /// earliest": a run's t_a is a first entry).
    Unreachable { task: usize, earliest: Option<f64>, first_entry: Option<f64>, stall: Vec<f64> },
    /// No point satisfies the tasks of a stage together (the best min h found ≤ 0).
    NoCommonPoint { task: usize, others: Vec<usize>, best: f64 },
    /// A funnel whose γ∞ would have to fall below the floor; `at` is the binding time and
    /// `others` the tasks active then; `start` when the binding time is 0. `slower`: a reach
    /// task active then, with no deadline of the user's, and a later t* for it in its window —
    /// a slower nominal (a stretched path, a smaller agent tube) may make room.
    Infeasible { task: usize, others: Vec<usize>, at: f64, gamma_inf: f64, needed: f64, slower: Option<(usize, f64)> },
}

/// A successful construction at one η.
#[derive(Clone, Debug)]
pub(crate) struct Built {
    pub tasks: Vec<TaskBarrier>,
    pub stages: Vec<Stage>,
    pub safety: f64,
    /// Per task: the margin d_j kept along g_nom.
    pub margins: Vec<f64>,
    /// The smallest smooth-min value along g_nom.
    pub min_smooth: f64,
    /// Profile funnels: g_nom, sampled, for the governor to track.
    pub guide: Option<super::program::Guide>,
}

/// Where stage `task` starts moving on the nominal timeline: at the previous stage's t*
/// (`prev`), or later, when an earlier staged `G` task's window ends after `prev` and before
/// this task's own window ends — the governor holds that region until its window is over
/// (hold, then move on; docs/method.md#funnel-construction, step 3).
fn stage_start(pending: &[Pending], earlier: &[Stage], prev: f64, task: usize) -> f64 {
    let own_end = pending[task].window.1;
    earlier
        .iter()
        .map(|s| &pending[s.task])
        .filter(|p| p.kind == TaskKind::Always && p.window.1 < own_end)
        .map(|p| p.window.1)
        .fold(prev, f64::max)
}

/// The tube's ramp `(t₀, t₁)` of a task ([`TaskBarrier::tube_ramp`]): full weight from where
/// the agent's predicate is due (t₁: a `G`'s window start, an `F`'s window end), rising from
/// the task's t* (or its rise's start when t* is not before t₁)
/// (docs/method.md#agent-level-task-barriers).
pub(crate) fn tube_ramp(p: &Pending, rise: f64, t_star: f64) -> (f64, f64) {
    let due = match p.kind {
        TaskKind::Always => p.window.0,
        TaskKind::Eventually => p.window.1,
    };
    (if t_star < due { t_star } else { rise.min(due) }, due)
}

/// The latest t* a staged task may have: an `F`'s window end, a `G`'s window start (its funnel
/// must be at γ∞ when the window opens).
fn latest_t_star(p: &Pending) -> f64 {
    match p.kind {
        TaskKind::Eventually => p.window.1,
        TaskKind::Always => p.window.0,
    }
}

fn default_gamma_inf(h: &StateFunction) -> f64 {
    (0.5 * h.h_max).min(super::GAMMA_INF_CAP)
}

/// Maximises `f` by compass search from `start`; returns (value, argmax).
pub(crate) fn argmax(f: &dyn Fn(&[f64]) -> f64, start: Vec<f64>) -> (f64, Vec<f64>) {
    let p = start.len();
    let mut x = start;
    let mut best = f(&x);
    let mut step = 4.0;
    let mut trial = x.clone();
    let mut iterations = 0;
    while step > 1e-6 && iterations < 20_000 {
        iterations += 1;
        let mut moved = false;
        for i in 0..p {
            for s in [step, -step] {
                trial.copy_from_slice(&x);
                trial[i] += s;
                let v = f(&trial);
                if v > best {
                    best = v;
                    x.copy_from_slice(&trial);
                    moved = true;
                }
            }
        }
        if !moved {
            step *= 0.5;
        }
    }
    (best, x)
}

/// `base` started from rest at `from` (`x₀ = M_x g`, `g₀ = g`), or as it is for the first stage.
fn at_rest(base: &Program, from: Option<&[f64]>) -> Program {
    let mut prog = base.clone();
    if let Some(g) = from {
        let pl = &mut prog.plant;
        let mut x = vec![0.0; pl.n];
        crate::sim::erg::matvec(&pl.mx, g, &mut x);
        pl.x0 = x;
        pl.g0 = g.to_vec();
    }
    prog
}

/// The full-authority reachability run of one stage: from rest at `from` (or the program's
/// x₀ for the first stage), pulled towards `target` until the governor reaches depth `level`
/// of `h`; then g is held there and the plant alone runs until the agent is at depth
/// `agent_level` *at the agent's level* — `h(g) − L·τ_ε(V) ≥ agent_level` (docs/method.md#agent-level-task-barriers),
/// which implies `h(y) ≥ agent_level` — or `limit` seconds pass. Returns (the governor's arrival
/// time, the agent's) and the governor's path (constant after its arrival).
fn pull(
    base: &Program,
    h: &StateFunction,
    from: Option<&[f64]>,
    target: &[f64],
    level: f64,
    agent_level: f64,
    limit: f64,
) -> (Option<(f64, f64)>, GovernorPath) {
    let mut prog = at_rest(base, from);
    let dt = prog.simulate.dt;
    let steps = crate::limits::compile_run_steps(limit, dt);
    prog.simulate.steps = steps;
    prog.simulate.horizon = steps as f64 * dt;
    let point = StateFunction {
        atoms: vec![Atom::Region { name: "ξ".into(), shape: Shape::point(target.to_vec()), negated: false, strict: false }],
        eta: h.eta,
        h_max: 0.0,
    };
    prog.tasks = vec![TaskBarrier {
        kind: TaskKind::Always,
        window: (0.0, f64::INFINITY),
        h: point,
        h0: 0.0,
        funnel: Funnel::linear(PULL_LEVEL, PULL_LEVEL, 0.0, 0.0),
        active_until: f64::INFINITY,
        // The pull is the governor's: no agent tube.
        tube: 0.0,
        tube_ramp: (0.0, 0.0),
        released_by: None,
        body: 0,
        origin: base.plant.origin,
        feasibility: None,
    }];
    let lipschitz = h.lipschitz();
    let kappa = prog.plant.kappa;
    let agent_ok = |g: &[f64], v: f64| h.eval_value(g) - lipschitz * super::tube_radius(kappa, v) >= agent_level;
    let mut sim = Simulator::new(&prog);
    let mut trace = Trace::with_capacity(&prog);
    let mut path = Vec::with_capacity(steps + 1);
    let clock = crate::sim::Clock::new(dt);
    let mut scratch = crate::sim::erg::DsmScratch::new(&prog);
    for k in 0..=steps {
        let t = clock.at(k);
        let g = sim.governor().to_vec();
        let x = sim.state().to_vec();
        let Some(record) = sim.step(t, &mut trace) else {
            break;
        };
        path.push((t, g.clone()));
        if h.eval_value(&g) >= level {
            // Hold g: x_{j+1} = Φ x_j + Γ g until the agent is at depth.
            let pl = &prog.plant;
            let (mut x, mut next) = (x, vec![0.0; pl.n]);
            let mut v = record.v;
            for j in k..=steps {
                if agent_ok(&g, v) {
                    return (Some((t, clock.at(j))), path);
                }
                crate::sim::erg::matvec(&pl.phi, &x, &mut next);
                crate::sim::erg::matvec_add(&pl.gamma, &g, &mut next);
                std::mem::swap(&mut x, &mut next);
                v = crate::sim::erg::lyapunov_energy(&prog, &x, &g, &mut scratch);
            }
            return (None, path);
        }
        if k < steps {
            sim.advance();
        }
    }
    (None, path)
}

/// The first time, within `until` s of the stage's start, at which the agent's output
/// `y = C x` satisfies ψ (`h(y) > 0`) when the plant is driven from the stage's start (rest at
/// `from`, or the program's x₀) by the governor `path` (held at its last point after it ends):
/// exact, `x_{k+1} = Φ x_k + Γ g_k`. This is what a run's completion time t_a measures, and the
/// number W0311 prints as "at the earliest"; the stage's duration (the agent at depth) is later.
fn first_entry(base: &Program, h: &StateFunction, from: Option<&[f64]>, path: &GovernorPath, until: f64) -> Option<f64> {
    let prog = at_rest(base, from);
    let pl = &prog.plant;
    let dt = prog.simulate.dt;
    let clock = crate::sim::Clock::new(dt);
    let (mut x, mut next, mut y) = (pl.x0.clone(), vec![0.0; pl.n], vec![0.0; pl.p]);
    let last = path.last()?.1.clone();
    let steps = (until / dt).ceil() as usize + 1;
    for k in 0..=steps {
        crate::sim::erg::matvec(&pl.c, &x, &mut y);
        if h.eval_value(&y) > 0.0 {
            return Some(clock.at(k));
        }
        let g = path.get(k).map_or(&last, |p| &p.1);
        crate::sim::erg::matvec(&pl.phi, &x, &mut next);
        crate::sim::erg::matvec_add(&pl.gamma, g, &mut next);
        std::mem::swap(&mut x, &mut next);
    }
    None
}

/// Planning clearances tried, largest first (docs/method.md#planning): the route keeps the
/// first of these at which one exists. The straight pull is kept when the straight segment keeps
/// the last.
pub const PLAN_CLEARANCES: [f64; 5] = [0.5, 0.35, 0.25, 0.15, 0.08];
/// Route following: the guide's speeds tried, as fractions of `k_g·u_max`, fastest first.
pub const FOLLOW_SPEEDS: [f64; 8] = [1.0, 0.7, 0.5, 0.35, 0.25, 0.18, 0.12, 0.08];
/// Route following: a speed is sustained when the governor stays within this fraction of the
/// route's clearance of the guide point.
pub const FOLLOW_LAG: f64 = 0.5;

/// The planner's view of the program's obstacles.
fn plan_obstacles(base: &Program) -> Vec<crate::plan::Obstacle<'_>> {
    base.obstacles.iter().map(|o| crate::plan::Obstacle { shape: &o.shape, inflation: o.inflation }).collect()
}

/// The regions a task's `out(R)` atoms keep the governor out of (`h` is the smooth minimum of
/// its atoms, so each `out(R)` must hold on its own).
pub(crate) fn keep_out(h: &StateFunction) -> impl Iterator<Item = &Shape> {
    h.atoms.iter().filter_map(|a| match a {
        Atom::Region { shape, negated: true, .. } => Some(shape),
        _ => None,
    })
}

/// What the route of stage `task` keeps clear of (docs/method.md#planning): the program's
/// obstacles, and the regions of the `out(R)` atoms of the `G` tasks that may be active on the
/// way — an until's left side while its right side is not among the stages `done` before this
/// one (the right side's own stage included: the left side holds until it is done), and any
/// other `G` whose window meets this stage's window. These regions have no inflation.
pub(crate) fn stage_obstacles<'a>(
    base: &'a Program,
    pending: &'a [Pending],
    task: usize,
    done: &[usize],
) -> Vec<crate::plan::Obstacle<'a>> {
    let mut obstacles = plan_obstacles(base);
    let t = &pending[task];
    let (lo, hi) = (t.deadline.unwrap_or(t.window.0), t.window.1);
    for (j, p) in pending.iter().enumerate() {
        if p.kind != TaskKind::Always || j == task {
            continue;
        }
        let active = match p.until_of {
            Some(f) => !done.contains(&f),
            None => p.window.0 <= hi && p.window.1 >= lo,
        };
        if active {
            obstacles.extend(keep_out(&p.h).map(|shape| crate::plan::Obstacle { shape, inflation: 0.0 }));
        }
    }
    obstacles
}

/// A stage's target ξ (step 1): the point that maximises `min(h_task, h_G)` over the `G` tasks
/// of `holds` whose window meets the task's, searched from `from` and the task's anchor points.
/// Returns those `G` tasks, the best value and ξ.
fn stage_target(pending: &[Pending], holds: &[usize], task: usize, from: &[f64]) -> (Vec<usize>, f64, Vec<f64>) {
    let t = &pending[task];
    let (lo, hi) = (t.deadline.unwrap_or(t.window.0), t.window.1);
    let with: Vec<usize> = holds.iter().copied().filter(|&j| pending[j].window.0 <= hi && pending[j].window.1 >= lo).collect();
    let objective = |xi: &[f64]| with.iter().map(|&j| pending[j].h.eval_value(xi)).fold(t.h.eval_value(xi), f64::min);
    let mut starts = vec![from.to_vec()];
    starts.extend(t.h.anchor_points());
    let (best, target) =
        starts.into_iter().map(|s| argmax(&objective, s)).fold((f64::NEG_INFINITY, from.to_vec()), |a, b| if b.0 > a.0 { b } else { a });
    (with, best, target)
}

/// Orders of at most this many reach stages are searched by the planned pass (docs/method.md#planning).
pub const ORDER_SEARCH_STAGES: usize = 6;

/// Whether reach stage `next` may follow the stages of `before` (docs/method.md#planning): each
/// earlier stage's window opens no later than `next`'s closes, an earlier staged `G` (held over
/// its window, then left) closes no later than `next` closes, and the file's `@ t` are in order.
fn may_follow(pending: &[Pending], before: &[usize], next: usize) -> bool {
    let n = &pending[next];
    before.iter().all(|&b| {
        let p = &pending[b];
        let opens = crate::time::not_after(p.window.0, n.window.1);
        let held = p.kind != TaskKind::Always || crate::time::not_after(p.window.1, n.window.1);
        let given = match (p.given, n.given) {
            (Some(a), Some(b)) => crate::time::not_after(a, b),
            _ => true,
        };
        opens && held && given
    })
}

/// The order of the reach stages in the planned pass (docs/method.md#planning): among the
/// orders [`may_follow`] allows, the one whose planned route from g₀ through the stages'
/// targets is shortest — each leg routed around the obstacles and the regions
/// [`stage_obstacles`] names for it, a leg with no route ruling its order out — with `order`
/// (the window order) winning ties and kept when it is the only order allowed, when no order
/// has a route, or beyond [`ORDER_SEARCH_STAGES`] stages. Targets are each stage's ξ searched
/// from g₀ (the construction searches them again from the previous stage's end).
fn planned_order(base: &Program, pending: &[Pending], holds: &[usize], g0: &[f64], order: Vec<usize>) -> Vec<usize> {
    let n = order.len();
    if !(2..=ORDER_SEARCH_STAGES).contains(&n) || !(2..=3).contains(&g0.len()) {
        return order;
    }
    // More than one order allowed?
    fn count(pending: &[Pending], order: &[usize], prefix: &mut Vec<usize>, limit: usize) -> usize {
        if prefix.len() == order.len() {
            return 1;
        }
        let mut found = 0;
        for &k in order {
            if found >= limit {
                break;
            }
            if !prefix.contains(&k) && may_follow(pending, prefix, k) {
                prefix.push(k);
                found += count(pending, order, prefix, limit - found);
                prefix.pop();
            }
        }
        found
    }
    if count(pending, &order, &mut Vec::new(), 2) < 2 {
        return order;
    }
    let targets: Vec<Vec<f64>> = order.iter().map(|&i| stage_target(pending, holds, i, g0).2).collect();
    let smallest = PLAN_CLEARANCES[PLAN_CLEARANCES.len() - 1];
    // Leg length from (position, done) to stage k; a blocked start or end falls back to the
    // straight distance, as the construction falls back to the straight pull.
    // Legs are cached by (the stage before, the stage, which until right sides are done): the
    // obstacles of a leg depend on nothing else.
    let untils: Vec<usize> = pending.iter().filter_map(|p| p.until_of).collect();
    let cache = std::cell::RefCell::new(std::collections::HashMap::<(Option<usize>, usize, Vec<bool>), f64>::new());
    let leg = |from: &[f64], done: &[usize], k: usize, to: &[f64]| -> f64 {
        let key = (done.last().copied(), k, untils.iter().map(|u| done.contains(u)).collect::<Vec<bool>>());
        if let Some(l) = cache.borrow().get(&key) {
            return *l;
        }
        let obstacles = stage_obstacles(base, pending, k, done);
        let l = match crate::plan::route(&obstacles, from, to, smallest) {
            Ok(r) => r.length,
            Err(crate::plan::NoRoute::Separated) => f64::INFINITY,
            Err(_) => crate::plan::distance(from, to),
        };
        cache.borrow_mut().insert(key, l);
        l
    };
    /// A leg's length: (from, the stages done, the stage, its target).
    type Leg<'s> = &'s dyn Fn(&[f64], &[usize], usize, &[f64]) -> f64;
    struct Search<'s> {
        best: Option<(f64, Vec<usize>)>,
        leg: Leg<'s>,
    }
    fn dfs(s: &mut Search, pending: &[Pending], order: &[usize], targets: &[Vec<f64>], at: &[f64], prefix: &mut Vec<usize>, cost: f64) {
        if s.best.as_ref().is_some_and(|(b, _)| cost >= *b) {
            return;
        }
        if prefix.len() == order.len() {
            s.best = Some((cost, prefix.clone()));
            return;
        }
        for (slot, &k) in order.iter().enumerate() {
            if prefix.contains(&k) || !may_follow(pending, prefix, k) {
                continue;
            }
            let l = (s.leg)(at, prefix, k, &targets[slot]);
            if !l.is_finite() {
                continue;
            }
            prefix.push(k);
            dfs(s, pending, order, targets, &targets[slot], prefix, cost + l);
            prefix.pop();
        }
    }
    let mut search = Search { best: None, leg: &leg };
    dfs(&mut search, pending, &order, &targets, g0, &mut Vec::new(), 0.0);
    search.best.map_or(order, |(_, best)| best)
}

/// The route of a stage from `from` to `target` in the planned pass (docs/method.md#planning):
/// the straight segment when it keeps the smallest of [`PLAN_CLEARANCES`] (followed at a
/// sustained speed like any other route: the full-authority pull's path starts with a burst —
/// the governor's speed scales with Δ, largest at rest — that a funnel stretched along it asks
/// the verification run to repeat), else the shortest route at the largest clearance of
/// [`PLAN_CLEARANCES`] at which one exists, or the planner's refusal at the smallest. `None`
/// without obstacles, outside 2-D and 3-D, or when the start or the target lies within the
/// smallest clearance (the straight full-authority pull is used, as without a planner).
pub(crate) fn stage_route(
    obstacles: &[crate::plan::Obstacle],
    from: &[f64],
    target: &[f64],
) -> Option<Result<crate::plan::Route, crate::plan::NoRoute>> {
    if obstacles.is_empty() || from.len() != target.len() || !(2..=3).contains(&from.len()) {
        return None;
    }
    let smallest = PLAN_CLEARANCES[PLAN_CLEARANCES.len() - 1];
    match crate::plan::route(obstacles, from, target, smallest) {
        Ok(r) if r.method == crate::plan::Method::Straight => return Some(Ok(r)),
        Err(crate::plan::NoRoute::StartBlocked) | Err(crate::plan::NoRoute::GoalBlocked) => return None,
        _ => {}
    }
    let mut last = Err(crate::plan::NoRoute::Separated);
    for c in PLAN_CLEARANCES {
        last = crate::plan::route(obstacles, from, target, c);
        if last.is_ok() {
            break;
        }
    }
    Some(last)
}

/// The route as a guide timed at speed `v` (m/s): g_nom(t) = the route's point at arc length v·t.
fn route_guide(route: &crate::plan::Route, v: f64, gain: f64) -> super::program::Guide {
    let mut t = vec![0.0];
    let mut g = vec![route.points[0].clone()];
    let mut s = 0.0;
    for w in route.points.windows(2) {
        s += crate::plan::distance(&w[0], &w[1]);
        t.push(s / v);
        g.push(w[1].clone());
    }
    super::program::Guide { t, g, gain }
}

/// The route-following run of one stage (docs/method.md#planning): as [`pull`], but the
/// governor follows the planned route — no task row; the guide of
/// docs/method.md#funnel-construction (step 8) timed along the route at speed v — for the
/// fastest v of [`FOLLOW_SPEEDS`]·`k_g·u_max` at which the governor stays within
/// [`FOLLOW_LAG`]·clearance of the guide point the whole way (the speed the governor and plant
/// sustain along this route). Then, as in [`pull`], g is held at the governor's arrival (depth
/// `level` of `h`) until the agent is at depth `agent_level` at the agent's level. Returns the
/// arrival times, the governor's path and v (None when no speed is sustained).
fn follow(
    base: &Program,
    h: &StateFunction,
    from: Option<&[f64]>,
    route: &crate::plan::Route,
    level: f64,
    agent_level: f64,
    limit: f64,
) -> (Option<(f64, f64)>, GovernorPath, Option<f64>) {
    let mut prog = at_rest(base, from);
    let dt = prog.simulate.dt;
    prog.tasks = vec![];
    let lipschitz = h.lipschitz();
    let kappa = prog.plant.kappa;
    let agent_ok = |g: &[f64], v: f64| h.eval_value(g) - lipschitz * super::tube_radius(kappa, v) >= agent_level;
    let top = base.governor.gain * base.governor.u_max;
    let mut last_path = Vec::new();
    for fraction in FOLLOW_SPEEDS {
        let v = fraction * top;
        if v <= 0.0 || !v.is_finite() {
            break;
        }
        let guide = route_guide(route, v, base.governor.alpha);
        let travel = route.polyline_length() / v;
        let run = (travel + limit.min(10.0 * travel + 60.0)).min(limit.max(travel));
        let steps = crate::limits::compile_run_steps(run, dt);
        prog.simulate.steps = steps;
        prog.simulate.horizon = steps as f64 * dt;
        prog.guide = Some(guide.clone());
        let mut sim = Simulator::new(&prog);
        let mut trace = Trace::with_capacity(&prog);
        let mut path = Vec::with_capacity(steps + 1);
        let clock = crate::sim::Clock::new(dt);
        let mut scratch = crate::sim::erg::DsmScratch::new(&prog);
        let (mut nominal, mut rate) = (vec![0.0; route.points[0].len()], vec![0.0; route.points[0].len()]);
        let mut kept = true;
        let mut done = None;
        for k in 0..=steps {
            let t = clock.at(k);
            let g = sim.governor().to_vec();
            let x = sim.state().to_vec();
            guide.at(t, &mut nominal, &mut rate);
            if crate::plan::distance(&g, &nominal) > FOLLOW_LAG * route.clearance {
                kept = false;
                break;
            }
            let Some(record) = sim.step(t, &mut trace) else {
                kept = false;
                break;
            };
            path.push((t, g.clone()));
            if t >= travel && h.eval_value(&g) >= level {
                let pl = &prog.plant;
                let (mut x, mut next) = (x, vec![0.0; pl.n]);
                let mut energy = record.v;
                for j in k..=steps {
                    if agent_ok(&g, energy) {
                        done = Some((t, clock.at(j)));
                        break;
                    }
                    crate::sim::erg::matvec(&pl.phi, &x, &mut next);
                    crate::sim::erg::matvec_add(&pl.gamma, &g, &mut next);
                    std::mem::swap(&mut x, &mut next);
                    energy = crate::sim::erg::lyapunov_energy(&prog, &x, &g, &mut scratch);
                }
                break;
            }
            if k < steps {
                sim.advance();
            }
        }
        if kept && done.is_some() {
            return (done, path, Some(v));
        }
        last_path = path;
    }
    (None, last_path, None)
}

/// The agent tube radius `τ_ε(V)` ([`super::tube_radius`]) along g_nom at each of `times`: the plant driven by g_nom
/// (`x_{k+1} = Φ_h x_k + Γ_h g_nom(t_k)`, exact for g held over each step h) from x₀, with
/// h = dt, or a coarser exact step when the horizon has more than [`TUBE_STEPS`] steps; at a
/// time between two samples, the larger of their values. This is what an agent tracking a
/// governor that follows g_nom lags by (docs/method.md#agent-level-task-barriers).
fn nominal_tube(base: &Program, nominal: &Nominal, times: &[f64]) -> Vec<f64> {
    let pl = &base.plant;
    let horizon = base.simulate.horizon;
    let steps = base.simulate.steps.clamp(1, TUBE_STEPS);
    let h = horizon / steps as f64;
    let (phi, gamma) = if steps == base.simulate.steps {
        (pl.phi.clone(), pl.gamma.clone())
    } else {
        match coarse_discretisation(pl, h) {
            Some(d) => d,
            None => (pl.phi.clone(), pl.gamma.clone()),
        }
    };
    let mut scratch = crate::sim::erg::DsmScratch::new(base);
    let mut x = pl.x0.clone();
    let mut next = vec![0.0; pl.n];
    let mut tube = Vec::with_capacity(steps + 1);
    for k in 0..=steps {
        let g = nominal.at(k as f64 * h);
        let v = crate::sim::erg::lyapunov_energy(base, &x, &g, &mut scratch);
        tube.push(super::tube_radius(pl.kappa, v));
        crate::sim::erg::matvec(&phi, &x, &mut next);
        crate::sim::erg::matvec_add(&gamma, &g, &mut next);
        std::mem::swap(&mut x, &mut next);
    }
    times
        .iter()
        .map(|&t| {
            let i = ((t / h).floor().max(0.0) as usize).min(steps);
            let j = (i + 1).min(steps);
            tube[i].max(tube[j])
        })
        .collect()
}

/// The nominal tube is computed on at most this many steps (docs/method.md#agent-level-task-barriers).
pub const TUBE_STEPS: usize = 200_000;

/// Φ_h, Γ_h of the program's closed loop at step `h` (the exact discretisation of
/// docs/method.md#discretisation).
fn coarse_discretisation(pl: &super::PlantProgram, h: f64) -> Option<(crate::check::typed::Matrix, crate::check::typed::Matrix)> {
    let m = |x: &crate::check::typed::Matrix| nalgebra::DMatrix::from_row_slice(x.rows, x.cols, &x.data);
    let (a, b, k, mx, mu) = (m(&pl.a), m(&pl.b), m(&pl.k), m(&pl.mx), m(&pl.mu));
    let a_cl = &a + &b * &k;
    let e = &b * (&mu - &k * &mx);
    let (phi, gamma) = crate::linalg::zoh(&a_cl, &e, h).ok()?;
    Some((super::to_matrix(&phi), super::to_matrix(&gamma)))
}

/// The nominal trajectory g_nom(t).
pub(crate) struct Nominal<'a> {
    g0: &'a [f64],
    stages: &'a [Stage],
    rise: Rise,
}

impl Nominal<'_> {
    fn at(&self, t: f64) -> Vec<f64> {
        let mut last = self.g0.to_vec();
        for s in self.stages {
            if t < s.start {
                return last;
            }
            let end = s.path.last().map(|p| p.1.clone()).unwrap_or_else(|| last.clone());
            if t >= s.t_star || s.t_star <= s.start {
                last = end;
                continue;
            }
            // Linear funnels: the measured path at its measured (full-authority) speed from the
            // stage's start, then at rest at its end until t* (not stretched over [start, t*]).
            // Profile funnels: the path stretched over [start, t*].
            let tau = match self.rise {
                Rise::Linear => t - s.start,
                Rise::Profile => (t - s.start) * s.duration / (s.t_star - s.start),
            };
            let i = s.path.partition_point(|p| p.0 <= tau);
            return match i {
                0 => s.path.first().map(|p| p.1.clone()).unwrap_or(last),
                i if i >= s.path.len() => end,
                i => {
                    let (t0, g0) = &s.path[i - 1];
                    let (t1, g1) = &s.path[i];
                    let w = if t1 > t0 { (tau - t0) / (t1 - t0) } else { 0.0 };
                    g0.iter().zip(g1).map(|(a, b)| a + w * (b - a)).collect()
                }
            };
        }
        last
    }

    /// Sample times: a fine grid over [0, horizon] and every stage's breakpoints.
    fn times(&self, horizon: f64) -> Vec<f64> {
        let n = 1500usize;
        let mut ts: Vec<f64> = (0..=n).map(|k| horizon * k as f64 / n as f64).collect();
        for s in self.stages {
            let m = 200usize;
            let moving = s.duration.min(s.t_star - s.start);
            for k in 0..=m {
                ts.push(s.start + (s.t_star - s.start) * k as f64 / m as f64);
                ts.push(s.start + moving * k as f64 / m as f64);
            }
        }
        ts.retain(|t| t.is_finite() && *t >= 0.0 && *t <= horizon);
        ts.sort_by(f64::total_cmp);
        ts.dedup();
        ts
    }
}

/// How a reach task's funnel rises from γ₀ to γ∞ (docs/method.md#funnel-construction, step 5).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) enum Rise {
    /// Linearly on [t*_{s−1}, t*_s], below the full-authority path that then rests at its end.
    Linear,
    /// Along the profile `min_{t' ≥ t} h(g_nom(t')) − d` of the full-authority path stretched
    /// over [t*_{s−1}, t*_s]: slow where the governor was slow (a passage), fast where it was fast.
    Profile,
}

/// Builds the funnels at smooth-min sharpness `eta`, rising as `shape` says.
/// With `plan`, the stages take the planned order ([`planned_order`]) and each follows its
/// route ([`stage_route`], [`follow`]) instead of the straight pull.
pub(crate) fn build(base: &Program, pending: &[Pending], g0: &[f64], eta: f64, shape: Rise, plan: bool) -> Result<Built, Failure> {
    let horizon = base.simulate.horizon;
    // 1. Stages, in window order.
    let mut order: Vec<usize> = (0..pending.len())
        .filter(|&i| match pending[i].kind {
            TaskKind::Eventually => true,
            TaskKind::Always => pending[i].window.0 > 0.0 && pending[i].until_of.is_none() && pending[i].h.eval_value(g0) <= 0.0,
        })
        .collect();
    order.sort_by(|&a, &b| {
        let (pa, pb) = (&pending[a], &pending[b]);
        let ka = (pa.given.unwrap_or(pa.window.0), pa.window.1);
        let kb = (pb.given.unwrap_or(pb.window.0), pb.window.1);
        ka.partial_cmp(&kb).unwrap_or(std::cmp::Ordering::Equal)
    });
    let holds: Vec<usize> = (0..pending.len()).filter(|i| pending[*i].kind == TaskKind::Always && !order.contains(i)).collect();
    // The planned pass chooses the order the windows allow with the shortest planned route.
    let order = if plan { planned_order(base, pending, &holds, g0, order) } else { order };
    let mut stages: Vec<Stage> = Vec::new();
    let mut from: Option<Vec<f64>> = None;
    let mut earliest_prev = 0.0_f64;
    // The same sum with each stage's first entry of the agent (what W0311 prints).
    let mut entry_prev = 0.0_f64;
    for &i in &order {
        let t = &pending[i];
        let (with, best, target) = stage_target(pending, &holds, i, from.as_deref().unwrap_or(g0));
        if best.is_nan() || best <= 0.0 {
            return Err(Failure::NoCommonPoint { task: i, others: with, best });
        }
        let depth = t.h.eval_value(&target);
        let level = match shape {
            Rise::Linear => PULL_DEPTH,
            Rise::Profile => PROFILE_DEPTH,
        } * depth;
        // The agent is at depth when its tube-bound value reaches the default γ∞ and the
        // margin (or nearly the governor's level, for a shallow region).
        // At rest the tube shrinks to ε (docs/method.md#agent-level-task-barriers), so the agent
        // can be at depth only below the governor's level by L·ε: twice that is left for the
        // exponential approach.
        let agent_level = (level - 2.0 * t.h.lipschitz() * super::TUBE_EPS).min(default_gamma_inf(&t.h) + super::GAMMA_MARGIN);
        // Long enough to find the earliest completion even past the window (for the advice).
        let limit = (horizon - earliest_prev).max(0.0) + 10.0 * horizon + 120.0;
        // The planned route when the straight way is blocked (docs/method.md#planning).
        let start_g = from.clone().unwrap_or_else(|| g0.to_vec());
        let route = if plan {
            let done: Vec<usize> = stages.iter().map(|s| s.task).collect();
            let obstacles = stage_obstacles(base, pending, i, &done);
            stage_route(&obstacles, &start_g, &target)
        } else {
            None
        };
        let (arrived, path, planned) = match &route {
            Some(Ok(r)) => {
                let (arrived, path, speed) = follow(base, &t.h, from.as_deref(), r, level, agent_level, limit);
                (arrived, path, speed.map(|speed| super::program::PlannedRoute { route: r.clone(), speed }))
            }
            _ => {
                let (arrived, path) = pull(base, &t.h, from.as_deref(), &target, level, agent_level, limit);
                (arrived, path, None)
            }
        };
        let Some((gov, agent)) = arrived else {
            let stall = path.last().map(|p| p.1.clone()).unwrap_or_default();
            return Err(Failure::Unreachable { task: i, earliest: None, first_entry: None, stall });
        };
        let duration = gov.max(agent).max(1e-6);
        let earliest = (earliest_prev + agent.max(gov)).max(t.window.0);
        let entry = first_entry(base, &t.h, from.as_deref(), &path, duration).unwrap_or(duration).min(duration);
        if crate::time::after(earliest, latest_t_star(t)) {
            return Err(Failure::Unreachable {
                task: i,
                earliest: Some(earliest_prev + duration),
                first_entry: Some(entry_prev + entry),
                stall: vec![],
            });
        }
        entry_prev = (entry_prev + entry).max(t.window.0);
        // Profile funnels: the path ends where the governor first reaches the level (with the
        // task row saturated it chatters about ξ afterwards, at up to dt·k_g·Δ·u_max a step),
        // and the nominal rests there while the agent arrives.
        let cut = path.partition_point(|p| {
            p.0 <= match shape {
                Rise::Linear => duration,
                Rise::Profile => gov,
            }
        });
        let mut path = path;
        path.truncate(cut.max(1));
        from = path.last().map(|p| p.1.clone());
        stages.push(Stage { task: i, target, path, duration, earliest, start: 0.0, t_star: 0.0, route: planned });
        earliest_prev = earliest;
    }
    // 3. t* with the largest safety factor that fits every window.
    let mut safety = SAFETY_FACTORS[SAFETY_FACTORS.len() - 1];
    for sigma in SAFETY_FACTORS {
        let mut prev = 0.0;
        let mut ok = true;
        for (k, s) in stages.iter().enumerate() {
            let t = &pending[s.task];
            let want = stage_start(pending, &stages[..k], prev, s.task) + sigma * s.duration;
            let ts = t.deadline.unwrap_or(match t.kind {
                TaskKind::Eventually => want.max(t.window.0),
                TaskKind::Always => want,
            });
            if t.deadline.is_none() && crate::time::after(want, latest_t_star(t)) {
                ok = false;
                break;
            }
            prev = ts;
        }
        if ok {
            safety = sigma;
            break;
        }
    }
    let mut prev = 0.0;
    for k in 0..stages.len() {
        let start = stage_start(pending, &stages[..k], prev, stages[k].task);
        let s = &mut stages[k];
        let t = &pending[s.task];
        let want = start + safety * s.duration;
        s.start = start;
        s.t_star = t.deadline.unwrap_or(match t.kind {
            // A reach: at t* ∈ [a, b], as early as the safety factor allows.
            TaskKind::Eventually => want.max(t.window.0).min(latest_t_star(t)),
            // A dwell: the governor arrives as early as the safety factor allows, by the
            // window's start at the latest, so the agent settles before the window opens.
            TaskKind::Always => want.min(latest_t_star(t)).max(start),
        });
        if s.t_star > prev {
            prev = s.t_star;
        }
    }
    let stage_of: Vec<Option<usize>> = (0..pending.len()).map(|i| stages.iter().position(|s| s.task == i)).collect();
    let nominal = Nominal { g0, stages: &stages, rise: shape };
    let times = nominal.times(horizon);
    let points: Vec<Vec<f64>> = times.iter().map(|&t| nominal.at(t)).collect();
    // The until's G part ends at its F part's t*.
    let windows: Vec<(f64, f64)> = pending.iter().map(|p| p.window).collect();
    let mut t_stars: Vec<f64> = vec![0.0; pending.len()];
    let mut rises: Vec<f64> = vec![0.0; pending.len()];
    for (i, p) in pending.iter().enumerate() {
        match stage_of[i] {
            Some(s) => {
                t_stars[i] = stages[s].t_star;
                rises[i] = if stages[s].start < stages[s].t_star { stages[s].start } else { 0.0 };
            }
            None => {
                t_stars[i] = p.window.0;
                rises[i] = 0.0;
            }
        }
    }
    // An until's left side is active until its right side is done: on the nominal
    // trajectory, at the right side's t*.
    let ends: Vec<f64> = pending
        .iter()
        .enumerate()
        .map(|(i, p)| match (p.kind, stage_of[i], p.until_of) {
            (_, _, Some(f)) => t_stars[f].min(windows[i].1),
            (TaskKind::Eventually, Some(s), _) => stages[s].t_star.min(windows[i].1),
            _ => windows[i].1,
        })
        .collect();
    // 5. Margins d_j, raised until the exact smooth minimum keeps GAMMA_MARGIN.
    let margin = super::GAMMA_MARGIN;
    let mut d: Vec<f64> = vec![margin; pending.len()];
    // The smooth minimum is ≥ margin exactly when Σ_active exp(−η b_j) ≤ budget.
    let budget = (-eta * margin).exp();
    // Profile funnels: the margin kept before the task's stage starts (it sets γ₀ only).
    let mut w: Vec<f64> = vec![margin; pending.len()];
    // Profile funnels: γ∞ ≤ cap, lowered (to the floor at most) for a task whose γ∞ is not
    // limited by h − d, where raising d would not change its barrier.
    let mut cap: Vec<f64> = vec![f64::INFINITY; pending.len()];
    // h_j at the agent's level along g_nom: h_j(g_nom(t)) − L_j·√(κV) with the nominal tube.
    let tube = nominal_tube(base, &nominal, &times);
    let tube_at = |t: f64| tube[times.partition_point(|s| *s < t).min(times.len() - 1)];
    let ramps: Vec<(f64, f64)> = (0..pending.len()).map(|j| tube_ramp(&pending[j], rises[j], t_stars[j])).collect();
    let weight = |j: usize, t: f64| super::ramp_weight(ramps[j], t).0 * pending[j].h.lipschitz();
    let hvals: Vec<Vec<f64>> = pending
        .iter()
        .enumerate()
        .map(|(j, p)| points.iter().zip(&tube).zip(&times).map(|((g, tau), &t)| p.h.eval_value(g) - weight(j, t) * tau).collect())
        .collect();
    let mut funnels: Vec<Funnel> = Vec::new();
    for _round in 0..60 {
        funnels.clear();
        for (j, p) in pending.iter().enumerate() {
            let target = default_gamma_inf(&p.h);
            let (rise, ts, end) = (rises[j], t_stars[j], ends[j]);
            let cap = cap[j].min(target);
            // γ∞ ≤ h − d on [t*, end].
            let mut room = f64::INFINITY;
            for (k, &t) in times.iter().enumerate() {
                if crate::time::within(t, ts, end) {
                    room = room.min(hvals[j][k] - d[j]);
                }
            }
            if p.kind == TaskKind::Eventually && !room.is_finite() {
                room = p.h.eval_value(&nominal.at(ts)) - weight(j, ts) * tube_at(ts) - d[j];
            }
            let gamma_inf = cap.min(room);
            let floor = GAMMA_FLOOR * target;
            if gamma_inf.is_nan() || gamma_inf < floor * (1.0 - VALUE_RELATIVE) || gamma_inf <= 0.0 {
                // Binding time: where h − d is smallest on [t*, end].
                let mut at = ts;
                let mut worst = f64::INFINITY;
                for (k, &t) in times.iter().enumerate() {
                    if crate::time::within(t, ts, end) && hvals[j][k] < worst {
                        worst = hvals[j][k];
                        at = t;
                    }
                }
                let others: Vec<usize> = (0..pending.len()).filter(|&o| o != j && crate::time::not_after(at, ends[o])).collect();
                let slower = std::iter::once(j)
                    .chain(others.iter().copied())
                    .find(|&o| {
                        let q = &pending[o];
                        q.kind == TaskKind::Eventually && q.deadline.is_none() && stage_of[o].is_some() && q.window.1 - t_stars[o] >= 0.1
                    })
                    .map(|o| (o, t_stars[o] + 0.5 * (pending[o].window.1 - t_stars[o])));
                return Err(Failure::Infeasible { task: j, others, at, gamma_inf, needed: floor, slower });
            }
            if shape == Rise::Profile && stage_of[j].is_some() && ts > rise {
                funnels.push(profile_funnel(&times, &hvals[j], d[j], w[j], gamma_inf, rise, ts, end));
                continue;
            }
            // γ₀: the covering rule on [0, t*).
            let mut gamma0 = gamma_inf;
            if ts > rise {
                for (k, &t) in times.iter().enumerate() {
                    if t >= ts {
                        break;
                    }
                    let room = hvals[j][k] - d[j];
                    let bound = if t <= rise {
                        room
                    } else {
                        let s = (t - rise) / (ts - rise);
                        (room - gamma_inf * s) / (1.0 - s)
                    };
                    gamma0 = gamma0.min(bound);
                }
            }
            funnels.push(Funnel::linear(gamma0, gamma_inf, rise, if ts > rise { ts } else { rise }));
        }
        // Sweep the exact smooth minimum.
        let mut worst: Option<(usize, f64)> = None;
        let mut min_smooth = f64::INFINITY;
        for (k, &t) in times.iter().enumerate() {
            let active_b: Vec<f64> =
                (0..pending.len()).filter(|&j| crate::time::not_after(t, ends[j])).map(|j| hvals[j][k] - funnels[j].gamma(t)).collect();
            if !active_b.is_empty() {
                let smooth = crate::smooth::smooth_min(&active_b, eta);
                if smooth < min_smooth {
                    min_smooth = smooth;
                }
                if smooth < margin - VALUE_ABSOLUTE && worst.is_none_or(|(_, w)| smooth < w) {
                    worst = Some((k, smooth));
                }
            }
        }
        let Some((k, _)) = worst else {
            let tasks = pending
                .iter()
                .enumerate()
                .map(|(j, p)| TaskBarrier {
                    kind: p.kind,
                    window: windows[j],
                    h: p.h.clone(),
                    h0: p.h.eval_value(g0),
                    funnel: funnels[j].clone(),
                    active_until: windows[j].1,
                    tube: p.h.lipschitz(),
                    tube_ramp: ramps[j],
                    released_by: p.until_of,
                    body: p.body,
                    origin: p.origin,
                    feasibility: None,
                })
                .collect();
            let guide = (shape == Rise::Profile).then(|| {
                let every = times.len().div_ceil(GUIDE_SAMPLES).max(1);
                let mut t: Vec<f64> = times.iter().copied().step_by(every).collect();
                t.extend(stages.iter().flat_map(|s| [s.start, s.t_star]));
                t.push(horizon);
                t.sort_by(f64::total_cmp);
                t.dedup();
                let g = t.iter().map(|&s| nominal.at(s)).collect();
                super::program::Guide { t, g, gain: base.governor.alpha }
            });
            return Ok(Built { tasks, stages: stages.clone(), safety, margins: d, min_smooth, guide });
        };
        // Raise the margins at the worst sample: tasks still before their t* first (that only
        // lowers γ₀), else all active tasks (that lowers γ∞).
        let t = times[k];
        let active: Vec<usize> = (0..pending.len()).filter(|&j| crate::time::not_after(t, ends[j])).collect();
        let b: Vec<f64> = active.iter().map(|&j| hvals[j][k] - funnels[j].gamma(t)).collect();
        // Profile funnels: a task still waiting for its stage (t before its rise) has its own
        // margin w, which only lowers γ₀; raise those first.
        let waiting: Vec<usize> = if shape == Rise::Profile {
            (0..active.len())
                .filter(|&a| {
                    stage_of[active[a]].is_some() && crate::time::before(t, rises[active[a]]) && t_stars[active[a]] > rises[active[a]]
                })
                .collect()
        } else {
            vec![]
        };
        if !waiting.is_empty() {
            let fixed: f64 = (0..active.len()).filter(|a| !waiting.contains(a)).map(|a| (-eta * b[a]).exp()).sum();
            let sum: f64 = waiting.iter().map(|&a| (-eta * b[a]).exp()).sum();
            // Enough to meet the budget alone when the others leave room, else to a twentieth
            // of it (the tasks in their stage are raised next).
            let room = if fixed < budget * 0.999 { budget - fixed } else { WAITING_SHARE * budget };
            if sum > room * 1.001 {
                let raise = (sum / room).ln() / eta + 1e-3;
                for &a in &waiting {
                    w[active[a]] += raise.max(1e-3);
                }
                continue;
            }
        }
        // Profile funnels: then lower γ∞ of the tasks past their t* whose γ∞ is below h − d
        // (room left unused), towards the floor.
        let capped: Vec<usize> = if shape == Rise::Profile {
            active
                .iter()
                .copied()
                .filter(|&j| {
                    let f = &funnels[j];
                    crate::time::not_before(t, f.t_star)
                        && hvals[j][k] - d[j] > f.gamma_inf + VALUE_ABSOLUTE
                        && f.gamma_inf > GAMMA_FLOOR * default_gamma_inf(&pending[j].h) * (1.0 + 1e-6)
                })
                .collect()
        } else {
            vec![]
        };
        if !capped.is_empty() {
            let total: f64 = b.iter().map(|v| (-eta * v).exp()).sum();
            let raise = (total / budget).ln() / eta + 1e-3;
            for &j in &capped {
                let floor = GAMMA_FLOOR * default_gamma_inf(&pending[j].h);
                cap[j] = (funnels[j].gamma_inf - raise.max(1e-3)).max(floor);
            }
            continue;
        }
        let free: Vec<usize> =
            (0..active.len()).filter(|&a| crate::time::before(t, t_stars[active[a]]) && t_stars[active[a]] > rises[active[a]]).collect();
        let fixed: f64 = (0..active.len()).filter(|a| !free.contains(a)).map(|a| (-eta * b[a]).exp()).sum();
        let free_sum: f64 = free.iter().map(|&a| (-eta * b[a]).exp()).sum();
        if !free.is_empty() && fixed < budget * 0.999 {
            let raise = (free_sum / (budget - fixed)).ln() / eta + 1e-3;
            for &a in &free {
                d[active[a]] += raise.max(1e-3);
            }
        } else {
            let total: f64 = b.iter().map(|v| (-eta * v).exp()).sum();
            let raise = (total / budget).ln() / eta + 1e-3;
            for &j in &active {
                d[j] += raise.max(1e-3);
            }
        }
    }
    // Did not converge: report the task with the smallest margin room.
    Err(Failure::Infeasible {
        task: order.first().copied().unwrap_or(0),
        others: vec![],
        at: 0.0,
        gamma_inf: 0.0,
        needed: 0.0,
        slower: None,
    })
}

/// The profile funnel of one staged task (docs/method.md#funnel-construction, step 5): with
/// `f(t) = min(γ∞, min_{t ≤ t' ≤ end} h(g_nom(t')) − d)` over the sample times,
/// γ₀ = `min(f(rise), min_{t ≤ rise} h(g_nom(t)) − w)` (below h on the whole way: the covering
/// rule, with the waiting margin w), and knots (t, f(t) − c·(t* − t)/(t* − rise)) at the samples
/// of (rise, t*), c = f(rise) − γ₀ ≥ 0 (the gap to γ₀ made up linearly), from (rise, γ₀) to
/// (t*, γ∞). f is non-decreasing, so the funnel is; at every sample it is ≤ h(g_nom) − d on
/// [rise, end] and ≤ h(g_nom) − w before.
#[allow(clippy::too_many_arguments)]
fn profile_funnel(times: &[f64], h: &[f64], d: f64, w: f64, gamma_inf: f64, rise: f64, t_star: f64, end: f64) -> Funnel {
    let mut suffix = vec![gamma_inf; times.len()];
    let mut running = gamma_inf;
    for k in (0..times.len()).rev() {
        if crate::time::within(times[k], rise, end) {
            running = running.min(h[k] - d);
        }
        suffix[k] = running;
    }
    let first = times.partition_point(|t| crate::time::before(*t, rise));
    let f_rise = suffix.get(first).copied().unwrap_or(gamma_inf);
    let mut gamma0 = f_rise;
    for (k, &t) in times.iter().enumerate() {
        if crate::time::before(t, rise) {
            gamma0 = gamma0.min(h[k] - w);
        }
    }
    // γ₀ below f(rise): the difference is made up linearly over the stage, so the funnel stays
    // ≤ f and rises continuously from γ₀.
    let catch_up = (f_rise - gamma0).max(0.0);
    let mut profile = vec![[rise, gamma0]];
    for (k, &t) in times.iter().enumerate() {
        if crate::time::after(t, rise) && crate::time::before(t, t_star) {
            let behind = catch_up * (t_star - t) / (t_star - rise);
            profile.push([t, (suffix[k] - behind).max(gamma0)]);
        }
    }
    profile.push([t_star, gamma_inf]);
    Funnel { gamma0, gamma_inf, rise_start: rise, t_star, profile }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        /// The profile funnel's guarantees (docs/method.md#funnel-construction, step 5): it
        /// starts at (rise, γ₀), ends at (t*, γ∞), never decreases, and lies at least d below h
        /// at every sample of [rise, end] and at least w below it before the rise.
        #[test]
        fn profile_funnels_stay_below_h_and_rise(
            h in proptest::collection::vec(-6.0f64..0.5, 40..120),
            d in 0.05f64..1.0,
            w in 0.05f64..3.0,
            rise_at in 0.0f64..0.4,
            t_star_at in 0.5f64..0.9,
        ) {
            let n = h.len();
            let times: Vec<f64> = (0..n).map(|k| k as f64 * 0.1).collect();
            let end_time = times[n - 1];
            let (rise, t_star) = (rise_at * end_time, t_star_at * end_time);
            let room = times.iter().zip(&h).filter(|(t, _)| **t >= t_star).map(|(_, h)| h - d).fold(f64::INFINITY, f64::min);
            let gamma_inf = room.min(0.25);
            let f = profile_funnel(&times, &h, d, w, gamma_inf, rise, t_star, end_time);
            prop_assert_eq!(f.profile.first().copied(), Some([rise, f.gamma0]));
            prop_assert_eq!(f.profile.last().copied(), Some([t_star, gamma_inf]));
            for k in f.profile.windows(2) {
                prop_assert!(k[1][0] > k[0][0] && k[1][1] >= k[0][1] - 1e-12, "{:?}", k);
            }
            for (k, &t) in times.iter().enumerate() {
                let below = if t < rise - 1e-9 { h[k] - w } else { h[k] - d };
                prop_assert!(f.gamma(t) <= below + 1e-9, "t = {}: γ = {} above {}", t, f.gamma(t), below);
            }
        }
    }
}
