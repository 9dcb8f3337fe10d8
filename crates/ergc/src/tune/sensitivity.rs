//! Forward sensitivities `S_x = ∂x/∂θ`, `S_g = ∂g/∂θ` of the ERG closed loop, propagated step by
//! step alongside the product's own [`Simulator`] (so the trajectory differentiated is exactly the
//! one `ergc simulate` computes).
//!
//! At step k, with `e = x − Mx g`:
//!
//! - `∂V = 2 (P e)ᵀ ∂e + eᵀ ∂P e`, `∂e = S_x − Mx S_g`;
//! - `∂sd_j = ∇sd_jᵀ S_g`, `∂∇sd_j = ∇²sd_j S_g` for every obstacle;
//! - Δ: the derivative of the branch that attains the minimum (`max(d_s, 0)² − κV` or an input
//!   term), with `∂ max(d_s, 0) = 0` when `d_s ≤ 0`;
//! - the task barrier's smooth minimum `B`, its gradient and `∂_t B` through the softmax weights
//!   and the Hessians of the predicates (tasks are active or dropped as in the run: a drop at
//!   satisfaction is a discrete event, held fixed);
//! - the governor QP through its KKT conditions on the solver's final working set (rows and box
//!   bounds): `∂H z + H ∂z + ∂q = Σ ∂λ_i a_i + Σ λ_i ∂a_i` on the free variables, `a_iᵀ ∂z +
//!   ∂a_iᵀ z = ∂b_i` on active rows, `∂z_j = 0` on active bounds. A weakly active constraint in the
//!   working set is kept as an equality (the one-sided derivative of that active set); when the
//!   active set changes between steps the new set is used from that step on. A failed QP holds g
//!   (`u_g = 0`, `∂u_g = 0`);
//! - `S_x ← Φ S_x + ∂Φ x + Γ S_g + ∂Γ g`, `S_g ← S_g + dt k_g (∂Δ⁺ u_g + Δ⁺ ∂u_g)` with
//!   `∂Δ⁺ = ∂Δ` when Δ > 0, else 0.
//!
//! The loss `L = Σ_{t_k ≤ t_a} ‖C x_k − g_k‖² dt` and its gradient are accumulated per sample, so
//! one pass serves any `t_a`.

// Index loops over several row-major arrays at once read better than zipped iterators here.
#![allow(clippy::needless_range_loop)]

use crate::compile::Program;
use crate::sim::erg::{Simulator, TASK_ROW};
use crate::sim::trace::Trace;
use crate::time::tolerance;

use super::hessian::{signed_distance_hessian, state_function_derivatives, MAX_P};
use super::plant::PlantDerivative;
use crate::smooth::SmoothMin;

/// One run with its sensitivities.
#[derive(Clone, Debug)]
pub struct SensitivityRun {
    /// The product's trace of the run.
    pub trace: Trace,
    /// `Σ_{j ≤ k} ‖C x_j − g_j‖² dt`, per sample k.
    pub loss_cumulative: Vec<f64>,
    /// Its gradient per sample, row-major `samples × |θ|`.
    pub gradient_cumulative: Vec<f64>,
    /// `∂Δ_k/∂θ`, row-major `samples × |θ|`.
    pub dsm_gradient: Vec<f64>,
    /// Number of parameters.
    pub parameters: usize,
}

impl SensitivityRun {
    /// The index of the last sample with `t_k ≤ t_a` (`None` for the whole run).
    pub fn last_index(&self, t_a: Option<f64>) -> usize {
        let n = self.loss_cumulative.len();
        match t_a {
            None => n.saturating_sub(1),
            Some(t) => self.trace.t.iter().rposition(|tk| *tk <= t + tolerance(t)).unwrap_or(0).min(n.saturating_sub(1)),
        }
    }

    /// The loss with the sum cut at `t_a`.
    pub fn loss(&self, t_a: Option<f64>) -> f64 {
        self.loss_cumulative.get(self.last_index(t_a)).copied().unwrap_or(0.0)
    }

    /// The gradient of [`SensitivityRun::loss`].
    pub fn gradient(&self, t_a: Option<f64>) -> Vec<f64> {
        let k = self.last_index(t_a);
        let q = self.parameters;
        if self.loss_cumulative.is_empty() {
            return vec![0.0; q];
        }
        self.gradient_cumulative[k * q..(k + 1) * q].to_vec()
    }
}

/// The loss of a plain trace, `Σ_{t_k ≤ t_a} ‖C x_k − g_k‖² dt` (what finite differences use).
pub fn trace_loss(program: &Program, trace: &Trace, t_a: Option<f64>) -> f64 {
    let pl = &program.plant;
    let dt = program.simulate.dt;
    let mut loss = 0.0;
    for k in 0..trace.t.len() {
        if let Some(ta) = t_a {
            if trace.t[k] > ta + tolerance(ta) {
                break;
            }
        }
        for i in 0..pl.p {
            let y: f64 = (0..pl.n).map(|j| pl.c.data[i * pl.n + j] * trace.x[j][k]).sum();
            let r = y - trace.g[i][k];
            loss += r * r * dt;
        }
    }
    loss
}

/// `out (r × q) = M (r × c) · S (c × q)`, all row-major.
fn mat_mul(m: &[f64], r: usize, c: usize, s: &[f64], q: usize, out: &mut [f64]) {
    for i in 0..r {
        for l in 0..q {
            let mut acc = 0.0;
            for j in 0..c {
                acc += m[i * c + j] * s[j * q + l];
            }
            out[i * q + l] = acc;
        }
    }
}

/// Solves `M X = R` in place (M is `n × n`, R is `n × q`, row-major) by Gaussian elimination
/// with partial pivoting. Returns false if M is singular to working precision.
fn solve_in_place(m: &mut [f64], n: usize, rhs: &mut [f64], q: usize) -> bool {
    let scale = m[..n * n].iter().fold(0.0f64, |a, v| a.max(v.abs())).max(1e-300);
    for col in 0..n {
        let mut piv = col;
        for r in col + 1..n {
            if m[r * n + col].abs() > m[piv * n + col].abs() {
                piv = r;
            }
        }
        if m[piv * n + col].abs() <= 1e-14 * scale {
            return false;
        }
        if piv != col {
            for j in 0..n {
                m.swap(col * n + j, piv * n + j);
            }
            for j in 0..q {
                rhs.swap(col * q + j, piv * q + j);
            }
        }
        let d = m[col * n + col];
        for r in col + 1..n {
            let f = m[r * n + col] / d;
            if f == 0.0 {
                continue;
            }
            for j in col..n {
                m[r * n + j] -= f * m[col * n + j];
            }
            for j in 0..q {
                rhs[r * q + j] -= f * rhs[col * q + j];
            }
        }
    }
    for col in (0..n).rev() {
        let d = m[col * n + col];
        for j in 0..q {
            let mut v = rhs[col * q + j];
            for k in col + 1..n {
                v -= m[col * n + k] * rhs[k * q + j];
            }
            rhs[col * q + j] = v / d;
        }
    }
    true
}

/// Preallocated sensitivity state and scratch.
struct Sensitivity<'a> {
    prog: &'a Program,
    derivs: &'a [PlantDerivative],
    q: usize,
    /// S_x (n × q), S_g (p × q).
    sx: Vec<f64>,
    sg: Vec<f64>,
    sx_next: Vec<f64>,
    /// ∂P e per parameter is formed on the fly; these are the flattened ∂Φ, ∂Γ, ∂P.
    dphi: Vec<Vec<f64>>,
    dgamma: Vec<Vec<f64>>,
    dp: Vec<Vec<f64>>,
    se: Vec<f64>,
    tmp: Vec<f64>,
    obstacle_grad: Vec<f64>,
    obstacle_hess: Vec<f64>,
    obstacle_sd: Vec<f64>,
    kkt: Vec<f64>,
    kkt_rhs: Vec<f64>,
    dz: Vec<f64>,
    /// ∂a_i (rows × nz × q) and ∂b_i (rows × q) of the QP rows.
    da: Vec<f64>,
    db: Vec<f64>,
    e: Vec<f64>,
    pe: Vec<f64>,
    dv: Vec<f64>,
    dds: Vec<f64>,
    dgrad_ds: Vec<f64>,
    task_b: Vec<f64>,
    /// Per task: the effective γ̇ of the simulator (γ̇ − λLω + λ̇Lτ) and its derivative.
    task_gdot: Vec<f64>,
    task_dgdot: Vec<f64>,
    /// The agent tube (docs/method.md#agent-level-task-barriers): ∂τ (q), ζ (p), ∂ζ (p × q),
    /// ∂ω (q), Q_V e (n).
    dtau: Vec<f64>,
    zeta: Vec<f64>,
    dzeta: Vec<f64>,
    domega: Vec<f64>,
    qe: Vec<f64>,
    task_w: Vec<f64>,
    task_grad: Vec<f64>,
    task_hess: Vec<f64>,
    task_db: Vec<f64>,
    d_b: Vec<f64>,
    d_bdt: Vec<f64>,
    d_gradb: Vec<f64>,
    rhs_stat: Vec<f64>,
    /// g_nom(t), ġ_nom(t) of the program's guide.
    guide_g: Vec<f64>,
    guide_v: Vec<f64>,
}

impl<'a> Sensitivity<'a> {
    fn new(prog: &'a Program, derivs: &'a [PlantDerivative]) -> Self {
        let pl = &prog.plant;
        let (n, p, q) = (pl.n, pl.p, derivs.len());
        let flat = |m: &nalgebra::DMatrix<f64>| -> Vec<f64> {
            let mut v = Vec::with_capacity(m.len());
            for i in 0..m.nrows() {
                for j in 0..m.ncols() {
                    v.push(m[(i, j)]);
                }
            }
            v
        };
        let rows = prog.obstacles.len() + 1;
        let nz = p + 1;
        Sensitivity {
            prog,
            derivs,
            q,
            sx: vec![0.0; n * q],
            sg: vec![0.0; p * q],
            sx_next: vec![0.0; n * q],
            dphi: derivs.iter().map(|d| flat(&d.phi)).collect(),
            dgamma: derivs.iter().map(|d| flat(&d.gamma)).collect(),
            dp: derivs.iter().map(|d| flat(&d.p)).collect(),
            se: vec![0.0; n * q],
            tmp: vec![0.0; n.max(p) * q],
            obstacle_grad: vec![0.0; prog.obstacles.len() * p],
            obstacle_hess: vec![0.0; prog.obstacles.len() * p * p],
            obstacle_sd: vec![0.0; prog.obstacles.len()],
            kkt: vec![0.0; (nz + rows) * (nz + rows)],
            kkt_rhs: vec![0.0; (nz + rows) * q],
            dz: vec![0.0; nz * q],
            da: vec![0.0; rows * nz * q],
            db: vec![0.0; rows * q],
            e: vec![0.0; n],
            pe: vec![0.0; n],
            dv: vec![0.0; q],
            dds: vec![0.0; q],
            dgrad_ds: vec![0.0; p * q],
            task_b: vec![0.0; prog.tasks.len()],
            task_gdot: vec![0.0; prog.tasks.len()],
            task_dgdot: vec![0.0; prog.tasks.len() * q],
            dtau: vec![0.0; q],
            zeta: vec![0.0; p],
            dzeta: vec![0.0; p * q],
            domega: vec![0.0; q],
            qe: vec![0.0; n],
            task_w: vec![0.0; prog.tasks.len()],
            task_grad: vec![0.0; prog.tasks.len() * p],
            task_hess: vec![0.0; prog.tasks.len() * p * p],
            task_db: vec![0.0; prog.tasks.len() * q],
            d_b: vec![0.0; q],
            d_bdt: vec![0.0; q],
            d_gradb: vec![0.0; p * q],
            rhs_stat: vec![0.0; nz * q],
            guide_g: vec![0.0; pl.p],
            guide_v: vec![0.0; pl.p],
        }
    }

    /// Derivatives at the step just taken by `sim` (state `x`, `g` before it): returns ∂Δ into
    /// `ddsm` and leaves ∂u_g in `self.dz`.
    #[allow(clippy::too_many_arguments)]
    fn step(&mut self, sim: &Simulator, t: f64, x: &[f64], g: &[f64], dsm: f64, ddsm: &mut [f64]) {
        let prog = self.prog;
        let pl = &prog.plant;
        let gov = &prog.governor;
        let (n, p, q) = (pl.n, pl.p, self.q);
        let nz = p + 1;

        // e, ∂e, V, ∂V.
        for i in 0..n {
            self.e[i] = x[i] - (0..p).map(|j| pl.mx.data[i * p + j] * g[j]).sum::<f64>();
        }
        mat_mul(&pl.mx.data, n, p, &self.sg, q, &mut self.tmp[..n * q]);
        for i in 0..n * q {
            self.se[i] = self.sx[i] - self.tmp[i];
        }
        for i in 0..n {
            self.pe[i] = (0..n).map(|j| pl.p_matrix.data[i * n + j] * self.e[j]).sum();
        }
        let e = &self.e;
        let v: f64 = e.iter().zip(&self.pe).map(|(a, b)| a * b).sum();
        for l in 0..q {
            let mut acc = 0.0;
            for i in 0..n {
                acc += 2.0 * self.pe[i] * self.se[i * q + l];
                let dpe: f64 = (0..n).map(|j| self.dp[l][i * n + j] * e[j]).sum();
                acc += e[i] * dpe;
            }
            self.dv[l] = acc;
        }

        // Obstacles: sd_j, ∇sd_j, ∇²sd_j; the nearest gives d_s.
        let mut d_s = f64::INFINITY;
        let mut nearest = usize::MAX;
        for (j, ob) in prog.obstacles.iter().enumerate() {
            let grad = &mut self.obstacle_grad[j * p..(j + 1) * p];
            let sd = ob.shape.signed_distance_grad(g, Some(grad)) - ob.inflation;
            signed_distance_hessian(&ob.shape, g, &mut self.obstacle_hess[j * p * p..(j + 1) * p * p]);
            self.obstacle_sd[j] = sd;
            if sd < d_s {
                d_s = sd;
                nearest = j;
            }
        }
        let mut grad_ds = [0.0f64; MAX_P];
        self.dds.iter_mut().for_each(|v| *v = 0.0);
        self.dgrad_ds.iter_mut().for_each(|v| *v = 0.0);
        if nearest != usize::MAX {
            grad_ds[..p].copy_from_slice(&self.obstacle_grad[nearest * p..(nearest + 1) * p]);
            for l in 0..q {
                self.dds[l] = (0..p).map(|i| grad_ds[i] * self.sg[i * q + l]).sum();
            }
            let h = &self.obstacle_hess[nearest * p * p..(nearest + 1) * p * p];
            mat_mul(h, p, p, &self.sg, q, &mut self.dgrad_ds);
        }
        let (dds, dv) = (&self.dds, &self.dv);

        // Δ: the branch that attains the minimum.
        let mut best = f64::INFINITY;
        ddsm.iter_mut().for_each(|v| *v = 0.0);
        if d_s.is_finite() {
            // The signed square d_s|d_s| (docs/method.md#dynamic-safety-margin), derivative 2|d_s|·∂d_s.
            best = crate::sim::erg::signed_square(d_s) - pl.kappa * v;
            for l in 0..q {
                let dpos = 2.0 * d_s.abs() * dds[l];
                ddsm[l] = dpos - self.derivs[l].kappa * v - pl.kappa * dv[l];
            }
        }
        if let Some(u_max) = pl.u_max {
            for (r, ik) in pl.input_kappa.iter().enumerate() {
                let ubar: f64 = (0..p).map(|j| pl.mu.data[r * p + j] * g[j]).sum();
                let a = u_max - ubar.abs();
                // The family's smallest member (crate::sim::erg::input_energy): W_r0 = ik·P is
                // differentiated through P(θ); a further member W_rj through e(θ) and ∂W_rj
                // (super::plant::PlantDerivative::input_margin).
                let (energy, member) = family_member(pl, r, *ik * v, e);
                let term = crate::sim::erg::signed_square(a) - energy;
                if term < best {
                    best = term;
                    for l in 0..q {
                        let dubar: f64 = (0..p).map(|j| pl.mu.data[r * p + j] * self.sg[j * q + l]).sum();
                        let da = -ubar.signum() * dubar;
                        let denergy = match member {
                            None => self.derivs[l].input_kappa[r] * v + ik * dv[l],
                            Some(j) => {
                                // ∂(eᵀW e) = 2 (W e)ᵀ ∂e + eᵀ ∂W e.
                                // A member without ∂W (super::plant::binding_members left it
                                // out) is read only where e = 0, where eᵀ∂W e = 0; anywhere
                                // else NaN says the set was wrong.
                                let w = &pl.input_margin[r][j];
                                let dw = self.derivs[l].input_margin.get(r).and_then(|f| f.get(j)).and_then(Option::as_ref);
                                let mut acc = 0.0;
                                for i in 0..n {
                                    let we: f64 = (0..n).map(|m| w.data[i * n + m] * e[m]).sum();
                                    let dwe = match dw {
                                        _ if e[i] == 0.0 => 0.0,
                                        Some(dw) => e[i] * (0..n).map(|m| dw[(i, m)] * e[m]).sum::<f64>(),
                                        None => f64::NAN,
                                    };
                                    acc += 2.0 * we * self.se[i * q + l] + dwe;
                                }
                                acc
                            }
                        };
                        ddsm[l] = 2.0 * a.abs() * da - denergy;
                    }
                }
            }
        }
        if best == f64::INFINITY {
            ddsm.iter_mut().for_each(|v| *v = 0.0);
        }

        // The agent tube τ = √(κV + ε²) and its derivatives (as in the simulator):
        // ∂τ = (∂κ V + κ ∂V) / (2τ); ζ = (κ/τ) Mxᵀ P e, ∂ζ = (∂κ/τ − κ ∂τ/τ²) Mxᵀ P e +
        // (κ/τ) Mxᵀ (∂P e + P ∂e); ω = (κ/(2τ)) eᵀ Q_V e, ∂ω = (∂κ/(2τ) − κ ∂τ/(2τ²)) eᵀ Q_V e
        // + (κ/τ) (Q_V e)ᵀ ∂e (Q_V symmetric, independent of the tuned parameters: the tuner
        // refuses an optimized P).
        let tau = crate::compile::tube_radius(pl.kappa, v);
        let vpos = if v > 0.0 { 1.0 } else { 0.0 };
        let mxpe = |k: usize, pe: &[f64]| (0..n).map(|i| pl.mx.data[i * p + k] * pe[i]).sum::<f64>();
        for l in 0..q {
            self.dtau[l] = vpos * (self.derivs[l].kappa * v + pl.kappa * dv[l]) / (2.0 * tau);
        }
        for k in 0..p {
            self.zeta[k] = pl.kappa / tau * mxpe(k, &self.pe);
        }
        for i in 0..n {
            self.qe[i] = (0..n).map(|j| pl.q_v.data[i * n + j] * e[j]).sum();
        }
        let eqe: f64 = e.iter().zip(&self.qe).map(|(a, b)| a * b).sum();
        let omega = 0.5 * pl.kappa / tau * eqe;
        for l in 0..q {
            let (dk, dt) = (self.derivs[l].kappa, self.dtau[l]);
            // ∂(P e) = ∂P e + P ∂e, in tmp[..n].
            for i in 0..n {
                let dpe: f64 = (0..n).map(|j| self.dp[l][i * n + j] * e[j] + pl.p_matrix.data[i * n + j] * self.se[j * q + l]).sum();
                self.tmp[i] = dpe;
            }
            for k in 0..p {
                self.dzeta[k * q + l] =
                    (dk / tau - pl.kappa * dt / (tau * tau)) * mxpe(k, &self.pe) + pl.kappa / tau * mxpe(k, &self.tmp[..n]);
            }
            let qde: f64 = (0..n).map(|i| self.qe[i] * self.se[i * q + l]).sum();
            self.domega[l] = (0.5 * dk / tau - 0.5 * pl.kappa * dt / (tau * tau)) * eqe + pl.kappa / tau * qde;
        }

        // Task barriers at the agent's level and their smooth minimum (activity as in the run;
        // crate::smooth): b_i = h_i(g) − λ_i L_i τ − γ_i(t), ∇b_i = ∇h_i + λ_i L_i ζ.
        let active = sim.task_active();
        let mut count = 0;
        for (i, task) in prog.tasks.iter().enumerate() {
            if !active[i] {
                continue;
            }
            let h = state_function_derivatives(
                &task.h,
                g,
                &mut self.task_grad[i * p..(i + 1) * p],
                &mut self.task_hess[i * p * p..(i + 1) * p * p],
            );
            let (lambda, lambda_dot) = task.tube_weight(t);
            let weight = task.tube * lambda;
            let (gamma, gamma_dot) = task.funnel.gamma_and_rate(t);
            self.task_b[i] = h - weight * tau - gamma;
            self.task_gdot[i] = gamma_dot - weight * omega + task.tube * lambda_dot * tau;
            for l in 0..q {
                // ∂b_i = ∇h_iᵀ S_g − λ L ∂τ (from the h-only gradient, before ζ is added).
                let dh = (0..p).map(|k| self.task_grad[i * p + k] * self.sg[k * q + l]).sum::<f64>();
                self.task_db[i * q + l] = dh - weight * self.dtau[l];
                self.task_dgdot[i * q + l] = -weight * self.domega[l] + task.tube * lambda_dot * self.dtau[l];
            }
            for k in 0..p {
                self.task_grad[i * p + k] += weight * self.zeta[k];
            }
            count += 1;
        }
        // task_w holds e_i first, then w_i = e_i / S (SmoothMin::weight's value, bit for bit).
        let smooth = SmoothMin::of_masked(&self.task_b, active, prog.eta, &mut self.task_w);
        let mut grad_b = [0.0f64; MAX_P];
        self.d_b.iter_mut().for_each(|v| *v = 0.0);
        self.d_bdt.iter_mut().for_each(|v| *v = 0.0);
        self.d_gradb.iter_mut().for_each(|v| *v = 0.0);
        for i in 0..prog.tasks.len() {
            self.task_w[i] = if active[i] && smooth.min != f64::INFINITY { self.task_w[i] / smooth.sum } else { 0.0 };
            if active[i] {
                SmoothMin::add_gradient(self.task_w[i], &self.task_grad[i * p..(i + 1) * p], &mut grad_b[..p]);
            }
        }
        // ∂B = Σ w_i ∂b_i; ∂w_i = −η w_i (∂b_i − ∂B).
        for i in 0..prog.tasks.len() {
            if active[i] {
                for l in 0..q {
                    self.d_b[l] += self.task_w[i] * self.task_db[i * q + l];
                }
            }
        }
        for (i, task) in prog.tasks.iter().enumerate() {
            if active[i] {
                let gdot = self.task_gdot[i];
                let weight = task.tube * task.tube_weight(t).0;
                let w = self.task_w[i];
                for l in 0..q {
                    let dw = smooth.weight_derivative(w, self.task_db[i * q + l], self.d_b[l]);
                    self.d_bdt[l] -= dw * gdot + w * self.task_dgdot[i * q + l];
                    for k in 0..p {
                        let hs: f64 = (0..p).map(|m| self.task_hess[i * p * p + k * p + m] * self.sg[m * q + l]).sum();
                        self.d_gradb[k * q + l] += dw * self.task_grad[i * p + k] + w * (hs + weight * self.dzeta[k * q + l]);
                    }
                }
            }
        }
        let (d_b, d_bdt, d_gradb, dgrad_ds) = (&self.d_b, &self.d_bdt, &self.d_gradb, &self.dgrad_ds);

        // The governor QP's data derivatives.
        let (qp, sol) = sim.qp();
        self.dz[..nz * q].iter_mut().for_each(|v| *v = 0.0);
        if !sol.status.counts() {
            return;
        }
        let z = &sol.z;
        let ratio = if d_s.is_finite() { 1.0 - d_s / gov.clearance_range } else { 0.0 };
        let phi = ratio.clamp(0.0, 1.0);
        let c = gov.clearance * phi;
        // With no obstacle d_s = ∞ and c = 0: the distance term is absent (as in the simulator).
        let ds_pos = if d_s.is_finite() { d_s.max(0.0) } else { 0.0 };
        // r_l = ∂H z + ∂q (stationarity residual of the data change), length nz per parameter.
        let rhs_stat = &mut self.rhs_stat;
        for l in 0..q {
            let dc = if d_s.is_finite() && ratio > 0.0 && ratio < 1.0 { -gov.clearance * dds[l] / gov.clearance_range } else { 0.0 };
            let dds_pos = if d_s > 0.0 { dds[l] } else { 0.0 };
            // ∂H_uu z_u = −dc ∇d (∇dᵀz) − c (∂∇d (∇dᵀ z) + ∇d (∂∇dᵀ z)).
            let gz: f64 = (0..p).map(|k| grad_ds[k] * z[k]).sum();
            let dgz: f64 = (0..p).map(|k| dgrad_ds[k * q + l] * z[k]).sum();
            for k in 0..p {
                let dhz = -dc * grad_ds[k] * gz - c * (dgrad_ds[k * q + l] * gz + grad_ds[k] * dgz);
                let dqk = -(dc * ds_pos + c * dds_pos) * grad_ds[k] - c * ds_pos * dgrad_ds[k * q + l];
                rhs_stat[k * q + l] = dhz + dqk;
            }
            rhs_stat[p * q + l] = 0.0;
        }
        // The guide's linear term q −= s·w, w = (ġ_nom + k (g_nom − g)) / (k_g Δ), s the
        // shrink to GUIDE_REACH·u_max (as in the simulator):
        // ∂w = (−k ∂g − w k_g ∂Δ) / (k_g Δ); ∂(s w) = s (∂w − w sign(w_m) ∂w_m / |w_m|) when
        // s < 1 (m the largest component), s ∂w otherwise.
        if let Some(guide) = &prog.guide {
            let scale = gov.gain * dsm;
            if scale > 0.0 {
                let reach = crate::sim::erg::GUIDE_REACH * gov.u_max;
                let (shrink, m) = guide.reference(t, g, scale, reach, &mut self.guide_g[..p], &mut self.guide_v[..p]);
                let w = &self.guide_v;
                for l in 0..q {
                    let dw = |k: usize| (-guide.gain * self.sg[k * q + l] - w[k] * gov.gain * ddsm[l]) / scale;
                    let dm = if shrink < 1.0 { w[m].signum() * dw(m) / w[m].abs() } else { 0.0 };
                    for k in 0..p {
                        rhs_stat[k * q + l] -= shrink * (dw(k) - w[k] * dm);
                    }
                }
            }
        }
        // Row data derivatives, per source: obstacle j in slot j, the task row in slot n_obs.
        // (The simulator leaves out obstacle rows the box implies, so QP row i comes from
        // slot `slot(i)`.)
        let n_obs = prog.obstacles.len();
        let origin = sim.row_origin();
        let slot = |i: usize| if origin[i] == TASK_ROW { n_obs } else { origin[i] };
        for j in 0..n_obs {
            let h = &self.obstacle_hess[j * p * p..(j + 1) * p * p];
            for l in 0..q {
                for k in 0..p {
                    let v: f64 = (0..p).map(|m| h[k * p + m] * self.sg[m * q + l]).sum();
                    self.da[(j * nz + k) * q + l] = v;
                }
                self.da[(j * nz + p) * q + l] = 0.0;
                let dsd: f64 = (0..p).map(|k| self.obstacle_grad[j * p + k] * self.sg[k * q + l]).sum();
                self.db[j * q + l] = -gov.alpha * dsd;
            }
        }
        if count > 0 {
            let j = n_obs;
            let scale = gov.gain * dsm.max(0.0);
            for l in 0..q {
                let dscale = if dsm > 0.0 { gov.gain * ddsm[l] } else { 0.0 };
                for k in 0..p {
                    self.da[(j * nz + k) * q + l] = dscale * grad_b[k] + scale * d_gradb[k * q + l];
                }
                self.da[(j * nz + p) * q + l] = 0.0;
                self.db[j * q + l] = -gov.alpha * d_b[l] - d_bdt[l];
            }
        }
        // Σ λ_i ∂a_i enters stationarity.
        for &i in &sol.active_rows {
            let lam = sol.row_multipliers[i];
            let j = slot(i);
            for k in 0..nz {
                for l in 0..q {
                    rhs_stat[k * q + l] -= lam * self.da[(j * nz + k) * q + l];
                }
            }
        }
        // The reduced KKT system on free variables F and active rows A.
        let mut free = [usize::MAX; MAX_P + 1];
        let mut nf = 0;
        for k in 0..nz {
            if !sol.active_bounds.iter().any(|b| b.index == k) {
                free[nf] = k;
                nf += 1;
            }
        }
        let na = sol.active_rows.len();
        let dim = nf + na;
        if dim == 0 {
            return;
        }
        let kkt = &mut self.kkt[..dim * dim];
        kkt.iter_mut().for_each(|v| *v = 0.0);
        let rhs = &mut self.kkt_rhs[..dim * q];
        for (a, &fa) in free[..nf].iter().enumerate() {
            for (b, &fb) in free[..nf].iter().enumerate() {
                kkt[a * dim + b] = qp.h[fa * nz + fb];
            }
            for (r, &i) in sol.active_rows.iter().enumerate() {
                kkt[a * dim + nf + r] = -qp.a[i * nz + fa];
                kkt[(nf + r) * dim + a] = qp.a[i * nz + fa];
            }
            for l in 0..q {
                rhs[a * q + l] = -rhs_stat[fa * q + l];
            }
        }
        for (r, &i) in sol.active_rows.iter().enumerate() {
            let j = slot(i);
            for l in 0..q {
                let daz: f64 = (0..nz).map(|k| self.da[(j * nz + k) * q + l] * z[k]).sum();
                rhs[(nf + r) * q + l] = self.db[j * q + l] - daz;
            }
        }
        if solve_in_place(kkt, dim, rhs, q) {
            for (a, &fa) in free[..nf].iter().enumerate() {
                for l in 0..q {
                    self.dz[fa * q + l] = rhs[a * q + l];
                }
            }
        }
    }

    /// `S_x ← Φ S_x + ∂Φ x + Γ S_g + ∂Γ g`, `S_g ← S_g + λ dt k_g (∂Δ⁺ u_g + Δ⁺ ∂u_g)` with the
    /// line search's accepted λ (docs/method.md#the-safe-step) held fixed: λ is piecewise constant
    /// in θ, so this is the derivative wherever λ does not switch; at a θ where a step's λ flips
    /// between 2⁻ʲ and 2⁻ʲ⁻¹ the loss jumps and finite differences across the jump disagree with it.
    fn advance(&mut self, x: &[f64], g: &[f64], u_g: &[f64], dsm: f64, lambda: f64, ddsm: &[f64]) {
        let prog = self.prog;
        let pl = &prog.plant;
        let (n, p, q) = (pl.n, pl.p, self.q);
        mat_mul(&pl.phi.data, n, n, &self.sx, q, &mut self.sx_next);
        mat_mul(&pl.gamma.data, n, p, &self.sg, q, &mut self.tmp[..n * q]);
        for i in 0..n {
            for l in 0..q {
                let dphix: f64 = (0..n).map(|j| self.dphi[l][i * n + j] * x[j]).sum();
                let dgamg: f64 = (0..p).map(|j| self.dgamma[l][i * p + j] * g[j]).sum();
                self.sx_next[i * q + l] += self.tmp[i * q + l] + dphix + dgamg;
            }
        }
        std::mem::swap(&mut self.sx, &mut self.sx_next);
        let dt_kg = lambda * prog.simulate.dt * prog.governor.gain;
        let pos = dsm.max(0.0);
        for i in 0..p {
            for l in 0..q {
                let dpos = if dsm > 0.0 { ddsm[l] } else { 0.0 };
                self.sg[i * q + l] += dt_kg * (dpos * u_g[i] + pos * self.dz[i * q + l]);
            }
        }
    }
}

/// Runs the product's closed loop on `program` and propagates the sensitivities along
/// `derivs` (one per parameter, from [`super::plant::plant_derivatives`]).
pub fn simulate_with_sensitivities(program: &Program, derivs: &[PlantDerivative]) -> SensitivityRun {
    let pl = &program.plant;
    let (n, p, q) = (pl.n, pl.p, derivs.len());
    let dt = program.simulate.dt;
    let samples = program.simulate.steps + 1;
    let mut sim = Simulator::new(program);
    let mut trace = Trace::with_capacity(program);
    let mut sens = Sensitivity::new(program, derivs);
    let mut loss_cumulative = Vec::with_capacity(samples);
    let mut gradient_cumulative = Vec::with_capacity(samples * q);
    let mut dsm_gradient = Vec::with_capacity(samples * q);
    let mut loss = 0.0;
    let mut grad = vec![0.0; q];
    let mut ddsm = vec![0.0; q];
    let mut x = vec![0.0; n];
    let mut g = vec![0.0; p];
    let mut u_g = vec![0.0; p];
    let clock = crate::sim::Clock::new(dt);
    for k in 0..samples {
        let t = clock.at(k);
        x.copy_from_slice(sim.state());
        g.copy_from_slice(sim.governor());
        let Some(rec) = sim.step(t, &mut trace) else {
            trace.stopped_early = true;
            break;
        };
        sens.step(&sim, t, &x, &g, rec.dsm, &mut ddsm);
        // Loss term ‖Cx − g‖² dt and its gradient 2 rᵀ (C S_x − S_g) dt.
        for i in 0..p {
            let r = (0..n).map(|j| pl.c.data[i * n + j] * x[j]).sum::<f64>() - g[i];
            loss += r * r * dt;
            for (l, gl) in grad.iter_mut().enumerate() {
                let dr = (0..n).map(|j| pl.c.data[i * n + j] * sens.sx[j * q + l]).sum::<f64>() - sens.sg[i * q + l];
                *gl += 2.0 * r * dr * dt;
            }
        }
        loss_cumulative.push(loss);
        gradient_cumulative.extend_from_slice(&grad);
        dsm_gradient.extend_from_slice(&ddsm);
        if k + 1 < samples {
            u_g.copy_from_slice(sim.direction());
            sens.advance(&x, &g, &u_g, rec.dsm, rec.lambda, &ddsm);
            sim.advance();
        }
    }
    SensitivityRun { trace, loss_cumulative, gradient_cumulative, dsm_gradient, parameters: q }
}

/// The smallest of input `r`'s family energies `eᵀW_rj e` ([`crate::sim::erg::input_energy`]):
/// `(energy, None)` when it is the program's own `ik·V` (`base`), else the member's index j
/// (≥ 1) in `pl.input_margin[r]`.
fn family_member(pl: &crate::compile::PlantProgram, r: usize, base: f64, e: &[f64]) -> (f64, Option<usize>) {
    let n = pl.n;
    let mut best = (base, None);
    if let Some(family) = pl.input_margin.get(r) {
        for (j, w) in family.iter().enumerate().skip(1) {
            let q: f64 = (0..n).map(|i| e[i] * (0..n).map(|m| w.data[i * n + m] * e[m]).sum::<f64>()).sum();
            if q < best.0 {
                best = (q, Some(j));
            }
        }
    }
    best
}
