//! The ERG-guided CBF closed loop (docs/method.md#governor): the agent tracks the governor g through the
//! prestabilised plant; g moves by `g_{k+1} = g_k + λ_k·dt·k_g·max(Δ_k, 0)·u_g,k` with u_g from the
//! governor QP and λ_k ∈ {1, ½, ¼, …, 0} the largest step that keeps `Δ(x_{k+1}, g_{k+1}) ≥ 0` at
//! the exactly predicted next state (docs/method.md#the-safe-step).

use serde::Serialize;

use crate::check::typed::Matrix;
use crate::compile::{Program, TaskSwitch};
use crate::sim::qp::{AnySolver, QpProblem, QpSolution, QpSolver, QpStatus};
use crate::sim::trace::{EventKind, Trace};
use crate::smooth::SmoothMin;

/// `out = M v` for a row-major matrix.
#[inline]
pub(crate) fn matvec(m: &Matrix, v: &[f64], out: &mut [f64]) {
    for (i, o) in out.iter_mut().enumerate().take(m.rows) {
        let row = &m.data[i * m.cols..(i + 1) * m.cols];
        *o = row.iter().zip(v).map(|(a, b)| a * b).sum();
    }
}

/// `out += M v`.
#[inline]
pub(crate) fn matvec_add(m: &Matrix, v: &[f64], out: &mut [f64]) {
    for (i, o) in out.iter_mut().enumerate().take(m.rows) {
        let row = &m.data[i * m.cols..(i + 1) * m.cols];
        *o += row.iter().zip(v).map(|(a, b)| a * b).sum::<f64>();
    }
}

/// The quantities of one control step (also what the tuner differentiates).
#[derive(Clone, Debug, Default)]
pub struct StepRecord {
    /// Δ.
    pub dsm: f64,
    /// V.
    pub v: f64,
    /// Smooth-min task barrier (+∞ when no task is active).
    pub barrier: f64,
    /// d_s.
    pub governor_clearance: f64,
    /// Slack.
    pub slack: f64,
    /// QP status.
    pub status: QpStatus,
    /// The accepted fraction λ of the governor's proposed step (1 unless the line search
    /// shortened it; 0 when g is held).
    pub lambda: f64,
}

/// Simulates the ERG-guided CBF closed loop of `program` over its horizon.
///
/// Guarantees: never panics on a compiled program; every sample of the returned trace is
/// finite up to `stopped_early`; every Δ < 0, slack > 0, QP failure, collision and non-finite
/// number is recorded as an [`crate::sim::trace::Event`].
pub fn simulate(program: &Program) -> Trace {
    Simulator::new(program).run()
}

/// The plant a perturbed run integrates in place of the controller's model
/// (docs/method.md#perturbed-runs): the controller (governor, DSM, safe step) still computes
/// with the program's model, while the state moves by the true gain and the disturbance,
/// `x_{k+1} = Φ' x_k + Γ' g_k + Γ_w w_k`, the exact zero-order hold of
/// `ẋ = A x + B (K'(x − M_x g) + M_u g + w)` with g and w held over the step.
#[derive(Clone, Debug)]
pub struct Truth {
    /// K', the gain the plant really applies (m × n).
    pub k: Matrix,
    /// Φ' = e^{(A + BK') dt}.
    pub phi: Matrix,
    /// Γ' = ∫₀^dt e^{(A + BK') s} ds · B (M_u − K' M_x).
    pub gamma: Matrix,
    /// Γ_w = ∫₀^dt e^{(A + BK') s} ds · B.
    pub gamma_w: Matrix,
    /// w_k, row-major (one row of m per step); shorter than the run: w = 0 after it.
    pub w: Vec<f64>,
}

/// The closed loop with all its buffers preallocated (no allocation per step).
pub struct Simulator<'a> {
    prog: &'a Program,
    /// A perturbed run's true plant ([`Simulator::with_truth`]); `None`: the model is the plant.
    truth: Option<&'a Truth>,
    /// The index k of the current sample.
    k: usize,
    solver: AnySolver,
    qp: QpProblem,
    sol: QpSolution,
    x: Vec<f64>,
    x_next: Vec<f64>,
    g: Vec<f64>,
    y: Vec<f64>,
    e: Vec<f64>,
    xbar: Vec<f64>,
    pe: Vec<f64>,
    u: Vec<f64>,
    ubar: Vec<f64>,
    grad_ds: Vec<f64>,
    grad_b: Vec<f64>,
    row: Vec<f64>,
    obstacle_sd: Vec<f64>,
    obstacle_grad: Vec<f64>,
    /// Which task barriers are active (the switching rule, docs/method.md#task-barriers).
    switch: TaskSwitch,
    /// The scene the output must stay in ([`Program::scene_bound`]) and its E0508 detail.
    scene: (Vec<f64>, f64),
    scene_detail: String,
    /// ζ = (κ/τ) Mxᵀ P e: the gradient in g of the agent tube τ = √(κV) is −ζ.
    zeta: Vec<f64>,
    /// Q_V e.
    qe: Vec<f64>,
    task_b: Vec<f64>,
    /// dγ_i/dt at the step's time, per task.
    task_gamma_dot: Vec<f64>,
    task_grad: Vec<f64>,
    /// The origin of each general row of the last QP: an obstacle index, or [`TASK_ROW`].
    row_origin: Vec<usize>,
    /// The governor after the accepted step, `g_{k+1}` (set by [`Simulator::step`]).
    g_next: Vec<f64>,
    /// Buffers of [`dsm_at`] for the line search.
    scratch: DsmScratch,
    /// g_nom(t) and ġ_nom(t) of the program's guide.
    guide_g: Vec<f64>,
    guide_v: Vec<f64>,
}

/// Halvings of the line search before the step is given up (λ = 0): λ ≥ 2⁻²⁰ ≈ 1e-6 otherwise.
pub const MAX_HALVINGS: u32 = 20;

/// Buffers for [`dsm_at`].
#[derive(Clone, Debug)]
pub struct DsmScratch {
    xbar: Vec<f64>,
    e: Vec<f64>,
    pe: Vec<f64>,
    ubar: Vec<f64>,
}

impl DsmScratch {
    /// Buffers sized for `program`'s plant.
    pub fn new(program: &Program) -> Self {
        let pl = &program.plant;
        DsmScratch { xbar: vec![0.0; pl.n], e: vec![0.0; pl.n], pe: vec![0.0; pl.n], ubar: vec![0.0; pl.m] }
    }
}

/// The obstacle term's signed square `d·|d|` (docs/method.md#dynamic-safety-margin): negative for
/// a governor inside an obstacle, so that Δ < 0 there even at V = 0 (`max(d, 0)²` would give 0).
#[inline]
pub fn signed_square(d: f64) -> f64 {
    d * d.abs()
}

/// The dynamic safety margin of docs/method.md#dynamic-safety-margin at any (x, g), with every term:
///
/// ```text
/// Δ(x, g) = min( d_s(g)·|d_s(g)| − κ V(x, g),  r_i(g)·|r_i(g)| − (K_i P⁻¹ K_iᵀ) V(x, g) ),
/// r_i(g) = u_max − |ū_g,i|,  V = (x − Mx g)ᵀ P (x − Mx g),
/// ```
///
/// the input terms only with a plant `u_max`; 1 when there is neither an obstacle nor an input
/// bound (nothing to keep). Allocation-free. This is the function the line search evaluates at the
/// predicted state, and the report re-evaluates between samples.
pub fn dsm_at(program: &Program, x: &[f64], g: &[f64], s: &mut DsmScratch) -> f64 {
    let (d_s, _, v) = dsm_ingredients(program, x, g, s);
    dsm_of(&program.plant, d_s, v, &s.e, &s.ubar)
}

/// The ingredients of Δ at (x, g): the governor's clearance `d_s = min_j sd_j(g) − inflation_j`
/// (`+∞` without obstacles), the nearest obstacle, `V(x, g)`; `s.ubar` = ū_g with a plant `u_max`.
fn dsm_ingredients(program: &Program, x: &[f64], g: &[f64], s: &mut DsmScratch) -> (f64, Option<usize>, f64) {
    let pl = &program.plant;
    let v = lyapunov_energy(program, x, g, s);
    let (mut d_s, mut nearest) = (f64::INFINITY, None);
    for (j, ob) in program.obstacles.iter().enumerate() {
        let d = ob.shape.signed_distance(g) - ob.inflation;
        // `f64::min`'s rule: a NaN distance is passed over.
        if d < d_s {
            (d_s, nearest) = (d, Some(j));
        }
    }
    if pl.u_max.is_some() {
        matvec(&pl.mu, g, &mut s.ubar);
    }
    (d_s, nearest, v)
}

/// The Lyapunov energy `V(x, g) = (x − Mx g)ᵀ P (x − Mx g)` (allocation-free).
pub fn lyapunov_energy(program: &Program, x: &[f64], g: &[f64], s: &mut DsmScratch) -> f64 {
    let pl = &program.plant;
    matvec(&pl.mx, g, &mut s.xbar);
    for ((e, xi), xb) in s.e.iter_mut().zip(x).zip(&s.xbar).take(pl.n) {
        *e = xi - xb;
    }
    matvec(&pl.p_matrix, &s.e, &mut s.pe);
    s.e.iter().zip(&s.pe).map(|(a, b)| a * b).sum()
}

/// Which term of Δ is the smallest ([`dsm_binding`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(tag = "term", rename_all = "snake_case")]
pub enum DsmTerm {
    /// The obstacle term `d_s·|d_s| − κV`, `d_s` the clearance to obstacle `obstacle`.
    Obstacle {
        /// Index into `program.obstacles`.
        obstacle: usize,
    },
    /// The input term of input `input`: `r_i·|r_i| − (K_i P⁻¹ K_iᵀ)V`.
    Input {
        /// Index of the input.
        input: usize,
    },
    /// Neither an obstacle nor an input bound: Δ = 1.
    None,
}

/// Δ from its ingredients and its smallest term: the governor's clearance `d_s` (`+∞` without
/// obstacles), `V(x, g)` and the equilibrium input `ū_g` (read only with a plant `u_max`); the
/// formula of [`dsm_at`], 1 when no term applies. The one place the terms are written (the
/// simulator's step, [`dsm_at`] and [`dsm_binding`] all call it); the first smallest term wins
/// a tie, the obstacle term first.
#[inline]
fn dsm_terms(pl: &crate::compile::PlantProgram, d_s: f64, v: f64, e: &[f64], ubar: &[f64]) -> (f64, Option<usize>) {
    let mut dsm = f64::INFINITY;
    let mut which = None;
    if d_s.is_finite() {
        dsm = signed_square(d_s) - pl.kappa * v;
    }
    if let Some(u_max) = pl.u_max {
        for (i, (r, ik)) in ubar.iter().zip(&pl.input_kappa).enumerate() {
            let term = signed_square(u_max - r.abs()) - input_energy(pl, i, *ik, v, e);
            if term < dsm {
                which = Some(i);
            }
            dsm = dsm.min(term);
        }
    }
    if dsm == f64::INFINITY {
        (1.0, None)
    } else {
        (dsm, which)
    }
}

/// The energy input i's DSM term charges against its margin, `min_j eᵀW_ij e`
/// over the program's family ([`crate::compile::PlantProgram::input_margin`],
/// docs/method.md#dynamic-safety-margin); `input_kappa_i·V` when the program carries no family.
/// Every member bounds `(K_i e)²` and none increases along the held-g flow, so neither does
/// their minimum.
#[inline]
pub fn input_energy(pl: &crate::compile::PlantProgram, i: usize, input_kappa: f64, v: f64, e: &[f64]) -> f64 {
    let Some(family) = pl.input_margin.get(i) else { return input_kappa * v };
    let n = pl.n;
    let mut best = input_kappa * v;
    for w in family.iter().skip(1) {
        let mut q = 0.0;
        for r in 0..n {
            let row = &w.data[r * n..(r + 1) * n];
            q += e[r] * row.iter().zip(e).map(|(a, b)| a * b).sum::<f64>();
        }
        best = best.min(q);
    }
    best
}

/// Δ alone ([`dsm_terms`]).
#[inline]
fn dsm_of(pl: &crate::compile::PlantProgram, d_s: f64, v: f64, e: &[f64], ubar: &[f64]) -> f64 {
    dsm_terms(pl, d_s, v, e, ubar).0
}

/// Δ(x, g) as [`dsm_at`] computes it, with its smallest term: the constraint that limits the
/// governor's speed `k_g·Δ` there (a stalled governor's blocking constraint, docs/method.md#stalls).
pub fn dsm_binding(program: &Program, x: &[f64], g: &[f64]) -> (f64, DsmTerm) {
    let mut s = DsmScratch::new(program);
    let (d_s, nearest, v) = dsm_ingredients(program, x, g, &mut s);
    let (dsm, input) = dsm_terms(&program.plant, d_s, v, &s.e, &s.ubar);
    let term = match (input, nearest) {
        (Some(input), _) => DsmTerm::Input { input },
        (None, Some(obstacle)) => DsmTerm::Obstacle { obstacle },
        (None, None) => DsmTerm::None,
    };
    (dsm, term)
}

/// A guide's u_ref is scaled down to at most this multiple of u_max per component.
pub const GUIDE_REACH: f64 = 4.0;

/// [`Simulator::row_origin`] of the task row.
pub const TASK_ROW: usize = usize::MAX;

impl<'a> Simulator<'a> {
    /// Buffers for `program`.
    pub fn new(prog: &'a Program) -> Self {
        let pl = &prog.plant;
        let (n, m, p) = (pl.n, pl.m, pl.p);
        let nz = p + 1;
        let mut qp = QpProblem::with_capacity(nz, prog.obstacles.len() + 1);
        qp.lo = vec![-prog.governor.u_max; nz];
        qp.hi = vec![prog.governor.u_max; nz];
        qp.lo[p] = 0.0;
        qp.hi[p] = f64::INFINITY;
        let scene = prog.scene_bound();
        Simulator {
            prog,
            truth: None,
            k: 0,
            solver: AnySolver::new(prog.governor.solver),
            qp,
            sol: QpSolution::with_capacity(nz, prog.obstacles.len() + 1),
            x: pl.x0.clone(),
            x_next: vec![0.0; n],
            g: pl.g0.clone(),
            y: vec![0.0; p],
            e: vec![0.0; n],
            xbar: vec![0.0; n],
            pe: vec![0.0; n],
            u: vec![0.0; m],
            ubar: vec![0.0; m],
            grad_ds: vec![0.0; p],
            grad_b: vec![0.0; p],
            row: vec![0.0; nz],
            obstacle_sd: vec![0.0; prog.obstacles.len()],
            obstacle_grad: vec![0.0; prog.obstacles.len() * p],
            switch: TaskSwitch::new(&prog.tasks),
            scene_detail: crate::sim::trace::scene_detail(&scene),
            scene,
            zeta: vec![0.0; p],
            qe: vec![0.0; n],
            task_b: vec![0.0; prog.tasks.len()],
            task_gamma_dot: vec![0.0; prog.tasks.len()],
            task_grad: vec![0.0; prog.tasks.len() * p],
            row_origin: Vec::with_capacity(prog.obstacles.len() + 1),
            g_next: pl.g0.clone(),
            scratch: DsmScratch::new(prog),
            guide_g: vec![0.0; p],
            guide_v: vec![0.0; p],
        }
    }

    /// Buffers for `program` whose state moves by `truth` (a perturbed run): the controller
    /// computes exactly as in [`Simulator::new`]; the recorded u is the one its true gain
    /// commands, and the trace keeps the disturbance (`Trace::w`).
    pub fn with_truth(prog: &'a Program, truth: &'a Truth) -> Self {
        let mut sim = Simulator::new(prog);
        sim.truth = Some(truth);
        sim
    }

    /// w_k of the truth (zero past its end).
    fn disturbance(&self, i: usize) -> f64 {
        let m = self.prog.plant.m;
        self.truth.and_then(|t| t.w.get(self.k * m + i).copied()).unwrap_or(0.0)
    }

    /// Runs the whole horizon.
    pub fn run(mut self) -> Trace {
        let prog = self.prog;
        let samples = prog.simulate.steps + 1;
        let mut trace = Trace::with_capacity(prog);
        let clock = super::Clock::new(prog.simulate.dt);
        for k in 0..samples {
            let t = clock.at(k);
            if self.step(t, &mut trace).is_none() {
                trace.stopped_early = true;
                break;
            }
            if k + 1 < samples {
                self.advance();
            }
        }
        trace
    }

    /// Computes the control at sample time `t` from the current (x, g), records the sample,
    /// leaves u_g in `self.sol.z`, predicts `x_{k+1} = Φ x_k + Γ g_k` and chooses the governor's
    /// next value `g_{k+1} = g_k + λ·dt·k_g·max(Δ_k, 0)·u_g,k` with the largest
    /// λ ∈ {1, ½, …, 2⁻²⁰} such that `Δ(x_{k+1}, g_{k+1}) ≥ 0` ([`dsm_at`], every term), else
    /// λ = 0 (docs/method.md#the-safe-step). [`Simulator::advance`] then moves to sample k + 1.
    /// Returns `None` (after recording the event) when a number is not finite.
    pub fn step(&mut self, t: f64, trace: &mut Trace) -> Option<StepRecord> {
        let prog = self.prog;
        let pl = &prog.plant;
        let gov = &prog.governor;
        let p = pl.p;
        if self.x.iter().chain(&self.g).any(|v| !v.is_finite()) {
            trace.event(EventKind::NonFinite, t, f64::NAN, |_, _| false, "state");
            return None;
        }
        if let Some(v) = crate::sim::trace::diverged(&self.x).or_else(|| crate::sim::trace::diverged(&self.g)) {
            trace.event(EventKind::Diverged, t, v.abs(), |a, b| a > b, "state");
            return None;
        }
        // Output, tracking error and Lyapunov energy.
        matvec(&pl.c, &self.x, &mut self.y);
        if let Some(d) = crate::sim::trace::left_scene(&self.y, &self.scene) {
            trace.event(EventKind::Diverged, t, d, |a, b| a > b, &self.scene_detail);
            return None;
        }
        matvec(&pl.mx, &self.g, &mut self.xbar);
        for i in 0..pl.n {
            self.e[i] = self.x[i] - self.xbar[i];
        }
        matvec(&pl.p_matrix, &self.e, &mut self.pe);
        let v: f64 = self.e.iter().zip(&self.pe).map(|(a, b)| a * b).sum();
        // Agent input u = K e + ū_g (a perturbed run: the true K').
        matvec(&pl.mu, &self.g, &mut self.ubar);
        matvec(self.truth.map_or(&pl.k, |t| &t.k), &self.e, &mut self.u);
        for i in 0..pl.m {
            self.u[i] += self.ubar[i];
        }

        // Obstacles: governor barriers, nearest distance d_s, agent clearance.
        let mut d_s = f64::INFINITY;
        let mut nearest = usize::MAX;
        for (j, ob) in prog.obstacles.iter().enumerate() {
            let grad = &mut self.obstacle_grad[j * p..(j + 1) * p];
            let sd = ob.shape.signed_distance_grad(&self.g, Some(grad)) - ob.inflation;
            self.obstacle_sd[j] = sd;
            if sd < d_s {
                d_s = sd;
                nearest = j;
            }
            let c = ob.shape.signed_distance(&self.y) - ob.inflation;
            trace.clearance[j].push(c);
            if c < 0.0 {
                trace.event(EventKind::Collision, t, c, |a, b| a < b, &ob.name);
            }
        }
        if nearest != usize::MAX {
            self.grad_ds.copy_from_slice(&self.obstacle_grad[nearest * p..(nearest + 1) * p]);
            if d_s < 0.0 {
                trace.event(EventKind::GovernorInObstacle, t, d_s, |a, b| a < b, &prog.obstacles[nearest].name);
            }
        }

        // Dynamic safety margin Δ = min(d_s|d_s| − κV, r_i|r_i| − K_iP⁻¹K_iᵀ V), r_i = u_max − |ū_i|;
        // 1 with no obstacle and no input bound (nothing limits the governor's speed but u_max).
        let dsm = dsm_of(pl, d_s, v, &self.e, &self.ubar);
        if let Some(u_max) = pl.u_max {
            for u in self.u.iter().take(pl.input_kappa.len()) {
                if u.abs() > u_max * (1.0 + 1e-9) {
                    trace.event(EventKind::InputBoundExceeded, t, u.abs(), |a, b| a > b, "");
                }
            }
        }
        if dsm < 0.0 {
            trace.event(EventKind::DsmNegative, t, dsm, |a, b| a < b, "");
        }

        // Task barriers at the agent's level and their smooth minimum b = smin_η(b_i)
        // (crate::smooth, docs/method.md#agent-level-task-barriers):
        // b_i = h_i(g) − λ_i(t) L_i τ − γ_i(t), τ = √(κV + ε²), with ∇_g b_i = ∇h_i + λ_i L_i ζ,
        // ζ = (κ/τ) Mxᵀ P e (∇_g V = −2 Mxᵀ P e), and the rate along the held-g flow
        // ∂_t b_i = −γ̇_i + λ_i L_i ω − λ̇_i L_i τ, ω = (κ/(2τ)) eᵀ Q_V e (V̇ = −eᵀ Q_V e with g held).
        self.switch.update(&prog.tasks, t, &self.y);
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
        for j in 0..prog.obstacles.len() {
            // A row ∇sdᵀu ≥ −α·sd that the box |u_i| ≤ u_max already implies
            // (min over the box of ∇sdᵀu is −u_max‖∇sd‖₁) cannot change the solution: skip it.
            let grad = &self.obstacle_grad[j * p..(j + 1) * p];
            let reach = gov.u_max * grad.iter().map(|v| v.abs()).sum::<f64>();
            if gov.alpha * self.obstacle_sd[j] > reach {
                continue;
            }
            self.row[..p].copy_from_slice(grad);
            self.row[p] = 0.0;
            self.qp.push_row(&self.row, -gov.alpha * self.obstacle_sd[j]);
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
            let detail = if trace.find(EventKind::QpFailed).is_some() { String::new() } else { format!("governor QP: {status:?}; g held") };
            trace.event(EventKind::QpFailed, t, 0.0, |_, _| false, &detail);
            self.sol.z.clear();
            self.sol.z.resize(nz, 0.0);
        }
        if slack > 1e-9 {
            trace.event(EventKind::SlackUsed, t, slack, |a, b| a > b, "");
        }
        if !(dsm.is_finite() && v.is_finite() && self.sol.z.iter().all(|z| z.is_finite())) {
            trace.event(EventKind::NonFinite, t, f64::NAN, |_, _| false, "control step");
            return None;
        }

        // Record the sample.
        trace.t.push(t);
        for i in 0..p {
            trace.y[i].push(self.y[i]);
            trace.g[i].push(self.g[i]);
            trace.u_g[i].push(self.sol.z[i]);
        }
        for i in 0..pl.n {
            trace.x[i].push(self.x[i]);
        }
        for i in 0..pl.m {
            trace.u[i].push(self.u[i]);
        }
        if self.truth.is_some() {
            trace.w.resize_with(pl.m, Vec::new);
            for i in 0..pl.m {
                let w = self.disturbance(i);
                trace.w[i].push(w);
            }
        }
        trace.dsm.push(dsm);
        trace.v.push(v);
        trace.task_barrier.push(barrier);
        trace.governor_clearance.push(d_s);
        trace.slack.push(slack);
        trace.qp_status.push(status);
        trace.active_tasks.push(active);
        // The last sample has no next step to choose.
        let last = t > (prog.simulate.steps as f64 - 0.5) * prog.simulate.dt;
        let lambda = if last { 1.0 } else { self.line_search(t, dsm, trace) };
        Some(StepRecord { dsm, v, barrier, governor_clearance: d_s, slack, status, lambda })
    }

    /// The safe step (docs/method.md#the-safe-step): predicts `x_{k+1} = Φ x_k + Γ g_k` into
    /// `x_next` and sets `g_next = g_k + λ·δ`, `δ = dt·k_g·max(Δ_k, 0)·u_g,k`, with the largest
    /// λ = 2⁻ʲ (j ≤ [`MAX_HALVINGS`]) at which `Δ(x_{k+1}, g_k + λδ) ≥ 0`, else λ = 0. Returns λ;
    /// a λ < 1 is recorded as a shortened step (W0503) with the smallest λ as its worst value.
    ///
    /// Guarantee: whenever `Δ(x_k, g_k) ≥ 0`, the chosen `g_{k+1}` has `Δ(x_{k+1}, g_{k+1}) ≥ 0`
    /// (λ = 0 always qualifies: with g held V does not increase, and the r_j do not depend on x).
    fn line_search(&mut self, t: f64, dsm: f64, trace: &mut Trace) -> f64 {
        let prog = self.prog;
        let pl = &prog.plant;
        matvec(&pl.phi, &self.x, &mut self.x_next);
        matvec_add(&pl.gamma, &self.g, &mut self.x_next);
        let scale = prog.simulate.dt * prog.governor.gain * dsm.max(0.0);
        self.g_next.copy_from_slice(&self.g);
        if scale == 0.0 || self.sol.z[..pl.p].iter().all(|z| *z == 0.0) {
            return 1.0;
        }
        let mut lambda = 1.0;
        for _ in 0..=MAX_HALVINGS {
            for i in 0..pl.p {
                self.g_next[i] = self.g[i] + lambda * scale * self.sol.z[i];
            }
            if dsm_at(prog, &self.x_next, &self.g_next, &mut self.scratch) >= 0.0 {
                break;
            }
            lambda *= 0.5;
        }
        if lambda < 0.5f64.powi(MAX_HALVINGS as i32) {
            lambda = 0.0;
            self.g_next.copy_from_slice(&self.g);
        }
        if lambda < 1.0 {
            trace.event(EventKind::StepShortened, t, lambda, |a, b| a < b, "");
        }
        lambda
    }

    /// The plant state x.
    pub fn state(&self) -> &[f64] {
        &self.x
    }

    /// The governor g.
    pub fn governor(&self) -> &[f64] {
        &self.g
    }

    /// The agent input u of the last [`Simulator::step`].
    pub fn input(&self) -> &[f64] {
        &self.u
    }

    /// The governor QP of the last [`Simulator::step`] and its solution (active set and
    /// multipliers; the tuner differentiates its KKT system).
    pub fn qp(&self) -> (&QpProblem, &QpSolution) {
        (&self.qp, &self.sol)
    }

    /// Where each general row of the last QP came from: the obstacle's index, or [`TASK_ROW`]
    /// (obstacle rows the governor's box already implies are left out of the QP).
    pub fn row_origin(&self) -> &[usize] {
        &self.row_origin
    }

    /// Which task barriers were active at the last [`Simulator::step`].
    pub fn task_active(&self) -> &[bool] {
        self.switch.active()
    }

    /// The governor direction u_g of the last [`Simulator::step`].
    pub fn direction(&self) -> &[f64] {
        &self.sol.z[..self.prog.plant.p]
    }

    /// Moves to the next sample: `x_{k+1} = Φ x_k + Γ g_k` (exact, g held over the step; a
    /// perturbed run: by its [`Truth`]) and the governor `g_{k+1}` that the last
    /// [`Simulator::step`]'s line search accepted.
    pub fn advance(&mut self) {
        if let Some(truth) = self.truth {
            // The true plant moves, not the model's prediction (which the safe step used).
            matvec(&truth.phi, &self.x, &mut self.x_next);
            matvec_add(&truth.gamma, &self.g, &mut self.x_next);
            let m = self.prog.plant.m;
            let start = (self.k * m).min(truth.w.len());
            let w = &truth.w[start..(start + m).min(truth.w.len())];
            if w.len() == m {
                matvec_add(&truth.gamma_w, w, &mut self.x_next);
            }
        }
        self.k += 1;
        std::mem::swap(&mut self.x, &mut self.x_next);
        std::mem::swap(&mut self.g, &mut self.g_next);
    }

    /// The predicted next state `x_{k+1}` and the accepted `g_{k+1}` of the last
    /// [`Simulator::step`].
    pub fn next(&self) -> (&[f64], &[f64]) {
        (&self.x_next, &self.g_next)
    }
}
