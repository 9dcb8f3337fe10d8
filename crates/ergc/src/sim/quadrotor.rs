//! The rigid-body quadrotor (docs/method.md#quadrotor): the ERG-guided CBF stack runs on the vehicle's
//! 3-D double-integrator reference model, and a rigid body on SE(3) tracks that model's
//! position x_d with the geometric controller of Lee, Leok & McClamroch (2010).
//!
//! # Frames and units
//! The vehicle is simulated in Lee's frame, whose third axis e₃ points **down**:
//! `ẋ = v`, `m v̇ = m g e₃ − f R e₃`, `Ṙ = R Ω̂`, `J Ω̇ + Ω × JΩ = M`, with f ≥ 0 the total
//! thrust along −b₃ and M the body moment. The mission (regions, obstacles, the governor, the
//! reference model, every trace column and plot) uses a frame whose z axis points **up**. The
//! two are related by the rotation by π about x, `T = diag(1, −1, −1)` (`T = Tᵀ = T⁻¹`):
//! `x_Lee = T x_mission`. A heading `yaw` ψ is measured in the mission frame (counter-clockwise
//! from +x seen from above), so `b₁d = T (cos ψ, sin ψ, 0)`.
//! SI units throughout: m, s, kg, N, N·m, rad; g = 9.81 m/s².
//!
//! # Gains
//! Lee 2010 (§V) uses k_x = 16 m, k_v = 5.6 m, k_R = 8.81, k_Ω = 2.54, with the paper's
//! notation: the plant's `kx` (N/m) and `kv` (N·s/m) are **force gains**, used as given in
//! `A = −kx e_x − kv e_v − m g e₃ + m ẍ_d`; their defaults are 16·mass and 5.6·mass, so that the
//! translational error dynamics `ë_x ≈ −(kx/m) e_x − (kv/m) ė_x` are Lee's for any mass.
//! `kR` (N·m/rad) and `kOmega` (N·m·s/rad) are used as given; they do not scale with J.
//!
//! # Integration
//! The governor and reference model step at the program's dt (100 Hz in the paper scenes). The
//! vehicle is integrated at sub-steps h = dt/N with N = ⌈dt/`substep`⌉ (1 kHz by default); f and
//! M are computed at the start of each sub-step and held over it (a 1 kHz digital controller).
//! Each sub-step is one Runge–Kutta–Munthe-Kaas step of order 4: `R = R₀ exp(θ̂)`, classical RK4
//! on `(θ, x, v, Ω)` with `θ̇ = J_r(θ)⁻¹ Ω`, then `R ← R₀ exp(θ̂)`. R stays on SO(3) to rounding
//! (no re-orthonormalisation is ever applied, so the reported drift is the integrator's).
//!
//! # Desired attitude rates
//! The reference model is linear, `ẋ_ref = A_cl x_ref + E g`, and g is held over each governor
//! step, so x_d, ẋ_d and ẍ_d are exact and analytic inside a step: `ẏ = C ẋ_ref`,
//! `ÿ = C A_cl ẋ_ref`. The controller computes Ω_d and Ω̇_d in closed form from x_d … x_d⁽⁴⁾ (the
//! derivatives of b₃d = −A/‖A‖ and b₂d, as in Lee et al.'s extended version); nothing is
//! differenced. What is approximated is the jerk and snap: at every governor step g jumps by
//! Δg, so ẍ_d jumps by −kp Δg and its true derivative holds an impulse there. By default
//! ([`Feedforward::GovernorRate`]) the impulse is spread over the step: the governor is taken to
//! move at its step rate ġ_k = k_g max(Δ_k, 0) u_g,k, so `x_d⁽³⁾ = C A_cl² ẋ_ref + C A_cl E ġ` and
//! `x_d⁽⁴⁾ = C A_cl³ ẋ_ref + C A_cl² E ġ` (g̈ = 0). [`Feedforward::Held`] uses ġ = 0 instead (the
//! exact right derivatives between jumps), which biases the jerk by kp ġ while g moves. Either
//! way R_d jumps by a small angle at every governor step (ẍ_d is discontinuous), and the
//! attitude feedback absorbs it; the run reports the largest |M| and thrust.

use nalgebra::{DMatrix, Matrix3, SMatrix, SVector, Vector3};
use serde::Serialize;

use crate::check::typed::PlantKind;
use crate::compile::Program;
use crate::sim::erg::Simulator;
use crate::sim::se3::{dexp_inv_right, exp_so3, hat, orthogonality_error, unit_derivatives, vee};
use crate::sim::trace::{EventKind, Trace};

/// Standard gravity used by the vehicle, m/s².
pub const GRAVITY: f64 = 9.81;

/// Default vehicle sub-step, s (1 kHz).
pub const DEFAULT_SUBSTEP: f64 = 1e-3;

/// `e₃` of Lee's frame (down).
fn e3() -> Vector3<f64> {
    Vector3::new(0.0, 0.0, 1.0)
}

/// Mission frame (z up) ↔ Lee frame (z down): `T v = (v₀, −v₁, −v₂)`; T is its own inverse.
#[inline]
pub fn flip(v: &Vector3<f64>) -> Vector3<f64> {
    Vector3::new(v.x, -v.y, -v.z)
}

/// The vehicle's physical and control parameters (units in the module docs).
#[derive(Clone, Debug, Serialize)]
pub struct QuadrotorParams {
    /// Mass m, kg (> 0).
    pub mass: f64,
    /// Principal moments of inertia, kg·m² (all > 0); J = diag(inertia).
    pub inertia: [f64; 3],
    /// Centre-to-rotor distance, m.
    pub arm: f64,
    /// Position force gain k_x, N/m.
    pub kx: f64,
    /// Velocity force gain k_v, N·s/m.
    pub kv: f64,
    /// Attitude gain k_R, N·m/rad.
    pub k_r: f64,
    /// Angular-rate gain k_Ω, N·m·s/rad.
    pub k_omega: f64,
    /// Heading ψ in the mission frame, rad.
    pub yaw: f64,
    /// Initial position in the mission frame (at hover).
    pub start: [f64; 3],
    /// Gravity, m/s².
    pub gravity: f64,
}

impl QuadrotorParams {
    /// The parameters of a `quadrotor` plant; `None` for any other kind.
    pub fn from_plant(kind: &PlantKind) -> Option<QuadrotorParams> {
        match kind {
            PlantKind::Quadrotor { mass, inertia, arm, kx, kv, k_r, k_omega, start, yaw, .. } => Some(QuadrotorParams {
                mass: *mass,
                inertia: *inertia,
                arm: *arm,
                kx: *kx,
                kv: *kv,
                k_r: *k_r,
                k_omega: *k_omega,
                yaw: *yaw,
                start: *start,
                gravity: GRAVITY,
            }),
            _ => None,
        }
    }

    fn j(&self) -> Vector3<f64> {
        Vector3::from(self.inertia)
    }

    /// The desired heading b₁d in Lee's frame.
    pub fn b1d(&self) -> Vector3<f64> {
        flip(&Vector3::new(self.yaw.cos(), self.yaw.sin(), 0.0))
    }
}

/// The rigid body's state in Lee's frame.
#[derive(Clone, Debug, PartialEq)]
pub struct RigidBody {
    /// Position x, m.
    pub x: Vector3<f64>,
    /// Velocity v, m/s.
    pub v: Vector3<f64>,
    /// Attitude R ∈ SO(3) (body → inertial).
    pub r: Matrix3<f64>,
    /// Body angular velocity Ω, rad/s.
    pub omega: Vector3<f64>,
}

/// What is held over one rigid-body step: thrust f, moment M and the acceleration disturbance w.
struct Held {
    thrust: f64,
    moment: Vector3<f64>,
    w: Vector3<f64>,
}

/// The time derivative of `(θ, x, v, Ω)` in one RKMK stage.
struct Rates {
    theta: Vector3<f64>,
    x: Vector3<f64>,
    v: Vector3<f64>,
    omega: Vector3<f64>,
}

impl RigidBody {
    /// At rest at `position` (Lee frame) with attitude `r`.
    pub fn at_rest(position: Vector3<f64>, r: Matrix3<f64>) -> RigidBody {
        RigidBody { x: position, v: Vector3::zeros(), r, omega: Vector3::zeros() }
    }

    /// Rotational kinetic energy ½ ΩᵀJΩ, J.
    pub fn rotational_energy(&self, inertia: &[f64; 3]) -> f64 {
        let j = Vector3::from(*inertia);
        0.5 * self.omega.dot(&j.component_mul(&self.omega))
    }

    /// Angular momentum in the inertial frame, `R J Ω`.
    pub fn angular_momentum(&self, inertia: &[f64; 3]) -> Vector3<f64> {
        self.r * Vector3::from(*inertia).component_mul(&self.omega)
    }

    /// Whether every entry is finite.
    pub fn is_finite(&self) -> bool {
        self.x.iter().chain(self.v.iter()).chain(self.r.iter()).chain(self.omega.iter()).all(|v| v.is_finite())
    }

    fn rates(&self, p: &QuadrotorParams, held: &Held, theta: &Vector3<f64>, v: &Vector3<f64>, omega: &Vector3<f64>) -> Rates {
        let j = p.j();
        let r = self.r * exp_so3(theta);
        let b3 = r.column(2).into_owned();
        let j_omega = j.component_mul(omega);
        Rates {
            theta: dexp_inv_right(theta, omega),
            x: *v,
            v: e3() * p.gravity - b3 * (held.thrust / p.mass) + held.w,
            omega: (held.moment - omega.cross(&j_omega)).component_div(&j),
        }
    }

    /// One RKMK4 step of length h with thrust f and moment M held (module docs).
    pub fn step(&mut self, p: &QuadrotorParams, thrust: f64, moment: &Vector3<f64>, h: f64) {
        self.step_disturbed(p, thrust, moment, &Vector3::zeros(), h);
    }

    /// [`RigidBody::step`] with an acceleration disturbance `w` (Lee frame, m/s²) held over the
    /// step: `m v̇ = m g e₃ − f R e₃ + m w` (a perturbed run's, docs/method.md#perturbed-runs).
    pub fn step_disturbed(&mut self, p: &QuadrotorParams, thrust: f64, moment: &Vector3<f64>, w: &Vector3<f64>, h: f64) {
        let z = Vector3::zeros();
        let held = Held { thrust, moment: *moment, w: *w };
        let k1 = self.rates(p, &held, &z, &self.v, &self.omega);
        let k2 = self.rates(p, &held, &(k1.theta * (h / 2.0)), &(self.v + k1.v * (h / 2.0)), &(self.omega + k1.omega * (h / 2.0)));
        let k3 = self.rates(p, &held, &(k2.theta * (h / 2.0)), &(self.v + k2.v * (h / 2.0)), &(self.omega + k2.omega * (h / 2.0)));
        let k4 = self.rates(p, &held, &(k3.theta * h), &(self.v + k3.v * h), &(self.omega + k3.omega * h));
        let w = h / 6.0;
        let theta = (k1.theta + (k2.theta + k3.theta) * 2.0 + k4.theta) * w;
        self.x += (k1.x + (k2.x + k3.x) * 2.0 + k4.x) * w;
        self.v += (k1.v + (k2.v + k3.v) * 2.0 + k4.v) * w;
        self.omega += (k1.omega + (k2.omega + k3.omega) * 2.0 + k4.omega) * w;
        self.r *= exp_so3(&theta);
    }
}

/// The desired flat outputs: position and its first four derivatives (Lee frame).
#[derive(Clone, Copy, Debug, Default)]
pub struct Desired {
    /// x_d.
    pub x: Vector3<f64>,
    /// ẋ_d.
    pub v: Vector3<f64>,
    /// ẍ_d.
    pub a: Vector3<f64>,
    /// x_d⁽³⁾ (jerk).
    pub jerk: Vector3<f64>,
    /// x_d⁽⁴⁾ (snap).
    pub snap: Vector3<f64>,
}

/// The geometric controller's output and the errors it acted on.
#[derive(Clone, Debug)]
pub struct Control {
    /// Total thrust f, N.
    pub thrust: f64,
    /// Body moment M, N·m.
    pub moment: Vector3<f64>,
    /// The computed desired attitude R_c = [b₁c, b₂c, b₃c].
    pub r_d: Matrix3<f64>,
    /// Ω_c, rad/s.
    pub omega_d: Vector3<f64>,
    /// Ω̇_c, rad/s².
    pub omega_dot_d: Vector3<f64>,
    /// e_x = x − x_d.
    pub e_x: Vector3<f64>,
    /// e_v = v − ẋ_d.
    pub e_v: Vector3<f64>,
    /// e_R = ½ (R_cᵀR − RᵀR_c)^∨.
    pub e_r: Vector3<f64>,
    /// e_Ω = Ω − RᵀR_c Ω_c.
    pub e_omega: Vector3<f64>,
}

/// Lee, Leok & McClamroch (2010) geometric tracking control on SE(3), with the desired
/// attitude's rates in closed form from the flat outputs (module docs).
///
/// `A = −kx e_x − kv e_v − m g e₃ + m ẍ_d`, `f = −A·Re₃`, `b₃c = −A/‖A‖`,
/// `b₂c = b₃c × b₁d/‖b₃c × b₁d‖`, `b₁c = b₂c × b₃c`, and
/// `M = −k_R e_R − k_Ω e_Ω + Ω × JΩ − J (Ω̂ RᵀR_c Ω_c − RᵀR_c Ω̇_c)`.
/// Returns `None` when the thrust direction or the heading is undefined (‖A‖ = 0 or b₃c ∥ b₁d).
pub fn geometric_control(p: &QuadrotorParams, body: &RigidBody, d: &Desired, b1d: &Vector3<f64>) -> Option<Control> {
    let m = p.mass;
    let (kx, kv) = (p.kx, p.kv);
    let j = p.j();
    let e_x = body.x - d.x;
    let e_v = body.v - d.v;
    let a = -e_x * kx - e_v * kv - e3() * (m * p.gravity) + d.a * m;
    let b3 = body.r.column(2).into_owned();
    let thrust = -a.dot(&b3);
    // Derivatives of A along the true dynamics with this thrust.
    let v_dot = e3() * p.gravity - b3 * (thrust / m);
    let e_a = v_dot - d.a;
    let a_dot = -e_v * kx - e_a * kv + d.jerk * m;
    let b3_dot = body.r * hat(&body.omega) * e3();
    let thrust_dot = -a_dot.dot(&b3) - a.dot(&b3_dot);
    let v_ddot = -b3 * (thrust_dot / m) - b3_dot * (thrust / m);
    let e_j = v_ddot - d.jerk;
    let a_ddot = -e_a * kx - e_j * kv + d.snap * m;
    // Desired axes and their derivatives.
    let [b3c, b3c_dot, b3c_ddot] = unit_derivatives(&-a, &-a_dot, &-a_ddot)?;
    let c = b3c.cross(b1d);
    let c_dot = b3c_dot.cross(b1d);
    let c_ddot = b3c_ddot.cross(b1d);
    let [b2c, b2c_dot, b2c_ddot] = unit_derivatives(&c, &c_dot, &c_ddot)?;
    let b1c = b2c.cross(&b3c);
    let b1c_dot = b2c_dot.cross(&b3c) + b2c.cross(&b3c_dot);
    let b1c_ddot = b2c_ddot.cross(&b3c) + b2c_dot.cross(&b3c_dot) * 2.0 + b2c.cross(&b3c_ddot);
    let r_d = Matrix3::from_columns(&[b1c, b2c, b3c]);
    let r_d_dot = Matrix3::from_columns(&[b1c_dot, b2c_dot, b3c_dot]);
    let r_d_ddot = Matrix3::from_columns(&[b1c_ddot, b2c_ddot, b3c_ddot]);
    let omega_d = vee(&(r_d.transpose() * r_d_dot));
    let omega_d_hat = hat(&omega_d);
    let omega_dot_d = vee(&(r_d.transpose() * r_d_ddot - omega_d_hat * omega_d_hat));
    // Attitude errors and the moment.
    let rt_rd = body.r.transpose() * r_d;
    let e_r = vee(&(r_d.transpose() * body.r - rt_rd)) * 0.5;
    let e_omega = body.omega - rt_rd * omega_d;
    let j_omega = j.component_mul(&body.omega);
    let feedforward = hat(&body.omega) * rt_rd * omega_d - rt_rd * omega_dot_d;
    let moment = -e_r * p.k_r - e_omega * p.k_omega + body.omega.cross(&j_omega) - j.component_mul(&feedforward);
    let finite = thrust.is_finite() && moment.iter().all(|v| v.is_finite());
    finite.then_some(Control { thrust, moment, r_d, omega_d, omega_dot_d, e_x, e_v, e_r, e_omega })
}

/// Why a program cannot be flown as a quadrotor.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "error", rename_all = "snake_case")]
pub enum QuadrotorError {
    /// The reference model is not the 3-D double integrator (n = 6, p = 3, m = 3).
    ReferenceShape {
        /// State dimension found.
        n: usize,
        /// Input dimension found.
        m: usize,
        /// Output dimension found.
        p: usize,
    },
    /// A non-physical parameter (mass, inertia, sub-step).
    Parameter {
        /// Which one.
        name: &'static str,
        /// Its value.
        value: f64,
    },
    /// The sub-step reference model could not be discretised.
    Linalg(String),
}

type Mat6 = SMatrix<f64, 6, 6>;
type Vec6 = SVector<f64, 6>;

/// The linear reference model `ẋ_ref = A_cl x_ref + E g` of a compiled quadrotor program, in the
/// mission frame, with its exact sub-step discretisation and its output derivatives.
#[derive(Clone, Debug)]
pub struct ReferenceModel {
    a_cl: Mat6,
    e: SMatrix<f64, 6, 3>,
    /// `C A_clᵏ` for k = 0..3.
    c_powers: [SMatrix<f64, 3, 6>; 4],
    /// `C A_clᵏ E` for k = 0..2.
    c_powers_e: [SMatrix<f64, 3, 3>; 3],
    c: SMatrix<f64, 3, 6>,
    phi_h: Mat6,
    gamma_h: SMatrix<f64, 6, 3>,
}

impl ReferenceModel {
    /// The reference model of `program`, discretised at the sub-step `h`.
    pub fn new(program: &Program, h: f64) -> Result<ReferenceModel, QuadrotorError> {
        let pl = &program.plant;
        if (pl.n, pl.m, pl.p) != (6, 3, 3) {
            return Err(QuadrotorError::ReferenceShape { n: pl.n, m: pl.m, p: pl.p });
        }
        let (a, b, c, k) = (pl.a.to_dmatrix(), pl.b.to_dmatrix(), pl.c.to_dmatrix(), pl.k.to_dmatrix());
        let a_cl: DMatrix<f64> = &a + &b * &k;
        let e: DMatrix<f64> = &b * (pl.mu.to_dmatrix() - &k * pl.mx.to_dmatrix());
        let (phi_h, gamma_h) = crate::linalg::zoh(&a_cl, &e, h).map_err(|e| QuadrotorError::Linalg(format!("{e:?}")))?;
        let a_cl = Mat6::from_fn(|i, j| a_cl[(i, j)]);
        let c = SMatrix::<f64, 3, 6>::from_fn(|i, j| c[(i, j)]);
        let mut c_powers = [c; 4];
        for k in 1..4 {
            c_powers[k] = c_powers[k - 1] * a_cl;
        }
        let e = SMatrix::<f64, 6, 3>::from_fn(|i, j| e[(i, j)]);
        let c_powers_e = [c_powers[0] * e, c_powers[1] * e, c_powers[2] * e];
        Ok(ReferenceModel {
            a_cl,
            e,
            c_powers,
            c_powers_e,
            c,
            phi_h: Mat6::from_fn(|i, j| phi_h[(i, j)]),
            gamma_h: SMatrix::<f64, 6, 3>::from_fn(|i, j| gamma_h[(i, j)]),
        })
    }

    /// y, ẏ, ÿ, y⁽³⁾, y⁽⁴⁾ at state `x` for a governor at g moving at ġ (g̈ = 0):
    /// `ẋ = A_cl x + E g`, `ẏ = C ẋ`, `y⁽ᵏ⁺¹⁾ = C A_clᵏ ẋ + C A_clᵏ⁻¹ E ġ` (k = 1, 2, 3).
    /// With ġ = 0 these are the exact right derivatives of the held-g model; for the double
    /// integrator `C E = 0`, so ÿ is exact for any ġ and only jerk and snap see ġ.
    pub fn outputs(&self, x: &Vec6, g: &Vector3<f64>, g_dot: &Vector3<f64>) -> [Vector3<f64>; 5] {
        let x_dot = self.a_cl * x + self.e * g;
        [
            self.c * x,
            self.c_powers[0] * x_dot,
            self.c_powers[1] * x_dot + self.c_powers_e[0] * g_dot,
            self.c_powers[2] * x_dot + self.c_powers_e[1] * g_dot,
            self.c_powers[3] * x_dot + self.c_powers_e[2] * g_dot,
        ]
    }

    /// `C E` (zero for the double integrator: the governor enters through the acceleration).
    pub fn output_feedthrough(&self) -> SMatrix<f64, 3, 3> {
        self.c_powers_e[0]
    }

    /// `x(t + h) = Φ_h x + Γ_h g`, exact with g held.
    pub fn propagate(&self, x: &Vec6, g: &Vector3<f64>) -> Vec6 {
        self.phi_h * x + self.gamma_h * g
    }

    /// The desired flat outputs for the vehicle (converted to Lee's frame); ġ as in
    /// [`ReferenceModel::outputs`].
    pub fn desired(&self, x: &Vec6, g: &Vector3<f64>, g_dot: &Vector3<f64>) -> Desired {
        let [y, y1, y2, y3, y4] = self.outputs(x, g, g_dot);
        Desired { x: flip(&y), v: flip(&y1), a: flip(&y2), jerk: flip(&y3), snap: flip(&y4) }
    }
}

/// Options of the quadrotor simulation.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct QuadrotorOptions {
    /// Longest vehicle sub-step, s; the governor step dt is split into ⌈dt/substep⌉ equal parts.
    pub substep: f64,
    /// How the jerk and snap fed forward to the attitude loop treat the governor's motion.
    pub feedforward: Feedforward,
}

impl Default for QuadrotorOptions {
    fn default() -> Self {
        QuadrotorOptions { substep: DEFAULT_SUBSTEP, feedforward: Feedforward::GovernorRate }
    }
}

/// The governor model behind x_d⁽³⁾ and x_d⁽⁴⁾ (x_d, ẋ_d and ẍ_d are exact either way).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Feedforward {
    /// g held over the governor step (ġ = 0): the exact right derivatives of the reference
    /// model between jumps. While the governor moves, the jump of ẍ_d at every step (−kp Δg) is
    /// left out, so the jerk is biased by kp ġ and the attitude loop carries a steady error.
    Held,
    /// g moving at its step rate ġ_k = k_g max(Δ_k, 0) u_g,k (g̈ = 0): the impulse of each
    /// jump of ẍ_d is spread over the step, which is the mean jerk of the reference model.
    GovernorRate,
}

/// A value and when it happened.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Peak {
    /// The value.
    pub value: f64,
    /// Its time, s.
    pub at: f64,
}

impl Peak {
    fn max() -> Peak {
        Peak { value: f64::NEG_INFINITY, at: 0.0 }
    }
    fn min() -> Peak {
        Peak { value: f64::INFINITY, at: 0.0 }
    }
    fn raise(&mut self, v: f64, t: f64) {
        if v > self.value {
            *self = Peak { value: v, at: t };
        }
    }
    fn lower(&mut self, v: f64, t: f64) {
        if v < self.value {
            *self = Peak { value: v, at: t };
        }
    }
}

/// Extremes over every vehicle sub-step (not only the governor samples).
#[derive(Clone, Debug, Serialize)]
pub struct VehicleExtremes {
    /// Smallest thrust f, N.
    pub thrust_min: Peak,
    /// Largest thrust f, N.
    pub thrust_max: Peak,
    /// Largest ‖M‖, N·m.
    pub moment_max: Peak,
    /// Largest |M_i| per body axis, N·m.
    pub moment_axis_max: [Peak; 3],
    /// Largest tilt (angle between the thrust axis and the vertical), rad.
    pub tilt_max: Peak,
    /// Largest ‖Ω‖, rad/s.
    pub rate_max: Peak,
    /// Largest position tracking error ‖x − x_d‖, m.
    pub tracking_error_max: Peak,
    /// Largest ‖e_R‖.
    pub attitude_error_max: Peak,
    /// Largest ‖RᵀR − I‖_F.
    pub orthogonality_max: Peak,
    /// Largest |det R − 1|.
    pub determinant_max: Peak,
    /// Smallest vehicle clearance (centre distance minus arm) per obstacle, m.
    pub clearance_min: Vec<Peak>,
}

/// The vehicle's own columns, one entry per governor sample (aligned with `Trace::t`), and its
/// extremes over every sub-step. Positions and velocities are in the mission frame (z up);
/// moments are in the body frame.
#[derive(Clone, Debug, Serialize)]
pub struct VehicleTrace {
    /// The sub-step length h, s.
    pub substep: f64,
    /// Sub-steps per governor step.
    pub substeps_per_step: usize,
    /// The jerk and snap model used.
    pub feedforward: Feedforward,
    /// The reference model's position x_d (the ERG "agent" output), per axis.
    pub reference: Vec<Vec<f64>>,
    /// The reference model's clearance to each obstacle (signed distance minus arm).
    pub reference_clearance: Vec<Vec<f64>>,
    /// Samples at which the reference model's clearance was negative.
    pub reference_collisions: usize,
    /// The vehicle's velocity, per axis.
    pub velocity: Vec<Vec<f64>>,
    /// Thrust f, N.
    pub thrust: Vec<f64>,
    /// Body moment M, N·m, per axis.
    pub moment: Vec<Vec<f64>>,
    /// Tilt, rad.
    pub tilt: Vec<f64>,
    /// ‖x − x_d‖, m.
    pub tracking_error: Vec<f64>,
    /// ‖e_R‖.
    pub attitude_error: Vec<f64>,
    /// Extremes over every sub-step.
    pub extremes: VehicleExtremes,
}

/// A quadrotor run: the ERG trace with `y` and `clearance` replaced by the **vehicle's**
/// position and clearance (so that monitoring, completion times and collision events are the
/// vehicle's), and the vehicle's own columns.
#[derive(Clone, Debug)]
pub struct QuadrotorRun {
    /// The ERG trace; `y`, `clearance` and the collision event are the vehicle's; `x` and `u`
    /// are the reference model's state and input ẍ_d.
    pub trace: Trace,
    /// The vehicle's columns.
    pub vehicle: VehicleTrace,
    /// The vehicle's final state (Lee frame).
    pub final_state: RigidBody,
}

/// The tilt of attitude R: the angle between the body thrust axis b₃ and e₃, rad.
pub fn tilt(r: &Matrix3<f64>) -> f64 {
    r[(2, 2)].clamp(-1.0, 1.0).acos()
}

/// The hover attitude with heading b₁d: b₃ = e₃, b₂ = e₃ × b₁d/‖·‖, b₁ = b₂ × b₃.
fn hover_attitude(b1d: &Vector3<f64>) -> Matrix3<f64> {
    let b3 = e3();
    let b2 = b3.cross(b1d).normalize();
    Matrix3::from_columns(&[b2.cross(&b3), b2, b3])
}

/// Records the quantities of one control evaluation and the state it acted on.
struct Recorder<'p> {
    prog: &'p Program,
    arm: f64,
    v: VehicleTrace,
}

impl Recorder<'_> {
    fn state(&mut self, t: f64, body: &RigidBody, trace: &mut Trace) {
        let x = &mut self.v.extremes;
        x.tilt_max.raise(tilt(&body.r), t);
        x.rate_max.raise(body.omega.norm(), t);
        x.orthogonality_max.raise(orthogonality_error(&body.r), t);
        x.determinant_max.raise((body.r.determinant() - 1.0).abs(), t);
        let y = flip(&body.x);
        for (j, ob) in self.prog.obstacles.iter().enumerate() {
            let c = ob.shape.signed_distance(y.as_slice()) - self.arm;
            x.clearance_min[j].lower(c, t);
            if c < 0.0 {
                trace.event(EventKind::Collision, t, c, |a, b| a < b, &ob.name);
            }
        }
    }

    fn control(&mut self, t: f64, c: &Control) {
        let x = &mut self.v.extremes;
        x.thrust_min.lower(c.thrust, t);
        x.thrust_max.raise(c.thrust, t);
        x.moment_max.raise(c.moment.norm(), t);
        for i in 0..3 {
            x.moment_axis_max[i].raise(c.moment[i].abs(), t);
        }
        x.tracking_error_max.raise(c.e_x.norm(), t);
        x.attitude_error_max.raise(c.e_r.norm(), t);
    }
}

/// Flies `program` (a compiled quadrotor mission) with the vehicle `params`: the ERG loop on the
/// reference model at dt, the rigid body at sub-steps (module docs).
///
/// Guarantees: never panics; a non-finite vehicle state or an undefined controller (‖A‖ = 0)
/// stops the run with a [`EventKind::NonFinite`] event, and a vehicle output outside the scene
/// bound ([`Program::scene_bound`]) or a velocity or body rate beyond the divergence bound with a
/// [`EventKind::Diverged`] one, at the governor's samples; every vehicle clearance below zero, at
/// any sub-step, is a [`EventKind::Collision`] event. The reference model's own collisions are
/// counted in [`VehicleTrace::reference_collisions`] instead.
pub fn simulate(program: &Program, params: &QuadrotorParams, options: &QuadrotorOptions) -> Result<QuadrotorRun, QuadrotorError> {
    simulate_in(program, params, options, None)
}

/// What a perturbed copy changes about the vehicle and its world, unknown to the controller
/// (docs/method.md#perturbed-runs): the rigid body's true mass and inertia (the geometric
/// controller computes with the file's), its start, and an acceleration disturbance.
#[derive(Clone, Debug, PartialEq)]
pub struct VehicleTruth {
    /// The vehicle's true mass, kg.
    pub mass: f64,
    /// Its true principal moments of inertia, kg·m².
    pub inertia: [f64; 3],
    /// Offset of its start position (m) from the file's, mission frame.
    pub start_position: [f64; 3],
    /// Its start velocity (m/s), mission frame (the file's vehicle starts at rest).
    pub start_velocity: [f64; 3],
    /// The acceleration disturbance w_k (m/s², mission frame) held over governor step k; a
    /// missing step has none.
    pub w: Vec<[f64; 3]>,
}

/// [`simulate`] with the vehicle of `truth` in place of `params`' own (`None`: the file's
/// vehicle, exactly [`simulate`]). The ERG loop and the geometric controller compute with
/// `params`; the rigid body moves with the truth's mass, inertia, start and disturbance.
pub fn simulate_in(
    program: &Program,
    params: &QuadrotorParams,
    options: &QuadrotorOptions,
    truth: Option<&VehicleTruth>,
) -> Result<QuadrotorRun, QuadrotorError> {
    let mut vehicle = params.clone();
    if let Some(t) = truth {
        vehicle.mass = t.mass;
        vehicle.inertia = t.inertia;
    }
    for (name, value) in [
        ("mass", params.mass.min(vehicle.mass)),
        ("inertia", params.inertia.iter().chain(&vehicle.inertia).copied().fold(f64::INFINITY, f64::min)),
        ("substep", options.substep),
    ] {
        if !(value.is_finite() && value > 0.0) {
            return Err(QuadrotorError::Parameter { name, value });
        }
    }
    let dt = program.simulate.dt;
    let substeps = ((dt / options.substep) - 1e-9).ceil().max(1.0) as usize;
    let h = dt / substeps as f64;
    let model = ReferenceModel::new(program, h)?;
    let b1d = params.b1d();
    let samples = program.simulate.steps + 1;
    let obstacles = program.obstacles.len();
    let columns = |k: usize| vec![Vec::with_capacity(samples); k];
    let mut rec = Recorder {
        prog: program,
        arm: params.arm,
        v: VehicleTrace {
            substep: h,
            substeps_per_step: substeps,
            feedforward: options.feedforward,
            reference: columns(3),
            reference_clearance: columns(obstacles),
            reference_collisions: 0,
            velocity: columns(3),
            thrust: Vec::with_capacity(samples),
            moment: columns(3),
            tilt: Vec::with_capacity(samples),
            tracking_error: Vec::with_capacity(samples),
            attitude_error: Vec::with_capacity(samples),
            extremes: VehicleExtremes {
                thrust_min: Peak::min(),
                thrust_max: Peak::max(),
                moment_max: Peak::max(),
                moment_axis_max: [Peak::max(); 3],
                tilt_max: Peak::max(),
                rate_max: Peak::max(),
                tracking_error_max: Peak::max(),
                attitude_error_max: Peak::max(),
                orthogonality_max: Peak::max(),
                determinant_max: Peak::max(),
                clearance_min: vec![Peak::min(); obstacles],
            },
        },
    };
    let mut sim = Simulator::new(program);
    // The vehicle's clearance replaces the reference model's in each obstacle's column.
    let mut trace = Trace::with_every_clearance(program);
    let scene = program.scene_bound();
    let mut body = RigidBody::at_rest(flip(&Vector3::from(params.start)), hover_attitude(&b1d));
    if let Some(t) = truth {
        body.x += flip(&Vector3::from(t.start_position));
        body.v = flip(&Vector3::from(t.start_velocity));
    }
    let disturbance = |k: usize| truth.and_then(|t| t.w.get(k)).map_or_else(Vector3::zeros, |w| flip(&Vector3::from(*w)));
    let stop = |trace: &mut Trace, t: f64, what: &str| {
        trace.event(EventKind::NonFinite, t, f64::NAN, |_, _| false, what);
        trace.stopped_early = true;
    };
    let clock = super::Clock::new(dt);
    for k in 0..samples {
        let t = clock.at(k);
        // The ERG step records the reference model's sample; keep the vehicle's collision record.
        let collisions = trace.find(EventKind::Collision).cloned();
        let Some(step) = sim.step(t, &mut trace) else {
            trace.stopped_early = true;
            break;
        };
        trace.events.retain(|e| e.kind != EventKind::Collision);
        trace.events.extend(collisions);
        let y = flip(&body.x);
        for i in 0..3 {
            let column = &mut trace.y[i];
            let reference = column.pop().unwrap_or(f64::NAN);
            rec.v.reference[i].push(reference);
            column.push(y[i]);
        }
        let mut reference_hit = false;
        for (j, ob) in program.obstacles.iter().enumerate() {
            let column = &mut trace.clearance[j];
            let c_ref = column.pop().unwrap_or(f64::NAN);
            reference_hit |= c_ref < 0.0;
            rec.v.reference_clearance[j].push(c_ref);
            column.push(ob.shape.signed_distance(y.as_slice()) - params.arm);
        }
        rec.v.reference_collisions += usize::from(reference_hit);
        // The vehicle leaving the scene, or a state or body rate beyond the divergence bound,
        // fails the run (E0508) as it does for the reference model.
        let rates = [body.v.as_slice(), body.omega.as_slice()].concat();
        if let Some(d) = crate::sim::trace::left_scene(y.as_slice(), &scene) {
            trace.event(EventKind::Diverged, t, d, |a, b| a > b, &format!("vehicle {}", crate::sim::trace::scene_detail(&scene)));
            trace.stopped_early = true;
            break;
        }
        if let Some(v) = crate::sim::trace::diverged(&rates) {
            trace.event(EventKind::Diverged, t, v.abs(), |a, b| a > b, "vehicle velocity or body rate");
            trace.stopped_early = true;
            break;
        }
        if k == 0 {
            rec.state(t, &body, &mut trace);
        }
        // The reference state at t_k and the governor held over [t_k, t_k+1).
        let mut x_ref = Vec6::from_column_slice(sim.state());
        let g = Vector3::from_column_slice(sim.governor());
        let g_dot = match options.feedforward {
            Feedforward::Held => Vector3::zeros(),
            Feedforward::GovernorRate => {
                Vector3::from_column_slice(sim.direction()) * (program.governor.gain * step.lambda * step.dsm.max(0.0))
            }
        };
        let Some(mut control) = geometric_control(params, &body, &model.desired(&x_ref, &g, &g_dot), &b1d) else {
            stop(&mut trace, t, "quadrotor controller (thrust direction or heading undefined)");
            break;
        };
        rec.control(t, &control);
        let vel = flip(&body.v);
        for i in 0..3 {
            rec.v.velocity[i].push(vel[i]);
            rec.v.moment[i].push(control.moment[i]);
        }
        rec.v.thrust.push(control.thrust);
        rec.v.tilt.push(tilt(&body.r));
        rec.v.tracking_error.push(control.e_x.norm());
        rec.v.attitude_error.push(control.e_r.norm());
        if k + 1 == samples {
            break;
        }
        let mut failed = false;
        let w = disturbance(k);
        for i in 0..substeps {
            body.step_disturbed(&vehicle, control.thrust, &control.moment, &w, h);
            x_ref = model.propagate(&x_ref, &g);
            let ts = t + (i + 1) as f64 * h;
            if !body.is_finite() {
                stop(&mut trace, ts, "quadrotor state");
                failed = true;
                break;
            }
            rec.state(ts, &body, &mut trace);
            if i + 1 < substeps {
                match geometric_control(params, &body, &model.desired(&x_ref, &g, &g_dot), &b1d) {
                    Some(c) => control = c,
                    None => {
                        stop(&mut trace, ts, "quadrotor controller (thrust direction or heading undefined)");
                        failed = true;
                        break;
                    }
                }
                rec.control(ts, &control);
            }
        }
        if failed {
            break;
        }
        sim.advance();
    }
    Ok(QuadrotorRun { trace, vehicle: rec.v, final_state: body })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn lee_params() -> QuadrotorParams {
        QuadrotorParams {
            mass: 4.34,
            inertia: [0.0820, 0.0845, 0.1377],
            arm: 0.315,
            kx: 16.0 * 4.34,
            kv: 5.6 * 4.34,
            k_r: 8.81,
            k_omega: 2.54,
            yaw: 0.0,
            start: [0.0, 0.0, 1.0],
            gravity: GRAVITY,
        }
    }

    fn compiled(text: &str) -> (crate::check::Mission, Program) {
        let fe = crate::pipeline::front_end(0, text, &crate::check::CheckOptions { name: "quadrotor".into(), overrides: vec![] });
        let mission = fe.mission.unwrap_or_else(|| panic!("{:?}", fe.diagnostics));
        let (program, _) = crate::compile::compile(&mission).unwrap();
        (mission, program)
    }

    /// The disturbance enters as an acceleration: with no thrust and no moment the body falls
    /// with g e₃ + w, x(t) = x₀ + v₀ t + ½ (g e₃ + w) t², which RK4 integrates exactly.
    #[test]
    fn a_disturbance_is_an_acceleration() {
        let p = lee_params();
        let w = Vector3::new(0.3, -0.2, 0.7);
        let mut body = RigidBody::at_rest(Vector3::new(1.0, 2.0, -3.0), Matrix3::identity());
        body.v = Vector3::new(0.5, 0.0, -0.25);
        let (x0, v0) = (body.x, body.v);
        let (h, steps) = (1e-2, 150);
        for _ in 0..steps {
            body.step_disturbed(&p, 0.0, &Vector3::zeros(), &w, h);
        }
        let t = h * steps as f64;
        let exact = x0 + v0 * t + (e3() * p.gravity + w) * (0.5 * t * t);
        assert!((body.x - exact).norm() < 1e-11, "{} vs {}", body.x, exact);
        assert!((body.v - (v0 + (e3() * p.gravity + w) * t)).norm() < 1e-11);
    }

    /// `simulate_in` with the file's own vehicle and no disturbance is `simulate`, sample for
    /// sample; a heavier vehicle than the controller assumes sags below its reference.
    #[test]
    fn the_truth_changes_the_vehicle_only() {
        let (mission, program) = compiled(include_str!("../../../../specs/paper/quadrotor.stl"));
        let params = QuadrotorParams::from_plant(&mission.plant.as_ref().unwrap().kind).unwrap();
        let options = QuadrotorOptions::default();
        let nominal = simulate(&program, &params, &options).unwrap();
        let same =
            VehicleTruth { mass: params.mass, inertia: params.inertia, start_position: [0.0; 3], start_velocity: [0.0; 3], w: vec![] };
        let run = simulate_in(&program, &params, &options, Some(&same)).unwrap();
        assert_eq!(run.trace.y, nominal.trace.y);
        assert_eq!(run.vehicle.tracking_error, nominal.vehicle.tracking_error);
        let heavy = VehicleTruth { mass: params.mass * 1.1, ..same };
        let run = simulate_in(&program, &params, &options, Some(&heavy)).unwrap();
        // The reference model is the controller's and does not change.
        assert_eq!(run.vehicle.reference, nominal.vehicle.reference);
        let worst = |r: &QuadrotorRun| r.vehicle.tracking_error.iter().copied().fold(0.0f64, f64::max);
        assert!(worst(&run) > 2.0 * worst(&nominal), "{} vs {}", worst(&run), worst(&nominal));
    }

    #[test]
    fn torque_free_rotation_conserves_energy_and_angular_momentum() {
        let p = lee_params();
        let mut body = RigidBody::at_rest(Vector3::zeros(), exp_so3(&Vector3::new(0.3, -0.5, 0.2)));
        // A tumble about all three axes, near the unstable intermediate axis.
        body.omega = Vector3::new(0.8, 2.5, -1.5);
        let (e0, pi0) = (body.rotational_energy(&p.inertia), body.angular_momentum(&p.inertia));
        let mut worst = (0.0f64, 0.0f64, 0.0f64);
        for _ in 0..10_000 {
            body.step(&p, 0.0, &Vector3::zeros(), 1e-3);
            worst.0 = worst.0.max((body.rotational_energy(&p.inertia) - e0).abs() / e0);
            worst.1 = worst.1.max((body.angular_momentum(&p.inertia) - pi0).norm() / pi0.norm());
            worst.2 = worst.2.max(orthogonality_error(&body.r).max((body.r.determinant() - 1.0).abs()));
        }
        eprintln!("torque-free 10 s at 1 kHz: energy {:.2e}, momentum {:.2e}, SO(3) {:.2e}", worst.0, worst.1, worst.2);
        assert!(worst.0 < 1e-9 && worst.1 < 1e-9 && worst.2 < 1e-9, "{worst:?}");
    }

    #[test]
    fn rkmk4_is_fourth_order() {
        // Halving h divides the attitude error after 1 s by about 2⁴.
        let p = lee_params();
        let run = |h: f64| {
            let mut b = RigidBody::at_rest(Vector3::zeros(), Matrix3::identity());
            b.omega = Vector3::new(3.0, -6.0, 4.0);
            for _ in 0..(1.0 / h).round() as usize {
                b.step(&p, 30.0, &Vector3::new(0.2, -0.1, 0.05), h);
            }
            b
        };
        let exact = run(1e-4);
        let err = |h: f64| {
            let b = run(h);
            (b.r - exact.r).norm() + (b.omega - exact.omega).norm()
        };
        let ratio = err(4e-3) / err(2e-3);
        assert!((12.0..20.0).contains(&ratio), "{ratio}");
    }

    #[test]
    fn hover_with_weight_thrust_and_no_moment_stays_put() {
        let p = lee_params();
        let start = Vector3::new(1.0, -2.0, -1.5);
        let mut body = RigidBody::at_rest(start, Matrix3::identity());
        for _ in 0..10_000 {
            body.step(&p, p.mass * p.gravity, &Vector3::zeros(), 1e-3);
        }
        assert!((body.x - start).norm() < 1e-12 && body.v.norm() < 1e-12 && body.omega.norm() == 0.0, "{body:?}");
        // The controller at hover commands exactly that.
        let d = Desired { x: start, ..Desired::default() };
        let c = geometric_control(&p, &body, &d, &p.b1d()).unwrap();
        assert!((c.thrust - p.mass * p.gravity).abs() < 1e-12 && c.moment.norm() < 1e-12, "{c:?}");
    }

    #[test]
    fn desired_angular_velocity_and_acceleration_are_the_rates_of_the_desired_attitude() {
        // Track a smooth figure eight with a fine step so that the closed loop is nearly
        // continuous; compare Ω_d, Ω̇_d with central differences of R_d and Ω_d along it.
        let p = lee_params();
        let desired = |t: f64| {
            let (s, c) = (t.sin(), t.cos());
            let (s2, c2) = ((2.0 * t).sin(), (2.0 * t).cos());
            Desired {
                x: Vector3::new(2.0 * s, s2, -1.0),
                v: Vector3::new(2.0 * c, 2.0 * c2, 0.0),
                a: Vector3::new(-2.0 * s, -4.0 * s2, 0.0),
                jerk: Vector3::new(-2.0 * c, -8.0 * c2, 0.0),
                snap: Vector3::new(2.0 * s, 16.0 * s2, 0.0),
            }
        };
        let mut body = RigidBody::at_rest(Vector3::new(0.3, -0.2, -0.8), exp_so3(&Vector3::new(0.1, 0.05, 0.0)));
        let h = 1e-5;
        let mut history = vec![];
        for k in 0..=150_000 {
            let t = k as f64 * h;
            let c = geometric_control(&p, &body, &desired(t), &p.b1d()).unwrap();
            if k >= 149_000 && k % 500 == 0 {
                history.push(c.clone());
            }
            body.step(&p, c.thrust, &c.moment, h);
        }
        // history[0], [1], [2] at t = 1.49, 1.495, 1.5 s.
        let delta = 500.0 * h;
        let omega_fd = vee(&(history[1].r_d.transpose() * (history[2].r_d - history[0].r_d))) / (2.0 * delta);
        let omega_dot_fd = (history[2].omega_d - history[0].omega_d) / (2.0 * delta);
        let c = &history[1];
        assert!((omega_fd - c.omega_d).norm() < 1e-4 * (1.0 + c.omega_d.norm()), "{omega_fd} vs {}", c.omega_d);
        assert!((omega_dot_fd - c.omega_dot_d).norm() < 1e-3 * (1.0 + c.omega_dot_d.norm()), "{omega_dot_fd} vs {}", c.omega_dot_d);
        // And it tracks: the initial 0.36 m offset has decayed by more than ten times.
        assert!(c.e_x.norm() < 0.03 && c.e_r.norm() < 0.01, "{c:?}");
    }

    #[test]
    fn reference_model_derivatives_are_analytic_within_a_step() {
        let (_, program) = compiled(include_str!("../../../../specs/paper/quadrotor.stl"));
        let h = 1e-4;
        let model = ReferenceModel::new(&program, h).unwrap();
        let x = Vec6::from_column_slice(&[0.1, -0.2, 1.1, 0.5, 0.3, -0.4]);
        let g = Vector3::new(1.0, 0.5, 1.5);
        let z = Vector3::zeros();
        let (o0, o1) = (model.outputs(&x, &g, &z), model.outputs(&model.propagate(&x, &g), &g, &z));
        for k in 0..4 {
            // Forward differences of each derivative reproduce the next one to O(h).
            let fd = (o1[k] - o0[k]) / h;
            assert!((fd - o0[k + 1]).norm() < 1e-3 * (1.0 + o0[k + 1].norm()), "derivative {k}: {fd} vs {}", o0[k + 1]);
        }
        // y'' = kp (y − g) + kd y' for the double integrator, and C E = 0.
        let expect = (o0[0] - g) * -6.0 + o0[1] * -4.0;
        assert!((o0[2] - expect).norm() < 1e-12);
        assert_eq!(model.output_feedthrough(), SMatrix::<f64, 3, 3>::zeros());
        // With g moving at ġ (refreshed every 0.1 ms), the jerk is the derivative of ÿ.
        let g_dot = Vector3::new(0.4, -0.3, 0.2);
        let mut s = x;
        for k in 0..100 {
            s = model.propagate(&s, &(g + g_dot * (k as f64 * h)));
        }
        let moved = model.outputs(&s, &(g + g_dot * (100.0 * h)), &g_dot);
        let mid = model.outputs(&x, &g, &g_dot);
        let fd = (moved[2] - mid[2]) / (100.0 * h);
        assert!((fd - mid[3]).norm() < 2e-2 * (1.0 + mid[3].norm()), "{fd} vs {}", mid[3]);
    }

    #[test]
    fn feeding_forward_the_governor_rate_removes_the_steady_attitude_error() {
        let (mission, program) = compiled(include_str!("../../../../specs/paper/quadrotor.stl"));
        let params = QuadrotorParams::from_plant(&mission.plant.as_ref().unwrap().kind).unwrap();
        let fly = |feedforward| {
            simulate(&program, &params, &QuadrotorOptions { feedforward, ..QuadrotorOptions::default() }).unwrap().vehicle.extremes
        };
        let (held, rate) = (fly(Feedforward::Held), fly(Feedforward::GovernorRate));
        eprintln!(
            "held: tracking {:.4} m, |e_R| {:.4}, |M| {:.4}; governor rate: tracking {:.4} m, |e_R| {:.4}, |M| {:.4}",
            held.tracking_error_max.value,
            held.attitude_error_max.value,
            held.moment_max.value,
            rate.tracking_error_max.value,
            rate.attitude_error_max.value,
            rate.moment_max.value
        );
        assert!(rate.tracking_error_max.value < held.tracking_error_max.value);
        assert!(rate.attitude_error_max.value < held.attitude_error_max.value);
    }

    #[test]
    fn paper_mission_is_flown_safely_by_the_rigid_body() {
        let (mission, program) = compiled(include_str!("../../../../specs/paper/quadrotor.stl"));
        let params = QuadrotorParams::from_plant(&mission.plant.as_ref().unwrap().kind).unwrap();
        let run = simulate(&program, &params, &QuadrotorOptions::default()).unwrap();
        let x = &run.vehicle.extremes;
        assert_eq!(run.vehicle.substeps_per_step, 10);
        assert!(!run.trace.stopped_early && run.trace.len() == program.simulate.steps + 1);
        assert!(x.orthogonality_max.value < 1e-9 && x.determinant_max.value < 1e-9, "{x:?}");
        assert!(x.clearance_min.iter().all(|c| c.value >= 0.0), "{:?}", x.clearance_min);
        assert!(run.trace.dsm.iter().all(|d| *d > 0.0));
        assert!(run.trace.find(EventKind::Collision).is_none() && run.vehicle.reference_collisions == 0);
        // The spec holds on the vehicle's own position.
        let agent = crate::report::spec_result(&mission, "", &run.trace.t, &run.trace.y).unwrap();
        assert!(agent.satisfied, "{agent:?}");
        eprintln!("{x:#?}");
    }
}
