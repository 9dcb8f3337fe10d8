//! The HOCBF baseline's configuration (Xiao & Belta; docs/method.md#hocbf-baseline): the agent's own QP with
//! high-order barriers, no governor.
//!
//! # What is supported
//! Plants whose input drives the end of an integrator chain per output axis: `double_integrator`
//! (relative degree r = 2) and `integrator_chain` of order r (1 ≤ r ≤ 8). The state is
//! `[y; ẏ; …; y^(r−1)]` and `y^(r) = u`. `linear` and `quadrotor` plants are rejected (E0413): a
//! general `(A, B, C)` needs a relative-degree analysis per barrier and the quadrotor's input is
//! thrust and moments, not the reference model's acceleration.
//!
//! # The construction
//! For a barrier b(y, t) (an obstacle's signed distance, or the smooth minimum of the active task
//! barriers `h_i(y) − γ_i(t)`), with linear class-K functions,
//! `ψ₀ = b`, `ψ_i = ψ̇_{i−1} + α_i ψ_{i−1}`, so `ψ_r = Π_i (d/dt + α_i) b = Σ_k e_{r−k}(α) b^{(k)}`,
//! affine in u through `b^{(r)} = ∇_y b · u + (terms without u)`. The derivatives `b^{(k)}` along
//! the chain are computed exactly by truncated Taylor arithmetic ([`Jet`]) on
//! `y(t + τ) = Σ_k y^(k) τ^k / k!`, which applies the chain rule to every order at once. Signed
//! distances are smooth away from kinks; at each point the locally active piece is used
//! ([`Piece`], chosen by [`crate::geometry::Shape::piece`]): a ball, a box corner/edge or a
//! polygon vertex is a Euclidean norm (its Hessian is `(I − nnᵀ)/‖p − c‖` on the active axes), a
//! box face or polygon edge is affine.
//! With only `alpha1` and `alpha2` in the language, a chain of order r > 2 uses
//! `α₃ = … = α_r = α₂`; order 1 uses `α₁` only.
//!
//! # Smooth funnels
//! ψ_r contains `γ^{(r)}`, so γ must be C^{r−1}: the piecewise-linear γ of the ERG has a kink at
//! its rise start and at t*. The HOCBF uses the same γ₀, γ∞, rise start and t*, with the linear
//! ramp replaced by the smoothstep polynomial of order r − 1 (`S(s) = 3s² − 2s³` for r = 2),
//! which has the same end values and zero derivatives up to order r − 1 at both ends.

// Jets and chain orders are indexed arithmetic; index loops read like the formulas.
#![allow(clippy::needless_range_loop)]

use serde::Serialize;

use super::program::{Atom, Funnel, ObstacleBarrier, Program, StateFunction, TaskBarrier};
use super::{to_matrix, CompileError, CompileWarning};
use crate::check::typed::{Hocbf, Matrix, Mission, Solver};
use crate::geometry::Piece;
use crate::linalg;
use crate::smooth;
use crate::span::Span;

pub use crate::jet::{Jet, MAX_ORDER};

/// The rule for γ stated in the compiled output.
pub const FUNNEL_RULE: &str = "HOCBF funnels: the ERG's gamma0, gamma_inf, rise start and t* with the linear ramp replaced by the \
smoothstep S of order r - 1 (gamma = gamma0 + (gamma_inf - gamma0) S((t - rise)/(t* - rise)), S(s) = 3s^2 - 2s^3 for r = 2), so gamma \
is C^(r-1) as psi_r needs; S(0) = 0, S(1) = 1, S(1/2) = 1/2.";

/// What the HOCBF supports, stated in the compiled output.
pub const SUPPORTED: &str =
    "double_integrator (r = 2) and integrator_chain (order r <= 8); psi_0 = b, psi_i = d/dt psi_(i-1) + alpha_i psi_(i-1); \
alpha_i = alpha2 for i > 2; obstacles hard, the task (smooth-min of the active task barriers) with slack; derivatives of b by exact \
truncated Taylor arithmetic on the locally smooth piece of each signed distance.";

/// The compiled HOCBF controller.
#[derive(Clone, Debug, Serialize)]
pub struct HocbfProgram {
    /// Relative degree r of every position barrier (the chain order).
    pub order: usize,
    /// α₁ … α_r.
    pub alphas: Vec<f64>,
    /// The agent input bound `|u_i| ≤ u_max` (None: unbounded).
    pub u_max: Option<f64>,
    /// Where `u_max` comes from: `hocbf`, `plant` or `none`.
    pub u_max_source: String,
    /// ρ of the task slack (the governor's, so both controllers relax the task alike).
    pub slack_weight: f64,
    /// The QP solver (the governor's).
    pub solver: Solver,
    /// One smooth funnel per task of [`Program::tasks`], in the same order.
    pub funnels: Vec<SmoothFunnel>,
    /// [`FUNNEL_RULE`].
    pub funnel_rule: String,
    /// [`SUPPORTED`].
    pub supported: String,
    /// Φ = e^{A dt} of the open-loop plant (n × n).
    pub phi: Matrix,
    /// Γ (n × m): x_{k+1} = Φ x_k + Γ u_k, exact with u held over the step.
    pub gamma: Matrix,
    /// ψ₀ … ψ_{r−1} of every barrier at (x₀, t = 0); all should be ≥ 0.
    pub start: Vec<StartPsi>,
}

/// The values ψ₀ … ψ_{r−1} of one barrier at the start.
#[derive(Clone, Debug, Serialize)]
pub struct StartPsi {
    /// The obstacle's name, or `task`.
    pub barrier: String,
    /// ψ₀ … ψ_{r−1}.
    pub psi: Vec<f64>,
    /// Where the barrier comes from.
    pub origin: Span,
}

/// A C^{r−1} funnel: `γ₀` until `rise_start`, `γ₀ + (γ∞ − γ₀) S(s)` with
/// `s = (t − rise_start)/(t* − rise_start)` on the rise, then `γ∞`. It has the ends and times
/// of the ERG's funnel; an ERG funnel that rises along a profile (its knots are only C⁰) is
/// smoothed as the linear rise between the same ends (docs/method.md#hocbf-baseline).
#[derive(Clone, Debug, Serialize)]
pub struct SmoothFunnel {
    /// The ERG funnel it smooths (same ends and times).
    pub linear: Funnel,
    /// Coefficients of S(s), ascending powers.
    pub smoothstep: Vec<f64>,
}

fn binomial(n: usize, k: usize) -> f64 {
    if k > n {
        return 0.0;
    }
    (0..k).fold(1.0, |acc, i| acc * (n - i) as f64 / (i + 1) as f64)
}

/// The smoothstep of order `n` (C^n): `S(s) = Σ_{k=0}^{n} C(n+k,k) C(2n+1,n−k) (−1)^k s^{n+k+1}`,
/// as ascending coefficients. Order 0 is `s`.
pub fn smoothstep(n: usize) -> Vec<f64> {
    let mut c = vec![0.0; 2 * n + 2];
    for k in 0..=n {
        let sign = if k % 2 == 0 { 1.0 } else { -1.0 };
        c[n + k + 1] = sign * binomial(n + k, k) * binomial(2 * n + 1, n - k);
    }
    c
}

impl SmoothFunnel {
    /// The funnel of order r (C^{r−1}) between the ends of `funnel` (its profile, if any, is
    /// not used).
    pub fn new(funnel: &Funnel, order: usize) -> Self {
        let linear = Funnel::linear(funnel.gamma0, funnel.gamma_inf, funnel.rise_start, funnel.t_star);
        SmoothFunnel { linear, smoothstep: smoothstep(order.saturating_sub(1)) }
    }

    /// γ(t + τ) as a jet of degree `d` in τ (right derivatives at the breakpoints, as
    /// [`Funnel::gamma_dot`]).
    pub fn jet(&self, t: f64, d: usize) -> Jet {
        let f = &self.linear;
        if f.t_star <= f.rise_start {
            return Jet::constant(f.gamma_inf, d);
        }
        if t < f.rise_start {
            return Jet::constant(f.gamma0, d);
        }
        if t >= f.t_star {
            return Jet::constant(f.gamma_inf, d);
        }
        let span = f.t_star - f.rise_start;
        let s0 = (t - f.rise_start) / span;
        let mut out = Jet::constant(0.0, d);
        // S(s0 + τ/T) = Σ_k τ^k / T^k Σ_j S_j C(j, k) s0^{j−k}.
        for k in 0..=d {
            let mut sum = 0.0;
            for (j, sj) in self.smoothstep.iter().enumerate().skip(k) {
                sum += sj * binomial(j, k) * s0.powi((j - k) as i32);
            }
            out.c[k] = (f.gamma_inf - f.gamma0) * sum / span.powi(k as i32);
        }
        out.c[0] += f.gamma0;
        out
    }

    /// γ(t).
    pub fn gamma(&self, t: f64) -> f64 {
        self.jet(t, 0).c[0]
    }
}

impl Piece {
    /// The piece along the position jets `pos` (one per axis).
    pub fn jet(&self, pos: &[Jet]) -> Jet {
        let d = pos[0].d;
        match self {
            Piece::Linear { normal, offset } => {
                let mut out = Jet::constant(*offset, d);
                for (p, n) in pos.iter().zip(normal) {
                    out = out.add_scaled(p, *n);
                }
                out
            }
            Piece::Norm { center, mask, radius } => {
                let mut sq = Jet::constant(0.0, d);
                for (i, p) in pos.iter().enumerate() {
                    if mask[i] {
                        let e = p.add_scaled(&Jet::constant(center[i], d), -1.0);
                        sq = sq.add_scaled(&e.mul(&e), 1.0);
                    }
                }
                if sq.c[0] <= 1e-24 {
                    // At the centre the distance has no derivative; use the gradient-zero
                    // convention of `Shape::signed_distance_grad`.
                    return Jet::constant(sq.c[0].max(0.0).sqrt() - radius, d);
                }
                let mut out = sq.sqrt();
                out.c[0] -= radius;
                out
            }
        }
    }
}

fn atom_jet(a: &Atom, pos: &[Jet], y: &[f64]) -> Jet {
    match a {
        Atom::Affine { coefficients, constant, .. } => {
            let mut out = Jet::constant(*constant, pos[0].d);
            for (p, c) in pos.iter().zip(coefficients) {
                out = out.add_scaled(p, *c);
            }
            out
        }
        Atom::Region { shape, negated, .. } => {
            let j = shape.piece(y).jet(pos);
            if *negated {
                j
            } else {
                j.scale(-1.0)
            }
        }
    }
}

/// h(y(t + τ)) of a state function along the position jets; `y` is the current position (it
/// selects each signed distance's active piece). The atoms' jets go to `atoms` (cleared first;
/// it allocates only when it must grow beyond its capacity).
pub fn state_jet(h: &StateFunction, pos: &[Jet], y: &[f64], atoms: &mut Vec<Jet>) -> Jet {
    atoms.clear();
    atoms.extend(h.atoms.iter().map(|a| atom_jet(a, pos, y)));
    smooth::jet(atoms, h.eta).unwrap_or_else(|| Jet::constant(f64::INFINITY, pos[0].d))
}

/// Reusable buffers for the jets of one HOCBF step, so that the closed loop allocates nothing
/// per step: one jet per task and one per atom of the largest state formula.
#[derive(Clone, Debug, Default)]
pub struct JetScratch {
    /// One jet per active task.
    pub tasks: Vec<Jet>,
    /// One jet per atom of a state formula.
    pub atoms: Vec<Jet>,
}

impl JetScratch {
    /// Buffers large enough for every step of `program`.
    pub fn for_program(program: &Program) -> JetScratch {
        let atoms = program.tasks.iter().map(|t| t.h.atoms.len()).max().unwrap_or(0);
        JetScratch { tasks: Vec::with_capacity(program.tasks.len()), atoms: Vec::with_capacity(atoms) }
    }
}

/// The position jets `y_i(τ) = Σ_{k<r} x_{k·p+i} τ^k/k!` of an integrator chain of order
/// `order` with `p` axes and state `x`, of degree `d`, plus `dir·τ` when `dir` is given.
pub fn position_jets(order: usize, p: usize, x: &[f64], d: usize, dir: Option<&[f64]>) -> Vec<Jet> {
    let mut out = vec![Jet::constant(0.0, d); p];
    position_jets_into(order, x, d, dir, &mut out);
    out
}

/// [`position_jets`] into `out` (one jet per axis, `p = out.len()`).
pub fn position_jets_into(order: usize, x: &[f64], d: usize, dir: Option<&[f64]>, out: &mut [Jet]) {
    let p = out.len();
    for (i, j) in out.iter_mut().enumerate() {
        *j = Jet::constant(x[i], d);
        let mut fact = 1.0;
        for k in 1..order.min(d + 1) {
            fact *= k as f64;
            j.c[k] = x[k * p + i] / fact;
        }
        if let Some(dir) = dir {
            if d >= 1 {
                j.c[1] += dir[i];
            }
        }
    }
}

/// `ψ_i = ψ̇_{i−1} + α_i ψ_{i−1}` from the derivatives `b, ḃ, …, b^(r)` (r = α.len()):
/// returns ψ₀ … ψ_r.
pub fn psi_chain(derivatives: &[f64], alphas: &[f64]) -> Vec<f64> {
    let mut d: Vec<f64> = derivatives.to_vec();
    let mut psi = vec![0.0; alphas.len() + 1];
    psi_chain_into(&mut d, alphas, &mut psi);
    psi
}

/// [`psi_chain`] in place: `derivatives` (length ≥ r + 1) is overwritten, ψ₀ … ψ_r go to `psi`
/// (length ≥ r + 1).
pub fn psi_chain_into(derivatives: &mut [f64], alphas: &[f64], psi: &mut [f64]) {
    psi[0] = derivatives[0];
    let mut len = derivatives.len();
    for (i, a) in alphas.iter().enumerate() {
        for k in 0..len - 1 {
            derivatives[k] = derivatives[k + 1] + a * derivatives[k];
        }
        len -= 1;
        psi[i + 1] = derivatives[0];
    }
}

/// The smooth minimum of the active task barriers `h_i(y(t+τ)) − γ_i(t+τ)` (time frozen when
/// `time_moves` is false); None when no task is active. The jets go to `scratch` (no
/// allocation once it is [`JetScratch::for_program`]).
#[allow(clippy::too_many_arguments)]
pub fn task_jet(
    scratch: &mut JetScratch,
    tasks: &[TaskBarrier],
    funnels: &[SmoothFunnel],
    active: &[bool],
    eta: f64,
    pos: &[Jet],
    y: &[f64],
    t: f64,
    time_moves: bool,
) -> Option<Jet> {
    let d = pos[0].d;
    let JetScratch { tasks: jets, atoms } = scratch;
    jets.clear();
    for ((task, f), a) in tasks.iter().zip(funnels).zip(active) {
        if !*a {
            continue;
        }
        let gamma = if time_moves { f.jet(t, d) } else { Jet::constant(f.gamma(t), d) };
        jets.push(state_jet(&task.h, pos, y, atoms).add_scaled(&gamma, -1.0));
    }
    smooth::jet(jets, eta)
}

/// b(y, t) = sd(y) − inflation of an obstacle along the position jets.
pub fn obstacle_jet(ob: &ObstacleBarrier, pos: &[Jet], y: &[f64]) -> Jet {
    let mut j = ob.shape.piece(y).jet(pos);
    j.c[0] -= ob.inflation;
    j
}

/// The HOCBF settings for `mission`: its `hocbf` block, or the defaults (α₁ = α₂ = 1, the
/// plant's `u_max`) when `--controller hocbf` asks for a file without one.
pub fn settings(mission: &Mission) -> Option<Hocbf> {
    let plant = mission.plant.as_ref()?;
    Some(mission.hocbf.clone().unwrap_or(Hocbf { alpha1: 1.0, alpha2: 1.0, u_max: None, span: plant.span }))
}

/// Compiles the HOCBF controller for a compiled `program` of `mission`, with the start check.
pub fn compile_hocbf(mission: &Mission, program: &Program, warnings: &mut Vec<CompileWarning>) -> Result<HocbfProgram, CompileError> {
    let no_plant = || CompileError::NoPlant { span: mission.formulas.node(mission.spec).span };
    let plant = mission.plant.as_ref().ok_or_else(no_plant)?;
    let order =
        plant.kind.hocbf_order().ok_or_else(|| CompileError::HocbfUnsupportedPlant { span: plant.span, kind: plant.kind.name().into() })?;
    let set = settings(mission).ok_or_else(no_plant)?;
    let alphas: Vec<f64> = (1..=order).map(|i| if i == 1 { set.alpha1 } else { set.alpha2 }).collect();
    let (u_max, u_max_source) = match (set.u_max, plant.u_max) {
        (Some(u), _) => (Some(u), "hocbf"),
        (None, Some(u)) => (Some(u), "plant"),
        (None, None) => {
            warnings.push(CompileWarning::HocbfUnbounded { span: plant.span });
            (None, "none")
        }
    };
    let pl = &program.plant;
    let la = |e: linalg::LinalgError| CompileError::Linalg { span: plant.span, reason: format!("{e:?}") };
    let (phi, gamma) = linalg::zoh(&pl.a.to_dmatrix(), &pl.b.to_dmatrix(), program.simulate.dt).map_err(la)?;
    let funnels: Vec<SmoothFunnel> = program.tasks.iter().map(|t| SmoothFunnel::new(&t.funnel, order)).collect();

    // The start check: ψ₀ … ψ_{r−1} ≥ 0 at (x₀, 0) for every barrier.
    let p = pl.p;
    let x0 = &pl.x0;
    let y0: Vec<f64> = x0[..p].to_vec();
    let pos = position_jets(order, p, x0, order, None);
    let mut start = Vec::new();
    let mut derivs = vec![0.0; order + 1];
    for ob in &program.obstacles {
        obstacle_jet(ob, &pos, &y0).derivatives(&mut derivs);
        let psi = psi_chain(&derivs, &alphas);
        start.push(StartPsi { barrier: ob.name.clone(), psi: psi[..order].to_vec(), origin: ob.origin });
    }
    let mut switch = super::TaskSwitch::new(&program.tasks);
    switch.update(&program.tasks, 0.0, &y0);
    if let Some(j) = task_jet(&mut JetScratch::default(), &program.tasks, &funnels, switch.active(), program.eta, &pos, &y0, 0.0, true) {
        j.derivatives(&mut derivs);
        let psi = psi_chain(&derivs, &alphas);
        let origin = program.tasks.first().map_or(set.span, |t| t.origin);
        start.push(StartPsi { barrier: "task".into(), psi: psi[..order].to_vec(), origin });
    }
    for s in &start {
        if let Some((i, v)) = s.psi.iter().enumerate().find(|(_, v)| v.is_nan() || **v < 0.0) {
            warnings.push(CompileWarning::HocbfStartOutside { span: s.origin, barrier: s.barrier.clone(), index: i, value: *v });
        }
    }
    Ok(HocbfProgram {
        order,
        alphas,
        u_max,
        u_max_source: u_max_source.into(),
        slack_weight: mission.governor.slack_weight,
        solver: mission.governor.solver,
        funnels,
        funnel_rule: FUNNEL_RULE.into(),
        supported: SUPPORTED.into(),
        phi: to_matrix(&phi),
        gamma: to_matrix(&gamma),
        start,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Shape;

    fn circle(c: [f64; 2], r: f64) -> Shape {
        Shape::Ball { center: c.to_vec(), radius: r }
    }

    #[test]
    fn smoothstep_ends_and_smoothness() {
        assert_eq!(smoothstep(0), vec![0.0, 1.0]);
        assert_eq!(smoothstep(1), vec![0.0, 0.0, 3.0, -2.0]);
        for n in 0..5 {
            let s = smoothstep(n);
            let at = |x: f64| s.iter().enumerate().map(|(k, c)| c * x.powi(k as i32)).sum::<f64>();
            assert!((at(0.0)).abs() < 1e-12 && (at(1.0) - 1.0).abs() < 1e-12 && (at(0.5) - 0.5).abs() < 1e-12, "n = {n}");
        }
        // C¹ at both ends for r = 2: the jet's first derivative vanishes at the breakpoints.
        let f = SmoothFunnel::new(&Funnel::linear(-1.0, 0.5, 2.0, 7.0), 2);
        assert!(f.jet(2.0, 2).c[1].abs() < 1e-12);
        assert!(f.jet(7.0 - 1e-9, 2).c[1].abs() < 1e-8);
        assert!((f.gamma(4.5) - (-0.25)).abs() < 1e-12);
        assert!((f.gamma(7.0) - 0.5).abs() < 1e-12 && (f.gamma(0.0) + 1.0).abs() < 1e-12);
    }

    #[test]
    fn funnel_jet_matches_finite_differences() {
        let f = SmoothFunnel::new(&Funnel::linear(-1.0, 0.5, 2.0, 7.0), 3);
        let t = 3.3;
        let j = f.jet(t, 3);
        let mut d = [0.0; 4];
        j.derivatives(&mut d);
        let e = 1e-4;
        let fd1 = (f.gamma(t + e) - f.gamma(t - e)) / (2.0 * e);
        let fd2 = (f.gamma(t + e) - 2.0 * f.gamma(t) + f.gamma(t - e)) / (e * e);
        assert!((d[1] - fd1).abs() < 1e-7, "{} vs {fd1}", d[1]);
        assert!((d[2] - fd2).abs() < 1e-4, "{} vs {fd2}", d[2]);
    }

    #[test]
    fn circle_hessian_is_closed_form() {
        // d²/dτ² ‖p + vτ − c‖ at τ = 0 is vᵀ (I − nnᵀ) v / ‖p − c‖.
        let shape = circle([1.0, 2.0], 0.5);
        let p = [2.3, 1.1];
        let v = [0.7, -1.9];
        let x = [p[0], p[1], v[0], v[1]];
        let pos = position_jets(2, 2, &x, 2, None);
        let mut d = [0.0; 3];
        shape.piece(&p).jet(&pos).derivatives(&mut d);
        let (dx, dy) = (p[0] - 1.0, p[1] - 2.0);
        let r = (dx * dx + dy * dy).sqrt();
        let n = [dx / r, dy / r];
        let vn = v[0] * n[0] + v[1] * n[1];
        let want = (v[0] * v[0] + v[1] * v[1] - vn * vn) / r;
        assert!((d[0] - (r - 0.5)).abs() < 1e-12);
        assert!((d[1] - vn).abs() < 1e-12);
        assert!((d[2] - want).abs() < 1e-12, "{} vs {want}", d[2]);
    }

    #[test]
    fn pieces_reproduce_signed_distance_and_gradient() {
        let shapes = [
            circle([0.0, 0.0], 1.0),
            Shape::Box { lo: vec![-1.0, -0.5], hi: vec![2.0, 1.0] },
            Shape::Polygon { vertices: vec![[0.0, 0.0], [2.0, 0.0], [1.0, 1.5]] },
        ];
        let mut seed = 12345u64;
        let mut rand = || {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 53) as f64) * 8.0 - 4.0
        };
        for shape in &shapes {
            for _ in 0..500 {
                let p = [rand(), rand()];
                let mut grad = [0.0; 2];
                let sd = shape.signed_distance_grad(&p, Some(&mut grad));
                let pc = shape.piece(&p);
                for (axis, g) in grad.iter().enumerate() {
                    let mut dir = [0.0; 2];
                    dir[axis] = 1.0;
                    let pos = position_jets(1, 2, &p, 1, Some(&dir));
                    let j = pc.jet(&pos);
                    assert!((j.c[0] - sd).abs() < 1e-12, "{shape:?} at {p:?}: {} vs {sd}", j.c[0]);
                    assert!((j.c[1] - g).abs() < 1e-9, "{shape:?} at {p:?}: axis {axis} {} vs {g}", j.c[1]);
                }
            }
        }
    }

    #[test]
    fn psi_chain_is_the_product_of_linear_operators() {
        // (D + a1)(D + a2) b = b'' + (a1 + a2) b' + a1 a2 b.
        let psi = psi_chain(&[2.0, -1.0, 0.5], &[1.5, 4.0]);
        assert_eq!(psi.len(), 3);
        assert!((psi[1] - (-1.0 + 1.5 * 2.0)).abs() < 1e-12);
        assert!((psi[2] - (0.5 - 5.5 + 6.0 * 2.0)).abs() < 1e-12);
    }

    #[test]
    fn jet_elementary_functions() {
        // f(τ) = 1 + 2τ + 3τ²: compare exp, ln, sqrt with finite differences of the functions.
        let mut a = Jet::constant(1.0, 3);
        a.c[1] = 2.0;
        a.c[2] = 3.0;
        let f = |t: f64| 1.0 + 2.0 * t + 3.0 * t * t;
        let check = |j: Jet, g: &dyn Fn(f64) -> f64| {
            let e = 1e-3;
            let d1 = (g(1e-5) - g(-1e-5)) / 2e-5;
            let d2 = (g(e) - 2.0 * g(0.0) + g(-e)) / (e * e);
            assert!((j.c[0] - g(0.0)).abs() < 1e-12);
            assert!((j.c[1] - d1).abs() < 1e-5, "{} vs {d1}", j.c[1]);
            assert!((2.0 * j.c[2] - d2).abs() < 1e-4, "{} vs {d2}", 2.0 * j.c[2]);
        };
        check(a.exp(), &|t| f(t).exp());
        check(a.ln(), &|t| f(t).ln());
        check(a.sqrt(), &|t| f(t).sqrt());
        check(a.mul(&a), &|t| f(t) * f(t));
    }
}
