//! The HOCBF baseline closed loop (Xiao & Belta; docs/method.md#hocbf-baseline): no governor, the agent's own QP
//!
//! ```text
//! minimise    ‖u‖² + ρ s²
//! subject to  ∇b_jᵀ u + drift_j ≥ 0        every obstacle j (hard):  ψ_r,j ≥ 0
//!             ∇bᵀ u + drift + s ≥ 0        the smooth-min task barrier (soft)
//!             |u_i| ≤ u_max, s ≥ 0
//! ```
//!
//! with `ψ_r = ∇bᵀu + drift` from [`crate::compile::hocbf`]. The plant is integrated exactly
//! with u held over the step. When the QP is not solved (its status is recorded as an
//! [`EventKind::QpFailed`] event: `Infeasible` is the HOCBF losing feasibility, `MaxIterations` or
//! `NumericalError` is solver trouble) the step applies the solution of a fallback QP in which the
//! obstacle rows are softened too (weight 10⁶ρ), so the trace after a failure still shows what the
//! least-violating input does; if that fails as well, u = 0.

// Column-per-axis trace pushes and the ZOH update are index arithmetic.
#![allow(clippy::needless_range_loop)]

use crate::compile::hocbf::{obstacle_jet, position_jets_into, psi_chain_into, task_jet, HocbfProgram, Jet, JetScratch};
use crate::compile::Program;
use crate::sim::erg::matvec;
use crate::sim::qp::{AnySolver, QpProblem, QpSolution, QpSolver, QpStatus};
use crate::sim::trace::{EventKind, Trace};

/// Weight of the obstacle slack in the fallback QP, relative to ρ.
pub const FALLBACK_WEIGHT: f64 = 1e6;

/// ψ_r = ∇bᵀu + drift of one barrier at one state.
#[derive(Clone, Debug, PartialEq)]
pub struct Constraint {
    /// b.
    pub value: f64,
    /// ∇_y b.
    pub grad: Vec<f64>,
    /// ψ_r at u = 0.
    pub drift: f64,
    /// ψ₀ … ψ_{r−1}.
    pub psi: Vec<f64>,
}

impl Constraint {
    /// An empty constraint with room for `p` gradient entries and `order` ψ's.
    fn with_capacity(p: usize, order: usize) -> Constraint {
        Constraint { value: f64::NAN, grad: vec![0.0; p], drift: f64::NAN, psi: Vec::with_capacity(order) }
    }
}

/// Buffers for the constraints of one step (the closed loop allocates nothing per step).
#[derive(Clone, Debug)]
pub struct Scratch {
    pos: Vec<Jet>,
    pos1: Vec<Jet>,
    dir: Vec<f64>,
    derivatives: Vec<f64>,
    psi: Vec<f64>,
    y: Vec<f64>,
    jets: JetScratch,
}

impl Scratch {
    /// Buffers for `program` with the HOCBF of relative degree `order`.
    pub fn new(program: &Program, order: usize) -> Scratch {
        let p = program.plant.p;
        Scratch {
            pos: vec![Jet::constant(0.0, order); p],
            pos1: vec![Jet::constant(0.0, 1); p],
            dir: vec![0.0; p],
            derivatives: vec![0.0; order + 1],
            psi: vec![0.0; order + 1],
            y: vec![0.0; p],
            jets: JetScratch::for_program(program),
        }
    }
}

/// A barrier as a jet function of (jet buffers, position jets, whether time moves).
type JetFn<'a> = dyn FnMut(&mut JetScratch, &[Jet], bool) -> Option<Jet> + 'a;

/// The constraint of a barrier given as a jet function `f(jet buffers, position jets, time
/// moves)`, into `out`; false when `f` gives none.
fn constraint(order: usize, x: &[f64], alphas: &[f64], s: &mut Scratch, f: &mut JetFn<'_>, out: &mut Constraint) -> bool {
    let p = s.pos.len();
    position_jets_into(order, x, order, None, &mut s.pos);
    let Some(jet) = f(&mut s.jets, &s.pos, true) else {
        return false;
    };
    jet.derivatives(&mut s.derivatives);
    out.value = s.derivatives[0];
    psi_chain_into(&mut s.derivatives, alphas, &mut s.psi);
    out.grad.resize(p, 0.0);
    for i in 0..p {
        s.dir.iter_mut().for_each(|v| *v = 0.0);
        s.dir[i] = 1.0;
        position_jets_into(1, x, 1, Some(&s.dir), &mut s.pos1);
        let Some(j) = f(&mut s.jets, &s.pos1, false) else {
            return false;
        };
        out.grad[i] = j.c[1];
    }
    out.drift = s.psi[order];
    out.psi.clear();
    out.psi.extend_from_slice(&s.psi[..order]);
    true
}

/// ψ_r of obstacle `j` of `program` at state `x`.
pub fn obstacle_constraint(program: &Program, hocbf: &HocbfProgram, j: usize, x: &[f64]) -> Constraint {
    let mut out = Constraint::with_capacity(program.plant.p, hocbf.order);
    obstacle_constraint_into(program, hocbf, j, x, &mut Scratch::new(program, hocbf.order), &mut out);
    out
}

/// [`obstacle_constraint`] into `out` with the buffers `s` (value and drift NaN, gradient 0 when
/// the barrier has no jet).
pub fn obstacle_constraint_into(program: &Program, hocbf: &HocbfProgram, j: usize, x: &[f64], s: &mut Scratch, out: &mut Constraint) {
    let p = program.plant.p;
    s.y.copy_from_slice(&x[..p]);
    let y = std::mem::take(&mut s.y);
    let ob = &program.obstacles[j];
    if !constraint(hocbf.order, x, &hocbf.alphas, s, &mut |_, pos, _| Some(obstacle_jet(ob, pos, &y)), out) {
        out.value = f64::NAN;
        out.grad.iter_mut().for_each(|v| *v = 0.0);
        out.drift = f64::NAN;
        out.psi.clear();
    }
    s.y = y;
}

/// ψ_r of the smooth-min task barrier over the `active` tasks at (x, t); None when none is active.
pub fn task_constraint(program: &Program, hocbf: &HocbfProgram, active: &[bool], x: &[f64], t: f64) -> Option<Constraint> {
    let mut out = Constraint::with_capacity(program.plant.p, hocbf.order);
    task_constraint_into(program, hocbf, active, x, t, &mut Scratch::new(program, hocbf.order), &mut out).then_some(out)
}

/// [`task_constraint`] into `out` with the buffers `s`; false when no task is active.
#[allow(clippy::too_many_arguments)]
pub fn task_constraint_into(
    program: &Program,
    hocbf: &HocbfProgram,
    active: &[bool],
    x: &[f64],
    t: f64,
    s: &mut Scratch,
    out: &mut Constraint,
) -> bool {
    let p = program.plant.p;
    s.y.copy_from_slice(&x[..p]);
    let y = std::mem::take(&mut s.y);
    let found = constraint(
        hocbf.order,
        x,
        &hocbf.alphas,
        s,
        &mut |jets, pos, moves| task_jet(jets, &program.tasks, &hocbf.funnels, active, program.eta, pos, &y, t, moves),
        out,
    );
    s.y = y;
    found
}

/// Simulates the HOCBF closed loop of `program` over its horizon.
///
/// Guarantees: never panics on a compiled program; the trace has no governor columns (`g`,
/// `u_g`, `dsm`, `v` and `governor_clearance` are empty); every QP failure (with its status),
/// slack, collision and non-finite number is recorded as an event.
pub fn simulate(program: &Program, hocbf: &HocbfProgram) -> Trace {
    let pl = &program.plant;
    let (n, p) = (pl.n, pl.p);
    let m = pl.m;
    let nz = m + 1;
    let rows = program.obstacles.len() + 1;
    let bound = hocbf.u_max.unwrap_or(f64::INFINITY);
    let mut qp = QpProblem::with_capacity(nz, rows);
    let mut fallback = QpProblem::with_capacity(nz + 1, rows);
    for (k, prob) in [&mut qp, &mut fallback].into_iter().enumerate() {
        let size = nz + k;
        prob.h.iter_mut().for_each(|v| *v = 0.0);
        for i in 0..m {
            prob.h[i * size + i] = 2.0;
            prob.lo[i] = -bound;
            prob.hi[i] = bound;
        }
        prob.h[m * size + m] = 2.0 * hocbf.slack_weight;
        prob.lo[m] = 0.0;
        if k == 1 {
            prob.h[(m + 1) * size + m + 1] = 2.0 * hocbf.slack_weight * FALLBACK_WEIGHT;
            prob.lo[m + 1] = 0.0;
        }
    }
    let mut solver = AnySolver::new(hocbf.solver);
    let mut sol = QpSolution::with_capacity(nz + 1, rows);
    let mut x = pl.x0.clone();
    let mut x_next = vec![0.0; n];
    let mut y = vec![0.0; p];
    let mut u = vec![0.0; m];
    let mut row = vec![0.0; nz + 1];
    let mut switch = crate::compile::TaskSwitch::new(&program.tasks);
    let mut scratch = Scratch::new(program, hocbf.order);
    let mut con = Constraint::with_capacity(p, hocbf.order);
    let mut task = Constraint::with_capacity(p, hocbf.order);
    let mut trace = Trace::with_capacity(program);
    trace.g.clear();
    trace.u_g.clear();
    let samples = program.simulate.steps + 1;
    let scene = program.scene_bound();
    let scene_detail = crate::sim::trace::scene_detail(&scene);
    let clock = super::Clock::new(program.simulate.dt);
    for k in 0..samples {
        let t = clock.at(k);
        if x.iter().any(|v| !v.is_finite()) {
            trace.event(EventKind::NonFinite, t, f64::NAN, |_, _| false, "state");
            trace.stopped_early = true;
            break;
        }
        if let Some(v) = crate::sim::trace::diverged(&x).or_else(|| crate::sim::trace::diverged(&u)) {
            trace.event(
                EventKind::Diverged,
                t,
                v.abs(),
                |a, b| a > b,
                if x.iter().any(|s| s.abs() == v.abs()) { "state" } else { "input" },
            );
            trace.stopped_early = true;
            break;
        }
        matvec(&pl.c, &x, &mut y);
        if let Some(d) = crate::sim::trace::left_scene(&y, &scene) {
            trace.event(EventKind::Diverged, t, d, |a, b| a > b, &scene_detail);
            trace.stopped_early = true;
            break;
        }
        qp.clear_rows();
        fallback.clear_rows();
        let (mut best, mut nearest) = (f64::INFINITY, None);
        for (j, ob) in program.obstacles.iter().enumerate() {
            let c = ob.shape.signed_distance(&y) - ob.inflation;
            if let Some(column) = trace.clearance.get_mut(j) {
                column.push(c);
            }
            if c < best {
                (best, nearest) = (c, Some(j));
            }
            if c < 0.0 {
                trace.event(EventKind::Collision, t, c, |a, b| a < b, &ob.name);
            }
            obstacle_constraint_into(program, hocbf, j, &x, &mut scratch, &mut con);
            row[..m].copy_from_slice(&con.grad);
            row[m] = 0.0;
            qp.push_row(&row[..nz], -con.drift);
            row[m + 1] = 1.0;
            fallback.push_row(&row[..nz + 1], -con.drift);
        }
        if trace.clearance.is_empty() && !program.obstacles.is_empty() {
            trace.clearance_min.push(best);
            trace.clearance_nearest.push(nearest.map_or(u32::MAX, |j| j as u32));
        }
        switch.update(&program.tasks, t, &y);
        let active = switch.active();
        let has_task = task_constraint_into(program, hocbf, active, &x, t, &mut scratch, &mut task);
        let barrier = if has_task { task.value } else { f64::INFINITY };
        if has_task {
            let c = &task;
            row[..m].copy_from_slice(&c.grad);
            row[m] = 1.0;
            qp.push_row(&row[..nz], -c.drift);
            row[m + 1] = 0.0;
            fallback.push_row(&row[..nz + 1], -c.drift);
        }
        let finite = qp.a.iter().chain(&qp.b).all(|v| v.is_finite());
        if !finite {
            trace.event(EventKind::NonFinite, t, f64::NAN, |_, _| false, "HOCBF constraints");
            trace.stopped_early = true;
            break;
        }
        let status = solver.solve(&qp, &mut sol);
        let mut slack = 0.0;
        if status.counts() {
            u.copy_from_slice(&sol.z[..m]);
            slack = sol.z[m];
        } else {
            // The detail is kept from the first failure only: format it only then (no string
            // per failing step).
            let detail = if trace.find(EventKind::QpFailed).is_some() {
                String::new()
            } else {
                format!("HOCBF QP: {status:?}; the slack-relaxed QP or u = 0 used")
            };
            trace.event(EventKind::QpFailed, t, 0.0, |_, _| false, &detail);
            if solver.solve(&fallback, &mut sol).counts() {
                u.copy_from_slice(&sol.z[..m]);
                slack = sol.z[m];
            } else {
                u.iter_mut().for_each(|v| *v = 0.0);
            }
        }
        if crate::sim::trace::slack_used(slack) {
            trace.event(EventKind::SlackUsed, t, slack, |a, b| a > b, "");
        }
        if !(u.iter().all(|v| v.is_finite()) && slack.is_finite()) {
            trace.event(EventKind::NonFinite, t, f64::NAN, |_, _| false, "control step");
            trace.stopped_early = true;
            break;
        }
        trace.t.push(t);
        for i in 0..p {
            trace.y[i].push(y[i]);
        }
        for i in 0..n {
            trace.x[i].push(x[i]);
        }
        for i in 0..m {
            trace.u[i].push(u[i]);
        }
        trace.task_barrier.push(barrier);
        trace.slack.push(slack);
        trace.qp_status.push(status);
        trace.active_tasks.push(active.iter().filter(|a| **a).count() as u32);
        if k + 1 < samples {
            matvec(&hocbf.phi, &x, &mut x_next);
            for i in 0..n {
                x_next[i] += (0..m).map(|j| hocbf.gamma.get(i, j) * u[j]).sum::<f64>();
            }
            std::mem::swap(&mut x, &mut x_next);
        }
    }
    // Clearance columns have one entry per sample pushed before a break; trim to the samples.
    for c in &mut trace.clearance {
        c.truncate(trace.t.len());
    }
    trace.clearance_min.truncate(trace.t.len());
    trace.clearance_nearest.truncate(trace.t.len());
    trace
}

/// Counts QP answers that do not count ([`QpStatus::counts`]): `(infeasible, solver trouble)` —
/// `AlmostSolved`, `MaxIterations`, `NumericalError` and `InvalidData` are solver trouble, not
/// infeasibility.
pub fn qp_failures(trace: &Trace) -> (usize, usize) {
    let mut infeasible = 0;
    let mut trouble = 0;
    for s in &trace.qp_status {
        match s {
            s if s.counts() => {}
            QpStatus::Infeasible => infeasible += 1,
            _ => trouble += 1,
        }
    }
    (infeasible, trouble)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::CheckOptions;
    use crate::compile::compile;
    use crate::pipeline::front_end;

    fn program(src: &str) -> Program {
        let fe = front_end(0, src, &CheckOptions { name: "t".into(), overrides: vec![] });
        let mission = fe.mission.unwrap_or_else(|| panic!("{:?}", fe.diagnostics));
        let (program, _) = compile(&mission).unwrap_or_else(|e| panic!("{e:?}"));
        program
    }

    const ONE_CIRCLE: &str = "
plant double_integrator { dim = 2, kp = -6.0, kd = -4.0, start = (0.0, 0.0), u_max = 3.0 }
hocbf { alpha1 = 1.0, alpha2 = 2.0 }
simulate { dt = 0.01, horizon = 20, controller = hocbf }
region goal = circle((6.0, 0.3), 0.5)
region arena = circle((3.0, 0.0), 8.0)
obstacle rock = circle((3.0, 0.0), 1.0)
spec F[5, 15] in(goal) & G[0, 20] in(arena)
";

    /// ψ₂ = ψ̇₁ + α₂ψ₁: the constraint's ψ₂ at an input u equals the finite-difference derivative
    /// of ψ₁ along the plant driven by u, plus α₂ψ₁.
    #[test]
    fn psi2_matches_finite_differences() {
        let prog = program(ONE_CIRCLE);
        let h = prog.hocbf.as_ref().unwrap();
        let x = [1.2, 0.7, 0.9, -0.4];
        let u = [0.3, -1.1];
        let eps = 1e-6;
        let step = |x: &[f64], dt: f64| {
            [x[0] + x[2] * dt + 0.5 * u[0] * dt * dt, x[1] + x[3] * dt + 0.5 * u[1] * dt * dt, x[2] + u[0] * dt, x[3] + u[1] * dt]
        };
        let con = obstacle_constraint(&prog, h, 0, &x);
        let psi2 = con.drift + con.grad[0] * u[0] + con.grad[1] * u[1];
        let psi1 = |x: &[f64]| obstacle_constraint(&prog, h, 0, x).psi[1];
        let dpsi1 = (psi1(&step(&x, eps)) - psi1(&step(&x, -eps))) / (2.0 * eps);
        let want = dpsi1 + h.alphas[1] * psi1(&x);
        assert!((psi2 - want).abs() < 1e-6, "ψ₂ = {psi2}, finite differences {want}");
        // The same for the time-varying task barrier, during a funnel's rise.
        let active = vec![true; prog.tasks.len()];
        let t = 2.0;
        let tc = task_constraint(&prog, h, &active, &x, t).unwrap();
        let psi2 = tc.drift + tc.grad[0] * u[0] + tc.grad[1] * u[1];
        let psi1 = |x: &[f64], t: f64| task_constraint(&prog, h, &active, x, t).unwrap().psi[1];
        let dpsi1 = (psi1(&step(&x, eps), t + eps) - psi1(&step(&x, -eps), t - eps)) / (2.0 * eps);
        let want = dpsi1 + h.alphas[1] * psi1(&x, t);
        assert!((psi2 - want).abs() < 1e-5, "task ψ₂ = {psi2}, finite differences {want}");
    }

    /// On a single circular obstacle in the way, the HOCBF closed loop stays safe, respects the
    /// input bound, and its QP is solved at every step.
    #[test]
    fn single_circle_stays_safe() {
        let prog = program(ONE_CIRCLE);
        let h = prog.hocbf.as_ref().unwrap();
        let trace = simulate(&prog, h);
        assert!(!trace.stopped_early);
        assert_eq!(trace.len(), prog.simulate.steps + 1);
        let min = trace.clearance[0].iter().cloned().fold(f64::INFINITY, f64::min);
        assert!(min >= 0.0, "min clearance {min}");
        assert!(trace.find(EventKind::Collision).is_none());
        assert_eq!(qp_failures(&trace), (0, 0));
        assert!(trace.u.iter().flatten().all(|u| u.abs() <= 3.0 + 1e-9));
        assert!(trace.g.is_empty() && trace.dsm.is_empty());
        // It also made progress: the agent passed the obstacle (x = 3 ± 1) and reached the goal.
        assert!(trace.y[0].iter().cloned().fold(f64::NEG_INFINITY, f64::max) > 5.5);
    }

    /// Along the whole closed-loop run, every obstacle keeps ψ₀ = b ≥ 0 and ψ₁ = ḃ + α₁b ≥ 0 (the
    /// sets the HOCBF renders forward invariant), up to the discretisation: u is held over a
    /// 10 ms step, so ψ₁ may dip by O(dt²) between the instants where ψ₂ ≥ 0 is imposed.
    #[test]
    fn every_psi_stays_nonnegative_along_a_run() {
        // The goal almost straight behind the rock, so the agent has to brush past it.
        let prog = program(
            &ONE_CIRCLE
                .replace("circle((6.0, 0.3), 0.5)", "circle((6.0, 0.05), 0.5)")
                .replace("alpha1 = 1.0, alpha2 = 2.0", "alpha1 = 4.0, alpha2 = 4.0"),
        );
        let h = prog.hocbf.as_ref().unwrap();
        let trace = simulate(&prog, h);
        assert_eq!(trace.len(), prog.simulate.steps + 1);
        let n = prog.plant.n;
        let mut min_psi = [f64::INFINITY; 2];
        let mut closest = f64::INFINITY;
        for k in 0..trace.len() {
            let x: Vec<f64> = (0..n).map(|i| trace.x[i][k]).collect();
            for j in 0..prog.obstacles.len() {
                let con = obstacle_constraint(&prog, h, j, &x);
                assert_eq!(con.psi.len(), 2);
                for (m, v) in min_psi.iter_mut().zip(&con.psi) {
                    *m = m.min(*v);
                }
                closest = closest.min(con.value);
            }
        }
        assert!(min_psi[0] >= 0.0, "min ψ₀ = {}", min_psi[0]);
        assert!(min_psi[1] >= -1e-3, "min ψ₁ = {}", min_psi[1]);
        // The run came close to the set's boundary, so the constraint was active (the test can fail).
        assert!(closest < 0.2, "closest approach {closest}, min ψ₁ = {}", min_psi[1]);
    }

    /// A start moving fast towards the obstacle is outside ψ₁ ≥ 0: the compiler says so (W0412),
    /// with the value of ψ₁ at the start; the paper-style start at rest is inside every set. (The
    /// language's starts are at rest, so the moving start is set on the compiled program.)
    #[test]
    fn start_check_warns_outside_psi1() {
        use crate::compile::hocbf::compile_hocbf;
        use crate::compile::CompileWarning;
        let fe = front_end(0, ONE_CIRCLE, &CheckOptions { name: "t".into(), overrides: vec![] });
        let mission = fe.mission.unwrap_or_else(|| panic!("{:?}", fe.diagnostics));
        let (mut prog, warnings) = compile(&mission).unwrap_or_else(|e| panic!("{e:?}"));
        assert!(!warnings.iter().any(|w| matches!(w, CompileWarning::HocbfStartOutside { .. })), "{warnings:?}");
        let h = prog.hocbf.as_ref().unwrap();
        assert!(h.start.iter().all(|s| s.psi.iter().all(|v| *v >= 0.0)), "{:?}", h.start);
        // 0.5 m from the rock's surface (x = 1.5), moving at 5 m/s straight at it:
        // ψ₁ = ḃ + α₁ b = −5 + 1·0.5 = −4.5.
        prog.plant.x0 = vec![1.5, 0.0, 5.0, 0.0];
        let mut warnings = Vec::new();
        let h = compile_hocbf(&mission, &prog, &mut warnings).unwrap_or_else(|e| panic!("{e:?}"));
        let rock = h.start.iter().find(|s| s.barrier == "rock").unwrap();
        assert!((rock.psi[0] - 0.5).abs() < 1e-12 && (rock.psi[1] - (-4.5)).abs() < 1e-12, "{:?}", rock.psi);
        let found: Vec<_> = warnings
            .iter()
            .filter_map(|w| match w {
                CompileWarning::HocbfStartOutside { barrier, index, value, .. } => Some((barrier.clone(), *index, *value)),
                _ => None,
            })
            .collect();
        assert_eq!(found.len(), 1, "{warnings:?}");
        assert_eq!((found[0].0.as_str(), found[0].1), ("rock", 1));
        assert!((found[0].2 - (-4.5)).abs() < 1e-12);
        let d = crate::diagnostics::Diagnostic::from(&warnings[0]);
        assert_eq!(d.code, crate::diagnostics::Code::W0412);
    }

    /// Same inputs, same trace.
    #[test]
    fn deterministic() {
        let prog = program(ONE_CIRCLE);
        let h = prog.hocbf.as_ref().unwrap();
        let a = simulate(&prog, h);
        let b = simulate(&prog, h);
        assert_eq!(a.y, b.y);
        assert_eq!(a.u, b.u);
    }

    /// A triple integrator (r = 3) with one obstacle: the general order runs and stays safe.
    #[test]
    fn third_order_chain_stays_safe() {
        let prog = program(
            "
plant integrator_chain { order = 3, dim = 2, gains = (-6.0, -11.0, -6.0), start = (0.0, 0.0), u_max = 10.0 }
hocbf { alpha1 = 2.0, alpha2 = 2.0 }
simulate { dt = 0.01, horizon = 15, controller = hocbf }
region goal = circle((6.0, 0.3), 0.5)
obstacle rock = circle((3.0, 0.0), 1.0)
spec F[5, 12] in(goal)
",
        );
        let h = prog.hocbf.as_ref().unwrap();
        assert_eq!(h.order, 3);
        assert_eq!(h.alphas, vec![2.0, 2.0, 2.0]);
        let trace = simulate(&prog, h);
        let min = trace.clearance[0].iter().cloned().fold(f64::INFINITY, f64::min);
        assert!(min >= 0.0, "min clearance {min}");
        assert_eq!(qp_failures(&trace).1, 0);
    }
}
