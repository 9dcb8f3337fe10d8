//! The ERG-guided CBF controller as an object a user's loop steps: a compiled [`Program`] →
//! [`Controller`], `step(t, measured x) → u`. The one control loop of ergc: the CLI's
//! `simulate` ([`crate::sim::erg::Simulator`]), the perturbed runs, the quadrotor's reference
//! model, the compiler's own runs and the tuner all step this object; a user's simulator or robot
//! steps it the same way (docs/method.md#the-controller-in-a-users-loop).
//!
//! One step at sample time `t_k` with the measured state `x_k` and the governor `g_k` chosen by the
//! previous step (docs/method.md#governor):
//!
//! ```text
//! u_k     = K (x_k − M_x g_k) + M_u g_k                           (the prestabilised plant's input)
//! Δ_k     = Δ(x_k, g_k)                                           (docs/method.md#dynamic-safety-margin)
//! u_g,k   = the governor QP's direction at (x_k, g_k, t_k)       (docs/method.md#update-and-qp)
//! g_{k+1} = g_k + λ_k·dt·k_g·max(Δ_k, 0)·u_g,k,                   (docs/method.md#the-safe-step)
//!           λ_k the first of 1, ½, …, 2⁻²⁰ with Δ(Φ x_k + Γ g_k, g_{k+1}) ≥ 0, else 0.
//! ```
//!
//! Δ, the barriers and the safe step's prediction all start from the measured `x_k`, never from
//! the model's prediction of it. A measured `Δ_k < 0` holds the governor (`g_{k+1} = g_k`, the
//! only step the method allows there) and says so: [`StepStatus::DsmNegative`] and the E0501
//! event.

use std::borrow::Cow;

use serde::Serialize;

use crate::check::typed::Matrix;
use crate::compile::program::TaskKind;
use crate::compile::{Program, TaskSwitch};
use crate::sim::erg::{dsm_at, matvec, matvec_add, DsmScratch, StepRecord, GUIDE_REACH, MAX_HALVINGS, TASK_ROW};
use crate::sim::qp::{AnySolver, QpProblem, QpSolution, QpSolver};
use crate::sim::trace::{record_event, Event, EventKind};
use crate::smooth::SmoothMin;

pub mod admit;

/// What the last [`Controller::step`] did with the governor.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StepStatus {
    /// No step yet (after [`Controller::new`] or [`Controller::reset`]).
    Idle,
    /// `Δ(x_k, g_k) ≥ 0` and the governor took its whole proposed step (λ = 1), or had none to take.
    Nominal,
    /// `Δ(x_k, g_k) ≥ 0` and the safe step shortened the proposal (0 < λ < 1, W0503).
    Shortened,
    /// `Δ(x_k, g_k) ≥ 0` but no λ ≥ 2⁻²⁰ kept `Δ(x_{k+1}, g_{k+1}) ≥ 0`: the governor holds (λ = 0).
    Held,
    /// The governor QP gave no answer that counts (E0503): the governor holds.
    QpFailed,
    /// The measured `Δ(x_k, g_k) < 0` (E0501): the safe set was left between the samples (the
    /// measured state is not the model's prediction). The governor holds, `g_{k+1} = g_k`, and the
    /// input is the prestabilising feedback toward it.
    DsmNegative,
}

impl StepStatus {
    /// The name used in JSON and Python (`"nominal"`, `"dsm_negative"`, …).
    pub fn name(self) -> &'static str {
        match self {
            StepStatus::Idle => "idle",
            StepStatus::Nominal => "nominal",
            StepStatus::Shortened => "shortened",
            StepStatus::Held => "held",
            StepStatus::QpFailed => "qp_failed",
            StepStatus::DsmNegative => "dsm_negative",
        }
    }
}

/// Where one conjunct (one task barrier of [`Program::tasks`]) stands after the last step, by the
/// switching rule of docs/method.md#task-barriers ([`TaskSwitch`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ConjunctStatus {
    /// The barrier constrains the governor.
    Active,
    /// An `F[a,b] ψ` whose ψ held at the measured output inside \[a, b\]: done, dropped.
    Met,
    /// Past the barrier's active time (a `G`'s window end, an `F` not met by its window end).
    Ended,
    /// The left side of an until, dropped when its right side was met.
    Released,
}

impl ConjunctStatus {
    /// The name used in JSON and Python (`"active"`, `"met"`, `"ended"`, `"released"`).
    pub fn name(self) -> &'static str {
        match self {
            ConjunctStatus::Active => "active",
            ConjunctStatus::Met => "met",
            ConjunctStatus::Ended => "ended",
            ConjunctStatus::Released => "released",
        }
    }
}

/// One conjunct after the last step ([`Controller::conjunct`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Conjunct {
    /// `G` or `F`.
    pub kind: TaskKind,
    /// Where it stands.
    pub status: ConjunctStatus,
    /// Its barrier `b_i = h_i(g) − λ_i(t) L_i τ_ε(V) − γ_i(t)` at the last step
    /// (docs/method.md#agent-level-task-barriers); NaN when it was not active.
    pub barrier: f64,
    /// Its predicate at the measured output, `h_i(C x_k)` (≥ 0: ψ holds at the agent).
    pub predicate: f64,
}

/// A step the controller refuses, with nothing changed ([`Controller::step`]).
#[derive(Clone, Debug, PartialEq)]
pub enum StepError {
    /// The measured state does not have the plant's n components.
    StateLength {
        /// n.
        expected: usize,
        /// What was given.
        got: usize,
    },
    /// `t` is not finite, or earlier than the previous step's.
    Time {
        /// The time given.
        t: f64,
        /// The previous step's time.
        previous: f64,
    },
    /// A component of the measured state is not finite (E0504).
    NonFinite,
    /// A component of the state or the governor beyond ±10⁶, or the output outside the scene
    /// ([`Program::scene_bound`]) (E0508).
    Diverged(String),
    /// A number of the control step itself was not finite (E0504).
    ControlNonFinite,
}

impl std::fmt::Display for StepError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StepError::StateLength { expected, got } => write!(f, "the measured state has {got} components; the plant has {expected}"),
            StepError::Time { t, previous } => write!(f, "step time {t} is not finite or is earlier than the previous step's {previous}"),
            StepError::NonFinite => write!(f, "E0504: the measured state or the governor is not finite"),
            StepError::Diverged(what) => write!(f, "E0508: diverged: {what}"),
            StepError::ControlNonFinite => write!(f, "E0504: a number of the control step is not finite"),
        }
    }
}

impl std::error::Error for StepError {}

/// How an internal step stopped: the error, and whether the agent's clearances of the step were
/// computed (the simulator records them into its trace then, as it always has).
pub(crate) struct Halt {
    pub(crate) error: StepError,
    pub(crate) clearance: bool,
}

/// The ERG-guided CBF controller of a compiled program, with all its buffers preallocated: a step
/// allocates nothing (but the first record of an event kind).
///
/// Build it with [`Controller::new`] (borrowing the program) or [`Controller::owned`]; call
/// [`Controller::step`] once every [`Controller::dt`] with the measured state. Between two steps
/// the method assumes the plant runs the prestabilising feedback with the governor held,
/// `u(t) = K (x(t) − M_x g_k) + M_u g_k` ([`Controller::feedback`] evaluates it at any state); a
/// loop that holds `u_k` instead is a sampled-data loop, whose difference from the model the next
/// measured Δ sees.
pub struct Controller<'a> {
    prog: Cow<'a, Program>,
    /// The gain the plant really applies, in place of the program's K (a perturbed run's
    /// [`crate::sim::erg::Truth`]); `None` for the program's own.
    gain: Option<&'a Matrix>,
    s: Work,
    /// The state measured at the last public step (`None` before the first, after a reset).
    measured: Option<Vec<f64>>,
    /// The open-loop hold [`Controller::admit`] builds on its first call.
    open_loop: Option<admit::OpenLoop>,
}

/// The controller's state and buffers (split from the program so that a step borrows both).
struct Work {
    solver: AnySolver,
    qp: QpProblem,
    sol: QpSolution,
    /// The predicted `x_{k+1} = Φ x_k + Γ g_k`.
    x_pred: Vec<f64>,
    g: Vec<f64>,
    /// The governor after the accepted step, `g_{k+1}`.
    g_next: Vec<f64>,
    /// Whether `g_next` waits to become g (a public step committed at the next one).
    pending: bool,
    y: Vec<f64>,
    e: Vec<f64>,
    xbar: Vec<f64>,
    pe: Vec<f64>,
    u: Vec<f64>,
    ubar: Vec<f64>,
    grad_ds: Vec<f64>,
    grad_b: Vec<f64>,
    row: Vec<f64>,
    /// The obstacles whose governor row the step evaluates (those within reach,
    /// [`crate::spatial::ShapeIndex::within`]), with their `sd_j(g) − inflation_j` and gradients.
    candidates: Vec<usize>,
    obstacle_sd: Vec<f64>,
    obstacle_grad: Vec<f64>,
    /// Whether the step computes the agent's clearance to every obstacle (a map of at most
    /// [`crate::limits::CLEARANCE_COLUMNS`] obstacles, or asked for): else only the nearest's
    /// and those of the obstacles the output may be inside.
    every_clearance: bool,
    /// The agent's clearance to each obstacle at the last step (when `every_clearance`).
    clearance: Vec<f64>,
    /// The agent's nearest obstacle at the last step and its clearance.
    nearest_clearance: Option<(usize, f64)>,
    /// The governor's nearest obstacle at the last step (the next search's first candidate).
    governor_nearest: Option<usize>,
    switch: TaskSwitch,
    conjuncts: Vec<ConjunctStatus>,
    scene: (Vec<f64>, f64),
    scene_detail: String,
    /// ζ = (κ/τ) Mxᵀ P e: the gradient in g of the agent tube τ = √(κV) is −ζ.
    zeta: Vec<f64>,
    /// Q_V e.
    qe: Vec<f64>,
    task_b: Vec<f64>,
    task_gamma_dot: Vec<f64>,
    task_grad: Vec<f64>,
    row_origin: Vec<usize>,
    scratch: DsmScratch,
    guide_g: Vec<f64>,
    guide_v: Vec<f64>,
    record: StepRecord,
    status: StepStatus,
    last_t: Option<f64>,
    events: Vec<Event>,
}

impl<'a> Controller<'a> {
    /// The controller of `program`, at its initial governor `g_0` (no step taken).
    pub fn new(program: &'a Program) -> Self {
        Self::build(Cow::Borrowed(program))
    }

    /// The controller owning `program` (a controller that outlives the caller's program, as
    /// Python's `ergc.Controller`).
    pub fn owned(program: Program) -> Controller<'static> {
        Controller::build(Cow::Owned(program))
    }

    /// A controller whose input is computed with the gain `k` the plant really applies (a
    /// perturbed run, docs/method.md#perturbed-runs): `u = K' e + ū_g`; Δ and the safe step
    /// still use the program's model.
    pub(crate) fn with_gain(program: &'a Program, k: &'a Matrix) -> Self {
        let mut c = Self::new(program);
        c.gain = Some(k);
        c
    }

    fn build(prog: Cow<'a, Program>) -> Self {
        let s = Work::new(&prog);
        Controller { prog, gain: None, s, measured: None, open_loop: None }
    }

    /// The program it runs.
    pub fn program(&self) -> &Program {
        &self.prog
    }

    /// The control period dt of the compiled program (`simulate { dt }`): the step the governor
    /// update and the safe step's prediction `x_{k+1} = Φ x_k + Γ g_k` assume.
    pub fn dt(&self) -> f64 {
        self.prog.simulate.dt
    }

    /// Back to the state of [`Controller::new`]: `g = g_0`, every conjunct active, no events.
    pub fn reset(&mut self) {
        let s = &mut self.s;
        let pl = &self.prog.plant;
        s.g.copy_from_slice(&pl.g0);
        s.g_next.copy_from_slice(&pl.g0);
        s.pending = false;
        s.switch = TaskSwitch::new(&self.prog.tasks);
        s.conjuncts.iter_mut().for_each(|c| *c = ConjunctStatus::Active);
        s.u.iter_mut().for_each(|u| *u = 0.0);
        s.record = StepRecord::default();
        s.status = StepStatus::Idle;
        s.last_t = None;
        s.events.clear();
        self.measured = None;
    }

    /// One control step at sample time `t` with the measured plant state `x` (n components);
    /// returns the input `u_k = K (x_k − M_x g_k) + M_u g_k` to apply over `[t, t + dt)`.
    ///
    /// First the governor chosen by the previous step becomes the current one (`g_k`); then, all
    /// from the measured `x_k`: the output `y_k = C x_k`, `V = (x_k − M_x g_k)ᵀ P (x_k − M_x g_k)`,
    /// `Δ_k = Δ(x_k, g_k)` with every term (docs/method.md#dynamic-safety-margin), the switching
    /// rule and the task barriers (docs/method.md#agent-level-task-barriers), the governor QP
    /// (docs/method.md#update-and-qp), and the safe step (docs/method.md#the-safe-step):
    /// `g_{k+1} = g_k + λ_k·dt·k_g·max(Δ_k, 0)·u_g,k` with the largest `λ_k = 2⁻ʲ` (j ≤ 20) at
    /// which `Δ(Φ x_k + Γ g_k, g_{k+1}) ≥ 0`, else `λ_k = 0`.
    ///
    /// Guarantees: if `Δ(x_k, g_k) ≥ 0` and the plant over the step is the model, then
    /// `Δ(x(t), g_k) ≥ 0` on `[t_k, t_{k+1}]` and `Δ(x_{k+1}, g_{k+1}) ≥ 0`
    /// (docs/method.md#the-safe-step's claim). If the measured `Δ_k < 0`, the governor holds
    /// (`g_{k+1} = g_k`; a held g cannot make the model's Δ decrease) and the step's status is
    /// [`StepStatus::DsmNegative`] with the E0501 event. Every Δ < 0, slack > 0, failed QP,
    /// collision of the measured output, input beyond `u_max` and shortened step is recorded in
    /// [`Controller::events`]. Allocation-free but for an event kind's first record.
    ///
    /// Errors (nothing changed, no event): a state of the wrong length, a `t` that is not finite or
    /// earlier than the previous step's. Errors after which the step is recorded as an event
    /// (E0504, E0508) and the governor is not moved: a non-finite or diverged state, an output
    /// outside the scene, a non-finite number in the step.
    pub fn step(&mut self, t: f64, x: &[f64]) -> Result<&[f64], StepError> {
        let n = self.prog.plant.n;
        if x.len() != n {
            return Err(StepError::StateLength { expected: n, got: x.len() });
        }
        let previous = self.s.last_t.unwrap_or(f64::NEG_INFINITY);
        if !t.is_finite() || t < previous {
            return Err(StepError::Time { t, previous });
        }
        self.commit();
        let mut events = std::mem::take(&mut self.s.events);
        let result = self.step_with(t, x, &mut events, true);
        self.s.events = events;
        self.s.last_t = Some(t);
        match &mut self.measured {
            Some(m) => m.copy_from_slice(x),
            None => self.measured = Some(x.to_vec()),
        }
        match result {
            Ok(_) => Ok(&self.s.u),
            Err(halt) => Err(halt.error),
        }
    }

    /// The governor chosen by the last step becomes the current one (`g ← g_{k+1}`). A public
    /// [`Controller::step`] does this first; the simulator does it when it advances its plant.
    pub(crate) fn commit(&mut self) {
        if self.s.pending {
            std::mem::swap(&mut self.s.g, &mut self.s.g_next);
            self.s.pending = false;
        }
    }

    /// The step with its events recorded into `events`; `predict` false skips the safe step (the
    /// simulator's last sample, which has no next step to choose).
    pub(crate) fn step_with(&mut self, t: f64, x: &[f64], events: &mut Vec<Event>, predict: bool) -> Result<StepRecord, Halt> {
        let gain = self.gain.unwrap_or(&self.prog.plant.k);
        let r = self.s.step(&self.prog, gain, t, x, events, predict);
        match &r {
            Ok(rec) => {
                self.s.status = if rec.dsm < 0.0 {
                    StepStatus::DsmNegative
                } else if !rec.status.counts() {
                    StepStatus::QpFailed
                } else if rec.lambda == 0.0 {
                    StepStatus::Held
                } else if rec.lambda < 1.0 {
                    StepStatus::Shortened
                } else {
                    StepStatus::Nominal
                };
                self.s.record = rec.clone();
            }
            Err(_) => self.s.status = StepStatus::Idle,
        }
        r
    }

    /// The input `u = K (x − M_x g_k) + M_u g_k` of the prestabilised plant at state `x` with the
    /// current governor held (docs/method.md#plant): what the method assumes the plant runs
    /// between two steps. Writes `out` (m components); moves nothing.
    pub fn feedback(&self, x: &[f64], out: &mut [f64]) {
        let pl = &self.prog.plant;
        let k = self.gain.unwrap_or(&pl.k);
        for (i, o) in out.iter_mut().enumerate().take(pl.m) {
            let mut v = 0.0;
            for (j, xj) in x.iter().enumerate().take(pl.n) {
                let xbar: f64 = (0..pl.p).map(|l| pl.mx.data[j * pl.p + l] * self.s.g[l]).sum();
                v += k.data[i * pl.n + j] * (xj - xbar);
            }
            v += (0..pl.p).map(|l| pl.mu.data[i * pl.p + l] * self.s.g[l]).sum::<f64>();
            *o = v;
        }
    }

    /// The input of the last step (zero before the first).
    pub fn input(&self) -> &[f64] {
        &self.s.u
    }

    /// The governor `g_k` in effect over the current step (the one the last step's input tracks;
    /// `g_0` before the first step).
    pub fn governor(&self) -> &[f64] {
        &self.s.g
    }

    /// The governor `g_{k+1}` the last step's safe step chose (it becomes [`Controller::governor`]
    /// at the next step).
    pub fn next_governor(&self) -> &[f64] {
        if self.s.pending {
            &self.s.g_next
        } else {
            &self.s.g
        }
    }

    /// The model's prediction `x_{k+1} = Φ x_k + Γ g_k` from the last measured state.
    pub fn predicted_state(&self) -> &[f64] {
        &self.s.x_pred
    }

    /// Δ(x_k, g_k) of the last step, from the measured state (docs/method.md#dynamic-safety-margin).
    pub fn dsm(&self) -> f64 {
        self.s.record.dsm
    }

    /// The quantities of the last step: Δ, V, the smooth-min barrier, d_s, the slack, the QP's
    /// status, λ.
    pub fn record(&self) -> &StepRecord {
        &self.s.record
    }

    /// What the last step did with the governor.
    pub fn status(&self) -> StepStatus {
        self.s.status
    }

    /// Which task barriers were active at the last step ([`Program::tasks`]'s order).
    pub fn active(&self) -> &[bool] {
        self.s.switch.active()
    }

    /// Conjunct `i` ([`Program::tasks`]'s order) after the last step.
    pub fn conjunct(&self, i: usize) -> Conjunct {
        let task = &self.prog.tasks[i];
        let active = self.s.switch.active()[i];
        let stepped = self.s.status != StepStatus::Idle;
        Conjunct {
            kind: task.kind,
            status: self.s.conjuncts[i],
            barrier: if active && stepped { self.s.task_b[i] } else { f64::NAN },
            predicate: if stepped { task.h.eval_value(&self.s.y) } else { f64::NAN },
        }
    }

    /// The number of conjuncts (task barriers).
    pub fn conjuncts(&self) -> usize {
        self.prog.tasks.len()
    }

    /// The measured output `y_k = C x_k` of the last step.
    pub fn output(&self) -> &[f64] {
        &self.s.y
    }

    /// The agent's clearance to each obstacle at the last step, `sd_j(C x_k) − inflation_j`,
    /// for a map of at most [`crate::limits::CLEARANCE_COLUMNS`] obstacles (or after
    /// [`Controller::every_clearance`]); empty for a larger one, whose step computes only
    /// [`Controller::nearest_clearance`] (and the clearances of the obstacles the output may be
    /// inside, for the collision events).
    pub fn clearance(&self) -> &[f64] {
        if self.s.every_clearance {
            &self.s.clearance
        } else {
            &[]
        }
    }

    /// The agent's clearance to every obstacle at the last step, `sd_j(C x_k) − inflation_j`,
    /// whatever the map's size: [`Controller::clearance`] when the steps compute it, else
    /// computed now from the last measured output (`O(N)` per call, nothing per step). Empty
    /// before the first step (no output measured yet).
    pub fn clearance_all(&self) -> Vec<f64> {
        if self.s.status == StepStatus::Idle {
            return Vec::new();
        }
        if self.s.every_clearance && self.s.clearance.len() == self.prog.obstacles.len() {
            return self.s.clearance.clone();
        }
        self.prog.obstacles.iter().map(|o| o.shape.signed_distance(&self.s.y) - o.inflation).collect()
    }

    /// The agent's nearest obstacle at the last step and its clearance `sd_j(C x_k) −
    /// inflation_j` (the first of equal ones; `None` without obstacles).
    pub fn nearest_clearance(&self) -> Option<(usize, f64)> {
        self.s.nearest_clearance
    }

    /// Whether the steps compute the agent's clearance to every obstacle
    /// ([`Controller::clearance`]), whatever their number: `O(N)` a step when on.
    pub fn every_clearance(&mut self, on: bool) {
        self.s.every_clearance = on;
    }

    /// The governor direction u_g of the last step.
    pub fn direction(&self) -> &[f64] {
        &self.s.sol.z[..self.prog.plant.p]
    }

    /// The events since the last [`Controller::reset`], aggregated by kind (first and last time,
    /// count, worst value).
    pub fn events(&self) -> &[Event] {
        &self.s.events
    }

    /// The governor QP of the last step and its solution.
    pub fn qp(&self) -> (&QpProblem, &QpSolution) {
        (&self.s.qp, &self.s.sol)
    }

    /// Where each general row of the last QP came from: an obstacle's index, or [`TASK_ROW`].
    pub fn row_origin(&self) -> &[usize] {
        &self.s.row_origin
    }
}

impl Work {
    fn new(prog: &Program) -> Self {
        let pl = &prog.plant;
        let (n, m, p) = (pl.n, pl.m, pl.p);
        let nz = p + 1;
        let mut qp = QpProblem::with_capacity(nz, prog.obstacles.len() + 1);
        qp.lo = vec![-prog.governor.u_max; nz];
        qp.hi = vec![prog.governor.u_max; nz];
        qp.lo[p] = 0.0;
        qp.hi[p] = f64::INFINITY;
        let scene = prog.scene_bound();
        let mut sol = QpSolution::with_capacity(nz, prog.obstacles.len() + 1);
        sol.z.resize(nz, 0.0);
        Work {
            solver: AnySolver::new(prog.governor.solver),
            qp,
            sol,
            x_pred: vec![0.0; n],
            g: pl.g0.clone(),
            g_next: pl.g0.clone(),
            pending: false,
            y: vec![0.0; p],
            e: vec![0.0; n],
            xbar: vec![0.0; n],
            pe: vec![0.0; n],
            u: vec![0.0; m],
            ubar: vec![0.0; m],
            grad_ds: vec![0.0; p],
            grad_b: vec![0.0; p],
            row: vec![0.0; nz],
            candidates: Vec::with_capacity(prog.obstacles.len()),
            obstacle_sd: Vec::with_capacity(prog.obstacles.len()),
            obstacle_grad: Vec::with_capacity(prog.obstacles.len() * p),
            every_clearance: crate::limits::clearance_columns(prog.obstacles.len()),
            clearance: vec![0.0; prog.obstacles.len()],
            nearest_clearance: None,
            governor_nearest: None,
            switch: TaskSwitch::new(&prog.tasks),
            conjuncts: vec![ConjunctStatus::Active; prog.tasks.len()],
            scene_detail: crate::sim::trace::scene_detail(&scene),
            scene,
            zeta: vec![0.0; p],
            qe: vec![0.0; n],
            task_b: vec![0.0; prog.tasks.len()],
            task_gamma_dot: vec![0.0; prog.tasks.len()],
            task_grad: vec![0.0; prog.tasks.len() * p],
            row_origin: Vec::with_capacity(prog.obstacles.len() + 1),
            scratch: DsmScratch::new(prog),
            guide_g: vec![0.0; p],
            guide_v: vec![0.0; p],
            record: StepRecord::default(),
            status: StepStatus::Idle,
            last_t: None,
            events: Vec::new(),
        }
    }

    /// The step of [`Controller::step`] (see there), from the measured `x` and the current g.
    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        prog: &Program,
        gain: &Matrix,
        t: f64,
        x: &[f64],
        events: &mut Vec<Event>,
        predict: bool,
    ) -> Result<StepRecord, Halt> {
        let pl = &prog.plant;
        let gov = &prog.governor;
        let p = pl.p;
        let halt = |error| Err(Halt { error, clearance: false });
        if x.iter().chain(&self.g).any(|v| !v.is_finite()) {
            record_event(events, EventKind::NonFinite, t, f64::NAN, |_, _| false, "state");
            return halt(StepError::NonFinite);
        }
        if let Some(v) = crate::sim::trace::diverged(x).or_else(|| crate::sim::trace::diverged(&self.g)) {
            record_event(events, EventKind::Diverged, t, v.abs(), |a, b| a > b, "state");
            return halt(StepError::Diverged(format!("state or governor component {v}")));
        }
        // Output, tracking error and Lyapunov energy.
        matvec(&pl.c, x, &mut self.y);
        if let Some(d) = crate::sim::trace::left_scene(&self.y, &self.scene) {
            record_event(events, EventKind::Diverged, t, d, |a, b| a > b, &self.scene_detail);
            return halt(StepError::Diverged(self.scene_detail.clone()));
        }
        matvec(&pl.mx, &self.g, &mut self.xbar);
        for ((e, xi), xb) in self.e.iter_mut().zip(x).zip(&self.xbar) {
            *e = xi - xb;
        }
        matvec(&pl.p_matrix, &self.e, &mut self.pe);
        let v: f64 = self.e.iter().zip(&self.pe).map(|(a, b)| a * b).sum();
        // Agent input u = K e + ū_g (a perturbed run: the true K').
        matvec(&pl.mu, &self.g, &mut self.ubar);
        matvec(gain, &self.e, &mut self.u);
        for i in 0..pl.m {
            self.u[i] += self.ubar[i];
        }

        // Obstacles, through the spatial index (crate::spatial: every answer is the linear
        // scan's): the agent's clearances — every obstacle's for a small map, else the nearest's
        // and those the output may be inside (a collision, sd_j(y) − inflation_j < 0, needs the
        // lower bound ≤ 0) — in the obstacles' order, so the events are the linear scan's.
        if self.every_clearance {
            let (mut best, mut nearest) = (f64::INFINITY, None);
            for (j, ob) in prog.obstacles.iter().enumerate() {
                let c = ob.shape.signed_distance(&self.y) - ob.inflation;
                self.clearance[j] = c;
                if c < best {
                    (best, nearest) = (c, Some(j));
                }
                if c < 0.0 {
                    record_event(events, EventKind::Collision, t, c, |a, b| a < b, &ob.name);
                }
            }
            self.nearest_clearance = nearest.map(|j| (j, best));
        } else {
            let hint = self.nearest_clearance.map(|(j, _)| j);
            self.nearest_clearance = crate::sim::erg::nearest_obstacle_from(prog, &self.scratch.index, &self.y, hint);
            // No clearance is negative unless the smallest is.
            self.candidates.clear();
            if self.nearest_clearance.is_some_and(|(_, c)| c < 0.0) {
                self.scratch.index.within(&self.y, 0.0, &mut self.candidates);
            }
            for &j in &self.candidates {
                let ob = &prog.obstacles[j];
                let c = ob.shape.signed_distance(&self.y) - ob.inflation;
                if c < 0.0 {
                    record_event(events, EventKind::Collision, t, c, |a, b| a < b, &ob.name);
                }
            }
        }
        // The governor's nearest obstacle: d_s and its gradient.
        let mut d_s = f64::INFINITY;
        let found = crate::sim::erg::nearest_obstacle_from(prog, &self.scratch.index, &self.g, self.governor_nearest);
        self.governor_nearest = found.map(|(j, _)| j);
        if let Some((nearest, d)) = found {
            d_s = d;
            let ob = &prog.obstacles[nearest];
            ob.shape.signed_distance_grad(&self.g, Some(&mut self.grad_ds));
            if d_s < 0.0 {
                record_event(events, EventKind::GovernorInObstacle, t, d_s, |a, b| a < b, &ob.name);
            }
        }
        // The governor rows the box |u_i| ≤ u_max does not already imply: a row with
        // α·sd_j > u_max‖∇sd_j‖₁ is left out below, and ‖∇sd_j‖₁ ≤ √p‖∇sd_j‖₂ ≤ √p
        // (crate::geometry: ‖∇sd‖ ≤ 1), so only the obstacles with sd_j ≤ u_max√p/α can give
        // one (with a relative margin of 10⁻⁶ for the rounding of ‖∇sd_j‖₁; every obstacle
        // when α ≤ 0 or the bound is not a number).
        let reach = if gov.alpha > 0.0 { gov.u_max * (p as f64).sqrt() * (1.0 + 1e-6) / gov.alpha } else { f64::INFINITY };
        self.scratch.index.within(&self.g, reach, &mut self.candidates);
        self.obstacle_sd.clear();
        self.obstacle_grad.resize(self.candidates.len() * p, 0.0);
        for (k, &j) in self.candidates.iter().enumerate() {
            let ob = &prog.obstacles[j];
            let grad = &mut self.obstacle_grad[k * p..(k + 1) * p];
            self.obstacle_sd.push(ob.shape.signed_distance_grad(&self.g, Some(grad)) - ob.inflation);
        }

        // Dynamic safety margin Δ = min(d_s|d_s| − κV, r_i|r_i| − K_iP⁻¹K_iᵀ V), r_i = u_max − |ū_i|;
        // 1 with no obstacle and no input bound (nothing limits the governor's speed but u_max).
        let dsm = crate::sim::erg::dsm_of(pl, d_s, v, &self.e, &self.ubar);
        if let Some(u_max) = pl.u_max {
            for u in self.u.iter().take(pl.input_kappa.len()) {
                if u.abs() > u_max * (1.0 + 1e-9) {
                    record_event(events, EventKind::InputBoundExceeded, t, u.abs(), |a, b| a > b, "");
                }
            }
        }
        if dsm < 0.0 {
            record_event(events, EventKind::DsmNegative, t, dsm, |a, b| a < b, "");
        }

        // Task barriers at the agent's level and their smooth minimum b = smin_η(b_i)
        // (crate::smooth, docs/method.md#agent-level-task-barriers):
        // b_i = h_i(g) − λ_i(t) L_i τ − γ_i(t), τ = √(κV + ε²), with ∇_g b_i = ∇h_i + λ_i L_i ζ,
        // ζ = (κ/τ) Mxᵀ P e (∇_g V = −2 Mxᵀ P e), and the rate along the held-g flow
        // ∂_t b_i = −γ̇_i + λ_i L_i ω − λ̇_i L_i τ, ω = (κ/(2τ)) eᵀ Q_V e (V̇ = −eᵀ Q_V e with g held).
        self.switch.update(&prog.tasks, t, &self.y);
        for (i, task) in prog.tasks.iter().enumerate() {
            if self.conjuncts[i] == ConjunctStatus::Active && !self.switch.active()[i] {
                let done =
                    task.kind == TaskKind::Eventually && crate::time::within(t, task.window.0, task.window.1) && task.h.holds(&self.y);
                let over = t > task.active_until + crate::time::tolerance(task.active_until);
                self.conjuncts[i] = if done {
                    ConjunctStatus::Met
                } else if over {
                    ConjunctStatus::Ended
                } else {
                    ConjunctStatus::Released
                };
            }
        }
        let tau = crate::compile::tube_radius(pl.kappa, v);
        let mut omega = 0.0;
        if !prog.tasks.is_empty() {
            let scale = pl.kappa / tau;
            for j in 0..p {
                self.zeta[j] = scale * (0..pl.n).map(|i| pl.mx.data[i * p + j] * self.pe[i]).sum::<f64>();
            }
            matvec(&pl.q_v, &self.e, &mut self.qe);
            omega = 0.5 * scale * self.e.iter().zip(&self.qe).map(|(a, b)| a * b).sum::<f64>();
        }
        let mut active = 0u32;
        let mut b_min = f64::INFINITY;
        for (i, task) in prog.tasks.iter().enumerate() {
            if !self.switch.active()[i] {
                continue;
            }
            let grad = &mut self.task_grad[i * p..(i + 1) * p];
            let h = task.h.eval_grad(&self.g, grad);
            let (lambda, lambda_dot) = task.tube_weight(t);
            let weight = task.tube * lambda;
            if weight > 0.0 {
                for (gk, z) in grad.iter_mut().zip(&self.zeta) {
                    *gk += weight * z;
                }
            }
            let (gamma, gamma_dot) = task.funnel.gamma_and_rate(t);
            self.task_b[i] = h - weight * tau - gamma;
            // ∂_t b_i = −γ̇_i + λ L ω − λ̇ L τ, carried as an effective γ̇.
            self.task_gamma_dot[i] = gamma_dot - weight * omega + task.tube * lambda_dot * tau;
            b_min = b_min.min(self.task_b[i]);
            active += 1;
        }
        // ∇b = Σ w_i ∇b_i and ∂_t b = −Σ w_i γ̇_i, accumulated with the unnormalised weights
        // as they are computed, and divided by S once.
        let mut db_dt = 0.0;
        self.grad_b.iter_mut().for_each(|v| *v = 0.0);
        let (task_grad, grad_b) = (&self.task_grad, &mut self.grad_b);
        let gamma_dot = &self.task_gamma_dot;
        let smooth = SmoothMin::each_weight(&self.task_b, self.switch.active(), b_min, prog.eta, |i, e| {
            db_dt -= e * gamma_dot[i];
            SmoothMin::add_gradient(e, &task_grad[i * p..(i + 1) * p], grad_b);
        });
        let barrier = smooth.value();
        if active > 0 && smooth.sum > 0.0 {
            db_dt /= smooth.sum;
            self.grad_b.iter_mut().for_each(|v| *v /= smooth.sum);
        }

        // The governor QP in z = (u_g, s).
        let nz = p + 1;
        let phi = if d_s.is_finite() { (1.0 - d_s / gov.clearance_range).clamp(0.0, 1.0) } else { 0.0 };
        let c = gov.clearance * phi;
        for i in 0..nz {
            for j in 0..nz {
                self.qp.h[i * nz + j] = 0.0;
            }
        }
        for i in 0..p {
            for j in 0..p {
                let id = if i == j { 1.0 } else { 0.0 };
                self.qp.h[i * nz + j] = id - c * self.grad_ds[i] * self.grad_ds[j];
            }
            // With no obstacle, c = 0 and d_s = ∞: the product must be 0, not NaN.
            self.qp.q[i] = if c > 0.0 { -c * d_s.max(0.0) * self.grad_ds[i] } else { 0.0 };
        }
        // A guide: ½‖u_g − u_ref‖², u_ref = (ġ_nom + k (g_nom − g)) / (k_g Δ) (Program::guide).
        if let Some(guide) = &prog.guide {
            let scale = gov.gain * dsm;
            if scale > 0.0 {
                // u_ref beyond GUIDE_REACH·u_max (per component) is scaled down, direction kept:
                // the box saturates it anyway, and the QP stays well scaled as Δ → 0.
                let (shrink, _) = guide.reference(t, &self.g, scale, GUIDE_REACH * gov.u_max, &mut self.guide_g, &mut self.guide_v);
                for i in 0..p {
                    self.qp.q[i] -= shrink * self.guide_v[i];
                }
            }
        }
        // Slack cost ρ (s + s²): the linear term is an exact penalty — s = 0 whenever the hard
        // task constraint is feasible with a multiplier below ρ — where ρ s² alone gives every
        // binding step a slack of λ/(2ρ) > 0 (docs/method.md#update-and-qp).
        self.qp.h[p * nz + p] = 2.0 * gov.slack_weight;
        self.qp.q[p] = gov.slack_weight;
        self.qp.clear_rows();
        self.row_origin.clear();
        for (k, &j) in self.candidates.iter().enumerate() {
            // A row ∇sdᵀu ≥ −α·sd that the box |u_i| ≤ u_max already implies
            // (min over the box of ∇sdᵀu is −u_max‖∇sd‖₁) cannot change the solution: skip it.
            let grad = &self.obstacle_grad[k * p..(k + 1) * p];
            let reach = gov.u_max * grad.iter().map(|v| v.abs()).sum::<f64>();
            if gov.alpha * self.obstacle_sd[k] > reach {
                continue;
            }
            self.row[..p].copy_from_slice(grad);
            self.row[p] = 0.0;
            self.qp.push_row(&self.row, -gov.alpha * self.obstacle_sd[k]);
            self.row_origin.push(j);
        }
        let scale = gov.gain * dsm.max(0.0);
        if active > 0 {
            for i in 0..p {
                self.row[i] = scale * self.grad_b[i];
            }
            self.row[p] = 1.0;
            self.qp.push_row(&self.row, -gov.alpha * barrier - db_dt);
            self.row_origin.push(TASK_ROW);
        }
        let status = self.solver.solve(&self.qp, &mut self.sol);
        // Only an answer that counts moves the governor (QpStatus::counts): Clarabel's
        // reduced-accuracy `AlmostSolved` is reported as a QP failure with that status (E0503)
        // and g is held, like any failure.
        let (slack, solved) = if status.counts() { (self.sol.z[p], true) } else { (0.0, false) };
        if !solved {
            // The detail is kept from the first failure only: format it only then, so that a
            // run of failing steps does not allocate a string per step.
            let detail = if events.iter().any(|e| e.kind == EventKind::QpFailed) {
                String::new()
            } else {
                format!("governor QP: {status:?}; g held")
            };
            record_event(events, EventKind::QpFailed, t, 0.0, |_, _| false, &detail);
            self.sol.z.clear();
            self.sol.z.resize(nz, 0.0);
        }
        if crate::sim::trace::slack_used(slack) {
            record_event(events, EventKind::SlackUsed, t, slack, |a, b| a > b, "");
        }
        if !(dsm.is_finite() && v.is_finite() && self.sol.z.iter().all(|z| z.is_finite())) {
            record_event(events, EventKind::NonFinite, t, f64::NAN, |_, _| false, "control step");
            return Err(Halt { error: StepError::ControlNonFinite, clearance: true });
        }
        let lambda = if predict { self.line_search(prog, x, t, dsm, events) } else { 1.0 };
        Ok(StepRecord { dsm, v, barrier, governor_clearance: d_s, slack, status, lambda, active })
    }

    /// The safe step (docs/method.md#the-safe-step): predicts `x_{k+1} = Φ x_k + Γ g_k` into
    /// `x_pred` from the measured `x_k` and sets `g_next = g_k + λ·δ`,
    /// `δ = dt·k_g·max(Δ_k, 0)·u_g,k`, with the largest λ = 2⁻ʲ (j ≤ [`MAX_HALVINGS`]) at which
    /// `Δ(x_{k+1}, g_k + λδ) ≥ 0`, else λ = 0. Returns λ; a λ < 1 is recorded as a shortened step
    /// (W0503) with the smallest λ as its worst value.
    ///
    /// Guarantee: whenever `Δ(x_k, g_k) ≥ 0`, the chosen `g_{k+1}` has `Δ(x_{k+1}, g_{k+1}) ≥ 0`
    /// (λ = 0 always qualifies: with g held V does not increase, and the r_j do not depend on x).
    /// With `Δ_k < 0`, δ = 0: the governor holds.
    fn line_search(&mut self, prog: &Program, x: &[f64], t: f64, dsm: f64, events: &mut Vec<Event>) -> f64 {
        let pl = &prog.plant;
        matvec(&pl.phi, x, &mut self.x_pred);
        matvec_add(&pl.gamma, &self.g, &mut self.x_pred);
        let scale = prog.simulate.dt * prog.governor.gain * dsm.max(0.0);
        self.g_next.copy_from_slice(&self.g);
        self.pending = true;
        if scale == 0.0 || self.sol.z[..pl.p].iter().all(|z| *z == 0.0) {
            return 1.0;
        }
        let mut lambda = 1.0;
        for _ in 0..=MAX_HALVINGS {
            for i in 0..pl.p {
                self.g_next[i] = self.g[i] + lambda * scale * self.sol.z[i];
            }
            if dsm_at(prog, &self.x_pred, &self.g_next, &mut self.scratch) >= 0.0 {
                break;
            }
            lambda *= 0.5;
        }
        if lambda < 0.5f64.powi(MAX_HALVINGS as i32) {
            lambda = 0.0;
            self.g_next.copy_from_slice(&self.g);
        }
        if lambda < 1.0 {
            record_event(events, EventKind::StepShortened, t, lambda, |a, b| a < b, "");
        }
        lambda
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::CheckOptions;

    fn program(text: &str) -> Program {
        let fe = crate::pipeline::front_end(0, text, &CheckOptions { name: "t".into(), overrides: vec![] });
        crate::compile::compile(&fe.mission.expect("checks")).expect("compiles").0
    }

    fn paper() -> Program {
        program(include_str!("../../../../specs/paper/double_integrator.stl"))
    }

    /// A small xorshift generator: the scenes below are the same on every run.
    struct Rng(u64);
    impl Rng {
        fn next(&mut self) -> f64 {
            self.0 ^= self.0 << 13;
            self.0 ^= self.0 >> 7;
            self.0 ^= self.0 << 17;
            (self.0 >> 11) as f64 / (1u64 << 53) as f64
        }
        fn range(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.next()
        }
    }

    /// Random discs, boxes and convex pentagons (radius 0.03 to 0.35 m, every other one inflated
    /// by up to 0.2 m) uniformly over `[x0, x1] × [y0, y1]`, away from `(0, 0)` by 0.8 m.
    pub(crate) fn forest_obstacles(
        seed: u64,
        count: usize,
        (x0, x1, y0, y1): (f64, f64, f64, f64),
    ) -> Vec<crate::compile::ObstacleBarrier> {
        let mut rng = Rng(0x9E37_79B9_7F4A_7C15 ^ seed.wrapping_mul(0x2545_F491_4F6C_DD1D));
        let mut out = Vec::with_capacity(count);
        while out.len() < count {
            let (x, y, r) = (rng.range(x0, x1), rng.range(y0, y1), rng.range(0.03, 0.35));
            if x.hypot(y) < r + 0.8 {
                continue;
            }
            let shape = match out.len() % 3 {
                0 => crate::geometry::Shape::Ball { center: vec![x, y], radius: r },
                1 => crate::geometry::Shape::Box { lo: vec![x - r, y - 0.6 * r], hi: vec![x + r, y + 0.6 * r] },
                _ => {
                    let phase = rng.range(0.0, std::f64::consts::TAU);
                    let vertices = (0..5)
                        .map(|i| {
                            let a = phase + std::f64::consts::TAU * i as f64 / 5.0;
                            [x + r * a.cos(), y + r * a.sin()]
                        })
                        .collect();
                    crate::geometry::Shape::Polygon { vertices }
                }
            };
            let inflation = if out.len() % 2 == 0 { 0.0 } else { rng.range(0.0, 0.2) };
            out.push(crate::compile::ObstacleBarrier { name: format!("tree{}", out.len()), shape, inflation, origin: Default::default() });
        }
        out
    }

    /// The paper mission (35 s) with `count` forest obstacles added to its compiled program
    /// over the arena and around it, some in the agent's path (the run need not succeed: the
    /// scenes are for comparing two computations of the same step).
    fn forest(seed: u64, count: usize) -> Option<Program> {
        let text = include_str!("../../../../specs/paper/double_integrator.stl")
            .replace("simulate { dt = 0.01, horizon = 80 }", "simulate { dt = 0.01, horizon = 35 }")
            .replace("F[30, 80] in(goal2) & G[0, 80]", "F[30, 35] in(goal2) & G[0, 35]");
        let mut p = program(&text);
        p.obstacles.extend(forest_obstacles(seed, count, (-4.0, 12.0, -6.0, 9.0)));
        Some(p)
    }

    /// On random forest scenes (discs, boxes, polygons; below and above the number of
    /// clearance columns), the step through the spatial index is the linear scan's, bit for
    /// bit: the same nearest obstacle and d_s, the same QP rows (origins and numbers), the same
    /// QP solution, Δ, input, next governor, events and nearest agent clearance.
    #[test]
    fn the_indexed_step_is_the_linear_scans() {
        let mut compiled = 0;
        for (seed, count) in [(1, 20), (2, 60), (3, 150), (4, 400), (5, 400), (6, 1000)] {
            let Some(p) = forest(seed, count) else { continue };
            compiled += 1;
            let mut fast = Controller::new(&p);
            let mut slow = Controller::new(&p);
            slow.s.scratch = DsmScratch::with_linear_scan(&p);
            slow.every_clearance(true);
            let mut x = p.plant.x0.clone();
            let mut next = vec![0.0; p.plant.n];
            let clock = crate::sim::Clock::new(p.simulate.dt);
            let mut rows = 0;
            for k in 0..=p.simulate.steps {
                let t = clock.at(k);
                let a = fast.step(t, &x).map(<[f64]>::to_vec);
                let b = slow.step(t, &x).map(<[f64]>::to_vec);
                assert_eq!(a, b, "seed {seed}, k = {k}");
                if a.is_err() {
                    break;
                }
                let (qa, sa) = fast.qp();
                let (qb, sb) = slow.qp();
                assert_eq!(fast.row_origin(), slow.row_origin(), "seed {seed}, k = {k}");
                assert_eq!(format!("{qa:?}"), format!("{qb:?}"), "seed {seed}, k = {k}");
                assert_eq!(format!("{sa:?}"), format!("{sb:?}"), "seed {seed}, k = {k}");
                assert_eq!(fast.dsm().to_bits(), slow.dsm().to_bits(), "seed {seed}, k = {k}");
                assert_eq!(fast.next_governor(), slow.next_governor(), "seed {seed}, k = {k}");
                assert_eq!(format!("{:?}", fast.events()), format!("{:?}", slow.events()), "seed {seed}, k = {k}");
                // The nearest clearance is the first smallest of every obstacle's.
                let (mut best, mut nearest) = (f64::INFINITY, None);
                for (j, c) in slow.clearance().iter().enumerate() {
                    if *c < best {
                        (best, nearest) = (*c, Some(j));
                    }
                }
                assert_eq!(fast.nearest_clearance(), nearest.map(|j| (j, best)), "seed {seed}, k = {k}");
                assert_eq!(slow.nearest_clearance(), fast.nearest_clearance());
                // Every clearance, computed when asked on the indexed controller, is the one the
                // scanning step computed (a large map's step does not compute them all).
                assert_eq!(fast.clearance_all(), slow.clearance(), "seed {seed}, k = {k}");
                if count > crate::limits::CLEARANCE_COLUMNS {
                    assert!(fast.clearance().is_empty());
                }
                rows += fast.row_origin().iter().filter(|r| **r != TASK_ROW).count();
                matvec(&p.plant.phi, &x, &mut next);
                matvec_add(&p.plant.gamma, fast.governor(), &mut next);
                std::mem::swap(&mut x, &mut next);
            }
            assert!(rows > 0, "seed {seed}: no obstacle row was ever in the QP");
        }
        assert_eq!(compiled, 6);
    }

    /// A user's loop that integrates the model exactly (`x_{k+1} = Φ x_k + Γ g_k`) and steps the
    /// controller with its state gets ergc's own run, sample for sample.
    #[test]
    fn a_users_loop_on_the_model_is_ergcs_run() {
        let p = paper();
        let trace = crate::sim::erg::simulate(&p);
        let mut c = Controller::new(&p);
        let mut x = p.plant.x0.clone();
        let mut next = vec![0.0; p.plant.n];
        let clock = crate::sim::Clock::new(c.dt());
        for k in 0..trace.len() {
            let u = c.step(clock.at(k), &x).expect("finite").to_vec();
            assert_eq!(c.status() == StepStatus::DsmNegative, trace.dsm[k] < 0.0);
            assert_eq!(c.dsm(), trace.dsm[k], "k = {k}");
            for i in 0..p.plant.p {
                assert_eq!(c.governor()[i], trace.g[i][k], "k = {k}");
            }
            for (i, ui) in u.iter().enumerate() {
                assert_eq!(*ui, trace.u[i][k], "k = {k}");
            }
            matvec(&p.plant.phi, &x, &mut next);
            matvec_add(&p.plant.gamma, c.governor(), &mut next);
            std::mem::swap(&mut x, &mut next);
        }
        // Both goals were met by the agent and the arena's G ended with its window.
        let statuses: Vec<ConjunctStatus> = (0..c.conjuncts()).map(|i| c.conjunct(i).status).collect();
        assert!(statuses.iter().filter(|s| **s == ConjunctStatus::Met).count() == 2, "{statuses:?}");
        assert!(c.events().iter().all(|e| e.kind != EventKind::DsmNegative));
    }

    /// A measured state the model did not predict, far enough to lose the margin: the step says
    /// so and holds the governor; the input is the feedback toward the held g.
    #[test]
    fn a_measured_negative_margin_holds_the_governor() {
        let p = paper();
        let mut c = Controller::new(&p);
        let mut x = p.plant.x0.clone();
        for k in 0..50 {
            c.step(k as f64 * c.dt(), &x).unwrap();
            let mut next = vec![0.0; p.plant.n];
            matvec(&p.plant.phi, &x, &mut next);
            matvec_add(&p.plant.gamma, c.governor(), &mut next);
            x = next;
        }
        // A push of 30 m/s toward the wall: V ≫ d_s²/κ.
        let mut pushed = x.clone();
        pushed[2] += 30.0;
        let g = c.next_governor().to_vec();
        let u = c.step(50.0 * c.dt(), &pushed).unwrap().to_vec();
        assert!(c.dsm() < 0.0, "Δ = {}", c.dsm());
        assert_eq!(c.status(), StepStatus::DsmNegative);
        assert_eq!(c.governor(), g.as_slice());
        assert_eq!(c.next_governor(), g.as_slice(), "the governor holds");
        let e = c.events().iter().find(|e| e.kind == EventKind::DsmNegative).expect("E0501 recorded");
        assert_eq!((e.count, e.worst), (1, c.dsm()));
        let mut fb = vec![0.0; p.plant.m];
        c.feedback(&pushed, &mut fb);
        assert_eq!(fb, u);
        // Back on the model's track, the margin returns and the governor moves again.
        let back = c.step(51.0 * c.dt(), &x).unwrap().to_vec();
        assert!(c.dsm() >= 0.0 && back.iter().all(|v| v.is_finite()));
        assert_eq!(c.status(), StepStatus::Nominal);
        assert_ne!(c.next_governor(), g.as_slice());
    }

    #[test]
    fn refused_steps_change_nothing_and_reset_restarts() {
        let p = paper();
        let mut c = Controller::new(&p);
        let x0 = p.plant.x0.clone();
        assert_eq!(c.step(0.0, &x0[..2]), Err(StepError::StateLength { expected: 4, got: 2 }));
        assert!(matches!(c.step(f64::NAN, &x0), Err(StepError::Time { .. })));
        assert_eq!(c.status(), StepStatus::Idle);
        c.step(0.0, &x0).unwrap();
        c.step(0.01, &x0).unwrap();
        assert!(matches!(c.step(0.005, &x0), Err(StepError::Time { .. })));
        let mut bad = x0.clone();
        bad[1] = f64::NAN;
        assert_eq!(c.step(0.02, &bad), Err(StepError::NonFinite));
        assert!(c.events().iter().any(|e| e.kind == EventKind::NonFinite));
        c.reset();
        assert!(c.events().is_empty());
        assert_eq!(c.governor(), p.plant.g0.as_slice());
        assert_eq!(c.status(), StepStatus::Idle);
        let fresh = Controller::new(&p).step(0.0, &x0).unwrap().to_vec();
        assert_eq!(c.step(0.0, &x0).unwrap(), fresh.as_slice());
    }
}
