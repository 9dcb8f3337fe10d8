//! The `report` stage: a [`Trace`] → a [`Report`] (satisfaction, robustness, completion times,
//! safety margins, run-time events), and every output's form: `report.json` ([`Report`],
//! [`vehicle::QuadrotorReport`]), `compare.json` ([`compare`]), `ergc monitor --format json`
//! ([`monitored`]), the CSV files ([`csv`]), the one-row [`summary`] of a run, the text tables.
//! Numbers follow [`crate::number`].

#![warn(missing_docs)]

pub mod columns;
pub mod compare;
pub mod conjuncts;
pub mod csv;
pub mod monitored;
pub mod stall;
pub mod summary;
pub mod sweep;
pub mod vehicle;

use serde::Serialize;

use crate::check::typed::{Mission, Op};
use crate::compile::Program;
use crate::diagnostics::Code;
use crate::monitor::{self, EvalOptions, TraceView, Workspace};
use crate::sim::trace::{EventKind, Trace};
use crate::span::Span;

pub use crate::number::round;

/// The schema version of `report.json` (`docs/schema/report.schema.json`).
pub const REPORT_SCHEMA: u32 = 7;

/// A whole run's report.
#[derive(Clone, Debug, Serialize)]
pub struct Report {
    /// [`REPORT_SCHEMA`].
    pub schema: u32,
    /// The mission's name.
    pub mission: String,
    /// `erg` or `hocbf`.
    pub controller: String,
    /// The one-line verdict.
    pub verdict: Verdict,
    /// The spec on the agent output y(t).
    pub agent: SpecResult,
    /// The spec on the governor g(t) (absent for controllers without a governor).
    pub governor: Option<SpecResult>,
    /// Each task barrier's agent-level bound (empty without a governor).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub agent_bounds: Vec<AgentBound>,
    /// Completion times.
    pub completion: Completion,
    /// Dynamic safety margin (absent without a governor).
    pub dsm: Option<Extremum>,
    /// The agent's clearance to each obstacle; past [`crate::limits::CLEARANCE_COLUMNS`]
    /// obstacles one entry, the smallest over every obstacle (`obstacle` names where).
    pub clearance: Vec<ObstacleClearance>,
    /// The agent's clearance between samples: the closed loop re-integrated exactly at
    /// [`FINE_RESOLUTION`] sub-steps per step (g held), minimum over all obstacles.
    pub continuous_clearance: Option<FineClearance>,
    /// The dynamic safety margin between samples: Δ(x(t), g_k) re-evaluated on the exactly
    /// re-integrated closed loop at [`FINE_RESOLUTION`] sub-steps per step, g held (absent
    /// without a governor or when Δ is unbounded). Negative makes the run unsafe.
    pub continuous_dsm: Option<FineDsm>,
    /// The governor's distance to the nearest obstacle.
    pub governor_clearance: Option<Extremum>,
    /// Task slack.
    pub slack: SlackSummary,
    /// The largest agent input component |u_i| over the run, and when.
    pub max_input: Option<Peak>,
    /// The largest agent output speed ‖ẏ‖ = ‖C(Ax + Bu)‖₂ over the run, and when.
    pub max_speed: Option<Peak>,
    /// Run-time events, each with its code.
    pub events: Vec<ReportEvent>,
    /// What the front end and the compiler said before the run (W0311's slack estimate and the
    /// other warnings), each with its code and where in the source it points.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub compile_events: Vec<CompileEvent>,
    /// How the compiler lowered a spec with a choice, a dwell or a patrol (the program's
    /// `resolution`, docs/method.md#choices): the conjuncts as written and the tasks compiled in
    /// their place, and why; absent for a spec compiled as written. The verdict above is on the
    /// spec as written, not on the tasks compiled.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub compiled_as: Option<CompiledAs>,
    /// The pre-stabilising gain K of the loop `u = K (x − x̄_g) + ū_g` the run used and where it
    /// came from (absent for the HOCBF baseline, which does not use it).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gains: Option<Gains>,
    /// Samples, step and horizon.
    pub samples: usize,
    /// Step in seconds.
    #[serde(serialize_with = "crate::number::json::f64")]
    pub dt: f64,
    /// Horizon in seconds.
    #[serde(serialize_with = "crate::number::json::f64")]
    pub horizon: f64,
    /// Wall-clock figures (the only part that differs between identical runs).
    pub timing: Timing,
}

/// The verdict.
#[derive(Clone, Debug, Serialize)]
pub struct Verdict {
    /// No collision, Δ ≥ 0, no QP failure, no non-finite number, at every sample.
    pub safe: bool,
    /// The agent output satisfies the spec (Boolean semantics on the samples).
    pub satisfied: bool,
    /// The task constraint needed slack at some sample.
    pub task_relaxed: bool,
    /// What backs "satisfied" (docs/method.md#claims): `verified` (safe, satisfied, no slack
    /// used: the agent-level task barriers held as hard constraints at every sample, which implies
    /// the agent's predicates there — docs/method.md#agent-level-task-barriers — and, for a
    /// vehicle, its tracking error stayed within the reference model's clearance), `observed`
    /// (satisfied on the samples, and nothing more: the task was relaxed, the run was not safe, or
    /// the vehicle left that tube), `not satisfied`, or `failed` (the run stopped early).
    pub satisfaction: String,
    /// "safe, satisfied", "UNSAFE, …", "safe, VIOLATES the spec", with "(task relaxed)".
    pub summary: String,
    /// Why a satisfied run is only `observed` when the reason is not slack or safety (a
    /// vehicle's tracking error), in words.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub observed_because: Option<String>,
}

/// One task barrier's agent-level bound over the run (docs/method.md#agent-level-task-barriers):
/// `h_i(g_k) − L_i·τ_ε(V_k)`, a lower bound on `h_i(y_k)` at every sample, taken where the task
/// is due — a `G`'s minimum over its window (an until's left side: until its right side is
/// done), an `F`'s maximum over its window.
#[derive(Clone, Debug, Serialize)]
pub struct AgentBound {
    /// The clause as written (an until gives a `G` and an `F`).
    pub clause: String,
    /// `G` or `F`.
    pub kind: crate::compile::TaskKind,
    /// L_i, the Lipschitz constant multiplying the tube τ_ε = √(κV + ε²).
    #[serde(serialize_with = "crate::number::json::f64")]
    pub tube: f64,
    /// The bound; absent when no sample falls in the window.
    #[serde(serialize_with = "crate::number::json::opt_f64")]
    pub bound: Option<f64>,
}

/// The agent-level bound of every task barrier of `program` on `trace` (empty without a governor).
pub fn agent_bounds(source: &str, program: &Program, trace: &Trace) -> Vec<AgentBound> {
    let n = trace.t.len();
    if trace.g.is_empty() || trace.g.iter().any(|c| c.len() != n) || trace.v.len() != n {
        return Vec::new();
    }
    // An until's left side counts only while it is held: up to the sample its right side is
    // done (the switching rule, replayed on y).
    let mut released = vec![n; program.tasks.len()];
    crate::compile::TaskSwitch::replay(&program.tasks, &trace.t, &trace.y, |k, active| {
        for (i, task) in program.tasks.iter().enumerate() {
            if task.released_by.is_some() && released[i] == n && !active[i] {
                released[i] = k;
            }
        }
    });
    let mut g = vec![0.0; trace.g.len()];
    program
        .tasks
        .iter()
        .zip(released)
        .map(|(task, released)| {
            let mut bound: Option<f64> = None;
            for (k, &t) in trace.t.iter().enumerate().take(released) {
                if !crate::time::within(t, task.window.0, task.window.1) {
                    continue;
                }
                for (v, c) in g.iter_mut().zip(&trace.g) {
                    *v = c[k];
                }
                let b = task.agent_bound(&g, program.plant.kappa, trace.v[k]);
                bound = Some(match (bound, task.kind) {
                    (None, _) => b,
                    (Some(a), crate::compile::TaskKind::Always) => a.min(b),
                    (Some(a), crate::compile::TaskKind::Eventually) => a.max(b),
                });
            }
            AgentBound { clause: source.get(task.origin.range()).unwrap_or("").to_string(), kind: task.kind, tube: task.tube, bound }
        })
        .collect()
}

/// The spec's robustness and satisfaction on one trajectory.
#[derive(Clone, Debug, Serialize)]
pub struct SpecResult {
    /// Boolean satisfaction.
    pub satisfied: bool,
    /// Space robustness at t = 0.
    #[serde(serialize_with = "crate::number::json::f64")]
    pub robustness: f64,
    /// Per top-level conjunct.
    pub conjuncts: Vec<ConjunctResult>,
}

/// One conjunct's result.
#[derive(Clone, Debug, Serialize)]
pub struct ConjunctResult {
    /// The clause as written.
    pub clause: String,
    /// Robustness at t = 0.
    #[serde(serialize_with = "crate::number::json::f64")]
    pub robustness: f64,
    /// Satisfaction.
    pub satisfied: bool,
    /// For `F`/`U`: the first time in the window at which it holds.
    #[serde(serialize_with = "crate::number::json::opt_f64")]
    pub first_time: Option<f64>,
    /// Where it is written.
    pub span: Span,
}

/// Completion times (the paper's t_g and t_a): the time every reach task has been visited.
#[derive(Clone, Debug, Serialize)]
pub struct Completion {
    /// On the governor g(t) (None when some reach task is never met by g).
    #[serde(serialize_with = "crate::number::json::opt_f64")]
    pub t_g: Option<f64>,
    /// On the agent y(t).
    #[serde(serialize_with = "crate::number::json::opt_f64")]
    pub t_a: Option<f64>,
    /// A remark, e.g. when the agent completes a reach task before the governor.
    pub note: Option<String>,
}

/// A minimum and when it happens.
#[derive(Clone, Debug, Serialize)]
pub struct Extremum {
    /// The value.
    #[serde(serialize_with = "crate::number::json::f64")]
    pub min: f64,
    /// Its time.
    #[serde(serialize_with = "crate::number::json::f64")]
    pub at: f64,
    /// Samples at which the value is negative.
    pub negative_samples: usize,
}

/// The agent's clearance to one obstacle.
#[derive(Clone, Debug, Serialize)]
pub struct ObstacleClearance {
    /// The obstacle.
    pub obstacle: String,
    /// Minimum clearance and when.
    #[serde(flatten)]
    pub extremum: Extremum,
}

/// Sub-steps per control step at which the agent's clearance is re-checked between samples.
pub const FINE_RESOLUTION: usize = 10;

/// `v` to `digits` decimals, or `< 0.00…1` when it is positive but rounds to zero (a tiny
/// slack is still a slack, and its digits are solver noise).
fn at_least(v: f64, digits: i32) -> String {
    let unit = 10f64.powi(-digits);
    if v > 0.0 && v < unit / 2.0 {
        format!("< {unit:.prec$}", prec = digits as usize)
    } else {
        format!("= {v:.prec$}", prec = digits as usize)
    }
}

/// The minimum clearance found between samples.
#[derive(Clone, Debug, Serialize)]
pub struct FineClearance {
    /// Minimum over every sub-sample and obstacle.
    #[serde(serialize_with = "crate::number::json::f64")]
    pub min: f64,
    /// When.
    #[serde(serialize_with = "crate::number::json::f64")]
    pub at: f64,
    /// The obstacle.
    pub obstacle: String,
    /// Sub-steps per control step.
    pub resolution: usize,
}

/// A perturbed run's input disturbance, for the re-integration between samples: w_k held over
/// step k enters as `x ← x + Γ_w,h w_k` per sub-step, Γ_w,h = ∫₀^h e^{(A+BK) s} ds · B (with the
/// program's K, which for a perturbed run's report is the true gain).
struct Disturbance {
    gamma_w: nalgebra::DMatrix<f64>,
}

impl Disturbance {
    /// `Some(None)` when the trace has no disturbance; `None` when its ZOH cannot be computed
    /// (then no between-sample check is claimed).
    fn of(program: &Program, trace: &Trace, h: f64) -> Option<Option<Disturbance>> {
        let pl = &program.plant;
        if trace.w.is_empty() {
            return Some(None);
        }
        if trace.w.len() != pl.m || trace.g.len() != pl.p {
            return None;
        }
        let (a, b, k) = (pl.a.to_dmatrix(), pl.b.to_dmatrix(), pl.k.to_dmatrix());
        let (_, gamma_w) = crate::linalg::zoh(&(&a + &b * &k), &b, h).ok()?;
        Some(Some(Disturbance { gamma_w }))
    }

    /// w at sample `step`.
    fn at(&self, trace: &Trace, step: usize) -> nalgebra::DVector<f64> {
        nalgebra::DVector::from_iterator(trace.w.len(), trace.w.iter().map(|w| w.get(step).copied().unwrap_or(0.0)))
    }
}

/// Re-integrates the recorded run at `FINE_RESOLUTION` sub-steps per step, exactly, and returns
/// the smallest clearance: for a governor run (trace has `g`) the zero-order hold of the same
/// closed loop with the recorded g; for a run without a governor (the HOCBF baseline) the
/// zero-order hold of the open-loop plant `ẋ = A x + B u` with the recorded u.
fn fine_clearance(program: &Program, trace: &Trace) -> Option<FineClearance> {
    let pl = &program.plant;
    if program.obstacles.is_empty() || trace.len() < 2 || trace.x.len() != pl.n {
        return None;
    }
    let (a, b, k) = (pl.a.to_dmatrix(), pl.b.to_dmatrix(), pl.k.to_dmatrix());
    let h = program.simulate.dt / FINE_RESOLUTION as f64;
    let governed = trace.g.len() == pl.p;
    let disturbance = Disturbance::of(program, trace, h)?;
    let (phi, gamma) = if governed {
        let e = &b * (pl.mu.to_dmatrix() - &k * pl.mx.to_dmatrix());
        crate::linalg::zoh(&(&a + &b * &k), &e, h).ok()?
    } else if trace.u.len() == pl.m {
        crate::linalg::zoh(&a, &b, h).ok()?
    } else {
        return None;
    };
    let c = pl.c.to_dmatrix();
    let mut best = FineClearance { min: f64::INFINITY, at: 0.0, obstacle: String::new(), resolution: FINE_RESOLUTION };
    let mut y = vec![0.0; pl.p];
    // The nearest obstacle of each sub-step through the spatial index: the linear scan's first
    // smallest clearance (crate::spatial).
    let index = crate::sim::erg::obstacle_index(program);
    for step in 0..trace.len() - 1 {
        let mut x = nalgebra::DVector::from_iterator(pl.n, (0..pl.n).map(|i| trace.x[i][step]));
        let g = if governed {
            nalgebra::DVector::from_iterator(pl.p, (0..pl.p).map(|i| trace.g[i][step]))
        } else {
            nalgebra::DVector::from_iterator(pl.m, (0..pl.m).map(|i| trace.u[i][step]))
        };
        let w = disturbance.as_ref().map(|d| d.at(trace, step));
        for sub in 1..=FINE_RESOLUTION {
            x = &phi * &x + &gamma * &g;
            if let (Some(d), Some(w)) = (&disturbance, &w) {
                x += &d.gamma_w * w;
            }
            let yv = &c * &x;
            y.copy_from_slice(yv.as_slice());
            if let Some((j, d)) = crate::sim::erg::nearest_obstacle(program, &index, &y) {
                if d < best.min {
                    best.min = d;
                    best.at = trace.t[step] + sub as f64 * h;
                    best.obstacle.clone_from(&program.obstacles[j].name);
                }
            }
        }
    }
    Some(best)
}

/// A largest value and when.
#[derive(Clone, Debug, Serialize)]
pub struct Peak {
    /// The value.
    #[serde(serialize_with = "crate::number::json::f64")]
    pub max: f64,
    /// Its time.
    #[serde(serialize_with = "crate::number::json::f64")]
    pub at: f64,
}

/// The largest |u_i| and the largest ‖C(Ax + Bu)‖₂ over the recorded samples (None without
/// samples).
fn input_and_speed(program: &Program, trace: &Trace) -> (Option<Peak>, Option<Peak>) {
    let pl = &program.plant;
    if trace.is_empty() || trace.x.len() != pl.n || trace.u.len() != pl.m {
        return (None, None);
    }
    let mut input = Peak { max: 0.0, at: trace.t[0] };
    let mut speed = Peak { max: 0.0, at: trace.t[0] };
    let mut xdot = vec![0.0; pl.n];
    for (k, &t) in trace.t.iter().enumerate() {
        for i in 0..pl.m {
            let u = trace.u[i][k].abs();
            // Not `u <= max`, NaN included: a NaN input is the peak (a run never looks calmer).
            if u.partial_cmp(&input.max).is_none_or(|o| o.is_gt()) {
                input = Peak { max: u, at: t };
            }
        }
        for (i, xd) in xdot.iter_mut().enumerate() {
            let ax: f64 = (0..pl.n).map(|j| pl.a.data[i * pl.n + j] * trace.x[j][k]).sum();
            let bu: f64 = (0..pl.m).map(|j| pl.b.data[i * pl.m + j] * trace.u[j][k]).sum();
            *xd = ax + bu;
        }
        let v: f64 = (0..pl.p).map(|i| (0..pl.n).map(|j| pl.c.data[i * pl.n + j] * xdot[j]).sum::<f64>().powi(2)).sum::<f64>().sqrt();
        if v.partial_cmp(&speed.max).is_none_or(|o| o.is_gt()) {
            speed = Peak { max: v, at: t };
        }
    }
    (Some(input), Some(speed))
}

/// The minimum dynamic safety margin found between samples.
#[derive(Clone, Debug, Serialize)]
pub struct FineDsm {
    /// Minimum of Δ(x(t), g_k) over every sub-sample t ∈ (t_k, t_{k+1}].
    #[serde(serialize_with = "crate::number::json::f64")]
    pub min: f64,
    /// When.
    #[serde(serialize_with = "crate::number::json::f64")]
    pub at: f64,
    /// Sub-samples at which it is negative.
    pub negative_samples: usize,
    /// Sub-steps per control step.
    pub resolution: usize,
}

/// Re-integrates a governed run at [`FINE_RESOLUTION`] sub-steps per step, exactly (the zero-order
/// hold of the closed loop with the recorded g_k), and evaluates [`crate::sim::erg::dsm_at`] with
/// every term at each sub-sample: the check that Δ ≥ 0 holds between samples, not only at them
/// (docs/method.md#the-safe-step). None without a governor or when Δ is unbounded.
pub fn fine_dsm(program: &Program, trace: &Trace) -> Option<FineDsm> {
    let pl = &program.plant;
    let bounded = !program.obstacles.is_empty() || pl.u_max.is_some();
    if !bounded || trace.len() < 2 || trace.x.len() != pl.n || trace.g.len() != pl.p {
        return None;
    }
    let (a, b, k) = (pl.a.to_dmatrix(), pl.b.to_dmatrix(), pl.k.to_dmatrix());
    let h = program.simulate.dt / FINE_RESOLUTION as f64;
    let e = &b * (pl.mu.to_dmatrix() - &k * pl.mx.to_dmatrix());
    let (phi, gamma) = crate::linalg::zoh(&(&a + &b * &k), &e, h).ok()?;
    let disturbance = Disturbance::of(program, trace, h)?;
    let mut scratch = crate::sim::erg::DsmScratch::new(program);
    let mut best = FineDsm { min: f64::INFINITY, at: 0.0, negative_samples: 0, resolution: FINE_RESOLUTION };
    for step in 0..trace.len() - 1 {
        let mut x = nalgebra::DVector::from_iterator(pl.n, (0..pl.n).map(|i| trace.x[i][step]));
        let g = nalgebra::DVector::from_iterator(pl.p, (0..pl.p).map(|i| trace.g[i][step]));
        let w = disturbance.as_ref().map(|d| d.at(trace, step));
        for sub in 1..=FINE_RESOLUTION {
            x = &phi * &x + &gamma * &g;
            if let (Some(d), Some(w)) = (&disturbance, &w) {
                x += &d.gamma_w * w;
            }
            let d = crate::sim::erg::dsm_at(program, x.as_slice(), g.as_slice(), &mut scratch);
            if d < 0.0 {
                best.negative_samples += 1;
            }
            if d < best.min {
                best.min = d;
                best.at = trace.t[step] + sub as f64 * h;
            }
        }
    }
    Some(best)
}

/// Slack used by the task constraint.
#[derive(Clone, Debug, Serialize)]
pub struct SlackSummary {
    /// Largest slack.
    #[serde(serialize_with = "crate::number::json::f64")]
    pub max: f64,
    /// When.
    #[serde(serialize_with = "crate::number::json::f64")]
    pub at: f64,
    /// Samples that used slack (`sim::trace::slack_used`).
    pub samples: usize,
}

/// A run-time event with its code.
#[derive(Clone, Debug, Serialize)]
pub struct ReportEvent {
    /// E05xx.
    pub code: Code,
    /// What happened.
    pub message: String,
    /// The aggregated event.
    #[serde(flatten)]
    pub event: crate::sim::trace::Event,
}

/// A diagnostic of the front end or the compiler, as `report.json` keeps it.
#[derive(Clone, Debug, Serialize)]
pub struct CompileEvent {
    /// W0311, …
    pub code: Code,
    /// `warning` (a run only follows a mission that compiled).
    pub severity: crate::diagnostics::Severity,
    /// What was said.
    pub message: String,
    /// The primary label's span (byte offsets), if any.
    pub span: Option<Span>,
    /// Its start, 1-based line and column (columns count characters).
    pub start: Option<crate::diagnostics::render::Position>,
    /// The primary label's message.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub label: Option<String>,
    /// `note:` lines.
    pub notes: Vec<String>,
    /// The `help:` line.
    pub help: Option<String>,
}

/// The 1-based line and column (in characters) of byte `offset` of `source`.
fn position(source: &str, offset: u32) -> crate::diagnostics::render::Position {
    let offset = (offset as usize).min(source.len());
    let before = source.get(..offset).unwrap_or(source);
    let line = before.matches('\n').count() + 1;
    let column = before.rsplit('\n').next().unwrap_or("").chars().count() + 1;
    crate::diagnostics::render::Position { line, column }
}

/// The choices and rewrites the compiler made, as `report.json` keeps them
/// ([`crate::compile::rewrite::Resolution`] with its spans read in the source).
#[derive(Clone, Debug, Serialize)]
pub struct CompiledAs {
    /// The alternative compiled, 1-based.
    pub chosen: usize,
    /// Why that one.
    pub reason: String,
    /// Each rewritten conjunct of the alternative compiled.
    pub rewrites: Vec<CompiledConjunct>,
    /// Every alternative listed, in the order tried.
    pub alternatives: Vec<CompiledAlternative>,
}

/// One alternative the compiler listed.
#[derive(Clone, Debug, Serialize)]
pub struct CompiledAlternative {
    /// Its tasks, in words.
    pub tasks: Vec<String>,
    /// The planned route's length through its reach tasks, m (`None`: a stage has no route).
    pub travel: Option<f64>,
    /// Whether the governor's least travel time along that route misses a window end.
    pub too_slow: bool,
    /// `verified`, a warning or error with its message, or `not compiled`.
    pub outcome: String,
}

/// One conjunct of the spec as written and what was compiled in its place.
#[derive(Clone, Debug, Serialize)]
pub struct CompiledConjunct {
    /// The conjunct as written (its source text on one line).
    pub clause: String,
    /// Where it starts.
    pub start: crate::diagnostics::render::Position,
    /// `choice`, `dwell`, `patrol`.
    pub kinds: Vec<crate::compile::rewrite::RewriteKind>,
    /// The tasks compiled in its place.
    pub tasks: Vec<String>,
    /// Why these.
    pub reason: String,
}

/// `program`'s resolution as the report shows it (`None` for a spec compiled as written).
pub fn compiled_as(source: &str, program: &Program) -> Option<CompiledAs> {
    let r = program.resolution.as_ref()?;
    let rewrites = r
        .rewrites
        .iter()
        .map(|w| {
            let text = source.get(w.origin.start as usize..w.origin.end as usize).unwrap_or("");
            CompiledConjunct {
                clause: text.split_whitespace().collect::<Vec<_>>().join(" "),
                start: position(source, w.origin.start),
                kinds: w.kinds.clone(),
                tasks: w.tasks.clone(),
                reason: w.reason.clone(),
            }
        })
        .collect();
    let alternatives = r
        .alternatives
        .iter()
        .map(|a| CompiledAlternative {
            tasks: a.tasks.clone(),
            travel: a.travel.is_finite().then_some(a.travel),
            too_slow: a.too_slow,
            outcome: a.outcome.clone(),
        })
        .collect();
    Some(CompiledAs { chosen: r.chosen + 1, reason: r.reason.clone(), rewrites, alternatives })
}

/// The diagnostics `warnings` (spans into `source`) as `report.json`'s `compile_events`.
pub fn compile_events(source: &str, warnings: &[crate::diagnostics::Diagnostic]) -> Vec<CompileEvent> {
    warnings
        .iter()
        .map(|d| {
            let primary = d.labels.iter().find(|l| l.primary);
            let span = primary.map(|l| l.span);
            let start = span.map(|s| position(source, s.start));
            CompileEvent {
                code: d.code,
                severity: d.severity,
                message: d.message.clone(),
                span,
                start,
                label: primary.map(|l| l.message.clone()).filter(|m| !m.is_empty()),
                notes: d.notes.clone(),
                help: d.help.clone(),
            }
        })
        .collect()
}

/// Wall-clock figures, in milliseconds.
#[derive(Clone, Debug, Default, Serialize)]
pub struct Timing {
    /// Compilation.
    #[serde(serialize_with = "crate::number::json::f64")]
    pub compile_ms: f64,
    /// Simulation.
    #[serde(serialize_with = "crate::number::json::f64")]
    pub simulate_ms: f64,
    /// Monitoring and the report.
    #[serde(serialize_with = "crate::number::json::f64")]
    pub report_ms: f64,
    /// Control steps per second of the simulation.
    #[serde(serialize_with = "crate::number::json::f64")]
    pub steps_per_second: f64,
}

/// The code of a run-time event.
pub fn event_code(kind: EventKind) -> Code {
    match kind {
        EventKind::DsmNegative => Code::E0501,
        EventKind::SlackUsed => Code::W0502,
        EventKind::QpFailed => Code::E0503,
        EventKind::NonFinite => Code::E0504,
        EventKind::Collision => Code::E0505,
        EventKind::GovernorInObstacle => Code::E0506,
        EventKind::InputBoundExceeded => Code::E0507,
        EventKind::Diverged => Code::E0508,
        EventKind::StepShortened => Code::W0503,
        EventKind::Stalled => Code::W0504,
    }
}

fn event_message(e: &crate::sim::trace::Event) -> String {
    use crate::number::fixed;
    let (worst, when, first) = (fixed(e.worst, 4), fixed(e.worst_time, 2), fixed(e.first_time, 2));
    match e.kind {
        EventKind::DsmNegative => {
            format!("dynamic safety margin negative at {} samples (min {worst} at t = {when} s)", e.count)
        }
        EventKind::SlackUsed => format!(
            "task relaxed: slack used at {} samples from t = {first} s (max slack {} at t = {when} s)",
            e.count,
            at_least(e.worst, 4),
        ),
        EventKind::QpFailed => format!("QP not solved at {} samples from t = {first} s ({})", e.count, e.detail),
        EventKind::Diverged if e.detail.starts_with("output") => format!(
            "run diverged: the {} at t = {first} s (it reached {}); run stopped and failed",
            e.detail,
            crate::number::rounded(e.worst, 3)
        ),
        EventKind::Diverged => format!(
            "run diverged: the {} reached {} at t = {first} s (beyond {}); run stopped and failed",
            e.detail,
            crate::number::rounded(e.worst, 3),
            crate::sim::trace::DIVERGED
        ),
        EventKind::NonFinite => format!("non-finite number in the {} at t = {first} s; run stopped", e.detail),
        EventKind::Collision => {
            format!("collision with `{}`: clearance {worst} at t = {when} s ({} samples)", e.detail, e.count)
        }
        EventKind::GovernorInObstacle => format!("governor inside `{}` ({worst} at t = {when} s)", e.detail),
        EventKind::InputBoundExceeded => {
            format!("agent input above its bound at {} samples (max |u| {worst} at t = {when} s)", e.count)
        }
        EventKind::Stalled => format!("governor stalled from t = {first} s to {} s, outside an open reach task: {}", fixed(e.last_time, 2), e.detail),
        EventKind::StepShortened => format!(
            "governor step shortened at {} samples to keep Δ ≥ 0 at the predicted state (smallest λ = {} at t = {when} s, first at {first} s)",
            e.count,
            if e.worst > 0.0 { format!("1/{}", (1.0 / e.worst).round()) } else { "0 (g held)".to_string() },
        ),
    }
}

/// One E0504 event per recorded margin (an obstacle's clearance, the governor's clearance, Δ)
/// with a sample that is not a finite number. Such a distance is unknown, not large (a
/// distance beyond the range of `f64`, or NaN), so it can never count as safe
/// (docs/reliability.md#8-limits).
fn non_finite_margins(program: &Program, trace: &Trace) -> Vec<ReportEvent> {
    let mut margins: Vec<(String, &[f64])> =
        program.obstacles.iter().zip(&trace.clearance).map(|(o, c)| (format!("clearance to `{}`", o.name), c.as_slice())).collect();
    if trace.clearance.is_empty() && !trace.clearance_min.is_empty() {
        margins.push(("clearance to the nearest obstacle".into(), &trace.clearance_min));
    }
    if !program.obstacles.is_empty() {
        margins.push(("governor's clearance".into(), &trace.governor_clearance));
    }
    margins.push(("dynamic safety margin".into(), &trace.dsm));
    let mut out = Vec::new();
    for (what, values) in margins {
        let mut bad = values.iter().zip(&trace.t).filter(|(v, _)| !v.is_finite());
        let Some((&worst, &first_time)) = bad.next() else { continue };
        let (count, last_time) = bad.fold((1, first_time), |(n, _), (_, t)| (n + 1, *t));
        let message = format!(
            "{what} is not a finite number ({worst}) at {count} samples from t = {first_time:.2} s: it is unknown, so the run is not safe"
        );
        let event = crate::sim::trace::Event {
            kind: EventKind::NonFinite,
            first_time,
            last_time,
            count,
            worst,
            worst_time: first_time,
            detail: what,
        };
        out.push(ReportEvent { code: event_code(EventKind::NonFinite), message, event });
    }
    out
}

/// The smallest value and when it first occurs; NaN if any value is NaN (a NaN is not a
/// large margin).
/// The agent's smallest clearance per obstacle, from the trace's columns; for a trace without
/// them (a map past [`crate::limits::CLEARANCE_COLUMNS`] obstacles) one entry: the smallest of
/// [`Trace::clearance_min`] over the run (the smallest over every obstacle and sample, as the
/// columns' smallest would be), named by the obstacle where it was reached, with the samples at
/// which some clearance was negative.
fn obstacle_clearances(program: &Program, trace: &Trace) -> Vec<ObstacleClearance> {
    if trace.clearance.is_empty() && !program.obstacles.is_empty() && !trace.clearance_min.is_empty() {
        let extremum = minimum(&trace.clearance_min, &trace.t);
        let at = trace.t.iter().position(|t| *t == extremum.at).unwrap_or(0);
        let nearest = trace.clearance_nearest.get(at).and_then(|&j| program.obstacles.get(j as usize));
        let obstacle = nearest.map_or_else(|| "every obstacle".to_string(), |o| o.name.clone());
        return vec![ObstacleClearance { obstacle, extremum }];
    }
    program
        .obstacles
        .iter()
        .zip(&trace.clearance)
        .map(|(o, c)| ObstacleClearance { obstacle: o.name.clone(), extremum: minimum(c, &trace.t) })
        .collect()
}

fn minimum(values: &[f64], times: &[f64]) -> Extremum {
    let mut min = f64::INFINITY;
    let mut at = times.first().copied().unwrap_or(0.0);
    let mut negative_samples = 0;
    for (v, t) in values.iter().zip(times) {
        if !min.is_nan() && (v.is_nan() || *v < min) {
            min = *v;
            at = *t;
        }
        if *v < 0.0 {
            negative_samples += 1;
        }
    }
    Extremum { min, at, negative_samples }
}

/// Evaluates the spec on `columns` (one per output component, position = all of them).
pub fn spec_result(mission: &Mission, source: &str, times: &[f64], columns: &[Vec<f64>]) -> Result<SpecResult, monitor::EvalError> {
    let cols: Vec<&[f64]> = columns.iter().map(Vec::as_slice).collect();
    let position: Vec<usize> = (0..cols.len()).collect();
    let view = TraceView { times, columns: &cols, position: Some(&position) };
    let ev =
        monitor::evaluate_view(&mission.formulas, &mission.regions, view, mission.spec, &EvalOptions::default(), &mut Workspace::new())?;
    let conjuncts = ev
        .conjuncts
        .iter()
        .map(|c| ConjunctResult {
            clause: source.get(c.span.range()).unwrap_or("").to_string(),
            robustness: c.robustness,
            satisfied: c.satisfied,
            first_time: c.witness_time,
            span: c.span,
        })
        .collect();
    Ok(SpecResult { satisfied: ev.satisfied, robustness: ev.robustness, conjuncts })
}

/// The reach-task completion time: the latest first-satisfaction time of the `F`/`U`
/// conjuncts (None when one is never met, or there is none).
fn completion_time(mission: &Mission, r: &SpecResult) -> Option<f64> {
    let mut latest: Option<f64> = None;
    let mut any = false;
    for c in &r.conjuncts {
        let node = mission.formulas.nodes.iter().position(|n| n.span == c.span);
        let is_reach = node.is_some_and(|id| matches!(mission.formulas.node(id).op, Op::Eventually { .. } | Op::Until { .. }));
        if is_reach {
            any = true;
            latest = Some(latest.unwrap_or(f64::NEG_INFINITY).max(c.first_time?));
        }
    }
    if any {
        latest
    } else {
        None
    }
}

/// The gain the ERG loop ran with ([`Report::gains`]).
#[derive(Clone, Debug, Serialize)]
pub struct Gains {
    /// `given` (the file's numbers), `lqr` (from the file's Q and R) or `auto` (chosen by the
    /// checker for the plant's bound, docs/method.md#automatic-gains).
    pub source: String,
    /// A chain's gains per axis, `k_0 … k_{r−1}` (a double integrator's `kp, kd`): K's first
    /// row at columns 0, p, …, (r−1)p, as K = [k_0·I … k_{r−1}·I]; empty for other plants.
    #[serde(serialize_with = "crate::number::json::f64s")]
    pub per_axis: Vec<f64>,
    /// The names of `per_axis` as the file spells them (`kp`, `kd`; `gains` for a chain).
    pub names: Vec<String>,
    /// K (m × n), row by row.
    pub k: Vec<Vec<crate::number::json::Json>>,
    /// For `auto`: the design the checker chose and what it predicted.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub design: Option<GainChoice>,
}

/// What the checker chose for `auto` gains ([`crate::check::plants::gains::GainDesign`],
/// without its per-damping table).
#[derive(Clone, Debug, Serialize)]
pub struct GainChoice {
    /// The natural frequency ω of the placed poles, rad/s.
    #[serde(serialize_with = "crate::number::json::f64")]
    pub omega: f64,
    /// Their damping ratio ζ (1 for a first-order chain).
    #[serde(serialize_with = "crate::number::json::f64")]
    pub zeta: f64,
    /// The predicted time of the move below with these gains, s.
    #[serde(serialize_with = "crate::number::json::f64")]
    pub predicted_time: f64,
    /// The move's length d (output units)…
    #[serde(serialize_with = "crate::number::json::f64")]
    pub distance: f64,
    /// … the tolerance it ends within…
    #[serde(serialize_with = "crate::number::json::f64")]
    pub tolerance: f64,
    /// … and where d and the tolerance come from.
    pub move_source: String,
    /// The bang-bang bound 2√(d/u_max) of a double integrator's move, s (null otherwise).
    #[serde(serialize_with = "crate::number::json::opt_f64")]
    pub bang_bang: Option<f64>,
    /// The criterion, in words.
    pub criterion: String,
    /// How many pole placements were compared.
    pub candidates: usize,
}

/// The gains of `program`'s loop ([`Gains`]).
pub fn gains(program: &Program) -> Gains {
    let plant = &program.plant;
    let k = &plant.k;
    let rows = (0..k.rows).map(|i| (0..k.cols).map(|j| crate::number::json::Json(k.get(i, j))).collect()).collect();
    let (names, per_axis) = match plant.kind.as_str() {
        "double_integrator" | "integrator_chain" if plant.p > 0 && k.rows > 0 && k.cols.is_multiple_of(plant.p) => {
            let r = k.cols / plant.p;
            let per_axis: Vec<f64> = (0..r).map(|j| k.get(0, j * plant.p)).collect();
            let names = if plant.kind == "double_integrator" && r == 2 {
                vec!["kp".to_string(), "kd".to_string()]
            } else {
                (0..r).map(|j| format!("k{j}")).collect()
            };
            (names, per_axis)
        }
        _ => (Vec::new(), Vec::new()),
    };
    let design = plant.gain_design.as_ref().filter(|_| plant.k_source == "auto").map(|d| GainChoice {
        omega: d.omega,
        zeta: d.zeta,
        predicted_time: d.predicted_time,
        distance: d.distance,
        tolerance: d.tolerance,
        move_source: d.move_source.clone(),
        bang_bang: d.bang_bang,
        criterion: d.criterion.clone(),
        candidates: d.candidates,
    });
    Gains { source: plant.k_source.clone(), per_axis, names, k: rows, design }
}

impl Gains {
    /// The text report's line (`gains: kp = -1.2, kd = -1.6 (auto: …)`), for gains the file did
    /// not give as numbers (`auto`, `lqr`); `None` for given gains.
    pub fn text(&self) -> Option<String> {
        let f = |v: f64| crate::number::rounded(v, 3).to_string();
        let values = if self.per_axis.is_empty() {
            format!("K ({} × {})", self.k.len(), self.k.first().map_or(0, Vec::len))
        } else {
            self.names.iter().zip(&self.per_axis).map(|(n, v)| format!("{n} = {}", f(*v))).collect::<Vec<_>>().join(", ")
        };
        match (self.source.as_str(), &self.design) {
            ("given", _) => None,
            ("auto", Some(d)) => {
                let bound = d.bang_bang.map_or(String::new(), |b| format!("; bang-bang bound {} s", f(b)));
                Some(format!(
                    "gains: {values} (auto: ω = {} rad/s, ζ = {}; predicted {} s for a {} m move, {}{bound})",
                    f(d.omega),
                    f(d.zeta),
                    f(d.predicted_time),
                    f(d.distance),
                    d.move_source
                ))
            }
            (source, _) => Some(format!("gains: {values} ({source})")),
        }
    }
}

/// Builds the report of an ERG run.
pub fn report(
    mission: &Mission,
    source: &str,
    program: &Program,
    trace: &Trace,
    controller: &str,
    timing: Timing,
) -> Result<Report, monitor::EvalError> {
    report_with_fine_clearance(mission, source, program, trace, controller, timing, fine_clearance(program, trace))
}

/// [`report`] with the clearance between samples given by the caller: a quadrotor run checks its
/// rigid body at every vehicle sub-step itself (the recorded `x` is its reference model's, which
/// `fine_clearance` would re-integrate instead). A negative `continuous_clearance` makes the run
/// unsafe, as in [`report`].
pub fn report_with_fine_clearance(
    mission: &Mission,
    source: &str,
    program: &Program,
    trace: &Trace,
    controller: &str,
    timing: Timing,
    continuous_clearance: Option<FineClearance>,
) -> Result<Report, monitor::EvalError> {
    let agent = spec_result(mission, source, &trace.t, &trace.y)?;
    let has_governor = !trace.g.is_empty() && trace.g[0].len() == trace.t.len();
    let governor = if has_governor { Some(spec_result(mission, source, &trace.t, &trace.g)?) } else { None };
    let t_a = completion_time(mission, &agent);
    let t_g = governor.as_ref().and_then(|g| completion_time(mission, g));
    let note = match (t_g, t_a, has_governor) {
        (None, Some(_), true) => {
            Some("the agent completed the reach tasks; the governor never entered every goal (the agent is within Δ of it)".to_string())
        }
        (Some(g), Some(a), _) if a < g => Some(format!("the agent completed the reach tasks {:.2} s before the governor", g - a)),
        _ => None,
    };
    let clearance = obstacle_clearances(program, trace);
    // With no obstacle and no input bound nothing limits the governor: Δ is unbounded and the
    // simulator's placeholder is not a margin worth reporting.
    let dsm_bounded = !program.obstacles.is_empty() || program.plant.u_max.is_some();
    let dsm = (has_governor && dsm_bounded).then(|| minimum(&trace.dsm, &trace.t));
    let governor_clearance = (has_governor && !program.obstacles.is_empty()).then(|| minimum(&trace.governor_clearance, &trace.t));
    let mut slack = SlackSummary { max: 0.0, at: 0.0, samples: 0 };
    for (s, t) in trace.slack.iter().zip(&trace.t) {
        if *s > slack.max {
            slack.max = *s;
            slack.at = *t;
        }
        if crate::sim::trace::slack_used(*s) {
            slack.samples += 1;
        }
    }
    let mut events: Vec<ReportEvent> =
        trace.events.iter().map(|e| ReportEvent { code: event_code(e.kind), message: event_message(e), event: e.clone() }).collect();
    if has_governor {
        if let Some(e) = stall::stall(program, trace, source) {
            events.push(ReportEvent { code: event_code(e.kind), message: event_message(&e), event: e });
        }
    }
    let unknown_margins = non_finite_margins(program, trace);
    let margins_known = unknown_margins.is_empty();
    events.extend(unknown_margins);
    events.sort_by_key(|e| e.code);
    let unsafe_kinds = [
        EventKind::DsmNegative,
        EventKind::QpFailed,
        EventKind::NonFinite,
        EventKind::Collision,
        EventKind::GovernorInObstacle,
        EventKind::Diverged,
    ];
    let continuous_dsm = if has_governor { fine_dsm(program, trace) } else { None };
    let between_samples_ok = continuous_clearance.as_ref().is_none_or(|c| c.min.is_finite() && c.min >= 0.0)
        && continuous_dsm.as_ref().is_none_or(|d| d.min >= 0.0);
    let safe = !trace.stopped_early && margins_known && between_samples_ok && !trace.events.iter().any(|e| unsafe_kinds.contains(&e.kind));
    let satisfied = agent.satisfied && !trace.stopped_early;
    let task_relaxed = trace.find(EventKind::SlackUsed).is_some();
    let satisfaction = if trace.stopped_early {
        "failed"
    } else if !satisfied {
        "not satisfied"
    } else if safe && !task_relaxed {
        "verified"
    } else {
        "observed"
    }
    .to_string();
    let (max_input, max_speed) = input_and_speed(program, trace);
    let summary = format!(
        "{}, {}{}",
        if safe { "safe" } else { "UNSAFE" },
        if satisfied { "satisfied" } else { "VIOLATES the spec" },
        if task_relaxed { " (task relaxed)" } else { "" }
    );
    Ok(Report {
        schema: REPORT_SCHEMA,
        mission: mission.name.clone(),
        controller: controller.into(),
        verdict: Verdict { safe, satisfied, task_relaxed, satisfaction, summary, observed_because: None },
        agent_bounds: if has_governor { agent_bounds(source, program, trace) } else { Vec::new() },
        agent,
        governor,
        completion: Completion { t_g, t_a, note },
        dsm,
        clearance,
        continuous_clearance,
        continuous_dsm,
        governor_clearance,
        slack,
        max_input,
        max_speed,
        events,
        compile_events: Vec::new(),
        compiled_as: compiled_as(source, program),
        gains: (controller == "erg").then(|| gains(program)),
        samples: trace.len(),
        dt: program.simulate.dt,
        horizon: program.simulate.horizon,
        timing,
    })
}

impl Report {
    /// A human summary (the text output of `ergc simulate`), numbers rounded.
    pub fn text(&self) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let f = |v: f64| crate::number::rounded(v, 3).to_string();
        let o = |v: Option<f64>| v.map_or("never".to_string(), |x| format!("{:.2} s", round(x, 2)));
        let _ = writeln!(s, "mission `{}` ({}): {}", self.mission, self.controller, self.verdict.summary);
        let why = match self.verdict.satisfaction.as_str() {
            "verified" => "verified: no slack used, the agent-level task barriers held at every sample",
            "observed" if self.verdict.observed_because.is_some() => self.verdict.observed_because.as_deref().unwrap_or_default(),
            "observed" if !self.verdict.safe => "observed only: the run was not safe",
            "observed" => "observed only: the task was relaxed (slack used), no guarantee covers it",
            "failed" => "none: the run stopped early and failed",
            _ => "not satisfied",
        };
        let _ = writeln!(s, "  satisfaction: {why}");
        if let Some(line) = self.gains.as_ref().and_then(Gains::text) {
            let _ = writeln!(s, "  {line}");
        }
        let _ = writeln!(
            s,
            "  agent:    {} (robustness {})",
            if self.agent.satisfied { "satisfied" } else { "violated" },
            f(self.agent.robustness)
        );
        if let Some(g) = &self.governor {
            let _ = writeln!(s, "  governor: {} (robustness {})", if g.satisfied { "satisfied" } else { "violated" }, f(g.robustness));
        }
        for c in &self.agent.conjuncts {
            let when = c.first_time.map(|t| format!(", first at {:.2} s", round(t, 2))).unwrap_or_default();
            let _ = writeln!(s, "    {:<32} {:>8}  {}{}", c.clause, f(c.robustness), if c.satisfied { "ok" } else { "VIOLATED" }, when);
        }
        if !self.agent_bounds.is_empty() {
            let _ = writeln!(s, "  agent-level bounds h(g) - L sqrt(kappa V + eps^2), where due:");
            for b in &self.agent_bounds {
                let kind = match b.kind {
                    crate::compile::TaskKind::Always => "G",
                    crate::compile::TaskKind::Eventually => "F",
                };
                let value = b.bound.map_or("no sample in the window".to_string(), f);
                let _ = writeln!(s, "    {:<32} {:>8}  (as {kind}, L = {})", b.clause, value, f(b.tube));
            }
        }
        // A completion time is the reach tasks' alone: of a violated spec it is marked so.
        let violated = if !self.verdict.satisfied && (self.completion.t_g.is_some() || self.completion.t_a.is_some()) {
            " (reach tasks only: the spec is VIOLATED)"
        } else {
            ""
        };
        let _ = writeln!(s, "  completion: t_g = {}, t_a = {}{violated}", o(self.completion.t_g), o(self.completion.t_a));
        if let Some(n) = &self.completion.note {
            let _ = writeln!(s, "    note: {n}");
        }
        match (&self.dsm, &self.governor) {
            (Some(d), _) => {
                let _ = writeln!(s, "  min Δ = {} at {:.2} s", f(d.min), round(d.at, 2));
            }
            (None, Some(_)) => {
                let _ = writeln!(s, "  Δ unbounded: no obstacle or input bound limits the governor");
            }
            (None, None) => {}
        }
        if let Some(d) = &self.continuous_dsm {
            let _ = writeln!(s, "  min Δ between samples ({}× finer) = {} at {:.3} s", d.resolution, f(d.min), round(d.at, 3));
        }
        if let Some(c) = self.clearance.iter().min_by(|a, b| a.extremum.min.total_cmp(&b.extremum.min)) {
            let _ = writeln!(s, "  min clearance = {} to `{}` at {:.2} s", f(c.extremum.min), c.obstacle, round(c.extremum.at, 2));
        }
        if let Some(c) = &self.continuous_clearance {
            let _ = writeln!(
                s,
                "  min clearance between samples ({}× finer) = {} to `{}` at {:.3} s",
                c.resolution,
                f(c.min),
                c.obstacle,
                round(c.at, 3)
            );
        }
        let _ = writeln!(s, "  max slack {} ({} samples)", at_least(self.slack.max, 3), self.slack.samples);
        if let (Some(u), Some(v)) = (&self.max_input, &self.max_speed) {
            let _ = writeln!(s, "  max |u| = {} at {:.2} s, max speed = {} at {:.2} s", f(u.max), round(u.at, 2), f(v.max), round(v.at, 2));
        }
        if let Some(c) = &self.compiled_as {
            let _ = writeln!(
                s,
                "  compiled as alternative {} of {} ({}); the verdict is on the spec as written:",
                c.chosen,
                c.alternatives.len(),
                c.reason
            );
            for w in &c.rewrites {
                let kinds: Vec<String> = w.kinds.iter().map(|k| k.to_string()).collect();
                let _ = writeln!(
                    s,
                    "    line {}:{} `{}` ({}) as {}",
                    w.start.line,
                    w.start.column,
                    w.clause,
                    kinds.join(" + "),
                    w.tasks.join(" & ")
                );
                let _ = writeln!(s, "      because: {}", w.reason);
            }
            // The alternatives compiled, and the first not compiled: what the choice was against.
            let shown = c.alternatives.iter().position(|a| a.outcome == "not compiled").map_or(c.alternatives.len(), |k| k + 1);
            for (k, a) in c.alternatives.iter().enumerate().take(shown.max(c.chosen)) {
                let travel = a.travel.map_or("no planned route".to_string(), |v| format!("planned route {} m", f(v)));
                let slow = if a.too_slow { ", misses a window at the governor's largest speed" } else { "" };
                let mark = if k + 1 == c.chosen { "*" } else { " " };
                let _ = writeln!(s, "    {mark} {}. {} ({travel}{slow}): {}", k + 1, a.tasks.join(" & "), a.outcome);
            }
            if c.alternatives.len() > shown.max(c.chosen) {
                let _ = writeln!(s, "      … {} more, not compiled", c.alternatives.len() - shown.max(c.chosen));
            }
        }
        for e in &self.compile_events {
            let at = e.start.map(|p| format!(" (line {}:{})", p.line, p.column)).unwrap_or_default();
            let _ = writeln!(s, "  before the run, warning[{}]{at}: {}", e.code, e.message);
        }
        for e in &self.events {
            let severity = match e.code.severity() {
                crate::diagnostics::Severity::Warning => "warning",
                crate::diagnostics::Severity::Error => "error",
            };
            let _ = writeln!(s, "  {severity}[{}]: {}", e.code, e.message);
        }
        s
    }
}
