//! The `compile` stage: a checked mission → a [`Program`] of time-varying CBFs (Lindemann &
//! Dimarogonas 2018) and the ERG controller configuration (docs/method.md#task-barriers, docs/method.md#governor).
//!
//! Guarantees on success: `A + BK` is Hurwitz, `P ≻ 0` solves the Lyapunov equation, and the
//! funnels are built by [`funnel`] (docs/method.md#funnel-construction): along the nominal
//! governor trajectory the exact smooth minimum of the active barriers is ≥ [`GAMMA_MARGIN`]
//! (at t = 0 too), every γ∞ > 0, and each task's verdict (verified on the nominal model, or relying
//! on slack in the compiled closed loop) is in [`TaskBarrier::feasibility`].

#![warn(missing_docs)]

pub mod funnel;
pub mod hocbf;
pub mod program;
pub mod rewrite;
mod state;

use nalgebra::{DMatrix, DVector};

pub use funnel::{ETA_RANGE, GAMMA_FLOOR, SAFETY_FACTORS};
pub use program::*;

use crate::check::model::closed_loop;
use crate::check::typed::{Controller, InputMargin, Lyapunov, Matrix, Mission, Op};
use crate::check::{top_conjuncts, typed::FormulaId};
use crate::geometry::Shape;
use crate::linalg;
use crate::span::Span;

/// The margin every γ₀ leaves below `h_i(g₀) − ln(n)/η`, so `b(g₀, 0) ≥ margin > 0`.
pub const GAMMA_MARGIN: f64 = 0.1;
/// The largest γ∞ chosen by default: γ∞ = min(½ h_max, this), in the predicate's units.
pub const GAMMA_INF_CAP: f64 = 0.5;

/// What can stop a mission from compiling. Wording lives in [`crate::diagnostics`].
#[derive(Clone, Debug, PartialEq)]
pub enum CompileError {
    /// The file has no plant: it is a monitor spec (E0412).
    NoPlant {
        /// The spec.
        span: Span,
    },
    /// No horizon: the spec has no finite time bound and `simulate { horizon }` is not set (E0307).
    NoHorizon {
        /// The spec.
        span: Span,
    },
    /// The run is too large to start (E0414): more than [`crate::limits::MAX_STEPS`] steps,
    /// fewer than one, or more memory than [`crate::limits::MAX_RUN_BYTES`] by
    /// [`crate::limits::run_bytes`]. Checked on the mission as it will run, after every
    /// override (`--param`, `--horizon`, a sweep's grid point).
    RunTooLarge {
        /// The `simulate` block, or the spec when there is none.
        span: Span,
        /// The time step.
        dt: f64,
        /// The horizon.
        horizon: f64,
        /// round(horizon / dt) (possibly ∞).
        steps: f64,
        /// Numbers recorded per sample ([`crate::limits::columns`]).
        columns: u64,
        /// Robustness signals the report's monitor computes (two per formula node).
        signals: u64,
        /// The memory the run needs, bytes ([`crate::limits::run_bytes`]); 0 when the step count
        /// is already out of range.
        bytes: u64,
    },
    /// No funnel for this task keeps the smooth-min margin where its γ cannot rise (at the
    /// start, or on a `G` window): γ∞ would fall below the floor (E0311).
    FunnelAtStart {
        /// The task.
        span: Span,
        /// h(g₀).
        h0: f64,
        /// The smallest γ∞ accepted.
        needed: f64,
        /// The largest γ∞ that keeps the margin.
        gamma_inf: f64,
        /// The η of the last construction tried.
        eta: f64,
        /// Whether the file sets η.
        eta_given: bool,
        /// The other tasks active at the binding time.
        others: Vec<Span>,
    },
    /// A reach task cannot complete by its window end (reported through W0311 after the fallback): the governor and plant at full
    /// authority need until `earliest` (`None`: they never get there; `stall` is where they stop).
    Unreachable {
        /// The task.
        span: Span,
        /// Its window end.
        deadline: f64,
        /// The earliest completion (the agent at depth: what a construction needs).
        earliest: Option<f64>,
        /// The agent's first sample inside the region in the same full-authority runs (what a
        /// run's t_a can be at the earliest; docs/method.md#funnel-construction, step 2).
        first_entry: Option<f64>,
        /// Where the governor stops, when it never arrives.
        stall: Vec<f64>,
    },
    /// Two tasks must hold together on `[from, to]` and their state formulas share no point
    /// (E0312): a `G` with a `G` whose window overlaps it, or a `G` with an `F` whose window lies
    /// inside the `G`'s. Found before any funnel is built; no run satisfies both.
    Disjoint {
        /// The first task (the `F`, for a `G` with an `F` inside).
        span: Span,
        /// The second task (the `G`).
        other: Span,
        /// The interval on which both must hold (for a `G` with an `F` inside: the `F`'s window).
        from: f64,
        /// End of that interval.
        to: f64,
        /// The largest min(h_1, h_2) found (≤ 0).
        best: f64,
        /// Whether one of the two is an `F` (the help differs).
        reach: bool,
    },
    /// Two tasks on disjoint regions that the governor cannot travel between in the time their
    /// windows leave, in either order (E0312).
    TooFar {
        /// The task reached second (in the order with more time).
        span: Span,
        /// The task done first.
        other: Span,
        /// The regions' names (first, second).
        regions: (String, String),
        /// A lower bound of the regions' distance.
        distance: f64,
        /// The earliest time the first task lets the governor leave its region.
        leave: f64,
        /// The latest time the second task lets it arrive in its region.
        arrive: f64,
        /// `arrive − leave`.
        available: f64,
        /// The least travel time over `distance`.
        needed: f64,
        /// The first "task" is the start g₀ (`other` is then the plant, `leave` 0).
        from_start: bool,
        /// `distance` is the planned route's length round the obstacles (a lower bound of any
        /// governor path's), not the straight distance.
        along_route: bool,
    },
    /// No route from the start reaches a reach task's region (E0315): in 2-D, the planner's exact
    /// tangent graph finds no path from g₀ that keeps any clearance (1e-6 m) from the inflated
    /// obstacles to the region's deepest point nor to any sampled point of it
    /// (docs/method.md#planning). Found before any funnel is built.
    NoRoute {
        /// The task.
        span: Span,
        /// The region's deepest point ξ (the construction's target).
        target: Vec<f64>,
        /// The points of the region tried (ξ and a grid of the region's bounding box inside it).
        samples: usize,
        /// The obstacles (their declarations), which enclose the region or the start.
        obstacles: Vec<Span>,
    },
    /// At time `time`, no point satisfies every funnel active then (E0312).
    Conflict {
        /// The task whose deadline it is.
        span: Span,
        /// The other active tasks.
        others: Vec<Span>,
        /// t*.
        time: f64,
        /// The best value found (≤ 0: min h over the tasks, or the largest γ∞ left).
        best: f64,
    },
    /// The LQR request failed (E0410).
    Lqr {
        /// The plant.
        span: Span,
        /// Why.
        reason: String,
    },
    /// The plant cannot hold every output (E0411).
    NoEquilibrium {
        /// The plant.
        span: Span,
    },
    /// A linear-algebra step failed (E0406 for stability, else E0410).
    Linalg {
        /// The plant.
        span: Span,
        /// What failed.
        reason: String,
    },
    /// `lyapunov = optimized` could not be computed (E0416): more than
    /// [`linalg::MAX_DESIGN_STATES`] states, or a semidefinite program that failed.
    LyapunovDesign {
        /// The `lyapunov` value in the governor block (the plant when it is not written).
        span: Span,
        /// The plant.
        plant: Span,
        /// The state dimension n.
        n: usize,
        /// What failed.
        reason: String,
    },
    /// The HOCBF baseline was asked for on a plant it does not support (E0413).
    HocbfUnsupportedPlant {
        /// The plant.
        span: Span,
        /// Its kind.
        kind: String,
    },
}

/// Compile-time warnings (the program is still produced).
#[derive(Clone, Debug, PartialEq)]
pub enum CompileWarning {
    /// The compiled closed loop leans on slack for this task (W0311): "satisfied" would then
    /// rest on a soft constraint.
    ReliesOnSlack {
        /// The task.
        span: Span,
        /// First slack sample, s.
        from: f64,
        /// Last slack sample, s.
        to: f64,
        /// Largest slack.
        max: f64,
        /// Number of samples with slack.
        samples: usize,
        /// Whether the file sets η (else every η of the range was tried).
        eta_given: bool,
        /// The span of the file's `guide = none` (the construction ran without a guide).
        guide_off: Option<Span>,
    },
    /// A reach task cannot be completed by its deadline (W0311, checked before any run): the
    /// plant and governor at full authority complete it at `earliest` at the soonest (`None`:
    /// they stop at `stall` and never arrive). The default funnels are compiled instead.
    Unreachable {
        /// The task.
        span: Span,
        /// Its window end.
        deadline: f64,
        /// The earliest completion (the agent at depth: what a construction needs).
        earliest: Option<f64>,
        /// The agent's first sample inside the region in the same full-authority runs (what a
        /// run's t_a can be at the earliest; docs/method.md#funnel-construction, step 2).
        first_entry: Option<f64>,
        /// Where the governor stops, when it never arrives.
        stall: Vec<f64>,
        /// Whether a faster governor (`u_max`, `gain`) helps: the estimate with both ten times
        /// larger is at least 10 % earlier (`compile::governor_levers_help`).
        governor_levers: bool,
    },
    /// The HOCBF baseline runs with no input bound (W0413): neither the `hocbf` block nor the
    /// plant declares `u_max`, so the baseline may use any input (a comparison is not fair).
    HocbfUnbounded {
        /// The plant.
        span: Span,
    },
    /// The start is outside a HOCBF set ψ_i ≥ 0 (W0412): forward invariance is not guaranteed.
    HocbfStartOutside {
        /// The barrier's origin.
        span: Span,
        /// The obstacle's name or `task`.
        barrier: String,
        /// i.
        index: usize,
        /// ψ_i(x₀, 0).
        value: f64,
    },
}

pub(crate) fn to_matrix(m: &DMatrix<f64>) -> Matrix {
    let mut data = Vec::with_capacity(m.len());
    for i in 0..m.nrows() {
        for j in 0..m.ncols() {
            data.push(m[(i, j)]);
        }
    }
    Matrix { rows: m.nrows(), cols: m.ncols(), data }
}

/// Compiles a checked mission.
pub fn compile(mission: &Mission) -> Result<(Program, Vec<CompileWarning>), Vec<CompileError>> {
    let spec_span = mission.formulas.node(mission.spec).span;
    let plant = mission.plant.as_ref().ok_or_else(|| vec![CompileError::NoPlant { span: spec_span }])?;
    let horizon = mission.simulate.horizon.ok_or_else(|| vec![CompileError::NoHorizon { span: spec_span }])?;
    let dt = mission.simulate.dt;
    let run_span = mission.simulate.span.unwrap_or(spec_span);
    let signals = 2 * mission.formulas.nodes.len() as u64;
    let too_large = |steps: f64, columns: u64, bytes: u64| {
        vec![CompileError::RunTooLarge { span: run_span, dt, horizon, steps, columns, signals, bytes }]
    };
    // Steps first: before the plant is discretised or anything is allocated.
    let steps = crate::limits::steps(dt, horizon).map_err(|e| match e {
        crate::limits::StepsError::TooMany(count) => too_large(count, 0, 0),
        crate::limits::StepsError::ShorterThanStep => too_large((horizon / dt).round(), 0, 0),
    })?;
    let plant_program = compile_plant(mission, dt).map_err(|e| vec![e])?;
    let obstacle_count = mission.regions.iter().filter(|r| r.obstacle).count();
    let columns = crate::limits::columns(plant_program.n, plant_program.m, plant_program.p, obstacle_count, plant.kind.rigid_body());
    let bytes = crate::limits::run_bytes(steps, columns, signals);
    if bytes > crate::limits::MAX_RUN_BYTES {
        return Err(too_large(steps as f64, columns, bytes));
    }
    let eta = mission.governor.eta;
    let mut warnings = Vec::new();
    let inflation = plant.kind.inflation();
    let obstacles = mission
        .regions
        .iter()
        .filter(|r| r.obstacle)
        .map(|r| ObstacleBarrier { name: r.name.clone(), shape: r.shape.clone(), inflation, origin: r.span })
        .collect();
    let tasks = Vec::new();
    let g = &mission.governor;
    let p = plant_program.p;
    let mut program = Program {
        schema: PROGRAM_SCHEMA,
        name: mission.name.clone(),
        sequencing: SEQUENCING_RULE.to_string(),
        eta,
        construction: empty_construction(mission.governor.eta_span.is_some()),
        guide: None,
        margin: GAMMA_MARGIN,
        tasks,
        obstacles,
        governor: GovernorProgram {
            h: to_matrix(&DMatrix::identity(p, p)),
            alpha: g.alpha,
            u_max: g.u_max,
            gain: governor_gain(mission).0,
            gain_source: governor_gain(mission).1.into(),
            clearance: g.clearance,
            clearance_range: g.clearance_range,
            slack_weight: g.slack_weight,
            solver: g.solver,
            guide: g.guide,
        },
        simulate: SimulateProgram { dt, horizon, steps },
        plant: plant_program,
        hocbf: None,
        resolution: None,
    };
    if rewrite::needed(mission) {
        return compile_alternatives(mission, program);
    }
    compile_tasks(mission, &mut program, &mut warnings)?;
    Ok((program, warnings))
}

/// The funnels and, when asked for, the HOCBF baseline of a mission whose spec is in the
/// construction's fragment.
fn compile_tasks(mission: &Mission, program: &mut Program, warnings: &mut Vec<CompileWarning>) -> Result<(), Vec<CompileError>> {
    build_funnels(mission, program, warnings)?;
    if mission.hocbf.is_some() || mission.simulate.controller == Controller::Hocbf {
        program.hocbf = Some(hocbf::compile_hocbf(mission, program, warnings).map_err(|e| vec![e])?);
    }
    Ok(())
}

/// A compile warning that says the verification did not succeed without slack.
fn unverified(w: &CompileWarning) -> bool {
    matches!(w, CompileWarning::ReliesOnSlack { .. } | CompileWarning::Unreachable { .. })
}

/// A compile result in one line, for [`rewrite::AlternativeRecord::outcome`].
fn outcome(result: &Result<Vec<CompileWarning>, Vec<CompileError>>) -> String {
    // `{:#}`: the diagnostic's code and message (`Display`, worded in the diagnostics module).
    match result {
        Ok(w) => match w.iter().find(|w| unverified(w)) {
            None => "verified (the verification run needs no slack)".into(),
            Some(w) => format!("{w:#}"),
        },
        Err(e) => e.first().map_or_else(|| "error".into(), |e| format!("{e:#}")),
    }
}

/// Compiles a spec with choices, dwells or patrols (docs/method.md#choices): its alternatives
/// ([`rewrite::alternatives`], each implying the spec as written) in order, until one verifies
/// without slack; a dwell whose t* the reachability run finds too early (W0311) or whose run
/// leans on slack is retried with a later t*. At most [`rewrite::MAX_COMPILED`] are compiled.
/// When none verifies, the first that compiled is taken with its warnings; when none compiles,
/// the errors of the first are returned.
fn compile_alternatives(mission: &Mission, base: Program) -> Result<(Program, Vec<CompileWarning>), Vec<CompileError>> {
    let dt = base.simulate.dt;
    let mut queue: std::collections::VecDeque<rewrite::Alternative> = rewrite::alternatives(&base, mission).into();
    let mut records: Vec<rewrite::AlternativeRecord> = Vec::new();
    let mut taken: Option<(usize, Program, Vec<CompileWarning>, rewrite::Alternative, bool)> = None;
    let mut first_errors: Option<Vec<CompileError>> = None;
    let mut compiled = 0;
    while let Some(alt) = queue.pop_front() {
        let record =
            |outcome: String| rewrite::AlternativeRecord { tasks: alt.texts(mission), travel: alt.travel, too_slow: alt.too_slow, outcome };
        if compiled >= rewrite::MAX_COMPILED || taken.as_ref().is_some_and(|t| t.4) {
            records.push(record("not compiled".into()));
            continue;
        }
        compiled += 1;
        let m = alt.mission(mission);
        let mut program = base.clone();
        let mut warnings = Vec::new();
        let result = compile_tasks(&m, &mut program, &mut warnings).map(|_| warnings);
        records.push(record(outcome(&result)));
        match result {
            Ok(warnings) => {
                let verified = !warnings.iter().any(unverified);
                if !verified {
                    // A dwell the run could not meet in time: its t* later, tried next.
                    for (i, (term, origin)) in alt.terms.iter().enumerate() {
                        if !matches!(term, rewrite::Term::Dwell { .. }) {
                            continue;
                        }
                        let later = warnings.iter().find_map(|w| match w {
                            CompileWarning::Unreachable { span, earliest: Some(e), .. } if span == origin => Some(*e),
                            CompileWarning::ReliesOnSlack { span, .. } if span == origin => {
                                let (_, t, _) = alt.dwell_t_star.iter().find(|d| d.0 == i)?;
                                let rewrite::Term::Dwell { window, .. } = term else { return None };
                                Some(t + 0.5 * (window.hi - t))
                            }
                            _ => None,
                        });
                        if let Some(next) = later.and_then(|e| rewrite::retimed(&alt, i, e, dt)) {
                            queue.push_front(next);
                            break;
                        }
                    }
                }
                if taken.is_none() || verified {
                    taken = Some((records.len() - 1, program, warnings, alt.clone(), verified));
                }
            }
            Err(errors) => {
                first_errors.get_or_insert(errors);
            }
        }
    }
    let Some((chosen, mut program, warnings, alt, verified)) = taken else {
        return Err(first_errors.unwrap_or_default());
    };
    let reason = if verified {
        if chosen == 0 {
            "the first in the order (feasible, shortest planned route) verifies without slack".to_string()
        } else {
            format!("the first in the order that verifies without slack (alternative {} of {})", chosen + 1, records.len())
        }
    } else {
        "no alternative tried verifies without slack: the first that compiles is taken, with its warnings".to_string()
    };
    program.resolution = Some(rewrite::Resolution {
        rule: rewrite::RESOLUTION_RULE.to_string(),
        rewrites: alt.rewrites(mission),
        alternatives: records,
        chosen,
        reason,
    });
    Ok((program, warnings))
}

/// Recompiles `mission` — its plant changed (the tuner's gains), nothing else — holding the task
/// barriers of `held`: the funnels (γ₀, γ∞, t*, profile knots), η, the guide and the construction
/// record are `held`'s, the
/// plant program (K, P, κ, Φ, Γ, the equilibrium maps) and the HOCBF baseline are recomputed.
/// This is the map θ ↦ closed loop whose derivative the tuner's sensitivities compute: they treat
/// every γ as a constant (docs/method.md#tuning). The feasibility verdicts of `held`'s tasks were
/// measured at `held`'s plant and are kept as they are.
pub fn compile_holding_funnels(mission: &Mission, held: &Program) -> Result<Program, Vec<CompileError>> {
    let mut program = held.clone();
    program.plant = compile_plant(mission, held.simulate.dt).map_err(|e| vec![e])?;
    if held.hocbf.is_some() {
        let mut warnings = Vec::new();
        program.hocbf = None;
        program.hocbf = Some(hocbf::compile_hocbf(mission, &program, &mut warnings).map_err(|e| vec![e])?);
    }
    Ok(program)
}

/// The rule stated in every compiled program.
pub const SEQUENCING_RULE: &str = "Reach stages (F tasks, and G tasks whose ψ does not hold at the start) are ordered by \
window (start, then end). The first rises from t = 0 to its t*; each later one holds γ₀ until the previous stage's t* \
(or until the window of an earlier staged G task is over, when that comes later) and then rises to γ∞ by its own t*. \
An F's t* lies in its window; a staged G's t* is as early as the safety factor allows, by its window's start at the \
latest. γ₀ of every task lies below h along the whole nominal trajectory before its rise (the way to the earlier goals \
included). Other G tasks rise from t = 0 to γ∞ by the start of their window. Every barrier is at the agent's level \
where its predicate is due (a G on its window, an F at its window's end), its tube weight rising from its t*. An F \
barrier is dropped once the agent output satisfies ψ inside the window, or when the window ends; a G barrier when its \
window ends; an until's left side when its right side is done.";

fn compile_plant(mission: &Mission, dt: f64) -> Result<PlantProgram, CompileError> {
    let plant = mission.plant.as_ref().ok_or(CompileError::NoPlant { span: mission.formulas.node(mission.spec).span })?;
    let span = plant.span;
    let la = |e: linalg::LinalgError| CompileError::Linalg { span, reason: format!("{e:?}") };
    // The checker's closed loop, unless the plant changed since (the tuner's steps).
    let computed;
    let closed = match &plant.closed_loop {
        Some(c) if c.kind == plant.kind => c,
        _ => {
            computed = closed_loop(&plant.kind).map_err(|e| CompileError::Lqr { span, reason: format!("{e:?}") })?;
            &computed
        }
    };
    let (model, k, k_source, a_cl) = (&closed.model, &closed.k, closed.k_source, &closed.a_cl);
    let n = model.a.nrows();
    let m = model.b.ncols();
    let p = model.c.nrows();
    let eigenvalues = linalg::eigenvalues(a_cl).map_err(la)?;
    closed.hurwitz.clone().map_err(la)?;
    let eq = closed.equilibrium.clone().map_err(|e| match e {
        linalg::LinalgError::NoExactEquilibrium { .. } => CompileError::NoEquilibrium { span },
        other => la(other),
    })?;
    let identity = DMatrix::identity(n, n);
    let p_reference = linalg::lyapunov(a_cl, &identity).map_err(la)?;
    let lyapunov = mission.governor.lyapunov;
    let (p_matrix, q_v, lyapunov_design) = match lyapunov {
        Lyapunov::Identity => (p_reference.clone(), identity, None),
        Lyapunov::Optimized => {
            let obstacles = mission.regions.iter().any(|r| r.obstacle);
            let inputs = plant.u_max.map(|_| k);
            let (p, q, design) = design_lyapunov(a_cl, &model.c, &eq.mx, inputs, obstacles, &p_reference).map_err(|reason| {
                CompileError::LyapunovDesign { span: mission.governor.lyapunov_span.unwrap_or(span), plant: span, n, reason }
            })?;
            (p, q, Some(design))
        }
    };
    let residual = linalg::lyapunov_residual(a_cl, &p_matrix, &q_v).map_err(la)?;
    let kappa = linalg::kappa(&p_matrix, &model.c).map_err(la)?;
    // ẋ = (A + BK) x + B (ū_g − K x̄_g) = A_cl x + E g with E = B (Mu − K Mx).
    let e = &model.b * (&eq.mu - k * &eq.mx);
    let (phi, gamma) = linalg::zoh(a_cl, &e, dt).map_err(la)?;
    let x0 = plant.kind.initial_state(n);
    let g0 = (&model.c * DVector::from_column_slice(&x0)).iter().copied().collect();
    let input_kappa = match plant.u_max {
        Some(_) => (0..m)
            .map(|i| linalg::quad_form_inv(&p_matrix, &k.row(i).transpose().into_owned()))
            .collect::<Result<Vec<f64>, _>>()
            .map_err(la)?,
        None => vec![],
    };
    // The checker's choice, while the gains are still the chosen ones (the tuner's steps change them).
    let gain_design = plant.gain_design.clone().filter(|d| d.gains == plant.kind.chain_gains());
    let input_margin = match plant.u_max {
        Some(_) if mission.governor.input_margin == InputMargin::Family => {
            input_margin(a_cl, k, &eq.mx, &p_matrix, &p_reference, &input_kappa)
        }
        _ => vec![],
    };
    Ok(PlantProgram {
        kind: plant.kind.name().into(),
        n,
        m,
        p,
        a: to_matrix(&model.a),
        b: to_matrix(&model.b),
        c: to_matrix(&model.c),
        k: to_matrix(k),
        k_source: if gain_design.is_some() { "auto".into() } else { k_source.into() },
        gain_design,
        mx: to_matrix(&eq.mx),
        mu: to_matrix(&eq.mu),
        closed_loop_eigenvalues: eigenvalues,
        lyapunov,
        q_v: to_matrix(&q_v),
        p_matrix: to_matrix(&p_matrix),
        lyapunov_residual: residual,
        lyapunov_design,
        kappa,
        u_max: plant.u_max,
        input_kappa,
        input_margin,
        x0,
        g0,
        phi: to_matrix(&phi),
        gamma: to_matrix(&gamma),
        origin: span,
    })
}

/// How many directions of the error space per output direction the input terms' family of
/// Lyapunov matrices is built through: θ = jπ/6, j = 0 … 5, between the offset and the ramp
/// direction (docs/method.md#dynamic-safety-margin).
pub const INPUT_MARGIN_ANGLES: usize = 6;

/// The input terms' quadratic forms (docs/method.md#dynamic-safety-margin): per bounded input i, the
/// matrices `W_ij = (K_i P_j⁻¹ K_iᵀ) P_j` of a family of Lyapunov matrices `P_j`, the program's own
/// P first (`W_i0 = input_kappa_i · P`), so that the term `r_i|r_i| − min_j eᵀW_ij e` is never
/// smaller than the single-ellipsoid term: [`linalg::input_family`] with
/// [`INPUT_MARGIN_ANGLES`] directions per output direction.
///
/// Guarantees: for every member, `(K_i e)² ≤ eᵀW_ij e` (Cauchy–Schwarz in the P_j inner
/// product) and `eᵀW_ij e` does not increase along `ė = A_cl e`.
fn input_margin(
    a_cl: &DMatrix<f64>,
    k: &DMatrix<f64>,
    mx: &DMatrix<f64>,
    p_matrix: &DMatrix<f64>,
    p_reference: &DMatrix<f64>,
    input_kappa: &[f64],
) -> Vec<Vec<Matrix>> {
    linalg::input_family(a_cl, k, mx, p_matrix, p_reference, input_kappa, INPUT_MARGIN_ANGLES)
        .iter()
        .map(|members| members.iter().map(to_matrix).collect())
        .collect()
}

/// `λ_max(A_clᵀP + PA_cl)`, with the symmetrised matrix.
fn lyapunov_derivative(a_cl: &DMatrix<f64>, p: &DMatrix<f64>) -> Result<(f64, DMatrix<f64>), String> {
    let m = a_cl.transpose() * p + p * a_cl;
    let m = (&m + m.transpose()) * 0.5;
    let top = linalg::symmetric_eigen(&m).map_err(|e| format!("{e:?}"))?.values.max();
    Ok((top, m))
}

/// `λ_max(RᵀPR)`, `R = A_cl⁻¹ Mx`: the ramp energy τ of docs/method.md#optimized-lyapunov-matrix.
fn ramp_energy(r: &DMatrix<f64>, p: &DMatrix<f64>) -> Result<f64, String> {
    let m = r.transpose() * p * r;
    let m = (&m + m.transpose()) * 0.5;
    Ok(linalg::symmetric_eigen(&m).map_err(|e| format!("{e:?}"))?.values.max().max(0.0))
}

/// The `(obstacle, input)` brakes `(κτ, max_i K_iP⁻¹K_iᵀ·τ)` of `p` (docs/method.md#optimized-lyapunov-matrix).
fn brakes(p: &DMatrix<f64>, c: &DMatrix<f64>, r: &DMatrix<f64>, inputs: Option<&DMatrix<f64>>) -> Result<(f64, f64), String> {
    let tau = ramp_energy(r, p)?;
    let kappa = linalg::kappa(p, c).map_err(|e| format!("{e:?}"))?;
    let mut input = 0.0f64;
    if let Some(k) = inputs {
        for i in 0..k.nrows() {
            input = input.max(linalg::quad_form_inv(p, &k.row(i).transpose().into_owned()).map_err(|e| format!("{e:?}"))?);
        }
    }
    Ok((kappa * tau, input * tau))
}

/// `lyapunov = optimized` (docs/method.md#optimized-lyapunov-matrix): P from
/// [`linalg::optimized_lyapunov`], started from the `Q_V = I` solution `p_reference`, then
/// certified: with `M = A_clᵀP + PA_cl`, when `λ_max(M) > −μ` (μ = 10⁻⁹‖P‖) the reference is
/// added, `P ← P + ε P_I` with `ε = λ_max(M) + μ`, which gives `M − εI` (P_I solves the
/// equation with `Q_V = I`). Returns `(P, Q_V = −M, record)`.
///
/// Guarantees on `Ok`: P ≻ 0 and `λ_max(A_clᵀP + PA_cl) < 0` as computed, so V is a strict
/// Lyapunov function of the held-g closed loop (what the DSM and the safe step need). Errors
/// (the reason in words): more than [`linalg::MAX_DESIGN_STATES`] states, a semidefinite program
/// that fails, or a certificate that does not hold after the correction.
fn design_lyapunov(
    a_cl: &DMatrix<f64>,
    c: &DMatrix<f64>,
    mx: &DMatrix<f64>,
    inputs: Option<&DMatrix<f64>>,
    obstacles: bool,
    p_reference: &DMatrix<f64>,
) -> Result<(DMatrix<f64>, DMatrix<f64>, LyapunovDesign), String> {
    let n = a_cl.nrows();
    if n > linalg::MAX_DESIGN_STATES {
        return Err(format!(
            "the plant has {n} states; the optimized Lyapunov matrix is computed for at most {} (its semidefinite programs cost O(n⁶) per Newton step)",
            linalg::MAX_DESIGN_STATES
        ));
    }
    let designed = linalg::optimized_lyapunov(a_cl, c, mx, inputs, obstacles, p_reference)
        .map_err(|e| format!("the semidefinite program did not give a Lyapunov matrix: {e:?}"))?;
    let mut p = (&designed.p + designed.p.transpose()) * 0.5;
    let mu = LYAPUNOV_DECREASE_MARGIN * p.norm();
    let (top, _) = lyapunov_derivative(a_cl, &p)?;
    let correction = if top > -mu { top + mu } else { 0.0 };
    if correction > 0.0 {
        p += p_reference * correction;
    }
    let (top, m) = lyapunov_derivative(a_cl, &p)?;
    if top.is_nan() || top >= 0.0 || p.clone().cholesky().is_none() {
        return Err(format!("the designed P is not a strict Lyapunov matrix (λ_max(A_clᵀP + PA_cl) = {top:e})"));
    }
    let r = a_cl.clone().lu().solve(mx).ok_or_else(|| "A + BK is singular".to_string())?;
    let reference = brakes(p_reference, c, &r, inputs)?;
    let optimized = brakes(&p, c, &r, inputs)?;
    let reference_input_kappa = match inputs {
        Some(k) => (0..k.nrows())
            .map(|i| linalg::quad_form_inv(p_reference, &k.row(i).transpose().into_owned()))
            .collect::<Result<Vec<f64>, _>>()
            .map_err(|e| format!("{e:?}"))?,
        None => vec![],
    };
    let design = LyapunovDesign {
        reference_p: to_matrix(p_reference),
        reference_kappa: linalg::kappa(p_reference, c).map_err(|e| format!("{e:?}"))?,
        reference_input_kappa,
        obstacle_brake: Brake { reference: reference.0, optimized: optimized.0 },
        input_brake: Brake { reference: reference.1, optimized: optimized.1 },
        obstacle_floor: designed.obstacle_floor,
        lyapunov_max_eigenvalue: top,
        correction,
        gaps: designed.gaps,
    };
    Ok((p, -m, design))
}

/// The governor gain k_g the program runs with, and where it came from: the file's `gain`, else
/// `1/u_max²` when the plant declares `u_max`, else 1 (docs/method.md#update-and-qp). With a
/// bound, Δ's input terms at rest are `u_max²` (the signed square of `r_i = u_max` for `ū_g = 0`),
/// so this default makes the governor's speed at rest `k_g·Δ·|u_g| = |u_g|`, the speed the
/// unbounded default (Δ = 1, k_g = 1) has, whatever the bound's units and size.
pub fn governor_gain(mission: &Mission) -> (f64, &'static str) {
    let g = &mission.governor;
    match (g.gain_span, mission.plant.as_ref().and_then(|p| p.u_max)) {
        (Some(_), _) => (g.gain, "given"),
        (None, Some(u)) => (1.0 / (u * u), "1/u_max^2, the default with a plant bound"),
        (None, None) => (g.gain, "default"),
    }
}

thread_local! {
    /// Set while [`governor_levers_help`] compiles its faster copy (so that copy does not ask again).
    static LEVER_PROBE: std::cell::Cell<bool> = const { std::cell::Cell::new(false) };
}

/// Whether W0311's governor levers (`u_max`, `gain`) can help the reach task at `span` whose
/// full-authority estimate is `earliest`: the mission compiled with the governor's `u_max` and
/// `gain` both ten times larger completes the task at least 10 % earlier (or meets its
/// deadline). When the plant's input bound is what limits the governor, they do not, and the
/// help does not offer them (docs/errors/W0311.md).
fn governor_levers_help(mission: &Mission, span: Span, earliest: f64) -> bool {
    if LEVER_PROBE.with(|p| p.get()) {
        return false;
    }
    let mut faster = mission.clone();
    faster.governor.u_max *= 10.0;
    faster.governor.gain = 10.0 * governor_gain(mission).0;
    faster.governor.gain_span = Some(span);
    LEVER_PROBE.with(|p| p.set(true));
    let result = compile(&faster);
    LEVER_PROBE.with(|p| p.set(false));
    let Ok((_, warnings)) = result else { return false };
    match warnings.iter().find_map(|w| match w {
        CompileWarning::Unreachable { span: s, earliest: e, .. } if *s == span => Some(*e),
        _ => None,
    }) {
        None => true,
        Some(Some(e)) => e < 0.9 * earliest,
        Some(None) => false,
    }
}

/// The temporal conjuncts as [`funnel::Pending`] tasks, with h built at sharpness `eta`.
pub(crate) fn pending_tasks(mission: &Mission, eta: f64) -> Vec<funnel::Pending> {
    let f = &mission.formulas;
    let mut pending: Vec<funnel::Pending> = Vec::new();
    for id in top_conjuncts(f, mission.spec) {
        let node = f.node(id);
        let mut push = |kind, window: (f64, f64), deadline: Option<f64>, body: FormulaId, until_of: Option<usize>| {
            let h = state::state_function(mission, body, eta);
            // `G[a,b] true` and `F[a,b] true` hold trivially: they need no barrier.
            if h.atoms.is_empty() {
                return None;
            }
            pending.push(funnel::Pending { kind, window, deadline, given: deadline, body, h, origin: node.span, until_of });
            Some(pending.len() - 1)
        };
        match &node.op {
            Op::Always { interval, body } => {
                push(TaskKind::Always, (interval.lo, interval.hi), None, *body, None);
            }
            Op::Eventually { interval, body, deadline } => {
                push(TaskKind::Eventually, (interval.lo, interval.hi), *deadline, *body, None);
            }
            Op::Until { interval, lhs, rhs, deadline } => {
                // ψ₁ U[a,b] ψ₂ ⇐ G[0,t*] ψ₁ ∧ F[t*,t*] ψ₂, t* chosen in [a, b] like a reach task's.
                if let Some(reach) = push(TaskKind::Eventually, (interval.lo, interval.hi), *deadline, *rhs, None) {
                    // The left side holds from 0 until the right side is done (released_by),
                    // at the latest to the window's end (docs/method.md#task-barriers).
                    push(TaskKind::Always, (0.0, interval.hi), None, *lhs, Some(reach));
                } else {
                    push(TaskKind::Always, (0.0, deadline.unwrap_or(interval.lo)), None, *lhs, None);
                }
            }
            _ => unreachable!("the checker guarantees a conjunction of temporal operators"),
        }
    }
    pending
}

/// Slack used by the closed loop of `program`: (first time, last time, max, samples), if any.
fn verification(program: &Program) -> (Option<(f64, f64, f64, usize)>, crate::sim::trace::Trace) {
    let trace = crate::sim::erg::simulate(program);
    let mut out: Option<(f64, f64, f64, usize)> = None;
    for (k, s) in trace.slack.iter().enumerate() {
        if crate::sim::trace::slack_used(*s) {
            let t = trace.t[k];
            out = Some(match out {
                None => (t, t, *s, 1),
                Some((a, _, m, n)) => (a, t, m.max(*s), n + 1),
            });
        }
    }
    (out, trace)
}

/// The task most responsible for the slack at sample `k` of `trace`: the active one with the
/// smallest b_i(g_k, t_k).
fn binding_task(program: &Program, trace: &crate::sim::trace::Trace, k: usize) -> Option<usize> {
    // The switching of the run up to sample k (TaskSwitch), then the smallest active barrier.
    let last = k.min(trace.t.len().checked_sub(1)?);
    let switch = TaskSwitch::replay(&program.tasks, &trace.t[..=last], &trace.y, |_, _| {});
    let t = trace.t[k];
    let g: Vec<f64> = trace.g.iter().map(|c| c[k]).collect();
    let v = trace.v.get(k).copied().unwrap_or(0.0);
    let mut best: Option<(usize, f64)> = None;
    for (i, task) in program.tasks.iter().enumerate() {
        if !switch.active()[i] {
            continue;
        }
        let b = task.barrier(t, &g, program.plant.kappa, v);
        if best.is_none_or(|(_, v)| b < v) {
            best = Some((i, b));
        }
    }
    best.map(|(i, _)| i)
}

/// The optimized Lyapunov matrix's decrease margin, relative to ‖P‖: a designed P whose
/// `λ_max(A_clᵀP + PA_cl)` is above `−margin·‖P‖` is moved towards the reference P until it is
/// below, so the strict decrease the DSM relies on survives the SDP solver's rounding.
pub const LYAPUNOV_DECREASE_MARGIN: f64 = 1e-9;

/// How many times one η's construction is rebuilt with a later t* for the reach task the
/// verification run leans on slack for (docs/method.md#funnel-construction, step 7).
pub const T_STAR_RETRIES: usize = 4;

/// A later t* for reach task `j` after its verification run used slack: halfway from its t* to
/// the latest it may have — its window end, and before the window start of the next reach task,
/// so the stage order stays — or `None` when the file sets it (`@ t`), the task is the `F` part
/// of an until, or less than 0.1 s is left.
fn later_t_star(pending: &[funnel::Pending], built: &funnel::Built, j: usize, user_deadline: bool) -> Option<f64> {
    let p = &pending[j];
    let stage = built.stages.iter().position(|s| s.task == j)?;
    if user_deadline || p.kind != TaskKind::Eventually {
        return None;
    }
    let t_star = built.stages[stage].t_star;
    let next = built.stages.get(stage + 1).map_or(f64::INFINITY, |s| pending[s.task].window.0);
    let cap = p.window.1.min(next);
    (cap - t_star >= 0.1).then_some(t_star + 0.5 * (cap - t_star))
}

/// Slack in a verification run: (first time, last time, largest slack, samples).
type SlackSpan = (f64, f64, f64, usize);

/// A construction that leans on slack, in the η search of [`build_funnels`].
type SlackConstruction = (f64, funnel::Built, Option<SlackSpan>, crate::sim::trace::Trace);

/// How many further η an η search tries after its first construction that leans on slack.
const ETA_TRIES_AFTER_SLACK: usize = 3;

/// Records a construction that leans on slack (the first one is kept, with no t* counted as
/// moved) and counts it; true when the η search has tried enough after it and stops.
fn settle(
    first_ok: &mut Option<SlackConstruction>,
    moved: &mut Vec<bool>,
    tried: &mut usize,
    tasks: usize,
    built: SlackConstruction,
) -> bool {
    if first_ok.is_none() {
        *moved = vec![false; tasks];
        *first_ok = Some(built);
    }
    *tried += 1;
    *tried >= ETA_TRIES_AFTER_SLACK
}

/// Pairs of tasks that must hold together and share no point ([`CompileError::Disjoint`]): for
/// each `G` and each other task that overlaps it in time as a whole window (`G` with `G`: the
/// overlap of their windows; `G` with an `F`: an `F` window inside the `G`'s — the `F` is done
/// at some time in it, where both hold), the largest `min(h_1, h_2)` over the output space,
/// searched from both formulas' anchor points and the start (docs/method.md#funnel-construction,
/// step 1). A value ≤ 0 means no common point was found. An until's left side is released when
/// its right side is done, so the two are not paired.
fn disjoint_tasks(pending: &[funnel::Pending], g0: &[f64]) -> Vec<CompileError> {
    let mut errors = Vec::new();
    for (i, a) in pending.iter().enumerate() {
        if a.kind != TaskKind::Always {
            continue;
        }
        for (j, b) in pending.iter().enumerate() {
            if j == i || (b.kind == TaskKind::Always && j < i) || a.until_of == Some(j) || b.until_of == Some(i) {
                continue;
            }
            let (from, to) = match b.kind {
                TaskKind::Always => (a.window.0.max(b.window.0), a.window.1.min(b.window.1)),
                TaskKind::Eventually if b.window.0 >= a.window.0 && b.window.1 <= a.window.1 => b.window,
                TaskKind::Eventually => continue,
            };
            if from > to {
                continue;
            }
            // Searched on the smooth minimum (sharpest η), judged exactly at the points found.
            let objective = |y: &[f64]| a.h.eval_value(y).min(b.h.eval_value(y));
            let mut starts = vec![g0.to_vec()];
            starts.extend(a.h.anchor_points());
            starts.extend(b.h.anchor_points());
            let mut best = f64::NEG_INFINITY;
            let mut common = false;
            for s in starts {
                let (value, at) = funnel::argmax(&objective, s);
                common |= a.h.holds(&at) && b.h.holds(&at);
                best = best.max(value).max(a.h.exact_min(&at).min(b.h.exact_min(&at)));
            }
            if !common && (best <= 0.0 || best.is_nan()) {
                let reach = b.kind == TaskKind::Eventually;
                // A reach inside a `G` is the one that cannot be done: it carries the primary label.
                let (span, other) = if reach { (b.origin, a.origin) } else { (a.origin, b.origin) };
                errors.push(CompileError::Disjoint { span, other, from, to, best, reach });
            }
        }
    }
    errors
}

/// A lower bound of the Euclidean distance between two convex shapes: exact for two balls
/// (`‖c₁ − c₂‖ − r₁ − r₂`) and a ball with any shape (`sd_X(c) − r`, sd being the exact signed
/// distance), and the gap between their bounding boxes otherwise (a subset is farther apart than
/// its box). Never above the true distance.
pub fn distance_lower_bound(a: &Shape, b: &Shape) -> f64 {
    let (alo, ahi) = a.bounds();
    let (blo, bhi) = b.bounds();
    let gap: f64 = (0..alo.len().min(blo.len())).map(|i| (blo[i] - ahi[i]).max(alo[i] - bhi[i]).max(0.0).powi(2)).sum::<f64>().sqrt();
    let ball = match (a, b) {
        (Shape::Ball { center, radius }, other) | (other, Shape::Ball { center, radius }) => other.signed_distance(center) - radius,
        _ => f64::NEG_INFINITY,
    };
    gap.max(ball)
}

/// The least time the governor needs to move its output by `distance` from a point of `from`
/// (docs/method.md#funnel-construction, step 1): it moves by `ġ = k_g Δ u_g` with
/// `|u_g,i| ≤ u_max`, so `‖ġ‖ ≤ c Δ`, `c = k_g u_max √p`; Δ is 1 with no obstacle and no input
/// bound, at most `ū² ` with a plant bound ū (each input term is `(ū − |ū_g,i|)² − … ≤ ū²`), and
/// at most `d_s²` with obstacles, where the governor's clearance `d_s ≤ D₀ + s` after a path of
/// length s from a point of `from` (d_s is 1-Lipschitz; D₀ bounds it over `from`). So
/// `T ≥ ∫₀^d ds / (c · min(ū², (D₀ + s)²))`, bounded below by the larger of `d/(c ū²)` and
/// `d/(c D₀ (D₀ + d))` (the discrete update moves no faster: its rate is evaluated at the
/// start of each step, and the rate bound increases along the path).
pub fn least_travel_time(program: &Program, from: &Shape, distance: f64) -> f64 {
    let gov = &program.governor;
    let c = gov.gain * gov.u_max * (program.plant.p as f64).sqrt();
    let input = program.plant.u_max.map_or(f64::INFINITY, |u| u * u);
    // The obstacle term's bound (0: no obstacle, no bound from it).
    let obstacle = if program.obstacles.is_empty() {
        0.0
    } else {
        let (lo, hi) = from.bounds();
        let centre: Vec<f64> = lo.iter().zip(&hi).map(|(l, h)| 0.5 * (l + h)).collect();
        let half = 0.5 * lo.iter().zip(&hi).map(|(l, h)| (h - l).powi(2)).sum::<f64>().sqrt();
        let d0 = program.obstacles.iter().map(|o| o.shape.signed_distance(&centre) - o.inflation).fold(f64::INFINITY, f64::min) + half;
        if d0 <= 0.0 {
            return 0.0;
        }
        distance / (c * d0 * (d0 + distance))
    };
    // Δ ≤ ū² with a plant bound; with neither an obstacle nor a bound, Δ = 1.
    let capped = if input.is_finite() { distance / (c * input) } else { 0.0 };
    let t = if program.obstacles.is_empty() && input.is_infinite() { distance / c } else { obstacle.max(capped) };
    if t.is_finite() {
        t
    } else {
        0.0
    }
}

/// A lower bound of the length of any governor path from a point of `a` to a point of `b` that
/// keeps out of the inflated obstacles: the larger of [`distance_lower_bound`] and, in 2-D with
/// obstacles, the planned route between the shapes' centres at [`NO_ROUTE_CLEARANCE`] less both
/// shapes' radii about their centres and 1 mm. The route part needs both shapes clear of the
/// inflated obstacles (then any point of a shape is joined to its centre by a free segment no
/// longer than the radius, so a shorter path between the shapes would give a shorter route
/// between the centres); otherwise only the first bound is used. Returns `(bound, along_route)`.
pub fn path_lower_bound(program: &Program, a: &Shape, b: &Shape) -> (f64, bool) {
    let straight = distance_lower_bound(a, b);
    if program.obstacles.is_empty() || a.dim() != 2 || b.dim() != 2 {
        return (straight, false);
    }
    let clear = |s: &Shape| program.obstacles.iter().all(|o| distance_lower_bound(s, &o.shape) > o.inflation + NO_ROUTE_CLEARANCE);
    if !clear(a) || !clear(b) {
        return (straight, false);
    }
    let centre_radius = |s: &Shape| -> (Vec<f64>, f64) {
        match s {
            Shape::Ball { center, radius } => (center.clone(), *radius),
            _ => {
                let (lo, hi) = s.bounds();
                let c: Vec<f64> = lo.iter().zip(&hi).map(|(l, h)| 0.5 * (l + h)).collect();
                let r = 0.5 * lo.iter().zip(&hi).map(|(l, h)| (h - l).powi(2)).sum::<f64>().sqrt();
                (c, r)
            }
        }
    };
    let ((ca, ra), (cb, rb)) = (centre_radius(a), centre_radius(b));
    let obstacles: Vec<crate::plan::Obstacle> =
        program.obstacles.iter().map(|o| crate::plan::Obstacle { shape: &o.shape, inflation: o.inflation }).collect();
    match crate::plan::route(&obstacles, &ca, &cb, NO_ROUTE_CLEARANCE) {
        Ok(r) => {
            let routed = r.length - ra - rb - 1e-3;
            if routed > straight {
                (routed, true)
            } else {
                (straight, false)
            }
        }
        Err(_) => (straight, false),
    }
}

/// Pairs of tasks on disjoint regions that the governor cannot travel between in the time their
/// windows leave ([`CompileError::TooFar`]), whichever is done first, and reach tasks the
/// governor cannot reach from the start g₀ by their window's end. A task leaves its region at
/// the earliest at `dep` (an `F`: its window's start, as it may be done then; a `G`: its window's
/// end, as it holds throughout; the start: 0) and must be in the other's at the latest at `arr`
/// (an `F`: its window's end; a `G`: its window's start); order i → j is possible only if
/// `arr_j − dep_i ≥` [`least_travel_time`] over [`path_lower_bound`] (the planned route round
/// the obstacles when that is longer than the straight distance). Only tasks whose formula is
/// one `in(region)` are paired; an until's two sides are not.
fn too_far_tasks(program: &Program, pending: &[funnel::Pending]) -> Vec<CompileError> {
    let region = |p: &funnel::Pending| match p.h.atoms.as_slice() {
        [Atom::Region { shape, negated: false, name, .. }] => Some((shape.clone(), name.clone())),
        _ => None,
    };
    let dep = |p: &funnel::Pending| if p.kind == TaskKind::Always { p.window.1 } else { p.window.0 };
    let arr = |p: &funnel::Pending| if p.kind == TaskKind::Always { p.window.0 } else { p.window.1 };
    let mut errors = Vec::new();
    // From the start: every reach task (an F, or a G whose region does not hold g₀).
    let g0 = &program.plant.g0;
    let start = Shape::point(g0.clone());
    for b in pending.iter().filter(|p| p.until_of.is_none() && (p.kind == TaskKind::Eventually || p.window.0 > 0.0)) {
        let Some((rb, nb)) = region(b) else { continue };
        if rb.dim() != g0.len() || rb.signed_distance(g0) <= 0.0 {
            continue;
        }
        let (distance, along_route) = path_lower_bound(program, &start, &rb);
        let needed = least_travel_time(program, &start, distance);
        if distance > 0.0 && arr(b) < needed {
            errors.push(CompileError::TooFar {
                span: b.origin,
                other: program.plant.origin,
                regions: ("the start".into(), nb),
                distance,
                leave: 0.0,
                arrive: arr(b),
                available: arr(b),
                needed,
                from_start: true,
                along_route,
            });
        }
    }
    for (i, a) in pending.iter().enumerate() {
        for (j, b) in pending.iter().enumerate().skip(i + 1) {
            if a.until_of == Some(j) || b.until_of == Some(i) || a.until_of.is_some() || b.until_of.is_some() {
                continue;
            }
            let (Some((ra, na)), Some((rb, nb))) = (region(a), region(b)) else { continue };
            let (distance, along_route) = path_lower_bound(program, &ra, &rb);
            if distance <= 0.0 {
                continue;
            }
            let forward = least_travel_time(program, &ra, distance);
            let backward = least_travel_time(program, &rb, distance);
            let (gap_ab, gap_ba) = (arr(b) - dep(a), arr(a) - dep(b));
            if gap_ab < forward && gap_ba < backward {
                // Name the order with the more time; the error is at both spans.
                let (first, second, names, gap, need) = if gap_ab - forward >= gap_ba - backward {
                    (a, b, (na, nb), gap_ab, forward)
                } else {
                    (b, a, (nb, na), gap_ba, backward)
                };
                errors.push(CompileError::TooFar {
                    span: second.origin,
                    other: first.origin,
                    regions: names,
                    distance,
                    leave: dep(first),
                    arrive: arr(second),
                    available: gap,
                    needed: need,
                    from_start: false,
                    along_route,
                });
            }
        }
    }
    errors
}

/// The clearance below which the planner's refusal is taken as "no route at all" (E0315), m.
pub const NO_ROUTE_CLEARANCE: f64 = 1e-6;
/// E0315: the region is sampled on this many points per axis of its bounding box.
const NO_ROUTE_GRID: usize = 21;

/// Reach tasks whose region no route from g₀ reaches ([`CompileError::NoRoute`]), in 2-D where
/// the planner is exact (docs/method.md#planning): the route to the region's deepest point ξ is
/// refused at [`NO_ROUTE_CLEARANCE`], and so is the route to every point of a
/// [`NO_ROUTE_GRID`]² grid of the bounding box of the task's regions where the task's
/// predicate holds and the obstacles leave room. Whatever the order of the stages, every stage
/// starts in g₀'s part of the free space, so no stage can reach such a region.
fn unreached_regions(program: &Program, pending: &[funnel::Pending], g0: &[f64]) -> Vec<CompileError> {
    let obstacles: Vec<crate::plan::Obstacle> =
        program.obstacles.iter().map(|o| crate::plan::Obstacle { shape: &o.shape, inflation: o.inflation }).collect();
    if obstacles.is_empty() || g0.len() != 2 {
        return vec![];
    }
    let free = |p: &[f64]| obstacles.iter().all(|o| o.shape.signed_distance(p) - o.inflation > NO_ROUTE_CLEARANCE);
    if !free(g0) {
        return vec![];
    }
    let reached = |p: &[f64]| !matches!(crate::plan::route(&obstacles, g0, p, NO_ROUTE_CLEARANCE), Err(crate::plan::NoRoute::Separated));
    let mut errors = Vec::new();
    for p in pending.iter().filter(|p| p.kind == TaskKind::Eventually || p.h.eval_value(g0) <= 0.0) {
        let mut starts = vec![g0.to_vec()];
        starts.extend(p.h.anchor_points());
        let (best, target) = starts
            .into_iter()
            .map(|s| funnel::argmax(&|x: &[f64]| p.h.eval_value(x), s))
            .fold((f64::NEG_INFINITY, g0.to_vec()), |a, b| if b.0 > a.0 { b } else { a });
        if best.is_nan() || best <= 0.0 || !free(&target) || reached(&target) {
            continue;
        }
        // The bounding box of the task's regions.
        let (mut lo, mut hi) = (vec![f64::NEG_INFINITY; 2], vec![f64::INFINITY; 2]);
        for a in &p.h.atoms {
            if let program::Atom::Region { shape, negated: false, .. } = a {
                let (l, h) = shape.bounds();
                for i in 0..2 {
                    lo[i] = lo[i].max(l[i]);
                    hi[i] = hi[i].min(h[i]);
                }
            }
        }
        let mut samples = 1;
        let mut any = false;
        if lo.iter().chain(&hi).all(|v| v.is_finite()) {
            'grid: for i in 0..NO_ROUTE_GRID {
                for j in 0..NO_ROUTE_GRID {
                    let w = |k: usize, d: usize| lo[d] + (hi[d] - lo[d]) * k as f64 / (NO_ROUTE_GRID - 1) as f64;
                    let q = [w(i, 0), w(j, 1)];
                    if p.h.eval_value(&q) > 0.0 && free(&q) {
                        samples += 1;
                        if reached(&q) {
                            any = true;
                            break 'grid;
                        }
                    }
                }
            }
        }
        if !any {
            errors.push(CompileError::NoRoute {
                span: p.origin,
                target,
                samples,
                obstacles: program.obstacles.iter().map(|o| o.origin).collect(),
            });
        }
    }
    errors
}

/// W0311 for a task the verification run relaxed, `(from, to, max, samples)` of its slack.
fn relies_on_slack(mission: &Mission, span: Span, (from, to, max, samples): (f64, f64, f64, usize)) -> CompileWarning {
    let eta_given = mission.governor.eta_span.is_some();
    CompileWarning::ReliesOnSlack { span, from, to, max, samples, eta_given, guide_off: guide_off(mission) }
}

/// The span of the file's `guide = none`, when it turns the guide off.
fn guide_off(mission: &Mission) -> Option<Span> {
    (mission.governor.guide == crate::check::typed::GuideMode::None).then_some(mission.governor.guide_span).flatten()
}

/// Builds the funnels (docs/method.md#funnel-construction) into `program`: the file's η, or
/// the smallest of [`funnel::ETA_RANGE`] that gives a construction whose verification run
/// needs no slack. Pushes a W0311 per funnel that still relies on slack.
fn build_funnels(mission: &Mission, program: &mut Program, warnings: &mut Vec<CompileWarning>) -> Result<(), Vec<CompileError>> {
    let g0 = program.plant.g0.clone();
    let sharpest = pending_tasks(mission, funnel::ETA_RANGE[funnel::ETA_RANGE.len() - 1]);
    let disjoint = disjoint_tasks(&sharpest, &g0);
    if !disjoint.is_empty() {
        return Err(disjoint);
    }
    let too_far = too_far_tasks(program, &sharpest);
    if !too_far.is_empty() {
        return Err(too_far);
    }
    let unreached = unreached_regions(program, &pending_tasks(mission, funnel::ETA_RANGE[0]), &g0);
    if !unreached.is_empty() {
        return Err(unreached);
    }
    let given = mission.governor.eta_span.map(|_| mission.governor.eta);
    let candidates: Vec<f64> = match given {
        Some(eta) => vec![eta],
        None => funnel::ETA_RANGE.to_vec(),
    };
    let mut first_ok: Option<SlackConstruction> = None;
    let mut last_failure: Option<(f64, Vec<funnel::Pending>, funnel::Failure)> = None;
    let mut verified: Option<(f64, funnel::Built)> = None;
    let mut tried_after_ok;
    // t* moved later by the verification run, per task (for the report's source of t*).
    let mut moved: Vec<bool> = Vec::new();
    // Two passes (docs/method.md#funnel-construction, step 8): linear funnels over the η range,
    // then, when none runs without slack, profile funnels with a guide over the same range; then,
    // when neither verifies and an obstacle stands on a stage's straight way, profile funnels
    // along planned routes (docs/method.md#planning), taken only when one verifies without slack.
    let mut unreachable_seen = false;
    // Planning needs something to plan around: an obstacle, or a `G` task's `out(R)` (an
    // until's left side, a keep-out zone written as a task).
    let planning =
        !program.obstacles.is_empty() || sharpest.iter().any(|p| p.kind == TaskKind::Always && funnel::keep_out(&p.h).next().is_some());
    for (rise, plan) in [(funnel::Rise::Linear, false), (funnel::Rise::Profile, false), (funnel::Rise::Profile, true)] {
        if verified.is_some() || (plan && !planning) {
            break;
        }
        // `guide = none`: the paper's construction, linear funnels under the minimum-norm
        // governor (the profile pass exists to give the governor a path to track).
        if rise == funnel::Rise::Profile && program.governor.guide == crate::check::typed::GuideMode::None {
            break;
        }
        if unreachable_seen && !plan {
            continue;
        }
        tried_after_ok = 0;
        'eta: for &eta in &candidates {
            let mut pending = pending_tasks(mission, eta);
            if pending.is_empty() {
                program.eta = eta;
                program.tasks = vec![];
                program.construction = empty_construction(given.is_some());
                return Ok(());
            }
            let mut moved_here = vec![false; pending.len()];
            // The construction before any t* was moved: kept when no later t* removes the slack
            // (a moved t* is only taken when its verification run needs none).
            let mut initial: Option<(funnel::Built, Option<SlackSpan>, crate::sim::trace::Trace)> = None;
            let user_deadline: Vec<bool> = pending.iter().map(|p| p.deadline.is_some()).collect();
            for retry in 0..=T_STAR_RETRIES {
                match funnel::build(program, &pending, &g0, eta, rise, plan) {
                    Ok(built) => {
                        let mut candidate = program.clone();
                        candidate.eta = eta;
                        candidate.tasks = built.tasks.clone();
                        candidate.guide = built.guide.clone();
                        let (slack, trace) = verification(&candidate);
                        if slack.is_none() {
                            moved = moved_here;
                            verified = Some((eta, built));
                            break 'eta;
                        }
                        // The governor fell behind the funnel of the binding reach task: give that
                        // task a later t* in its window and build again.
                        let k = slack.map(|(first, ..)| trace.t.partition_point(|t| *t < first)).unwrap_or(0);
                        let binding = binding_task(&candidate, &trace, k.min(trace.t.len().saturating_sub(1)));
                        let later =
                            binding.filter(|_| retry < T_STAR_RETRIES).and_then(|j| later_t_star(&pending, &built, j, user_deadline[j]));
                        let (built, slack, trace) = match initial.take() {
                            Some(first) => first,
                            None => (built, slack, trace),
                        };
                        if let (Some(later), Some(j)) = (later, binding) {
                            initial = Some((built, slack, trace));
                            pending[j].deadline = Some(later);
                            moved_here[j] = true;
                            continue;
                        }
                        if plan {
                            // A planned construction is taken only when it verifies.
                            tried_after_ok += 1;
                            if tried_after_ok >= ETA_TRIES_AFTER_SLACK {
                                break 'eta;
                            }
                            break;
                        }
                        if settle(&mut first_ok, &mut moved, &mut tried_after_ok, pending.len(), (eta, built, slack, trace)) {
                            break 'eta;
                        }
                        break;
                    }
                    Err(failure) => {
                        // A moved t* that cannot be built: the construction before the move stands.
                        if plan {
                            // The planned pass adds no diagnostics: those of the local passes stand.
                            if initial.is_some()
                                || !matches!(failure, funnel::Failure::Infeasible { slower: Some(_), .. })
                                || retry >= T_STAR_RETRIES
                            {
                                break;
                            }
                        }
                        if let Some((built, slack, trace)) = initial.take() {
                            if settle(&mut first_ok, &mut moved, &mut tried_after_ok, pending.len(), (eta, built, slack, trace)) {
                                break 'eta;
                            }
                            break;
                        }
                        // The margins fail where a reach task could move more slowly: give it a
                        // later t* in its window and build again.
                        if let funnel::Failure::Infeasible { slower: Some((j, later)), .. } = failure {
                            if retry < T_STAR_RETRIES {
                                pending[j].deadline = Some(later);
                                moved_here[j] = true;
                                continue;
                            }
                        }
                        // An unreachable deadline does not depend on η (nor on the rise).
                        let unreachable = matches!(failure, funnel::Failure::Unreachable { .. });
                        // The diagnostics are the linear pass's.
                        if rise == funnel::Rise::Linear {
                            last_failure = Some((eta, pending.clone(), failure));
                        }
                        if unreachable && first_ok.is_none() {
                            unreachable_seen = true;
                            break 'eta;
                        }
                        break;
                    }
                }
            }
        }
    }
    let (eta, built, slack) = match (verified, first_ok) {
        (Some((eta, built)), _) => (eta, built, None),
        (None, Some((eta, built, slack, trace))) => {
            let mut candidate = program.clone();
            candidate.tasks = built.tasks.clone();
            candidate.guide = built.guide.clone();
            candidate.eta = eta;
            let k = slack.map(|(first, ..)| trace.t.partition_point(|t| *t < first)).unwrap_or(0);
            let binding = binding_task(&candidate, &trace, k.min(trace.t.len().saturating_sub(1)));
            (eta, built, slack.map(|s| (s, binding)))
        }
        (None, None) => {
            let Some((eta, pending, failure)) = last_failure else { unreachable!("at least one η is tried") };
            let error = failure_error(&g0, &pending, &failure, eta, given.is_some());
            // A reach task with no point in common with `G` tasks whose windows cover its whole
            // window cannot be satisfied by any run: E0312. (When a `G` window only meets the
            // reach window, the task may be done outside it, so the default funnels are tried.)
            if let funnel::Failure::NoCommonPoint { task, others, best } = &failure {
                let (a, b) = pending[*task].window;
                let covered = !others.is_empty() && others.iter().all(|&o| pending[o].window.0 <= a && pending[o].window.1 >= b);
                if covered && (*best < 0.0 || best.is_nan()) {
                    return Err(vec![error]);
                }
            }
            if !matches!(failure, funnel::Failure::Unreachable { .. })
                && !matches!(error, CompileError::Conflict { best, .. } if best < 0.0 || best.is_nan())
                && !matches!(failure, funnel::Failure::Infeasible { at, .. } if crate::time::after(at, 0.0))
            {
                return Err(vec![error]);
            }
            // The margins could not be kept along the nominal trajectory after the start, but a
            // point exists for every stage: fall back to the default funnels (t* = window start),
            // which lean on slack, and say so.
            let eta = given.unwrap_or(funnel::ETA_RANGE[0]);
            let pending = pending_tasks(mission, eta);
            let tasks = fallback_tasks(&pending, &g0, eta);
            let mut candidate = program.clone();
            candidate.tasks = tasks;
            candidate.eta = eta;
            let (slack, trace) = verification(&candidate);
            program.eta = eta;
            program.tasks = candidate.tasks.clone();
            program.construction = empty_construction(given.is_some());
            // The error's one-line message (its `Display`, worded with the diagnostics).
            let message = error.to_string();
            for (i, t) in program.tasks.iter_mut().enumerate() {
                let k = slack.map(|(first, ..)| trace.t.partition_point(|x| *x < first)).unwrap_or(0);
                let binding = slack.and_then(|_| binding_task(&candidate, &trace, k.min(trace.t.len().saturating_sub(1))));
                t.feasibility = Some(Feasibility {
                    verified: false,
                    reason: format!("no construction keeps the smooth-min margin along the nominal trajectory ({message}); default funnel"),
                });
                if binding == Some(i) {
                    if let Some((from, to, max, samples)) = slack {
                        // An unreachable deadline is the reason, said with the deadline and the
                        // earliest completion (the slack it causes follows from it).
                        match &error {
                            CompileError::Unreachable { span, deadline, earliest, first_entry, stall } if *span == t.origin => warnings
                                .push(CompileWarning::Unreachable {
                                    span: *span,
                                    deadline: *deadline,
                                    earliest: *earliest,
                                    first_entry: *first_entry,
                                    stall: stall.clone(),
                                    governor_levers: earliest.is_some_and(|e| governor_levers_help(mission, *span, e)),
                                }),
                            _ => warnings.push(relies_on_slack(mission, t.origin, (from, to, max, samples))),
                        }
                    }
                }
            }
            program.construction.verification_max_slack = slack.map(|s| s.2).unwrap_or(0.0);
            return Ok(());
        }
    };
    program.eta = eta;
    program.tasks = built.tasks;
    program.guide = built.guide;
    let mut stages = Vec::new();
    for s in &built.stages {
        let t = &program.tasks[s.task];
        let source = if mission_deadline(mission, t).is_some() {
            "given"
        } else if moved.get(s.task).copied().unwrap_or(false) {
            "moved later by the verification run"
        } else if crate::time::coincide(s.t_star, t.window.0) && crate::time::not_before(s.t_star, s.start + built.safety * s.duration) {
            "window start"
        } else if crate::time::coincide(s.t_star, t.window.1) {
            "window end"
        } else {
            "estimate"
        };
        stages.push(StagePlan {
            task: s.task,
            target: s.target.clone(),
            duration: s.duration,
            earliest: s.earliest,
            t_star_source: source.into(),
            t_star: s.t_star,
            margin: built.margins[s.task],
            route: s.route.clone(),
        });
    }
    program.construction = Construction {
        eta_source: if given.is_some() { "given".into() } else { "chosen".into() },
        eta_range: if given.is_some() { vec![] } else { funnel::ETA_RANGE.to_vec() },
        safety_factor: built.safety,
        nominal_min_barrier: built.min_smooth,
        stages,
        verification_max_slack: slack.map(|((_, _, m, _), _)| m).unwrap_or(0.0),
    };
    for (i, t) in program.tasks.iter_mut().enumerate() {
        let d = built.margins[i];
        t.feasibility = Some(match &slack {
            Some((s, Some(b))) if *b == i => {
                let (from, to, max, samples) = *s;
                warnings.push(relies_on_slack(mission, t.origin, *s));
                Feasibility {
                    verified: false,
                    reason: format!(
                        "the compiled closed loop leans on slack for this task from {} s to {} s (max {}, {} samples): the governor does not keep up with the funnel built along the nominal trajectory",
                        crate::number::Plain(from),
                        crate::number::Plain(to),
                        crate::number::fixed(max, 4),
                        samples
                    ),
                }
            }
            _ => Feasibility {
                verified: true,
                reason: format!(
                    "b ≥ {} along the nominal trajectory (smooth minimum of the active barriers ≥ {}), and the compiled closed loop needs no slack for it",
                    crate::number::fixed(d, 3),
                    crate::number::fixed(built.min_smooth.min(f64::MAX), 3)
                ),
            },
        });
    }
    Ok(())
}

/// The default funnels (no construction): t* = the window start or `@ t`, a later reach task
/// rising from the previous one's t*, `γ∞ = min(½ h_max, 0.5)`, `γ₀ = min(γ∞, h(g₀) − ln(n)/η − margin)`.
fn fallback_tasks(pending: &[funnel::Pending], g0: &[f64], eta: f64) -> Vec<TaskBarrier> {
    let gap = crate::smooth::gap(pending.len().max(1), eta) + GAMMA_MARGIN;
    let mut reach: Vec<usize> = (0..pending.len()).filter(|i| pending[*i].kind == TaskKind::Eventually).collect();
    reach.sort_by(|a, b| pending[*a].window.partial_cmp(&pending[*b].window).unwrap_or(std::cmp::Ordering::Equal));
    let t_star = |p: &funnel::Pending| if p.kind == TaskKind::Eventually { p.deadline.unwrap_or(p.window.0) } else { p.window.0 };
    let mut rise = vec![0.0; pending.len()];
    for w in reach.windows(2) {
        if t_star(&pending[w[0]]) < t_star(&pending[w[1]]) {
            rise[w[1]] = t_star(&pending[w[0]]);
        }
    }
    pending
        .iter()
        .enumerate()
        .map(|(i, p)| {
            let h0 = p.h.eval_value(g0);
            let gamma_inf = (0.5 * p.h.h_max).min(GAMMA_INF_CAP);
            let ts = t_star(p);
            let funnel = if ts <= rise[i] {
                let g = gamma_inf.min(h0 - gap).max(1e-3);
                Funnel::linear(g, g, rise[i], rise[i])
            } else {
                Funnel::linear((h0 - gap).min(gamma_inf), gamma_inf, rise[i], ts)
            };
            TaskBarrier {
                kind: p.kind,
                window: p.window,
                h: p.h.clone(),
                h0,
                funnel,
                active_until: p.window.1,
                tube: p.h.lipschitz(),
                tube_ramp: funnel::tube_ramp(p, 0.0, p.window.0),
                released_by: p.until_of,
                body: p.body,
                origin: p.origin,
                feasibility: None,
            }
        })
        .collect()
}

fn mission_deadline(mission: &Mission, t: &TaskBarrier) -> Option<f64> {
    for id in top_conjuncts(&mission.formulas, mission.spec) {
        let node = mission.formulas.node(id);
        if node.span == t.origin {
            return match &node.op {
                Op::Eventually { deadline, .. } | Op::Until { deadline, .. } => *deadline,
                _ => None,
            };
        }
    }
    None
}

fn empty_construction(given: bool) -> Construction {
    Construction {
        eta_source: if given { "given".into() } else { "chosen".into() },
        eta_range: if given { vec![] } else { funnel::ETA_RANGE.to_vec() },
        safety_factor: funnel::SAFETY_FACTORS[0],
        nominal_min_barrier: f64::INFINITY,
        stages: vec![],
        verification_max_slack: 0.0,
    }
}

/// The error for a construction that failed at the last η tried.
fn failure_error(g0: &[f64], pending: &[funnel::Pending], failure: &funnel::Failure, eta: f64, eta_given: bool) -> CompileError {
    match failure {
        funnel::Failure::Unreachable { task, earliest, first_entry, stall } => {
            let t = &pending[*task];
            CompileError::Unreachable {
                span: t.origin,
                deadline: t.window.1,
                earliest: *earliest,
                first_entry: *first_entry,
                stall: stall.clone(),
            }
        }
        funnel::Failure::NoCommonPoint { task, others, best } => CompileError::Conflict {
            span: pending[*task].origin,
            others: others.iter().map(|&o| pending[o].origin).filter(|s| *s != pending[*task].origin).collect(),
            time: pending[*task].deadline.unwrap_or(pending[*task].window.0),
            best: *best,
        },
        funnel::Failure::Infeasible { task, others, at, gamma_inf, needed, .. } => {
            let t = &pending[*task];
            let others: Vec<Span> = others.iter().map(|&o| pending[o].origin).filter(|s| *s != t.origin).collect();
            if crate::time::not_after(*at, 0.0) || others.is_empty() {
                CompileError::FunnelAtStart {
                    span: t.origin,
                    h0: t.h.eval_value(g0),
                    needed: *needed,
                    gamma_inf: *gamma_inf,
                    eta,
                    eta_given,
                    others,
                }
            } else {
                CompileError::Conflict { span: t.origin, others, time: *at, best: *gamma_inf }
            }
        }
    }
}
