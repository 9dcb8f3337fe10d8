//! Admitting an input other than the controller's own for one step: the check a safety filter
//! makes before it lets a policy's action through (docs/method.md#admitting-another-input).
//!
//! After [`Controller::step`] at `(t_k, x_k)` has chosen `g_{k+1}`, a proposed input `a`, held over
//! `[t_k, t_k + dt)`, is admitted when, on the controller's model `ẋ = A x + B a`:
//!
//! ```text
//! |a_i| ≤ u_max                          (with a plant bound)
//! Δ(x(s_j), g_k) ≥ 0,   s_j = j·dt/N,  j = 1 … N − 1      (N = ADMIT_SUBSAMPLES)
//! Δ(x(dt), g_{k+1}) ≥ 0
//! x(s) = e^{A s} x_k + ∫₀ˢ e^{A r} dr B a              (the exact zero-order hold)
//! ```
//!
//! and the last step's measured Δ_k was ≥ 0. Δ ≥ 0 at a state puts its output outside every
//! inflated obstacle (`‖C x − g‖ ≤ √(κ V) ≤ d_s`, docs/method.md#dynamic-safety-margin), and
//! `Δ(x_{k+1}, g_{k+1}) ≥ 0` is the state the next step starts from as after its own input, so the
//! controller can take over at any later step. What it does not give: a bound between the
//! sub-samples (the controller's own input has the invariance argument of
//! docs/method.md#the-safe-step; a held foreign input has none), and the tasks (the policy may
//! lead the agent away from the governor; the agent-level task barriers are not checked).

use super::{Controller, StepStatus};
use crate::sim::erg::dsm_at;

/// Sub-samples per step at which an admitted input keeps Δ ≥ 0 (the report's between-sample
/// check uses the same 10×, docs/method.md#what-a-runs-verdict-means).
pub const ADMIT_SUBSAMPLES: usize = 10;

/// Why a proposed input was not admitted.
#[derive(Clone, Debug, PartialEq)]
pub enum Refusal {
    /// No step was taken since the controller was built or reset.
    NoStep,
    /// The last step's measured Δ_k < 0, its QP failed, or it stopped on an error: only the
    /// controller's own input is the method's.
    Unsafe(StepStatus),
    /// The proposal does not have the plant's m components.
    Length {
        /// m.
        expected: usize,
        /// What was given.
        got: usize,
    },
    /// A component is not finite.
    NonFinite,
    /// The model's exact hold over the step could not be computed (a non-finite A, B or dt).
    Model,
    /// `|a_i| > u_max`.
    Bound {
        /// The input index.
        input: usize,
        /// a_i.
        value: f64,
    },
    /// Δ < 0 at the sub-sample `fraction·dt` of the step (1: at the next sample, with g_{k+1}).
    Dsm {
        /// j/N.
        fraction: f64,
        /// Δ there.
        value: f64,
    },
}

impl std::fmt::Display for Refusal {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Refusal::NoStep => write!(f, "no step has been taken: call step first"),
            Refusal::Unsafe(s) => write!(f, "the last step's status is {}: only the controller's own input is admitted", s.name()),
            Refusal::Length { expected, got } => write!(f, "the proposed input has {got} components; the plant has {expected}"),
            Refusal::NonFinite => write!(f, "the proposed input is not finite"),
            Refusal::Model => write!(f, "the model's hold over the step could not be computed"),
            Refusal::Bound { input, value } => write!(f, "input {input} = {value} is beyond the plant's u_max"),
            Refusal::Dsm { fraction, value } => write!(f, "Δ = {value:.4} < 0 at {fraction} of the step"),
        }
    }
}

/// The check's answer: admitted, or why not; and the smallest Δ seen (NaN when none was computed).
#[derive(Clone, Debug, PartialEq)]
pub struct Admission {
    /// `None`: admitted.
    pub refusal: Option<Refusal>,
    /// The smallest Δ over the sub-samples checked.
    pub min_dsm: f64,
}

impl Admission {
    /// Whether the proposal may be applied.
    pub fn admitted(&self) -> bool {
        self.refusal.is_none()
    }
}

/// The exact zero-order hold of the open-loop model at each sub-sample: `(e^{A s_j}, ∫ e^{A r} dr B)`.
pub(super) struct OpenLoop {
    steps: Vec<(nalgebra::DMatrix<f64>, nalgebra::DMatrix<f64>)>,
}

impl OpenLoop {
    fn new(a: &nalgebra::DMatrix<f64>, b: &nalgebra::DMatrix<f64>, dt: f64) -> Option<OpenLoop> {
        let steps: Option<Vec<_>> =
            (1..=ADMIT_SUBSAMPLES).map(|j| crate::linalg::zoh(a, b, dt * j as f64 / ADMIT_SUBSAMPLES as f64).ok()).collect();
        steps.map(|steps| OpenLoop { steps })
    }
}

impl Controller<'_> {
    /// Whether the input `a`, held over the current step instead of [`Controller::step`]'s own,
    /// is admitted (module docs: Δ ≥ 0 at `ADMIT_SUBSAMPLES` points of the step on the model,
    /// the last with `g_{k+1}`; the plant's bound). Call it after `step`; it moves nothing but
    /// builds the open-loop hold once.
    pub fn admit(&mut self, a: &[f64]) -> Admission {
        let refuse = |r: Refusal| Admission { refusal: Some(r), min_dsm: f64::NAN };
        let pl = &self.prog.plant;
        if self.measured.is_none() {
            return refuse(Refusal::NoStep);
        }
        match self.s.status {
            StepStatus::Nominal | StepStatus::Shortened | StepStatus::Held => {}
            StepStatus::Idle => return refuse(Refusal::NoStep),
            s @ (StepStatus::QpFailed | StepStatus::DsmNegative) => return refuse(Refusal::Unsafe(s)),
        }
        if a.len() != pl.m {
            return refuse(Refusal::Length { expected: pl.m, got: a.len() });
        }
        if a.iter().any(|v| !v.is_finite()) {
            return refuse(Refusal::NonFinite);
        }
        if let Some(bound) = pl.u_max {
            if let Some((input, &value)) = a.iter().enumerate().find(|(_, v)| v.abs() > bound) {
                return refuse(Refusal::Bound { input, value });
            }
        }
        if self.open_loop.is_none() {
            self.open_loop = OpenLoop::new(&pl.a.to_dmatrix(), &pl.b.to_dmatrix(), self.prog.simulate.dt);
        }
        let Some(open) = &self.open_loop else {
            return refuse(Refusal::Model);
        };
        let x0 = nalgebra::DVector::from_column_slice(self.measured.as_deref().unwrap_or_default());
        let a = nalgebra::DVector::from_column_slice(a);
        let g_next = if self.s.pending { self.s.g_next.clone() } else { self.s.g.clone() };
        let mut min_dsm = f64::INFINITY;
        for (j, (phi, gamma)) in open.steps.iter().enumerate() {
            let x = phi * &x0 + gamma * &a;
            let last = j + 1 == open.steps.len();
            let g = if last { &g_next } else { &self.s.g };
            let d = dsm_at(&self.prog, x.as_slice(), g, &mut self.s.scratch);
            min_dsm = min_dsm.min(d);
            if d.is_nan() || d < 0.0 {
                return Admission { refusal: Some(Refusal::Dsm { fraction: (j + 1) as f64 / ADMIT_SUBSAMPLES as f64, value: d }), min_dsm };
            }
        }
        Admission { refusal: None, min_dsm }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn program(text: &str) -> crate::compile::Program {
        crate::pipeline::load(0, text, &Default::default()).expect("compiles").program
    }

    const MISSION: &str = "plant double_integrator { kp = -4, kd = -4, start = (0, 0) }\n\
        region goal = circle((4, 0), 0.5)\nobstacle rock = circle((1.2, 0), 0.5)\n\
        spec F[0, 20] in(goal)\nsimulate { dt = 0.05, horizon = 20 }\n";

    /// A policy that pushes straight at the rock at every step: the check admits the push
    /// while it is safe and refuses it before contact, and the exact plant under what was
    /// applied keeps its clearance at 50 points of every step (5× finer than the check).
    #[test]
    fn a_push_into_the_rock_is_refused_before_contact() {
        let prog = program(MISSION);
        let mut c = Controller::new(&prog);
        assert_eq!(c.admit(&[0.0, 0.0]).refusal, Some(Refusal::NoStep));
        // Drive the agent straight at the rock, admitting only what the check admits.
        let (a, b) = (prog.plant.a.to_dmatrix(), prog.plant.b.to_dmatrix());
        let (phi, gamma) = crate::linalg::zoh(&a, &b, prog.simulate.dt).unwrap();
        let mut x = nalgebra::DVector::from_vec(prog.plant.x0.clone());
        let (mut admitted, mut refused) = (0, 0);
        for k in 0..400 {
            let own = c.step(k as f64 * prog.simulate.dt, x.as_slice()).unwrap().to_vec();
            let push = [3.0, 0.0];
            let verdict = c.admit(&push);
            let u = if verdict.admitted() {
                admitted += 1;
                push.to_vec()
            } else {
                refused += 1;
                own
            };
            // The exact plant under the applied input, sampled 50× finer than the check.
            for j in 1..=50 {
                let (p, g) = crate::linalg::zoh(&a, &b, prog.simulate.dt * j as f64 / 50.0).unwrap();
                let xs = &p * &x + &g * nalgebra::DVector::from_column_slice(&u);
                let clearance = ((xs[0] - 1.2).powi(2) + xs[1].powi(2)).sqrt() - 0.5;
                assert!(clearance > 0.0, "step {k}, sub-step {j}: clearance {clearance}");
            }
            x = &phi * &x + &gamma * nalgebra::DVector::from_column_slice(&u);
        }
        assert!(admitted > 0 && refused > 0, "{admitted} admitted, {refused} refused");
        // Wrong shapes and bounds are refused, not panicked on.
        assert!(matches!(c.admit(&[1.0]).refusal, Some(Refusal::Length { .. })));
        assert_eq!(c.admit(&[f64::NAN, 0.0]).refusal, Some(Refusal::NonFinite));
    }

    #[test]
    fn a_bounded_plant_refuses_an_input_beyond_its_bound() {
        let prog = program(&MISSION.replace("start = (0, 0) }", "start = (0, 0), u_max = 2 }"));
        let mut c = Controller::new(&prog);
        c.step(0.0, &prog.plant.x0).unwrap();
        assert_eq!(c.admit(&[2.5, 0.0]).refusal, Some(Refusal::Bound { input: 0, value: 2.5 }));
        assert!(c.admit(&[0.1, 0.0]).admitted());
    }
}
