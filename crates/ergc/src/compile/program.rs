//! The compiled `Program`: everything the simulator needs, as plain data a reviewer can read.

use serde::Serialize;

use crate::check::typed::{Lyapunov, Matrix, Solver};
use crate::geometry::Shape;
use crate::span::Span;

/// The schema version of [`Program`] (bumped on any change of its serialised form).
pub const PROGRAM_SCHEMA: u32 = 6;

/// A compiled mission.
#[derive(Clone, Debug, Serialize)]
pub struct Program {
    /// Schema version, [`PROGRAM_SCHEMA`].
    pub schema: u32,
    /// The mission's name.
    pub name: String,
    /// The prestabilised plant and its safety constants.
    pub plant: PlantProgram,
    /// One barrier per temporal conjunct (an until gives two).
    pub tasks: Vec<TaskBarrier>,
    /// The rule that orders the reach tasks, in words.
    pub sequencing: String,
    /// Smooth-min sharpness η of `b = −(1/η) ln Σ exp(−η b_i)`.
    pub eta: f64,
    /// How the funnels were built: η's source, the safety factor, the reach stages
    /// (docs/method.md#funnel-construction).
    pub construction: Construction,
    /// The nominal governor path the governor QP tracks, when the funnels rise along its
    /// profile (docs/method.md#funnel-construction, step 5).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub guide: Option<Guide>,
    /// The margin left below `h_i(g₀) − ln(n)/η` by every γ₀.
    pub margin: f64,
    /// Obstacle barriers of the governor.
    pub obstacles: Vec<ObstacleBarrier>,
    /// The governor QP.
    pub governor: GovernorProgram,
    /// Time step and number of steps.
    pub simulate: SimulateProgram,
    /// The HOCBF baseline, when the file has a `hocbf` block or asks for `controller = hocbf`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub hocbf: Option<super::hocbf::HocbfProgram>,
    /// How a spec with choices, a dwell (`F G`) or a patrol (`G F`) was lowered into the tasks
    /// above: the alternatives tried, the one compiled and why (docs/method.md#choices). The
    /// tasks imply the spec as written, which is what the monitor checks.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub resolution: Option<super::rewrite::Resolution>,
}

/// The linear closed loop `ẋ = A x + B (K (x − x̄_g) + ū_g)`, `y = C x`.
#[derive(Clone, Debug, Serialize)]
pub struct PlantProgram {
    /// `double_integrator`, `integrator_chain`, `linear` or `quadrotor` (its reference model).
    pub kind: String,
    /// State dimension n.
    pub n: usize,
    /// Input dimension m.
    pub m: usize,
    /// Output dimension p.
    pub p: usize,
    /// A (n × n).
    pub a: Matrix,
    /// B (n × m).
    pub b: Matrix,
    /// C (p × n).
    pub c: Matrix,
    /// K (m × n); for the double integrator `[kp·I kd·I]` (docs/method.md#erratum-2-the-gain-matrix).
    pub k: Matrix,
    /// How K was obtained: `given`, `lqr`, or `auto` (chosen by the checker for the plant's
    /// bound: [`PlantProgram::gain_design`]).
    pub k_source: String,
    /// What the checker chose for `auto` gains and why (docs/method.md#automatic-gains); only
    /// when `k_source` is `auto`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gain_design: Option<crate::check::plants::gains::GainDesign>,
    /// x̄_g = Mx g (n × p).
    pub mx: Matrix,
    /// ū_g = Mu g (m × p).
    pub mu: Matrix,
    /// Eigenvalues (re, im) of A + BK, all with re < 0.
    pub closed_loop_eigenvalues: Vec<(f64, f64)>,
    /// Which P the DSM uses: `identity` (Q_V = I) or `optimized`
    /// (docs/method.md#optimized-lyapunov-matrix).
    pub lyapunov: Lyapunov,
    /// The Lyapunov weight Q_V (n × n): I for `identity`; `−((A+BK)ᵀP + P(A+BK))` of the
    /// designed P for `optimized` (positive definite, by [`LyapunovDesign::correction`]).
    pub q_v: Matrix,
    /// P ≻ 0 with (A+BK)ᵀP + P(A+BK) = −Q_V: the one P that the simulator, the safe step, the
    /// report and the stall analysis read.
    pub p_matrix: Matrix,
    /// max |(A+BK)ᵀP + P(A+BK) + Q_V|.
    pub lyapunov_residual: f64,
    /// How the optimized P was chosen and what it changed; only for `lyapunov = optimized`.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub lyapunov_design: Option<LyapunovDesign>,
    /// κ = λ_max(C P⁻¹ Cᵀ), so that ‖Cx − g‖² ≤ κ V (docs/method.md#erratum-1-kappa).
    pub kappa: f64,
    /// The agent input bound, if declared.
    pub u_max: Option<f64>,
    /// K_i P⁻¹ K_iᵀ per input row (for the input DSM terms), when `u_max` is declared.
    pub input_kappa: Vec<f64>,
    /// Per bounded input i, the quadratic forms `W_ij` of its DSM term
    /// `r_i|r_i| − min_j eᵀW_ij e` (docs/method.md#dynamic-safety-margin): `W_i0 = input_kappa_i·P`,
    /// then the family of input-shaped Lyapunov matrices; empty without `u_max`.
    pub input_margin: Vec<Vec<Matrix>>,
    /// Initial state x₀.
    pub x0: Vec<f64>,
    /// Initial governor g₀ = C x₀.
    pub g0: Vec<f64>,
    /// Φ = e^{(A+BK) dt} (n × n).
    pub phi: Matrix,
    /// Γ (n × p): x_{k+1} = Φ x_k + Γ g_k, exact with g held over the step.
    pub gamma: Matrix,
    /// The plant item.
    pub origin: Span,
}

/// A DSM brake with the reference P (`Q_V = I`) and with the P the program uses.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Brake {
    /// With P from `Q_V = I`.
    pub reference: f64,
    /// With [`PlantProgram::p_matrix`].
    pub optimized: f64,
}

/// The record of `lyapunov = optimized` (docs/method.md#optimized-lyapunov-matrix). The brakes
/// are the products `k_j τ`, `τ = λ_max(RᵀPR)`, `R = (A+BK)⁻¹ Mx`: a ramp `ġ = v d` of the
/// governor (‖d‖ = 1) uses at most `v² k_j τ` of term j's margin `r_j²`. They are scale-free
/// (P ↦ sP leaves them unchanged), unlike κ and K_iP⁻¹K_iᵀ alone; all are computed from the
/// stored P.
#[derive(Clone, Debug, Serialize)]
pub struct LyapunovDesign {
    /// P from `Q_V = I` (n × n), the design's start.
    pub reference_p: Matrix,
    /// κ with the reference P.
    pub reference_kappa: f64,
    /// K_iP⁻¹K_iᵀ per input row with the reference P (empty without `u_max`).
    pub reference_input_kappa: Vec<f64>,
    /// The obstacle brake κτ.
    pub obstacle_brake: Brake,
    /// The input brake max_i K_iP⁻¹K_iᵀ·τ (0 without `u_max`).
    pub input_brake: Brake,
    /// `max_d ‖C R d‖²`: no P gives an obstacle brake below this (Cauchy–Schwarz).
    pub obstacle_floor: f64,
    /// λ_max((A+BK)ᵀP + P(A+BK)) of the stored P, < 0.
    pub lyapunov_max_eigenvalue: f64,
    /// ε ≥ 0 with P = P_sdp + ε·reference_p: the multiple of the reference added to the
    /// semidefinite program's answer so that `(A+BK)ᵀP + P(A+BK) ≺ 0` holds in floating point
    /// and not only to the solver's precision.
    pub correction: f64,
    /// The duality-gap bounds of the programs solved (in the brakes' units).
    pub gaps: Vec<f64>,
}

/// One atom of a state formula's predicate function h.
#[derive(Clone, Debug, Serialize)]
#[serde(tag = "atom", rename_all = "snake_case")]
pub enum Atom {
    /// h = cᵀ g + d.
    Affine {
        /// c (length p).
        coefficients: Vec<f64>,
        /// d.
        constant: f64,
        /// Whether the atom holds only for h > 0 (`>`, `<`) rather than h ≥ 0.
        strict: bool,
    },
    /// h = −sd_R(g) (`in(R)`) or sd_R(g) (`out(R)`).
    Region {
        /// The region's name.
        name: String,
        /// Its shape.
        shape: Shape,
        /// `true` for `out(R)`.
        negated: bool,
        /// Whether the atom holds only for h > 0 (`out`) rather than h ≥ 0 (`in`, closed).
        strict: bool,
    },
}

/// A state formula's predicate function `h(g)`: the smooth minimum (η) of its atoms.
#[derive(Clone, Debug, Serialize)]
pub struct StateFunction {
    /// The atoms; one atom means h is that atom.
    pub atoms: Vec<Atom>,
    /// Smooth-min sharpness.
    pub eta: f64,
    /// An upper bound of h over ℝᵖ (∞ when unbounded, written `"inf"` in JSON by
    /// [`crate::number`]'s rule).
    #[serde(serialize_with = "crate::number::json::f64")]
    pub h_max: f64,
}

/// The temporal role of a barrier.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum TaskKind {
    /// `G[a,b] ψ`: γ reaches γ∞ by a, the barrier is dropped after b.
    Always,
    /// `F[a,b] ψ`: γ reaches γ∞ by t*, dropped once the agent satisfies ψ in \[a, b\] or after b.
    Eventually,
}

/// The funnel γ(t): γ₀ until `rise_start`, rising to γ∞ at `t_star`, then γ∞. It rises
/// linearly, or — when `profile` is not empty — through the knots (t, γ) of a profile
/// (docs/method.md#funnel-construction, step 5): piecewise linear, non-decreasing, from
/// (`rise_start`, γ₀) to (`t_star`, γ∞).
#[derive(Clone, Debug, Serialize)]
pub struct Funnel {
    /// γ₀.
    pub gamma0: f64,
    /// γ∞ > 0.
    pub gamma_inf: f64,
    /// When γ starts rising.
    pub rise_start: f64,
    /// t*: when γ reaches γ∞ (= `rise_start` for a constant funnel).
    pub t_star: f64,
    /// The knots (t, γ) of a profile funnel, times increasing from `rise_start` to `t_star`;
    /// empty for a linear rise.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub profile: Vec<[f64; 2]>,
}

impl Funnel {
    /// A funnel rising linearly from γ₀ at `rise_start` to γ∞ at `t_star`.
    pub fn linear(gamma0: f64, gamma_inf: f64, rise_start: f64, t_star: f64) -> Self {
        Funnel { gamma0, gamma_inf, rise_start, t_star, profile: Vec::new() }
    }

    /// The knot segment that holds `t` (rise_start < t < t_star): index i with
    /// profile\[i\].t ≤ t < profile\[i+1\].t, clamped to the segments that exist.
    fn segment(&self, t: f64) -> usize {
        let i = self.profile.partition_point(|k| k[0] <= t);
        i.saturating_sub(1).min(self.profile.len().saturating_sub(2))
    }

    /// γ(t).
    pub fn gamma(&self, t: f64) -> f64 {
        if t <= self.rise_start || self.t_star <= self.rise_start {
            if self.t_star <= self.rise_start {
                self.gamma_inf
            } else {
                self.gamma0
            }
        } else if t >= self.t_star {
            self.gamma_inf
        } else if self.profile.len() >= 2 {
            let i = self.segment(t);
            let ([t0, g0], [t1, g1]) = (self.profile[i], self.profile[i + 1]);
            if t1 > t0 {
                g0 + (g1 - g0) * ((t - t0) / (t1 - t0)).clamp(0.0, 1.0)
            } else {
                g1
            }
        } else {
            self.gamma0 + (self.gamma_inf - self.gamma0) * (t - self.rise_start) / (self.t_star - self.rise_start)
        }
    }

    /// (γ(t), dγ/dt(t)) with one search of the profile: the values of [`Funnel::gamma`] and
    /// [`Funnel::gamma_dot`], bit for bit.
    pub fn gamma_and_rate(&self, t: f64) -> (f64, f64) {
        if self.profile.len() >= 2 && t > self.rise_start && t < self.t_star {
            let i = self.segment(t);
            let ([t0, g0], [t1, g1]) = (self.profile[i], self.profile[i + 1]);
            if t1 > t0 {
                (g0 + (g1 - g0) * ((t - t0) / (t1 - t0)).clamp(0.0, 1.0), (g1 - g0) / (t1 - t0))
            } else {
                (g1, 0.0)
            }
        } else {
            (self.gamma(t), self.gamma_dot(t))
        }
    }

    /// dγ/dt (right derivative).
    pub fn gamma_dot(&self, t: f64) -> f64 {
        if self.t_star > self.rise_start && t >= self.rise_start && t < self.t_star {
            if self.profile.len() >= 2 {
                let i = self.segment(t);
                let ([t0, g0], [t1, g1]) = (self.profile[i], self.profile[i + 1]);
                if t1 > t0 {
                    (g1 - g0) / (t1 - t0)
                } else {
                    0.0
                }
            } else {
                (self.gamma_inf - self.gamma0) / (self.t_star - self.rise_start)
            }
        } else {
            0.0
        }
    }

    /// The steepest rise, max dγ/dt.
    pub fn steepest(&self) -> f64 {
        if self.t_star <= self.rise_start {
            return 0.0;
        }
        if self.profile.len() >= 2 {
            self.profile.windows(2).filter(|w| w[1][0] > w[0][0]).map(|w| (w[1][1] - w[0][1]) / (w[1][0] - w[0][0])).fold(0.0, f64::max)
        } else {
            (self.gamma_inf - self.gamma0) / (self.t_star - self.rise_start)
        }
    }
}

/// The nominal governor path g_nom(t) of a profile construction, which the governor QP's
/// objective tracks: `½‖u_g − u_ref‖²` with `u_ref = (ġ_nom + k (g_nom − g)) / (k_g Δ)`, the
/// direction that moves g along g_nom (docs/method.md#update-and-qp). It changes only the
/// objective: the rows, the DSM and the safe step are those of every run.
#[derive(Clone, Debug, Serialize)]
pub struct Guide {
    /// Sample times, increasing.
    pub t: Vec<f64>,
    /// g_nom at each sample time.
    pub g: Vec<Vec<f64>>,
    /// The tracking gain k, 1/s.
    pub gain: f64,
}

impl Guide {
    /// Writes g_nom(t) and ġ_nom(t) (linear between samples; held, with ġ = 0, outside them).
    pub fn at(&self, t: f64, g: &mut [f64], g_dot: &mut [f64]) {
        let n = self.t.len();
        if n == 0 {
            return;
        }
        let i = self.t.partition_point(|s| *s <= t);
        if i == 0 || i >= n {
            g.copy_from_slice(&self.g[if i == 0 { 0 } else { n - 1 }]);
            g_dot.iter_mut().for_each(|v| *v = 0.0);
            return;
        }
        let (t0, t1) = (self.t[i - 1], self.t[i]);
        let w = if t1 > t0 { (t - t0) / (t1 - t0) } else { 1.0 };
        for k in 0..g.len() {
            let (a, b) = (self.g[i - 1][k], self.g[i][k]);
            g[k] = a + w * (b - a);
            g_dot[k] = if t1 > t0 { (b - a) / (t1 - t0) } else { 0.0 };
        }
    }

    /// The governor direction that moves g along g_nom, before shrinking:
    /// writes `w = (ġ_nom(t) + k (g_nom(t) − g)) / scale` (scale = k_g Δ > 0) into `w`, using
    /// `g_nom` as scratch, and returns (s, m): the shrink `s = min(1, reach / max_i |w_i|)` that
    /// brings every component within `reach`, and m, the first component of largest |w_m|.
    /// The simulator's u_ref is `s·w` (docs/method.md#funnel-construction, step 8); the tuner
    /// differentiates the same expression.
    pub fn reference(&self, t: f64, g: &[f64], scale: f64, reach: f64, g_nom: &mut [f64], w: &mut [f64]) -> (f64, usize) {
        self.at(t, g_nom, w);
        let mut largest = (0usize, 0.0f64);
        for k in 0..w.len() {
            w[k] = (w[k] + self.gain * (g_nom[k] - g[k])) / scale;
            if w[k].abs() > largest.1 {
                largest = (k, w[k].abs());
            }
        }
        let shrink = if largest.1 > reach { reach / largest.1 } else { 1.0 };
        (shrink, largest.0)
    }
}

/// How many scene extents an output may stray from the scene's centre before the run counts as
/// diverged (E0508): [`Program::scene_bound`].
pub const SCENE_FACTOR: f64 = 100.0;

/// The plan of a program as data (docs/method.md#planning): the governor's nominal path
/// g_nom(t) at the guide's samples, and one waypoint per reach stage — its target ξ, the time t*
/// the stage is timed to complete and the planned route that leads there. It restates what the
/// program holds (`guide`, `construction.stages`) and claims nothing more: safety does not depend
/// on it (the obstacle rows, Δ and the safe step are those of every run).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Plan {
    /// The guide's sample times, increasing; empty when the program has no guide (the funnels
    /// rise linearly, or `guide = none`): then nothing but the waypoints is planned.
    pub t: Vec<f64>,
    /// g_nom at each sample time (one row of p components per sample).
    pub g: Vec<Vec<f64>>,
    /// The reach stages, in the order they are timed.
    pub waypoints: Vec<Waypoint>,
}

/// One reach stage of a [`Plan`].
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Waypoint {
    /// The stage's task, an index into [`Program::tasks`].
    pub task: usize,
    /// The target ξ the governor is led to (p components).
    pub point: Vec<f64>,
    /// t*, the time the stage is timed to complete, s.
    pub t: f64,
    /// The planned route from the previous waypoint (or g₀) when the straight way is blocked
    /// (a polyline keeping the route's clearance); empty for a straight full-authority pull.
    pub route: Vec<Vec<f64>>,
}

impl Program {
    /// The plan: g_nom(t) from the guide, a waypoint per reach stage (see [`Plan`]).
    pub fn plan(&self) -> Plan {
        let (t, g) = self.guide.as_ref().map_or((Vec::new(), Vec::new()), |guide| (guide.t.clone(), guide.g.clone()));
        let waypoints = self
            .construction
            .stages
            .iter()
            .map(|s| Waypoint {
                task: s.task,
                point: s.target.clone(),
                t: s.t_star,
                route: s.route.as_ref().map_or(Vec::new(), |r| r.route.points.clone()),
            })
            .collect();
        Plan { t, g, waypoints }
    }

    /// The scene a run must stay in: `(centre, bound)` with the centre of the bounding box of the
    /// start output g₀, every obstacle and every region a task names (boxes with an infinite or
    /// non-finite corner left out), and `bound = SCENE_FACTOR · max(1, half the box's largest
    /// side)`. An output y with `max_i |y_i − centre_i| > bound` has left the scene: the run is
    /// stopped and failed (docs/method.md#what-a-runs-verdict-means). A scene whose box spans more
    /// than f64 can hold has no bound (`INFINITY`); the `trace::DIVERGED` cap still applies.
    pub fn scene_bound(&self) -> (Vec<f64>, f64) {
        let p = self.plant.p;
        let mut lo = self.plant.g0.clone();
        let mut hi = self.plant.g0.clone();
        let mut grow = |(l, h): (Vec<f64>, Vec<f64>)| {
            if l.len() == p && h.len() == p && l.iter().chain(&h).all(|v| v.is_finite()) {
                for i in 0..p {
                    lo[i] = lo[i].min(l[i]);
                    hi[i] = hi[i].max(h[i]);
                }
            }
        };
        for ob in &self.obstacles {
            grow(ob.shape.bounds());
        }
        for task in &self.tasks {
            for atom in &task.h.atoms {
                if let Atom::Region { shape, .. } = atom {
                    grow(shape.bounds());
                }
            }
        }
        let centre: Vec<f64> = lo.iter().zip(&hi).map(|(a, b)| 0.5 * a + 0.5 * b).collect();
        let half = lo.iter().zip(&hi).map(|(a, b)| 0.5 * b - 0.5 * a).fold(0.0, f64::max);
        let bound = SCENE_FACTOR * half.max(1.0);
        (centre, if bound.is_finite() { bound } else { f64::INFINITY })
    }
}

/// One task barrier at the agent's level (docs/method.md#agent-level-task-barriers):
/// `b_i(x, g, t) = h_i(g) − L_i·τ_ε(V(x, g)) − γ_i(t)`, with `L_i` ([`TaskBarrier::tube`]) a
/// Lipschitz constant of h_i and τ_ε = √(κV + ε²) ([`tube_radius`]). Since
/// `‖Cx − g‖ ≤ √(κV) ≤ τ_ε` (docs/method.md#erratum-1-kappa), `b_i ≥ 0` implies
/// `h_i(y) ≥ γ_i(t)` for the agent's own output `y = Cx`.
#[derive(Clone, Debug, Serialize)]
pub struct TaskBarrier {
    /// G or F.
    pub kind: TaskKind,
    /// The STL window [a, b].
    pub window: (f64, f64),
    /// The predicate function.
    pub h: StateFunction,
    /// h(g₀).
    pub h0: f64,
    /// γ(t).
    pub funnel: Funnel,
    /// The barrier is active on [0, active_until] (an F is dropped earlier once done).
    pub active_until: f64,
    /// L_i, the multiplier of the agent tube `√(κV)`: a Lipschitz constant of h_i
    /// ([`StateFunction::lipschitz`]). 0 would make the barrier the governor's only.
    pub tube: f64,
    /// `(t₀, t₁)`: the tube's weight λ_i(t) rises linearly from 0 at t₀ to 1 at t₁ and stays
    /// 1 after ([`TaskBarrier::tube_weight`]); a step at t₁ when t₀ ≥ t₁. t₁ is where the
    /// agent's predicate is due: a `G`'s window start, an `F`'s window end.
    pub tube_ramp: (f64, f64),
    /// For the left side φ of an until `φ U[a,b] ψ`: the index of its right side's reach task.
    /// This barrier is dropped at the sample its right side is done (docs/method.md#task-barriers).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub released_by: Option<usize>,
    /// The formula node of ψ (for the monitor: is ψ satisfied by the agent?).
    pub body: usize,
    /// The STL clause it came from.
    pub origin: Span,
    /// Whether the funnel is verified on the nominal model or relies on slack, and why (set by the
    /// compiler's verification run; `None` only inside the compiler).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub feasibility: Option<Feasibility>,
}

impl TaskBarrier {
    /// The agent tube `L_i·τ_ε(V)` of this barrier at Lyapunov energy `v` ([`tube_radius`]):
    /// an upper bound on how far h_i at the agent's output lies below h_i(g).
    #[inline]
    pub fn agent_tube(&self, kappa: f64, v: f64) -> f64 {
        self.tube * tube_radius(kappa, v)
    }

    /// `(λ_i(t), λ̇_i(t))`, the weight of the tube in the barrier at time t and its rate
    /// ([`TaskBarrier::tube_ramp`]): `b_i = h_i(g) − λ_i(t)·L_i·τ_ε − γ_i(t)`. λ_i = 1 on
    /// every time the agent's predicate is due, so there `b_i ≥ 0 ⇒ h_i(y) ≥ γ_i(t)`.
    #[inline]
    pub fn tube_weight(&self, t: f64) -> (f64, f64) {
        ramp_weight(self.tube_ramp, t)
    }

    /// The barrier `b_i(x, g, t) = h_i(g) − λ_i(t)·L_i·τ_ε(V) − γ_i(t)` at governor `g` and
    /// Lyapunov energy `v = V(x, g)`, as the ERG loop evaluates it.
    pub fn barrier(&self, t: f64, g: &[f64], kappa: f64, v: f64) -> f64 {
        self.h.eval_value(g) - self.tube_weight(t).0 * self.agent_tube(kappa, v) - self.funnel.gamma(t)
    }

    /// The agent-level bound `h_i(g) − L_i·τ_ε(V) ≤ h_i(Cx)` (docs/method.md#agent-level-task-barriers).
    pub fn agent_bound(&self, g: &[f64], kappa: f64, v: f64) -> f64 {
        self.h.eval_value(g) - self.agent_tube(kappa, v)
    }
}

/// `(λ(t), λ̇(t))` of a ramp `(t₀, t₁)`: 0 up to t₀, linear to 1 at t₁, 1 after (a step at
/// t₁ when t₀ ≥ t₁).
#[inline]
pub fn ramp_weight(ramp: (f64, f64), t: f64) -> (f64, f64) {
    let (t0, t1) = ramp;
    if t >= t1 {
        (1.0, 0.0)
    } else if t <= t0 || t0 >= t1 {
        (0.0, 0.0)
    } else {
        ((t - t0) / (t1 - t0), 1.0 / (t1 - t0))
    }
}

/// The smoothing of the tube radius (output units): [`tube_radius`] is `√(κV + ε²)`.
/// It costs at most `L_i·ε` of margin and makes the barrier differentiable where the agent
/// sits on its governor's equilibrium (V = 0), where `√(κV)` has a cone
/// (docs/method.md#agent-level-task-barriers).
pub const TUBE_EPS: f64 = 0.01;

/// The tube radius `τ_ε = √(κV + ε²) ≥ √(κV) ≥ ‖Cx − g‖` (docs/method.md#erratum-1-kappa),
/// with `ε` = [`TUBE_EPS`]; a `v < 0` from rounding counts as 0.
#[inline]
pub fn tube_radius(kappa: f64, v: f64) -> f64 {
    (kappa * v.max(0.0) + TUBE_EPS * TUBE_EPS).sqrt()
}

/// Which task barriers are active, sample by sample: the one switching rule of
/// docs/method.md#task-barriers, followed by both controllers, the compiler's own runs, the
/// report and the tuner. At sample time t with output y (the agent's, or for a quadrotor its
/// reference model's):
///
/// - barrier i is dropped once `t > active_until + ε(t)` (the window is over);
/// - an `F` is dropped at the first sample inside its window where y satisfies ψ (done);
/// - the left side of an until is dropped at the sample its right side is done (`released_by`).
///
/// A dropped barrier never comes back.
#[derive(Clone, Debug)]
pub struct TaskSwitch {
    active: Vec<bool>,
}

impl TaskSwitch {
    /// Every barrier of `tasks` active.
    pub fn new(tasks: &[TaskBarrier]) -> Self {
        TaskSwitch { active: vec![true; tasks.len()] }
    }

    /// Applies the rule at sample time `t` with output `y`. Allocation-free.
    pub fn update(&mut self, tasks: &[TaskBarrier], t: f64, y: &[f64]) {
        for (i, task) in tasks.iter().enumerate() {
            if !self.active[i] {
                continue;
            }
            let over = t > task.active_until + crate::time::tolerance(task.active_until);
            let done = task.kind == TaskKind::Eventually && crate::time::within(t, task.window.0, task.window.1) && task.h.holds(y);
            if over || done {
                self.active[i] = false;
            }
        }
        for (i, task) in tasks.iter().enumerate() {
            if let Some(r) = task.released_by {
                if self.active[i] && !self.active.get(r).copied().unwrap_or(true) {
                    self.active[i] = false;
                }
            }
        }
    }

    /// Whether each barrier is active.
    pub fn active(&self) -> &[bool] {
        &self.active
    }

    /// The rule replayed over a recorded run: at every sample k of `times`, y read from
    /// `outputs` (one column per output component; NaN past a column's end), [`TaskSwitch::update`]
    /// and then `each(k, active)`. Returns the switch after the last sample.
    pub fn replay(tasks: &[TaskBarrier], times: &[f64], outputs: &[Vec<f64>], mut each: impl FnMut(usize, &[bool])) -> TaskSwitch {
        let mut switch = TaskSwitch::new(tasks);
        let mut y = vec![0.0; outputs.len()];
        for (k, &t) in times.iter().enumerate() {
            for (v, c) in y.iter_mut().zip(outputs) {
                *v = c.get(k).copied().unwrap_or(f64::NAN);
            }
            switch.update(tasks, t, &y);
            each(k, &switch.active);
        }
        switch
    }
}

/// The verdict on one funnel (docs/method.md#claims).
#[derive(Clone, Debug, Serialize)]
pub struct Feasibility {
    /// `true`: *verified on the nominal model* — the compiled closed loop, simulated from the
    /// nominal start, needs no slack for this task; `false`: the task constraint leans on slack.
    /// Neither is a proof for other starts, gains or models (docs/method.md#claims).
    pub verified: bool,
    /// Why, in words.
    pub reason: String,
}

/// How the compiler built the funnels.
#[derive(Clone, Debug, Serialize)]
pub struct Construction {
    /// `given` (the file's `governor { eta }`) or `chosen` (the smallest of the stated range that works).
    pub eta_source: String,
    /// The η range searched when η is chosen.
    pub eta_range: Vec<f64>,
    /// σ: the nominal trajectory is the full-authority reachability run stretched by this factor.
    pub safety_factor: f64,
    /// The smallest exact smooth minimum of the active barriers along the nominal trajectory
    /// (∞ when there is none: no task, or the default funnels; `"inf"` in JSON by
    /// [`crate::number`]'s rule).
    #[serde(serialize_with = "crate::number::json::f64")]
    pub nominal_min_barrier: f64,
    /// One entry per reach stage, in order.
    pub stages: Vec<StagePlan>,
    /// Slack used by the compiler's verification run of the compiled closed loop (0 = none).
    pub verification_max_slack: f64,
}

/// One reach stage.
#[derive(Clone, Debug, Serialize)]
pub struct StagePlan {
    /// Index into `tasks`.
    pub task: usize,
    /// The target ξ (maximiser of the stage's task together with the G tasks active with it).
    pub target: Vec<f64>,
    /// L: seconds from the stage's start to the governor at depth and the agent in ψ, at full
    /// authority (or following the stage's planned route at its sustained speed).
    pub duration: f64,
    /// The earliest time the stage can complete.
    pub earliest: f64,
    /// Where t* came from: `given` (`@ t`), `window start`, `estimate` (previous t* + σ·L) or `window end`.
    pub t_star_source: String,
    /// t*.
    pub t_star: f64,
    /// The margin d kept by this task's barrier along the nominal trajectory.
    pub margin: f64,
    /// The planned route of the stage, when the straight way is blocked (docs/method.md#planning);
    /// absent when the stage is the straight full-authority pull.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub route: Option<PlannedRoute>,
}

/// A stage's planned route and the speed it is timed at (docs/method.md#planning).
#[derive(Clone, Debug, Serialize)]
pub struct PlannedRoute {
    /// The route (polyline, length, clearance, how it was found).
    #[serde(flatten)]
    pub route: crate::plan::Route,
    /// The guide speed the governor sustained along it in the route-following run, m/s.
    pub speed: f64,
}

/// `b_obs(g) = sd(g) − inflation`.
#[derive(Clone, Debug, Serialize)]
pub struct ObstacleBarrier {
    /// The obstacle's name.
    pub name: String,
    /// Its shape.
    pub shape: Shape,
    /// Inflation (the quadrotor's arm), 0 otherwise.
    pub inflation: f64,
    /// The declaration.
    pub origin: Span,
}

/// The governor QP `min ½ u_gᵀ H u_g + (distance term) + ρ s²` and the update law
/// `g_{k+1} = g_k + dt · k_g · Δ_k · u_g,k`.
#[derive(Clone, Debug, Serialize)]
pub struct GovernorProgram {
    /// H (p × p), identity.
    pub h: Matrix,
    /// Class-K gain α.
    pub alpha: f64,
    /// |u_g,i| ≤ u_max.
    pub u_max: f64,
    /// Governor gain k_g.
    pub gain: f64,
    /// Where k_g came from: `given`, `default`, or `1/u_max^2, the default with a plant bound`
    /// ([`super::governor_gain`]).
    pub gain_source: String,
    /// Distance-term weight (the paper's −Q), < λ_min(H).
    pub clearance: f64,
    /// The distance term fades to 0 at this distance from the nearest obstacle.
    pub clearance_range: f64,
    /// ρ.
    pub slack_weight: f64,
    /// The QP solver.
    pub solver: Solver,
    /// `guide = none`: no guide is ever compiled (the paper's minimum-norm governor);
    /// serialised only when not the default `auto`.
    #[serde(skip_serializing_if = "crate::check::typed::GuideMode::is_auto")]
    pub guide: crate::check::typed::GuideMode,
}

/// Time grid.
#[derive(Clone, Debug, Serialize)]
pub struct SimulateProgram {
    /// Step length in seconds.
    pub dt: f64,
    /// Horizon in seconds.
    pub horizon: f64,
    /// Number of steps: round(horizon / dt).
    pub steps: usize,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn profiled() -> Funnel {
        Funnel {
            gamma0: -2.0,
            gamma_inf: 0.25,
            rise_start: 1.0,
            t_star: 5.0,
            profile: vec![[1.0, -2.0], [2.0, -1.5], [4.0, -1.0], [5.0, 0.25]],
        }
    }

    #[test]
    fn the_plan_restates_the_guide_and_the_stages() {
        let source = include_str!("../../../../specs/examples/slalom.stl");
        let loaded = crate::pipeline::load(0, source, &crate::pipeline::LoadOptions::default()).expect("the slalom loads");
        let p = &loaded.program;
        let plan = p.plan();
        let guide = p.guide.as_ref().expect("the slalom is guided");
        assert_eq!((&plan.t, &plan.g), (&guide.t, &guide.g));
        assert_eq!(plan.waypoints.len(), p.construction.stages.len());
        for (w, s) in plan.waypoints.iter().zip(&p.construction.stages) {
            assert_eq!((w.task, &w.point, w.t), (s.task, &s.target, s.t_star));
            assert_eq!(Some(&w.route), s.route.as_ref().map(|r| &r.route.points));
        }
        // The route round the pylons, from g₀ to the target; g_nom keeps clear of every pylon.
        let (w, route) = (&plan.waypoints[0], p.construction.stages[0].route.as_ref().expect("a planned route"));
        assert!(w.route.len() > 2);
        assert_eq!((w.route.first(), w.route.last()), (Some(&p.plant.g0), Some(&w.point)));
        let kept = plan
            .g
            .iter()
            .flat_map(|g| p.obstacles.iter().map(move |o| o.shape.signed_distance(g) - o.inflation))
            .fold(f64::INFINITY, f64::min);
        assert!(kept > 0.5 * route.route.clearance, "g_nom comes within {kept} m of a pylon");
        // Without a guide only the waypoints are planned.
        let mut unguided = p.clone();
        unguided.guide = None;
        let plan = unguided.plan();
        assert!(plan.t.is_empty() && plan.g.is_empty() && plan.waypoints.len() == 1);
    }

    #[test]
    fn a_profile_funnel_interpolates_its_knots_and_holds_its_ends() {
        let f = profiled();
        assert_eq!(f.gamma(0.0), -2.0);
        assert_eq!(f.gamma(1.0), -2.0);
        assert!((f.gamma(1.5) + 1.75).abs() < 1e-12);
        assert!((f.gamma(3.0) + 1.25).abs() < 1e-12);
        assert!((f.gamma(4.5) + 0.375).abs() < 1e-12);
        assert_eq!(f.gamma(5.0), 0.25);
        assert_eq!(f.gamma(9.0), 0.25);
        // Continuous at every knot.
        for k in &f.profile {
            assert!((f.gamma(k[0] - 1e-9) - k[1]).abs() < 1e-6 && (f.gamma(k[0] + 1e-9) - k[1]).abs() < 1e-6, "{k:?}");
        }
    }

    #[test]
    fn gamma_dot_is_the_right_derivative_of_gamma() {
        let f = profiled();
        for t in [0.5, 1.0, 1.7, 2.0, 3.3, 4.0, 4.9, 5.0, 6.0] {
            let h = 1e-7;
            let fd = (f.gamma(t + h) - f.gamma(t)) / h;
            assert!((fd - f.gamma_dot(t)).abs() < 1e-5, "t = {t}: {fd} vs {}", f.gamma_dot(t));
        }
        assert_eq!(f.steepest(), 1.25);
        for t in [0.0, 1.0, 1.5, 2.0, 2.7, 4.0, 4.99, 5.0, 7.0] {
            assert_eq!(f.gamma_and_rate(t), (f.gamma(t), f.gamma_dot(t)), "t = {t}");
        }
        let linear = Funnel::linear(-1.0, 0.5, 2.0, 5.0);
        assert_eq!(linear.steepest(), 0.5);
        assert_eq!(linear.gamma_dot(3.0), 0.5);
    }

    #[test]
    fn a_guide_interpolates_and_holds_outside_its_samples() {
        let guide = Guide { t: vec![0.0, 2.0, 4.0], g: vec![vec![0.0, 0.0], vec![2.0, 1.0], vec![2.0, 3.0]], gain: 1.0 };
        let (mut g, mut v) = ([0.0; 2], [0.0; 2]);
        guide.at(1.0, &mut g, &mut v);
        assert_eq!((g, v), ([1.0, 0.5], [1.0, 0.5]));
        guide.at(3.0, &mut g, &mut v);
        assert_eq!((g, v), ([2.0, 2.0], [0.0, 1.0]));
        guide.at(-1.0, &mut g, &mut v);
        assert_eq!((g, v), ([0.0, 0.0], [0.0, 0.0]));
        guide.at(7.0, &mut g, &mut v);
        assert_eq!((g, v), ([2.0, 3.0], [0.0, 0.0]));
    }
}
