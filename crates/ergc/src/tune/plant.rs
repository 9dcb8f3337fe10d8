//! The tuned parameters θ and the θ-derivatives of the compiled plant: K, P, κ, the input-bound
//! constants, Φ and Γ.
//!
//! K is affine in every tunable parameter (`K(θ) = K₀ + Σ_i (θ_i − θ₀_i) D_i`), so each parameter
//! is a direction `D_i = ∂K/∂θ_i`. With `A_cl = A + BK` and `E = B (Mu − K Mx)`:
//!
//! - `∂A_cl = B D_i`, `∂E = −B D_i Mx` (Mx, Mu do not depend on K);
//! - `∂P` solves the Lyapunov equation `A_clᵀ ∂P + ∂P A_cl = −(∂A_clᵀ P + P ∂A_cl)`;
//! - `κ = λ_max(M)`, `M = C P⁻¹ Cᵀ`, `∂M = −W ᵀ ∂P W` with `W = P⁻¹Cᵀ`. When λ_max is repeated
//!   (the paper's gains: `M = κ I₂`) the directional derivative is `λ_max(Uᵀ ∂M U)` with U an
//!   orthonormal basis of the top eigenspace (the right derivative, and the derivative when the
//!   perturbation keeps the eigenvalue repeated, as per-axis gains `[kp I, kd I]` do);
//! - `∂(K_r P⁻¹ K_rᵀ) = 2 D_r P⁻¹ K_rᵀ − w_rᵀ ∂P w_r`, `w_r = P⁻¹ K_rᵀ`;
//! - `[[Φ, Γ], [0, I]] = expm(N)`, `N = [[A_cl, E], [0, 0]]·dt`, so `∂[[Φ, Γ],[0, I]]` is the
//!   top-right block of `expm([[N, ∂N], [0, N]])` (the derivative of the matrix exponential by
//!   the block-triangular augmentation).

use nalgebra::DMatrix;

use crate::check::plants::TunableError;
use crate::check::typed::{Lyapunov, Matrix, Mission};
use crate::compile::Program;
use crate::diagnostics::{Code, Diagnostic};
use crate::linalg;
use crate::span::Span;

/// Why a mission cannot be tuned (each becomes a diagnostic with a code: [`TuneError::diagnostic`]).
#[derive(Clone, Debug, PartialEq)]
pub enum TuneError {
    /// The mission has no plant (E0412).
    NoPlant,
    /// The plant kind has no tunable gain the ERG loop differentiates (an LQR gain): E0420.
    Unsupported {
        /// What and why.
        reason: String,
    },
    /// A parameter name that is not a tunable parameter of this plant (E0209, as the checker
    /// reports it; reached here only by a mission built without the checker).
    UnknownParameter {
        /// The name.
        name: String,
        /// The names this plant accepts.
        accepted: Vec<String>,
    },
    /// The mission does not compile at these parameters (E0422).
    Compile {
        /// The parameter values.
        theta: Vec<f64>,
        /// The compiler's errors, formatted.
        reason: String,
    },
    /// A linear-algebra step of the derivative failed (E0423).
    Linalg {
        /// What failed.
        reason: String,
    },
    /// The run could not be monitored for its completion times (E0425).
    Monitor {
        /// The monitor's error, formatted.
        reason: String,
    },
    /// The mission's governor sets `lyapunov = optimized` (E0428): the sensitivities
    /// differentiate P(θ) through the Lyapunov equation with `Q_V = I`, not through the
    /// semidefinite programs that choose the optimized P.
    OptimizedLyapunov {
        /// The `lyapunov` value.
        span: Option<Span>,
    },
    /// The run at the mission's own gains is not safe, and tuning from it was not asked for
    /// (E0426).
    UnsafeStart {
        /// The run's minimum Δ.
        dsm_min: f64,
    },
}

impl std::fmt::Display for TuneError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            TuneError::NoPlant => write!(f, "the file has no plant to tune"),
            TuneError::Unsupported { reason } => write!(f, "cannot tune this plant: {reason}"),
            TuneError::UnknownParameter { name, .. } => write!(f, "`{name}` is not a tunable parameter of this plant"),
            TuneError::Compile { theta, reason } => write!(f, "the mission does not compile at θ = {theta:?}: {reason}"),
            TuneError::Linalg { reason } => write!(f, "a linear-algebra step of the gradient failed: {reason}"),
            TuneError::Monitor { reason } => write!(f, "the run could not be monitored: {reason}"),
            TuneError::UnsafeStart { .. } => write!(f, "the run at the mission's own gains is not safe"),
            TuneError::OptimizedLyapunov { .. } => write!(f, "tuning needs `lyapunov = identity`: the optimized P is not differentiated"),
        }
    }
}

impl TuneError {
    /// The diagnostic for this error, labelled in `mission`'s source (the `tune` block for a
    /// parameter name, else the plant).
    pub fn diagnostic(&self, mission: &Mission) -> Diagnostic {
        let plant_span = mission.plant.as_ref().map(|p| p.span);
        let label = |d: Diagnostic, span: Option<Span>, msg: &str| match span {
            Some(s) => d.primary(s, msg),
            None => d,
        };
        match self {
            TuneError::NoPlant => Diagnostic::error(Code::E0412, "not a mission: the file has no `plant` to tune")
                .note("`ergc tune` tunes the feedback gains of a mission's plant"),
            TuneError::Unsupported { reason } => {
                label(Diagnostic::error(Code::E0420, format!("this plant cannot be tuned: {reason}")), plant_span, "this plant")
                    .note("`ergc tune` differentiates the linear ERG loop: double_integrator (kp, kd), integrator_chain (gains), linear with a given K")
            }
            TuneError::UnknownParameter { name, accepted } => label(
                Diagnostic::error(Code::E0209, format!("unknown tunable plant parameter `{name}`")),
                mission.tune.as_ref().map(|t| t.span).or(plant_span),
                "named here",
            )
            .help(format!("this plant's tunable parameters: {}", accepted.join(", "))),
            TuneError::Compile { theta, reason } => label(
                Diagnostic::error(Code::E0422, format!("the mission does not compile at the tuned parameters θ = {theta:?}")),
                plant_span,
                "the gains of this plant",
            )
            .note(reason.clone()),
            TuneError::Linalg { reason } => label(
                Diagnostic::error(Code::E0423, "the gradient could not be computed"),
                plant_span,
                "the gains of this plant",
            )
            .note(reason.clone()),
            TuneError::Monitor { reason } => {
                label(Diagnostic::error(Code::E0425, "a tuning run could not be monitored"), mission.formulas.nodes.get(mission.spec).map(|n| n.span), "this spec")
                    .note(reason.clone())
            }
            TuneError::OptimizedLyapunov { span } => label(
                Diagnostic::error(Code::E0428, "`ergc tune` needs the identity Lyapunov matrix"),
                span.or(plant_span),
                "`lyapunov = optimized`",
            )
            .note("the gradient differentiates P(θ) through (A+BK)ᵀP + P(A+BK) = −I; the optimized P comes out of two semidefinite programs, which the sensitivities do not differentiate")
            .help("tune with `lyapunov = identity` (or without the key), then switch to `lyapunov = optimized` on the tuned gains"),
            TuneError::UnsafeStart { dsm_min } => label(
                Diagnostic::error(Code::E0426, "the run at the mission's own gains is not safe: refusing to tune it"),
                plant_span,
                "the gains of this plant",
            )
            .note(format!("min Δ = {} (`ergc simulate` reports what failed)", crate::number::fixed(*dsm_min, 5)))
            .note("the tracking loss does not measure safety, so tuning an unsafe run can make it look better while it stays unsafe")
            .help("make the mission safe first, or pass `--from-unsafe` to tune it anyway"),
        }
    }
}

fn la(e: linalg::LinalgError) -> TuneError {
    TuneError::Linalg { reason: format!("{e:?}") }
}

/// The tuned parameters: names, current values, and `∂K/∂θ_i`.
#[derive(Clone, Debug)]
pub struct Parameters {
    /// Names as printed (`kp`, `kd`, `gains[1]`, `K[0,2]`).
    pub names: Vec<String>,
    /// Values θ.
    pub values: Vec<f64>,
    /// `∂K/∂θ_i` (m × n), one per parameter.
    pub directions: Vec<DMatrix<f64>>,
}

impl Parameters {
    /// The parameters named in the mission's `tune { params = (…) }` (default `kp`, `kd`), with
    /// their values in the mission. Double integrator: `kp`, `kd` (each applied to every axis);
    /// integrator chain: `gains` (every k_i); linear with a given K: `K` (every entry).
    pub fn of(mission: &Mission) -> Result<Parameters, TuneError> {
        let plant = mission.plant.as_ref().ok_or(TuneError::NoPlant)?;
        if mission.governor.lyapunov == Lyapunov::Optimized {
            return Err(TuneError::OptimizedLyapunov { span: mission.governor.lyapunov_span });
        }
        let requested = mission.tune.as_ref().map(|t| t.params.as_slice());
        let tunables = plant.kind.tunables(requested).map_err(|e| match e {
            TunableError::Unknown { name, accepted } => TuneError::UnknownParameter { name, accepted },
            TunableError::Unsupported { reason } => TuneError::Unsupported { reason },
        })?;
        let mut out = Parameters { names: vec![], values: vec![], directions: vec![] };
        for t in tunables {
            out.names.push(t.name);
            out.values.push(t.value);
            out.directions.push(t.direction);
        }
        Ok(out)
    }

    /// A copy of `mission` with the parameters set to `values`.
    pub fn apply(&self, mission: &Mission, values: &[f64]) -> Mission {
        let mut m = mission.clone();
        if let Some(plant) = m.plant.as_mut() {
            for (name, v) in self.names.iter().zip(values) {
                plant.kind.set_tunable(name, *v);
            }
        }
        m
    }
}

/// `∂/∂θ_i` of the compiled plant's pieces, for one parameter.
#[derive(Clone, Debug)]
pub struct PlantDerivative {
    /// ∂K (m × n).
    pub k: DMatrix<f64>,
    /// ∂P (n × n).
    pub p: DMatrix<f64>,
    /// ∂κ (the right derivative when κ's eigenvalue is repeated: [`PlantDerivative::kappa_split`]).
    pub kappa: f64,
    /// κ = λ_max(C P⁻¹ Cᵀ) is a repeated eigenvalue and this direction splits it (the eigenvalues
    /// of `Uᵀ ∂M U` differ): κ, and the loss through it, has a kink here along this gain, and
    /// [`PlantDerivative::kappa`] is only its right derivative.
    pub kappa_split: bool,
    /// ∂(K_r P⁻¹ K_rᵀ) per input row (empty without an input bound).
    pub input_kappa: Vec<f64>,
    /// ∂W_rj of the input terms' family (`crate::compile::PlantProgram::input_margin`), index for
    /// index: member 0 exactly (`∂(K_r P⁻¹ K_rᵀ) P + (K_r P⁻¹ K_rᵀ) ∂P`), the others by central
    /// differences of the compiler's own construction (docs/method.md#tuning); `None` for a
    /// member not asked for ([`plant_derivatives_for`]). Empty without a family.
    pub input_margin: Vec<Vec<Option<DMatrix<f64>>>>,
    /// ∂Φ (n × n).
    pub phi: DMatrix<f64>,
    /// ∂Γ (n × p).
    pub gamma: DMatrix<f64>,
}

/// A row-major [`Matrix`] as a `DMatrix`.
pub fn dmatrix(m: &Matrix) -> DMatrix<f64> {
    DMatrix::from_row_slice(m.rows, m.cols, &m.data)
}

/// Whether `A + B(K + step)` is Hurwitz (the tuner's stability test of a step).
pub fn is_stable(program: &Program) -> bool {
    let pl = &program.plant;
    let a_cl = dmatrix(&pl.a) + dmatrix(&pl.b) * dmatrix(&pl.k);
    linalg::is_hurwitz(&a_cl).is_ok()
}

/// The derivatives of `program`'s plant along each direction `∂K/∂θ_i`, with `∂W_rj` for every
/// member of the input family.
pub fn plant_derivatives(program: &Program, directions: &[DMatrix<f64>]) -> Result<Vec<PlantDerivative>, TuneError> {
    let every: Vec<Vec<bool>> = program.plant.input_margin.iter().map(|f| vec![true; f.len()]).collect();
    plant_derivatives_for(program, directions, &every)
}

/// [`plant_derivatives`] with `∂W_rj` only for the family members `members[r][j]` marks (the
/// others are `None`): [`binding_members`] of the run marks the ones its sensitivities read.
pub fn plant_derivatives_for(
    program: &Program,
    directions: &[DMatrix<f64>],
    members: &[Vec<bool>],
) -> Result<Vec<PlantDerivative>, TuneError> {
    let pl = &program.plant;
    let (n, p) = (pl.n, pl.p);
    let (a, b, c, k) = (dmatrix(&pl.a), dmatrix(&pl.b), dmatrix(&pl.c), dmatrix(&pl.k));
    let (mx, mu) = (dmatrix(&pl.mx), dmatrix(&pl.mu));
    let pm = dmatrix(&pl.p_matrix);
    let dt = program.simulate.dt;
    let a_cl = &a + &b * &k;
    let e = &b * (&mu - &k * &mx);
    let chol = pm.clone().cholesky().ok_or(TuneError::Linalg { reason: "P is not positive definite".into() })?;
    let w = chol.solve(&c.transpose());
    let m_out = &c * &w;
    let m_out = (&m_out + m_out.transpose()) * 0.5;
    let eig = linalg::symmetric_eigen(&m_out).map_err(la)?;
    let lmax = eig.values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    let top: Vec<usize> = (0..eig.values.len()).filter(|&i| eig.values[i] >= lmax - 1e-9 * lmax.abs().max(1.0)).collect();
    let u = DMatrix::from_fn(p, top.len(), |r, j| eig.vectors[(r, top[j])]);
    let big = |da: &DMatrix<f64>, de: &DMatrix<f64>| -> DMatrix<f64> {
        let nn = n + p;
        let mut aug = DMatrix::zeros(2 * nn, 2 * nn);
        for blk in [0, nn] {
            aug.view_mut((blk, blk), (n, n)).copy_from(&(&a_cl * dt));
            aug.view_mut((blk, blk + n), (n, p)).copy_from(&(&e * dt));
        }
        aug.view_mut((0, nn), (n, n)).copy_from(&(da * dt));
        aug.view_mut((0, nn + n), (n, p)).copy_from(&(de * dt));
        aug
    };
    let family = if pl.input_margin.is_empty() { None } else { Some(Family::at(program, members)?) };
    let mut out = Vec::with_capacity(directions.len());
    for d in directions {
        let da = &b * d;
        let pda = &pm * &da;
        let rhs = &pda + pda.transpose();
        let dp = linalg::lyapunov(&a_cl, &rhs).map_err(la)?;
        let dm = -(w.transpose() * &dp * &w);
        let proj = u.transpose() * &dm * &u;
        let proj = (&proj + proj.transpose()) * 0.5;
        let (dkappa, kappa_split) = if proj.nrows() == 1 {
            (proj[(0, 0)], false)
        } else {
            let values = linalg::symmetric_eigen(&proj).map_err(la)?.values;
            let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
            let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
            (hi, split(hi, lo, lmax))
        };
        let input_kappa = if pl.u_max.is_some() {
            (0..pl.m)
                .map(|r| {
                    let kr = k.row(r).transpose();
                    let wr = chol.solve(&kr);
                    2.0 * (d.row(r) * &wr)[(0, 0)] - (wr.transpose() * &dp * &wr)[(0, 0)]
                })
                .collect()
        } else {
            vec![]
        };
        let de = -(&b * d * &mx);
        let ex = linalg::expm(&big(&da, &de)).map_err(la)?;
        let nn = n + p;
        let phi = ex.view((0, nn), (n, n)).into_owned();
        let gamma = ex.view((0, nn + n), (n, p)).into_owned();
        let input_margin = match &family {
            Some(f) => f.derivative(program, d, &dp, &input_kappa)?,
            None => vec![],
        };
        out.push(PlantDerivative { k: d.clone(), p: dp, kappa: dkappa, kappa_split, input_kappa, input_margin, phi, gamma });
    }
    Ok(out)
}

/// Whether the eigenvalues `hi ≥ lo` of `Uᵀ ∂M U` split κ's repeated eigenvalue `kappa` (so κ has
/// a kink along the direction): `hi − lo > 10⁻⁶·max(|hi|, |lo|)` and `max(|hi|, |lo|) > 10⁻¹²·κ`
/// (rounding in a direction that keeps the eigenvalue repeated, as `[kp I, kd I]` does, stays
/// below both by orders of magnitude).
fn split(hi: f64, lo: f64, kappa: f64) -> bool {
    let size = hi.abs().max(lo.abs());
    size > 1e-12 * kappa.abs() && hi - lo > 1e-6 * size
}

/// The relative change of K with which `Family::derivative` differences the input family:
/// `K ± h D` with `h = FAMILY_STEP · max(max|K|, 1) / max|D|`. Chosen by measurement
/// (docs/method.md#tuning): the family's semidefinite programs are solved to about 10⁻⁷ of a
/// member's entries, so a central difference at step h carries ~10⁻⁷/h of noise and ~h² of
/// curvature; on bounded_straight_line.stl a member's ∂W/∂kp varies by 2·10⁻³ relative between
/// steps of 3·10⁻³ and 3·10⁻⁵ in kp, and is off by 4 % at 10⁻⁵ and by 60 % at 10⁻⁶.
pub const FAMILY_STEP: f64 = 1e-3;

/// The members of a program's input family to differentiate, each with its slot in
/// [`linalg::input_family_slots`] (recomputed from the plant's A, B, K, M_x as the compiler
/// computes it, `P` from `Q_V = I`: the tuner refuses `lyapunov = optimized`).
struct Family {
    /// Per input r, per member j of `input_margin[r]`: its slot, when it is to be differentiated.
    slots: Vec<Vec<Option<usize>>>,
}

impl Family {
    /// The slots of the members `wanted` marks. When input r's family has every slot (no
    /// candidate was left out) member j is slot j; otherwise the slots are matched against the
    /// whole family recomputed. Each wanted member recomputed at the program's gains must be the
    /// compiled one (else an error: the compiler built it some other way).
    fn at(program: &Program, wanted: &[Vec<bool>]) -> Result<Family, TuneError> {
        let pl = &program.plant;
        let k = dmatrix(&pl.k);
        let (a_cl, pm, ik) = (dmatrix(&pl.a) + dmatrix(&pl.b) * &k, dmatrix(&pl.p_matrix), &pl.input_kappa);
        let mx = dmatrix(&pl.mx);
        let angles = crate::compile::INPUT_MARGIN_ANGLES;
        let mismatch = || TuneError::Linalg { reason: "the input family recomputed at the program's gains is not the compiled one".into() };
        let mut whole = None;
        let mut slots = Vec::with_capacity(pl.input_margin.len());
        for (r, members) in pl.input_margin.iter().enumerate() {
            let want = |j: usize| wanted.get(r).and_then(|w| w.get(j)).copied().unwrap_or(false);
            let of: Vec<usize> = if linalg::input_family_slot_count(&a_cl, &k, &mx, angles, r) == members.len() {
                (0..members.len()).collect()
            } else {
                let all = match &whole {
                    Some(all) => all,
                    None => whole.insert(linalg::input_family_slots(&a_cl, &k, &mx, &pm, &pm, ik, angles)),
                };
                let present: Vec<usize> = all.get(r).map(|s| (0..s.len()).filter(|&i| s[i].is_some()).collect()).unwrap_or_default();
                if present.len() != members.len() {
                    return Err(mismatch());
                }
                present
            };
            let mut row = Vec::with_capacity(members.len());
            for (j, member) in members.iter().enumerate() {
                if !want(j) {
                    row.push(None);
                    continue;
                }
                let here = linalg::input_family_slot(&a_cl, &k, &mx, &pm, &pm, ik, angles, (r, of[j])).ok_or_else(mismatch)?;
                let compiled = dmatrix(member);
                if (&here - &compiled).amax() > 1e-9 * compiled.amax().max(f64::MIN_POSITIVE) {
                    return Err(mismatch());
                }
                row.push(Some(of[j]));
            }
            slots.push(row);
        }
        Ok(Family { slots })
    }

    /// `∂W_rj` along `d = ∂K/∂θ` for the wanted members (see [`PlantDerivative::input_margin`]):
    /// member 0 exactly, the others by central differences at `K ± hD` of the compiler's
    /// construction. A member present at K but left out at one of `K ± hD` (its certificate
    /// fails there: the family changes, and the loss with it) is differenced on the side where
    /// it exists.
    fn derivative(
        &self,
        program: &Program,
        d: &DMatrix<f64>,
        dp: &DMatrix<f64>,
        input_kappa: &[f64],
    ) -> Result<Vec<Vec<Option<DMatrix<f64>>>>, TuneError> {
        let pl = &program.plant;
        let k = dmatrix(&pl.k);
        let pm = dmatrix(&pl.p_matrix);
        let h = FAMILY_STEP * k.amax().max(1.0) / d.amax().max(f64::MIN_POSITIVE);
        let plus = Perturbed::at(program, &(&k + d * h))?;
        let minus = Perturbed::at(program, &(&k - d * h))?;
        let mut out = Vec::with_capacity(self.slots.len());
        for (r, slots) in self.slots.iter().enumerate() {
            let mut members = Vec::with_capacity(slots.len());
            for (j, slot) in slots.iter().enumerate() {
                let Some(slot) = *slot else {
                    members.push(None);
                    continue;
                };
                if slot == 0 {
                    members.push(Some(&pm * input_kappa[r] + dp * pl.input_kappa[r]));
                    continue;
                }
                let w = dmatrix(&pl.input_margin[r][j]);
                members.push(Some(match (plus.slot(r, slot), minus.slot(r, slot)) {
                    (Some(p), Some(m)) => (p - m) / (2.0 * h),
                    (Some(p), None) => (p - w) / h,
                    (None, Some(m)) => (w - m) / h,
                    (None, None) => DMatrix::zeros(w.nrows(), w.ncols()),
                }));
            }
            out.push(members);
        }
        Ok(out)
    }
}

/// The plant at another gain K', as the compiler would build its input family there.
struct Perturbed {
    k: DMatrix<f64>,
    a_cl: DMatrix<f64>,
    mx: DMatrix<f64>,
    p: DMatrix<f64>,
    input_kappa: Vec<f64>,
}

impl Perturbed {
    fn at(program: &Program, k: &DMatrix<f64>) -> Result<Perturbed, TuneError> {
        let pl = &program.plant;
        let a_cl = dmatrix(&pl.a) + dmatrix(&pl.b) * k;
        let p = linalg::lyapunov(&a_cl, &DMatrix::identity(pl.n, pl.n)).map_err(la)?;
        let input_kappa = (0..pl.m)
            .map(|i| linalg::quad_form_inv(&p, &k.row(i).transpose().into_owned()))
            .collect::<Result<Vec<f64>, _>>()
            .map_err(la)?;
        Ok(Perturbed { k: k.clone(), a_cl, mx: dmatrix(&pl.mx), p, input_kappa })
    }

    fn slot(&self, input: usize, slot: usize) -> Option<DMatrix<f64>> {
        let angles = crate::compile::INPUT_MARGIN_ANGLES;
        linalg::input_family_slot(&self.a_cl, &self.k, &self.mx, &self.p, &self.p, &self.input_kappa, angles, (input, slot))
    }
}

/// Which members of the input family the sensitivities of `trace`, a run of `program`, can
/// read: per input r, per member j, whether at some sample with `e = x − M_x g ≠ 0` input r's
/// term `r_r|r_r| − eᵀW_rj e` is within 10⁻⁹ (relative) of the run's Δ there and member j's
/// energy within 10⁻⁹ of the smallest of input r's (`crate::sim::erg::input_energy`). The
/// margins cover rounding: the sensitivities compute member 0's energy as
/// (K_r P⁻¹ K_rᵀ)·V and the terms themselves, and may break a near tie the other way. (At
/// e = 0 every energy and its derivative are 0, whatever ∂W is.)
pub fn binding_members(program: &Program, trace: &crate::sim::trace::Trace) -> Vec<Vec<bool>> {
    let pl = &program.plant;
    let (n, p) = (pl.n, pl.p);
    let mut out: Vec<Vec<bool>> = pl.input_margin.iter().map(|f| vec![false; f.len()]).collect();
    let Some(u_max) = pl.u_max else { return out };
    let near = |a: f64, b: f64| a <= b + 1e-9 * b.abs().max(a.abs()) + f64::MIN_POSITIVE;
    let mut e = vec![0.0; n];
    for k in 0..trace.t.len().min(trace.dsm.len()) {
        for (i, ei) in e.iter_mut().enumerate() {
            *ei = trace.x[i][k] - (0..p).map(|j| pl.mx.data[i * p + j] * trace.g[j][k]).sum::<f64>();
        }
        if e.iter().all(|v| *v == 0.0) {
            continue;
        }
        let quad = |m: &Matrix| (0..n).map(|i| e[i] * (0..n).map(|j| m.data[i * n + j] * e[j]).sum::<f64>()).sum::<f64>();
        for (r, family) in pl.input_margin.iter().enumerate() {
            let energies: Vec<f64> = family.iter().map(quad).collect();
            let best = energies.iter().copied().fold(f64::INFINITY, f64::min);
            let ubar: f64 = (0..p).map(|j| pl.mu.data[r * p + j] * trace.g[j][k]).sum();
            let term = crate::sim::erg::signed_square(u_max - ubar.abs()) - best;
            if !near(term, trace.dsm[k]) {
                continue;
            }
            for (j, q) in energies.iter().enumerate() {
                if near(*q, best) {
                    out[r][j] = true;
                }
            }
        }
    }
    out
}
