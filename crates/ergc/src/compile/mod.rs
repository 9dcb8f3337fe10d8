//! The `compile` stage: a checked mission → a [`Program`] of time-varying CBFs (Lindemann &
//! Dimarogonas 2018) and the ERG controller configuration (docs/method.md#task-barriers, docs/method.md#governor).
//!
//! Guarantees on success: `A + BK` is Hurwitz, `P ≻ 0` solves the Lyapunov equation, every
//! task barrier is positive at `(g₀, 0)` even after the smooth minimum (γ₀ leaves
//! `ln(n)/η + margin`), and after every deadline t* some point satisfies every funnel still
//! active then.

#![warn(missing_docs)]

pub mod hocbf;
pub mod program;
mod state;

use nalgebra::{DMatrix, DVector};

pub use program::*;

use crate::check::model::closed_loop;
use crate::check::typed::{Controller, Matrix, Mission, Op};
use crate::check::{top_conjuncts, typed::FormulaId};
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
    /// A deadline-0 funnel (`G[0,b]`, `F[0,…]` with t* = 0) whose ψ does not hold with margin at
    /// the start: γ cannot rise, so `h(g₀) > γ∞ + ln(n)/η + margin` is needed directly (E0311).
    FunnelAtStart {
        /// The task.
        span: Span,
        /// h(g₀).
        h0: f64,
        /// What h(g₀) must exceed.
        needed: f64,
    },
    /// After deadline `time`, no point satisfies every funnel still active (E0312).
    Conflict {
        /// The task whose deadline it is.
        span: Span,
        /// The other active tasks.
        others: Vec<Span>,
        /// t*.
        time: f64,
        /// The best min_i b_i(ξ, t*) found (≤ 0).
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
    /// With a linear class-K gain α, feasibility at the maximiser of h needs
    /// α ≥ (γ∞ − γ₀)/((t* − rise) (h_max − γ∞)) (W0311).
    AlphaTooSmall {
        /// The task.
        span: Span,
        /// α.
        alpha: f64,
        /// The bound.
        needed: f64,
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

fn to_matrix(m: &DMatrix<f64>) -> Matrix {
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
    let columns = crate::limits::columns(
        plant_program.n,
        plant_program.m,
        plant_program.p,
        obstacle_count,
        matches!(plant.kind, crate::check::typed::PlantKind::Quadrotor { .. }),
    );
    let bytes = crate::limits::run_bytes(steps, columns, signals);
    if bytes > crate::limits::MAX_RUN_BYTES {
        return Err(too_large(steps as f64, columns, bytes));
    }
    let eta = mission.governor.eta;
    let mut errors = Vec::new();
    let mut warnings = Vec::new();
    let tasks = compile_tasks(mission, &plant_program.g0, eta, &mut errors, &mut warnings);
    let inflation = plant.kind.inflation();
    let obstacles = mission
        .regions
        .iter()
        .filter(|r| r.obstacle)
        .map(|r| ObstacleBarrier { name: r.name.clone(), shape: r.shape.clone(), inflation, origin: r.span })
        .collect();
    if !errors.is_empty() {
        return Err(errors);
    }
    let g = &mission.governor;
    let p = plant_program.p;
    let mut program = Program {
        schema: PROGRAM_SCHEMA,
        name: mission.name.clone(),
        sequencing: SEQUENCING_RULE.to_string(),
        eta,
        margin: GAMMA_MARGIN,
        tasks,
        obstacles,
        governor: GovernorProgram {
            h: to_matrix(&DMatrix::identity(p, p)),
            alpha: g.alpha,
            u_max: g.u_max,
            gain: g.gain,
            clearance: g.clearance,
            clearance_range: g.clearance_range,
            slack_weight: g.slack_weight,
            solver: g.solver,
        },
        simulate: SimulateProgram { dt, horizon, steps },
        plant: plant_program,
        hocbf: None,
    };
    if mission.hocbf.is_some() || mission.simulate.controller == Controller::Hocbf {
        program.hocbf = Some(hocbf::compile_hocbf(mission, &program, &mut warnings).map_err(|e| vec![e])?);
    }
    Ok((program, warnings))
}

/// The rule stated in every compiled program.
pub const SEQUENCING_RULE: &str = "Reach (F) tasks are ordered by window (start, then end). The first rises from t = 0 to \
its t*; each later one holds γ₀ until the previous task's t* and then rises to γ∞ by its own t* (from t = 0 if its t* \
is not later). G tasks rise from t = 0 to γ∞ by the start of their window. An F barrier is dropped once the agent \
output satisfies ψ inside the window, or when the window ends; a G barrier when its window ends.";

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
    let q_v = DMatrix::identity(n, n);
    let p_matrix = linalg::lyapunov(a_cl, &q_v).map_err(la)?;
    let residual = linalg::lyapunov_residual(a_cl, &p_matrix, &q_v).map_err(la)?;
    let kappa = linalg::kappa(&p_matrix, &model.c).map_err(la)?;
    let eq = closed.equilibrium.clone().map_err(|e| match e {
        linalg::LinalgError::NoExactEquilibrium { .. } => CompileError::NoEquilibrium { span },
        other => la(other),
    })?;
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
    Ok(PlantProgram {
        kind: plant.kind.name().into(),
        n,
        m,
        p,
        a: to_matrix(&model.a),
        b: to_matrix(&model.b),
        c: to_matrix(&model.c),
        k: to_matrix(k),
        k_source: k_source.into(),
        mx: to_matrix(&eq.mx),
        mu: to_matrix(&eq.mu),
        closed_loop_eigenvalues: eigenvalues,
        q_v: to_matrix(&q_v),
        p_matrix: to_matrix(&p_matrix),
        lyapunov_residual: residual,
        kappa,
        u_max: plant.u_max,
        input_kappa,
        x0,
        g0,
        phi: to_matrix(&phi),
        gamma: to_matrix(&gamma),
        origin: span,
    })
}

/// One task before its funnel is built.
struct Pending {
    kind: TaskKind,
    window: (f64, f64),
    t_star: f64,
    body: FormulaId,
    h: StateFunction,
    origin: Span,
}

fn compile_tasks(
    mission: &Mission,
    g0: &[f64],
    eta: f64,
    errors: &mut Vec<CompileError>,
    warnings: &mut Vec<CompileWarning>,
) -> Vec<TaskBarrier> {
    let f = &mission.formulas;
    let mut pending = Vec::new();
    for id in top_conjuncts(f, mission.spec) {
        let node = f.node(id);
        let mut push = |kind, window: (f64, f64), t_star, body: FormulaId| {
            let h = state::state_function(mission, body, eta);
            // `G[a,b] true` and `F[a,b] true` hold trivially: they need no barrier.
            if !h.atoms.is_empty() {
                pending.push(Pending { kind, window, t_star, body, h, origin: node.span });
            }
        };
        match &node.op {
            Op::Always { interval, body } => push(TaskKind::Always, (interval.lo, interval.hi), interval.lo, *body),
            Op::Eventually { interval, body, deadline } => {
                push(TaskKind::Eventually, (interval.lo, interval.hi), deadline.unwrap_or(interval.lo), *body)
            }
            Op::Until { interval, lhs, rhs, deadline } => {
                // ψ₁ U[a,b] ψ₂ ⇐ G[0,t*] ψ₁ ∧ F[t*,t*] ψ₂.
                let t_star = deadline.unwrap_or(interval.lo);
                push(TaskKind::Always, (0.0, t_star), 0.0, *lhs);
                push(TaskKind::Eventually, (t_star, t_star), t_star, *rhs);
            }
            _ => unreachable!("the checker guarantees a conjunction of temporal operators"),
        }
    }
    let n = pending.len().max(1) as f64;
    let smooth_margin = n.ln() / eta + GAMMA_MARGIN;
    // Order the reach tasks by window for sequencing.
    let mut reach: Vec<usize> = (0..pending.len()).filter(|i| pending[*i].kind == TaskKind::Eventually).collect();
    reach.sort_by(|a, b| {
        let (pa, pb) = (&pending[*a], &pending[*b]);
        pa.window.partial_cmp(&pb.window).unwrap_or(std::cmp::Ordering::Equal)
    });
    let mut rise_start = vec![0.0; pending.len()];
    for w in reach.windows(2) {
        let (prev, cur) = (&pending[w[0]], &pending[w[1]]);
        if prev.t_star < cur.t_star {
            rise_start[w[1]] = prev.t_star;
        }
    }
    let mut tasks = Vec::new();
    for (i, t) in pending.into_iter().enumerate() {
        let h0 = t.h.eval_value(g0);
        let cap = (0.5 * t.h.h_max).min(GAMMA_INF_CAP);
        let rise = rise_start[i];
        let funnel = if t.t_star <= rise {
            // Deadline at the start of the funnel: γ is constant, so ψ must already hold with margin.
            let gamma_inf = cap.min(h0 - smooth_margin);
            if gamma_inf.is_nan() || gamma_inf <= 0.0 {
                errors.push(CompileError::FunnelAtStart { span: t.origin, h0, needed: smooth_margin });
                continue;
            }
            Funnel { gamma0: gamma_inf, gamma_inf, rise_start: rise, t_star: rise }
        } else {
            let gamma_inf = cap;
            let gamma0 = (h0 - smooth_margin).min(gamma_inf);
            Funnel { gamma0, gamma_inf, rise_start: rise, t_star: t.t_star }
        };
        if funnel.t_star > funnel.rise_start && t.h.h_max.is_finite() && t.h.h_max > funnel.gamma_inf {
            let needed = (funnel.gamma_inf - funnel.gamma0) / ((funnel.t_star - funnel.rise_start) * (t.h.h_max - funnel.gamma_inf));
            if mission.governor.alpha < needed {
                warnings.push(CompileWarning::AlphaTooSmall { span: t.origin, alpha: mission.governor.alpha, needed });
            }
        }
        let active_until = t.window.1;
        tasks.push(TaskBarrier { kind: t.kind, window: t.window, h: t.h, h0, funnel, active_until, body: t.body, origin: t.origin });
    }
    if errors.is_empty() {
        conflicts(&tasks, g0, errors);
    }
    tasks
}

/// After each t*, some point must make every still-active funnel positive.
fn conflicts(tasks: &[TaskBarrier], g0: &[f64], errors: &mut Vec<CompileError>) {
    for (k, task) in tasks.iter().enumerate() {
        if task.kind != TaskKind::Eventually {
            continue;
        }
        let time = task.funnel.t_star;
        // Active at t*: G tasks whose window has not ended, this task, and F tasks with later
        // deadlines (earlier ones are done by assumption: they were reached at their t*).
        let active: Vec<usize> = tasks
            .iter()
            .enumerate()
            .filter(|(j, o)| *j == k || (time <= o.active_until && (o.kind == TaskKind::Always || o.funnel.t_star > time)))
            .map(|(j, _)| j)
            .collect();
        let objective =
            |xi: &[f64]| active.iter().map(|&j| tasks[j].h.eval_value(xi) - tasks[j].funnel.gamma(time)).fold(f64::INFINITY, f64::min);
        let mut starts: Vec<Vec<f64>> = vec![g0.to_vec()];
        for &j in &active {
            starts.extend(tasks[j].h.anchor_points());
        }
        let best = starts.into_iter().map(|s| state::maximise(&objective, s)).fold(f64::NEG_INFINITY, f64::max);
        if best.is_nan() || best <= 0.0 {
            errors.push(CompileError::Conflict {
                span: task.origin,
                others: active.iter().filter(|&&j| j != k).map(|&j| tasks[j].origin).collect(),
                time,
                best,
            });
        }
    }
}
