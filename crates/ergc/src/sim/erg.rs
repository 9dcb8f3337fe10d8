//! The ERG-guided CBF closed loop (docs/method.md#governor): the agent tracks the governor g through the
//! prestabilised plant; g moves by `g_{k+1} = g_k + λ_k·dt·k_g·max(Δ_k, 0)·u_g,k` with u_g from the
//! governor QP and λ_k ∈ {1, ½, ¼, …, 0} the largest step that keeps `Δ(x_{k+1}, g_{k+1}) ≥ 0` at
//! the exactly predicted next state (docs/method.md#the-safe-step).

use serde::Serialize;

use crate::check::typed::Matrix;
use crate::compile::Program;
pub use crate::sim::controller::Controller;
use crate::sim::qp::{QpProblem, QpSolution, QpStatus};
use crate::sim::trace::Trace;
use crate::spatial::ShapeIndex;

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
    /// The number of active task barriers.
    pub active: u32,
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

/// The closed loop of ergc's own runs: the program's plant (or a perturbed run's [`Truth`])
/// driven by the one [`Controller`], with the trace recorded. A step hands the plant's state to
/// [`Controller`]'s step as the measured state, records the sample, and [`Simulator::advance`]
/// moves the plant (no allocation per step).
pub struct Simulator<'a> {
    prog: &'a Program,
    /// A perturbed run's true plant ([`Simulator::with_truth`]); `None`: the model is the plant.
    truth: Option<&'a Truth>,
    /// The index k of the current sample.
    k: usize,
    ctrl: Controller<'a>,
    /// The plant state x_k.
    x: Vec<f64>,
    x_next: Vec<f64>,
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
    /// `program`'s obstacles in a spatial index ([`crate::spatial`]).
    pub(crate) index: ShapeIndex,
    /// The nearest obstacle of the last evaluation: the search's first candidate
    /// ([`ShapeIndex::nearest_from`]; it does not change the answer).
    hint: Option<usize>,
}

impl DsmScratch {
    /// Buffers sized for `program`'s plant, and its obstacles' spatial index (built once here,
    /// `O(N log² N)`; a program whose obstacle count differs from the one it was built for is
    /// answered by the linear scan).
    pub fn new(program: &Program) -> Self {
        let pl = &program.plant;
        DsmScratch {
            xbar: vec![0.0; pl.n],
            e: vec![0.0; pl.n],
            pe: vec![0.0; pl.n],
            ubar: vec![0.0; pl.m],
            index: obstacle_index(program),
            hint: None,
        }
    }
}

#[cfg(test)]
impl DsmScratch {
    /// [`DsmScratch::new`] whose nearest obstacle is found by the linear scan.
    pub(crate) fn with_linear_scan(program: &Program) -> Self {
        DsmScratch { index: ShapeIndex::linear_scan(program.obstacles.len()), ..DsmScratch::new(program) }
    }
}

/// `program`'s obstacles, inflated, in a spatial index for points of the output's dimension.
pub fn obstacle_index(program: &Program) -> ShapeIndex {
    ShapeIndex::new(program.plant.p, program.obstacles.iter().map(|o| (&o.shape, o.inflation)))
}

/// The nearest obstacle to `q` and its clearance `sd_j(q) − inflation_j`: the smallest value
/// and the first obstacle attaining it, NaN distances passed over (`None` without obstacles),
/// exactly as the linear scan over `program.obstacles` — through `index` when it was built for
/// them ([`ShapeIndex::nearest`]).
pub fn nearest_obstacle(program: &Program, index: &ShapeIndex, q: &[f64]) -> Option<(usize, f64)> {
    nearest_obstacle_from(program, index, q, None)
}

/// [`nearest_obstacle`] with the obstacle `hint` evaluated first ([`ShapeIndex::nearest_from`]:
/// the same answer, found sooner when the hint is near).
pub fn nearest_obstacle_from(program: &Program, index: &ShapeIndex, q: &[f64], hint: Option<usize>) -> Option<(usize, f64)> {
    let distance = |j: usize| {
        let ob = &program.obstacles[j];
        ob.shape.signed_distance(q) - ob.inflation
    };
    if index.len() == program.obstacles.len() {
        return index.nearest_from(q, hint, distance);
    }
    let (mut best, mut nearest) = (f64::INFINITY, None);
    for j in 0..program.obstacles.len() {
        let d = distance(j);
        if d < best {
            (best, nearest) = (d, Some(j));
        }
    }
    nearest.map(|j| (j, best))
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
    // `f64::min`'s rule: a NaN distance is passed over.
    let (nearest, d_s) = match nearest_obstacle_from(program, &s.index, g, s.hint) {
        Some((j, d)) => (Some(j), d),
        None => (None, f64::INFINITY),
    };
    s.hint = nearest;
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
pub(crate) fn dsm_of(pl: &crate::compile::PlantProgram, d_s: f64, v: f64, e: &[f64], ubar: &[f64]) -> f64 {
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
        let n = prog.plant.n;
        Simulator { prog, truth: None, k: 0, ctrl: Controller::new(prog), x: prog.plant.x0.clone(), x_next: vec![0.0; n] }
    }

    /// Buffers for `program` whose state moves by `truth` (a perturbed run): the controller
    /// computes exactly as in [`Simulator::new`]; the recorded u is the one its true gain
    /// commands, and the trace keeps the disturbance (`Trace::w`).
    pub fn with_truth(prog: &'a Program, truth: &'a Truth) -> Self {
        let mut sim = Simulator::new(prog);
        sim.ctrl = Controller::with_gain(prog, &truth.k);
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

    /// The [`Controller`]'s step at sample time `t` with the plant's state x_k as the measured
    /// state (see [`Controller::step`] for what it computes and guarantees), recorded as the
    /// trace's sample k with its events; the safe step is skipped at the horizon's last sample,
    /// which has no next step to choose. [`Simulator::advance`] then moves to sample k + 1.
    /// Returns `None` (after recording the event) when a number is not finite or the run
    /// diverged.
    pub fn step(&mut self, t: f64, trace: &mut Trace) -> Option<StepRecord> {
        let prog = self.prog;
        let pl = &prog.plant;
        let last = t > (prog.simulate.steps as f64 - 0.5) * prog.simulate.dt;
        // The trace's columns decide whether the step computes every clearance
        // (Trace::with_capacity, Trace::with_every_clearance).
        let obstacles = prog.obstacles.len();
        self.ctrl.every_clearance(!trace.clearance.is_empty() && trace.clearance.len() == obstacles);
        let record = match self.ctrl.step_with(t, &self.x, &mut trace.events, !last) {
            Ok(record) => record,
            Err(halt) => {
                if halt.clearance {
                    trace.push_clearance(obstacles, self.ctrl.clearance(), self.ctrl.nearest_clearance());
                }
                return None;
            }
        };
        let ctrl = &self.ctrl;
        trace.push_clearance(obstacles, ctrl.clearance(), ctrl.nearest_clearance());
        trace.t.push(t);
        let (y, g, u_g) = (ctrl.output(), ctrl.governor(), ctrl.direction());
        for i in 0..pl.p {
            trace.y[i].push(y[i]);
            trace.g[i].push(g[i]);
            trace.u_g[i].push(u_g[i]);
        }
        for i in 0..pl.n {
            trace.x[i].push(self.x[i]);
        }
        for (column, u) in trace.u.iter_mut().zip(ctrl.input()) {
            column.push(*u);
        }
        if self.truth.is_some() {
            trace.w.resize_with(pl.m, Vec::new);
            for i in 0..pl.m {
                let w = self.disturbance(i);
                trace.w[i].push(w);
            }
        }
        trace.dsm.push(record.dsm);
        trace.v.push(record.v);
        trace.task_barrier.push(record.barrier);
        trace.governor_clearance.push(record.governor_clearance);
        trace.slack.push(record.slack);
        trace.qp_status.push(record.status);
        trace.active_tasks.push(record.active);
        Some(record)
    }

    /// The plant state x.
    pub fn state(&self) -> &[f64] {
        &self.x
    }

    /// The governor g.
    pub fn governor(&self) -> &[f64] {
        self.ctrl.governor()
    }

    /// The agent input u of the last [`Simulator::step`].
    pub fn input(&self) -> &[f64] {
        self.ctrl.input()
    }

    /// The controller the run steps.
    pub fn controller(&self) -> &Controller<'a> {
        &self.ctrl
    }

    /// The governor QP of the last [`Simulator::step`] and its solution (active set and
    /// multipliers; the tuner differentiates its KKT system).
    pub fn qp(&self) -> (&QpProblem, &QpSolution) {
        self.ctrl.qp()
    }

    /// Where each general row of the last QP came from: the obstacle's index, or [`TASK_ROW`]
    /// (obstacle rows the governor's box already implies are left out of the QP).
    pub fn row_origin(&self) -> &[usize] {
        self.ctrl.row_origin()
    }

    /// Which task barriers were active at the last [`Simulator::step`].
    pub fn task_active(&self) -> &[bool] {
        self.ctrl.active()
    }

    /// The governor direction u_g of the last [`Simulator::step`].
    pub fn direction(&self) -> &[f64] {
        self.ctrl.direction()
    }

    /// Moves to the next sample: `x_{k+1} = Φ x_k + Γ g_k` (exact, g held over the step: the
    /// controller's own prediction; a perturbed run: by its [`Truth`]) and the governor
    /// `g_{k+1}` that the last [`Simulator::step`]'s safe step accepted.
    pub fn advance(&mut self) {
        if let Some(truth) = self.truth {
            // The true plant moves, not the model's prediction (which the safe step used).
            let g = self.ctrl.governor();
            matvec(&truth.phi, &self.x, &mut self.x_next);
            matvec_add(&truth.gamma, g, &mut self.x_next);
            let m = self.prog.plant.m;
            let start = (self.k * m).min(truth.w.len());
            let w = &truth.w[start..(start + m).min(truth.w.len())];
            if w.len() == m {
                matvec_add(&truth.gamma_w, w, &mut self.x_next);
            }
        } else {
            self.x_next.copy_from_slice(self.ctrl.predicted_state());
        }
        self.k += 1;
        std::mem::swap(&mut self.x, &mut self.x_next);
        self.ctrl.commit();
    }

    /// The predicted next state `x_{k+1}` and the accepted `g_{k+1}` of the last
    /// [`Simulator::step`].
    pub fn next(&self) -> (&[f64], &[f64]) {
        (self.ctrl.predicted_state(), self.ctrl.next_governor())
    }
}
