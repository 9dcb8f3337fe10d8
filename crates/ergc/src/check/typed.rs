//! The checked mission: names resolved, numbers evaluated, every formula given a kind.
//!
//! This is the output of the `check` stage and the input of `compile` and `monitor`. It is plain
//! data (`Serialize`), snapshotted by the spec tests and shown by `ergc debug typed`.

use serde::Serialize;

use crate::geometry::Shape;
use crate::span::Span;

/// A checked mission file (or a monitor-only spec file when `plant` is `None`).
#[derive(Clone, Debug, Serialize)]
pub struct Mission {
    /// The mission's name (the file stem, chosen by the caller).
    pub name: String,
    /// The plant, if the file declares one; a file without a plant is a monitor spec.
    pub plant: Option<Plant>,
    /// Governor (ERG) settings; defaults when the file has no `governor` block.
    pub governor: Governor,
    /// HOCBF baseline settings, if the file declares a `hocbf` block.
    pub hocbf: Option<Hocbf>,
    /// Simulation settings.
    pub simulate: Simulate,
    /// Tuning settings, if the file declares a `tune` block.
    pub tune: Option<Tune>,
    /// Regions and obstacles, in declaration order; [`RegionId`] indexes this.
    pub regions: Vec<Region>,
    /// Scalar signals a formula may mention; [`SignalId`] indexes this. In a mission these are
    /// the output components `x`, `y` (and `z`), in that order.
    pub signals: Vec<Signal>,
    /// The signals that make up the position used by `in(R)` / `out(R)`, if there are any.
    pub position: Option<Vec<SignalId>>,
    /// Every `param`, with its value after overrides.
    pub params: Vec<Param>,
    /// All formula nodes; `spec` is the root.
    pub formulas: Formulas,
    /// The root of the `spec` formula.
    pub spec: FormulaId,
}

/// A named number after evaluation.
#[derive(Clone, Debug, Serialize)]
pub struct Param {
    /// The parameter's name.
    pub name: String,
    /// Its value (finite).
    pub value: f64,
    /// Where it is declared.
    pub span: Span,
}

/// A declared scalar signal.
#[derive(Clone, Debug, Serialize)]
pub struct Signal {
    /// The signal's name (also its CSV column name).
    pub name: String,
    /// Where it is declared (the plant for output signals).
    pub span: Span,
}

/// Index into [`Mission::signals`].
pub type SignalId = usize;
/// Index into [`Mission::regions`].
pub type RegionId = usize;

/// A region (goal, arena) or an obstacle.
#[derive(Clone, Debug, Serialize)]
pub struct Region {
    /// The declared name.
    pub name: String,
    /// `true` for `obstacle`, `false` for `region`.
    pub obstacle: bool,
    /// The shape, validated (radius > 0, lo < hi, convex polygon in counter-clockwise order).
    pub shape: Shape,
    /// The whole declaration.
    pub span: Span,
    /// The name in the declaration.
    pub name_span: Span,
}

/// A dense row-major matrix. Invariant: `data.len() == rows * cols`, all entries finite.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Matrix {
    /// Number of rows.
    pub rows: usize,
    /// Number of columns.
    pub cols: usize,
    /// Entries, row by row.
    pub data: Vec<f64>,
}

impl Matrix {
    /// Entry at row `i`, column `j`.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.data[i * self.cols + j]
    }

    /// Converts to an nalgebra matrix.
    pub fn to_dmatrix(&self) -> nalgebra::DMatrix<f64> {
        nalgebra::DMatrix::from_row_slice(self.rows, self.cols, &self.data)
    }
}

/// The plant and its agent input bound.
#[derive(Clone, Debug, Serialize)]
pub struct Plant {
    /// What kind of plant, with its parameters.
    pub kind: PlantKind,
    /// Optional bound `|u_i| ≤ u_max` on the agent's own input.
    pub u_max: Option<f64>,
    /// The whole `plant` item.
    pub span: Span,
    /// The closed loop (K, A + BK, its Hurwitz test, the equilibrium map) the checker computed
    /// for `kind` ([`super::model::closed_loop`]); the compiler reuses it while `kind` is
    /// unchanged. None before the check, or when the check stopped earlier (not controllable,
    /// no LQR solution).
    #[serde(skip)]
    pub closed_loop: Option<super::model::ClosedLoop>,
    /// Whether the file leaves the gains to the checker (`auto` or left out, with `u_max`).
    #[serde(skip)]
    pub auto_gains: bool,
    /// What the checker chose for `auto` gains and why ([`super::plants::gains`]); None when the
    /// file gives them.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub gain_design: Option<super::plants::gains::GainDesign>,
}

impl Plant {
    /// Dimension p of the output y = Cx (2 or 3 for the built-in kinds).
    pub fn output_dim(&self) -> usize {
        self.kind.output_dim()
    }
}

/// The plant kinds of the language.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum PlantKind {
    /// `p̈ = u` per axis, u = kp (p − g) + kd ṗ.
    DoubleIntegrator {
        /// Output dimension (2 or 3).
        dim: usize,
        /// Position gain (negative for stability).
        kp: f64,
        /// Velocity gain (negative for stability).
        kd: f64,
        /// Initial position (at rest).
        start: Vec<f64>,
    },
    /// `y^(r) = u` per axis, u = Σ_i k_i y^(i) (with y^(0) replaced by y − g).
    IntegratorChain {
        /// Relative degree r ≥ 1.
        order: usize,
        /// Output dimension.
        dim: usize,
        /// Gains k_0 … k_{r−1}.
        gains: Vec<f64>,
        /// Initial position (all derivatives zero).
        start: Vec<f64>,
    },
    /// `ẋ = A x + B u`, `y = C x`, u = K (x − x̄_g) + ū_g.
    Linear {
        /// State matrix, n × n.
        a: Matrix,
        /// Input matrix, n × m.
        b: Matrix,
        /// Output matrix, p × n.
        c: Matrix,
        /// The feedback gain, given or requested as LQR.
        gain: LinearGain,
        /// Initial state, length n.
        start: Vec<f64>,
    },
    /// Rigid-body quadrotor (Lee, Leok & McClamroch 2010) tracking a double-integrator reference.
    Quadrotor {
        /// Mass in kg.
        mass: f64,
        /// Principal moments of inertia (Jxx, Jyy, Jzz) in kg·m².
        inertia: [f64; 3],
        /// Centre-to-rotor distance in m; obstacles are inflated by it.
        arm: f64,
        /// Position error gain k_x, N/m (a force gain; Lee 2010: 16 m).
        kx: f64,
        /// Velocity error gain k_v, N·s/m (a force gain; Lee 2010: 5.6 m).
        kv: f64,
        /// Attitude error gain k_R.
        k_r: f64,
        /// Angular-velocity error gain k_Ω.
        k_omega: f64,
        /// Reference-model position gain.
        kp: f64,
        /// Reference-model velocity gain.
        kd: f64,
        /// Initial position (hover).
        start: [f64; 3],
        /// Heading (yaw) in radians.
        yaw: f64,
    },
}

/// How a `linear` plant's feedback gain is given.
#[derive(Clone, Debug, PartialEq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum LinearGain {
    /// A user gain K (m × n).
    K(Matrix),
    /// An LQR request: K = −R⁻¹BᵀX with X the stabilising solution of the CARE.
    Lqr {
        /// State weight (n × n, symmetric positive semi-definite).
        q: Matrix,
        /// Input weight (m × m, symmetric positive definite).
        r: Matrix,
    },
}

/// Which QP solver the governor uses.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Solver {
    /// The exact dense active-set solver (default; fast for these small problems).
    Exact,
    /// Clarabel (interior point).
    Clarabel,
}

/// Which Lyapunov matrix P the dynamic safety margin uses (docs/method.md#optimized-lyapunov-matrix).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Lyapunov {
    /// P from `(A+BK)ᵀP + P(A+BK) = −Q_V` with `Q_V = I` (default).
    #[default]
    Identity,
    /// P chosen by the compiler for the obstacle and input terms (`linalg::optimized_lyapunov`).
    Optimized,
}

impl Lyapunov {
    /// Its name in the language and in reports: `identity`, `optimized`.
    pub fn name(self) -> &'static str {
        match self {
            Lyapunov::Identity => "identity",
            Lyapunov::Optimized => "optimized",
        }
    }

    /// Whether this is the default (`identity`); the typed mission leaves it out then.
    pub fn is_identity(&self) -> bool {
        *self == Lyapunov::Identity
    }
}

/// What the governor QP's objective tracks besides the minimum norm
/// (docs/method.md#update-and-qp): `governor { guide = auto | none }`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum GuideMode {
    /// The compiler's choice (default): the governor tracks the nominal path g_nom when the
    /// construction needs profile funnels to run without slack, and is the paper's minimum-norm
    /// governor otherwise (docs/method.md#funnel-construction, step 8).
    #[default]
    Auto,
    /// The paper's controller: linear funnels under the minimum-norm governor (objective
    /// ½‖u_g‖² with the distance term); the profile pass, whose funnels follow a path for the
    /// governor to track, is not tried.
    None,
}

impl GuideMode {
    /// Its name in the language and in reports: `auto`, `none`.
    pub fn name(self) -> &'static str {
        match self {
            GuideMode::Auto => "auto",
            GuideMode::None => "none",
        }
    }

    /// Whether this is the default (`auto`); the typed mission leaves it out then.
    pub fn is_auto(&self) -> bool {
        *self == GuideMode::Auto
    }
}

/// The quadratic forms of the DSM's input terms (docs/method.md#dynamic-safety-margin).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum InputMargin {
    /// The smallest of a family of input-shaped invariant ellipsoids, the DSM's P among them
    /// (default).
    #[default]
    Family,
    /// The DSM's P alone: `r_i|r_i| − (K_i P⁻¹ K_iᵀ) V`.
    Ellipsoid,
}

impl InputMargin {
    /// Its name in the language and in reports: `family`, `ellipsoid`.
    pub fn name(self) -> &'static str {
        match self {
            InputMargin::Family => "family",
            InputMargin::Ellipsoid => "ellipsoid",
        }
    }

    /// Whether this is the default (`family`); the typed mission leaves it out then.
    pub fn is_family(&self) -> bool {
        *self == InputMargin::Family
    }
}

/// Which controller `simulate` runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Controller {
    /// The ERG-guided CBF (the paper's method).
    Erg,
    /// The high-order CBF baseline.
    Hocbf,
}

impl Controller {
    /// Every controller, in the order reports list them.
    pub const ALL: [Controller; 2] = [Controller::Erg, Controller::Hocbf];

    /// Its name in files, arguments, reports and tables: `erg`, `hocbf` (what [`str::parse`]
    /// reads back).
    pub fn name(self) -> &'static str {
        match self {
            Controller::Erg => "erg",
            Controller::Hocbf => "hocbf",
        }
    }

    /// One line saying what it is (for a command's help).
    pub fn description(self) -> &'static str {
        match self {
            Controller::Erg => "the ERG-guided CBF (the paper's method)",
            Controller::Hocbf => "the high-order CBF baseline",
        }
    }
}

/// A word that names no controller (see [`Controller::ALL`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct UnknownController(pub String);

impl std::fmt::Display for UnknownController {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let names: Vec<String> = Controller::ALL.iter().map(|c| format!("`{}`", c.name())).collect();
        write!(f, "`{}` is not a controller (expected {})", self.0, names.join(" or "))
    }
}

impl std::error::Error for UnknownController {}

/// The one parser of controller names, for files (`simulate { controller = … }`), command
/// arguments and the Python package: exactly the [`Controller::name`]s; any other word is an
/// error, never a default.
impl std::str::FromStr for Controller {
    type Err = UnknownController;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Controller::ALL.into_iter().find(|c| c.name() == s).ok_or_else(|| UnknownController(s.to_string()))
    }
}

/// Governor (ERG) settings. Defaults are documented in docs/language.md.
#[derive(Clone, Debug, Serialize)]
pub struct Governor {
    /// Linear class-K gain α(b) = alpha · b (default 1).
    pub alpha: f64,
    /// Box bound on the governor's direction u_g (default 3).
    pub u_max: f64,
    /// Governor gain k_g in ġ = k_g Δ u_g (default 1, or 1/u_max² for a plant with `u_max`:
    /// [`crate::compile::governor_gain`]).
    pub gain: f64,
    /// The span of the `gain` value when the file sets it.
    #[serde(skip)]
    pub gain_span: Option<Span>,
    /// Weight of the distance term (default 0.1); must be below λ_min(H) = 1 for convexity.
    pub clearance: f64,
    /// Distance from the nearest obstacle at which the distance term fades to zero (default 1).
    pub clearance_range: f64,
    /// Smooth-min sharpness η (default: chosen by the compiler, docs/method.md#funnel-construction).
    pub eta: f64,
    /// The span of the `eta` value when the file sets it (`None`: the compiler chooses η).
    #[serde(skip)]
    pub eta_span: Option<Span>,
    /// Weight ρ of the squared task slack (default 1000).
    pub slack_weight: f64,
    /// QP solver (default exact).
    pub solver: Solver,
    /// The DSM's Lyapunov matrix (default identity, i.e. `Q_V = I`); serialised only when not
    /// the default.
    #[serde(skip_serializing_if = "Lyapunov::is_identity")]
    pub lyapunov: Lyapunov,
    /// The span of the `lyapunov` value when the file sets it.
    #[serde(skip)]
    pub lyapunov_span: Option<Span>,
    /// Whether the governor may track a nominal path (default `auto`); serialised only when
    /// not the default.
    #[serde(skip_serializing_if = "GuideMode::is_auto")]
    pub guide: GuideMode,
    /// The span of the `guide` entry when the file sets it.
    #[serde(skip)]
    pub guide_span: Option<Span>,
    /// The input terms' quadratic forms (default family); serialised only when not the default.
    #[serde(skip_serializing_if = "InputMargin::is_family")]
    pub input_margin: InputMargin,
    /// The `governor` block, if written.
    pub span: Option<Span>,
}

impl Default for Governor {
    fn default() -> Self {
        Governor {
            alpha: 1.0,
            u_max: 3.0,
            gain: 1.0,
            gain_span: None,
            clearance: 0.1,
            clearance_range: 1.0,
            eta: 1.0,
            eta_span: None,
            slack_weight: 1e3,
            solver: Solver::Exact,
            lyapunov: Lyapunov::Identity,
            lyapunov_span: None,
            guide: GuideMode::Auto,
            guide_span: None,
            input_margin: InputMargin::Family,
            span: None,
        }
    }
}

/// HOCBF baseline settings.
#[derive(Clone, Debug, Serialize)]
pub struct Hocbf {
    /// First class-K gain α₁ (default 1).
    pub alpha1: f64,
    /// Second class-K gain α₂ (default 1).
    pub alpha2: f64,
    /// Agent input bound for the baseline (defaults to the plant's `u_max`).
    pub u_max: Option<f64>,
    /// The `hocbf` block.
    pub span: Span,
}

/// Simulation settings.
#[derive(Clone, Debug, Serialize)]
pub struct Simulate {
    /// Control period in seconds (default 0.01).
    pub dt: f64,
    /// Simulated duration in seconds (default: the spec's largest time bound).
    pub horizon: Option<f64>,
    /// Controller to run (default erg).
    pub controller: Controller,
    /// The `simulate` block, if written.
    pub span: Option<Span>,
}

impl Default for Simulate {
    fn default() -> Self {
        Simulate { dt: 0.01, horizon: None, controller: Controller::Erg, span: None }
    }
}

/// Tuning settings.
#[derive(Clone, Debug, Serialize)]
pub struct Tune {
    /// Names of the plant parameters to tune (default `kp`, `kd`).
    pub params: Vec<String>,
    /// Number of gradient steps (default 20).
    pub iterations: usize,
    /// Gradient step size.
    pub step: f64,
    /// The `tune` block.
    pub span: Span,
}

/// Index of a node in [`Formulas`].
pub type FormulaId = usize;

/// Every formula node of a mission, in an arena.
///
/// Invariant: the children of node `i` all have ids `< i`, so evaluating nodes in index order
/// evaluates children first, without recursion. Nodes may be shared (a `let` used twice).
#[derive(Clone, Debug, Default, Serialize)]
pub struct Formulas {
    /// The nodes; see the invariant above.
    pub nodes: Vec<FormulaNode>,
}

impl Formulas {
    /// The node with id `id`.
    pub fn node(&self, id: FormulaId) -> &FormulaNode {
        &self.nodes[id]
    }

    /// Appends a node and returns its id. The caller guarantees its children exist.
    pub fn push(&mut self, node: FormulaNode) -> FormulaId {
        self.nodes.push(node);
        self.nodes.len() - 1
    }
}

/// One formula node.
#[derive(Clone, Debug, Serialize)]
pub struct FormulaNode {
    /// The operator and its operands.
    pub op: Op,
    /// The synthesisable-fragment kind of this sub-formula.
    pub kind: Kind,
    /// The source text of the sub-formula.
    pub span: Span,
}

/// The kinds of the synthesisable STL fragment (docs/method.md#the-synthesisable-fragment).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Kind {
    /// ψ: `true`, μ, `!μ`, ψ ∧ ψ — no temporal operator, no disjunction.
    State,
    /// φ: `G[a,b] ψ`, `F[a,b] ψ`, `ψ U[a,b] ψ`, φ ∧ φ.
    Task,
    /// Any other STL formula: `ergc monitor` can evaluate it, the CBF construction cannot.
    MonitorOnly,
}

/// Comparison operators: the syntax's own, kept as written (`e < c` and `e <= c` differ only
/// in the Boolean semantics).
pub use crate::syntax::ast::Comparison as CmpOp;

/// A function of signals: `Σ coefficient · signal + Σ weight · |inner| + constant`, affine when
/// `abs` is empty (the only functions a monitor predicate adds are absolute values, `abs(e)`).
///
/// Invariant: at most one term per signal, all numbers finite. Its value is computed exactly and
/// rounded once ([`Affine::eval`]): no cancellation, no intermediate overflow
/// (docs/semantics.md#space-robustness-donzémaler-discrete-time).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Affine {
    /// `(signal, coefficient)` pairs, sorted by signal.
    pub terms: Vec<(SignalId, f64)>,
    /// `(inner, weight)` pairs: `weight · |inner|`, in source order.
    #[serde(skip_serializing_if = "Vec::is_empty", default)]
    pub abs: Vec<(Affine, f64)>,
    /// The constant term.
    pub constant: f64,
}

impl Affine {
    /// An affine function (no `abs` terms).
    pub fn linear(terms: Vec<(SignalId, f64)>, constant: f64) -> Affine {
        Affine { terms, abs: Vec::new(), constant }
    }

    /// Whether it is affine (has no `abs` term).
    pub fn is_affine(&self) -> bool {
        self.abs.is_empty()
    }

    /// Every signal it reads, with repeats.
    pub fn signals(&self) -> Vec<SignalId> {
        let mut out = Vec::new();
        let mut stack = vec![self];
        while let Some(a) = stack.pop() {
            out.extend(a.terms.iter().map(|t| t.0));
            stack.extend(a.abs.iter().map(|(inner, _)| inner));
        }
        out
    }

    /// The value at one sample, `x(signal)` giving each signal's value: the exact value rounded
    /// once, `±∞` only when the exact value is beyond `±f64::MAX`, NaN when a product is beyond
    /// about 2¹⁰⁸⁸: `Σ cᵢ·xᵢ + Σ wⱼ·|innerⱼ| + constant` summed exactly, each `|innerⱼ|` exact
    /// too, rounded once as [`crate::exact::dot`] (the fast and the reference evaluators both use
    /// it).
    pub fn eval(&self, x: &impl Fn(SignalId) -> f64) -> f64 {
        crate::exact::with_retry(|sum| self.fill(sum, x))
    }

    fn fill(&self, sum: &mut crate::exact::ExactSum, x: &impl Fn(SignalId) -> f64) {
        for &(signal, coefficient) in &self.terms {
            sum.add_product(coefficient, x(signal));
        }
        for (inner, weight) in &self.abs {
            let mut s = sum.nested();
            inner.fill(&mut s, x);
            sum.add_abs(*weight, &s);
        }
        sum.add_product(self.constant, 1.0);
    }
}

/// A time interval `[lo, hi]` relative to the current time, in seconds.
///
/// Invariant: `0 ≤ lo ≤ hi`; `lo` finite; `hi` is `+∞` for an unbounded operator.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Interval {
    /// Start of the window.
    pub lo: f64,
    /// End of the window (`f64::INFINITY` when unbounded; serialised as `null`).
    #[serde(serialize_with = "serialize_bound")]
    pub hi: f64,
}

fn serialize_bound<S: serde::Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
    if v.is_finite() {
        s.serialize_f64(*v)
    } else {
        s.serialize_none()
    }
}

/// Formula operators after name resolution (`let`s are shared nodes, not operators).
#[derive(Clone, Debug, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Op {
    /// ⊤.
    True,
    /// ⊥.
    False,
    /// `diff op 0`, where `diff` is the left side minus the right side. Robustness: `diff` for
    /// `>`/`>=`, `−diff` for `<`/`<=`.
    Compare {
        /// Left side minus right side.
        diff: Affine,
        /// The comparison.
        op: CmpOp,
    },
    /// `in(R)` (robustness: signed distance inside positive) or, when `negated`, `out(R)`.
    Region {
        /// The region.
        region: RegionId,
        /// `true` for `out(R)`.
        negated: bool,
    },
    /// ¬φ.
    Not(FormulaId),
    /// φ₁ ∧ … ∧ φₙ (n ≥ 2, flattened).
    And(Vec<FormulaId>),
    /// φ₁ ∨ … ∨ φₙ (n ≥ 2, flattened).
    Or(Vec<FormulaId>),
    /// φ → ψ.
    Implies(FormulaId, FormulaId),
    /// `G[a,b] φ`.
    Always {
        /// The window.
        interval: Interval,
        /// φ.
        body: FormulaId,
    },
    /// `F[a,b] φ`, with an optional user deadline t* ∈ [a, b] (`@ t`).
    Eventually {
        /// The window.
        interval: Interval,
        /// φ.
        body: FormulaId,
        /// The user's t*, if given.
        deadline: Option<f64>,
    },
    /// `φ U[a,b] ψ`, with an optional user deadline t* ∈ [a, b].
    Until {
        /// The window.
        interval: Interval,
        /// φ (must hold on the closed interval up to the witness).
        lhs: FormulaId,
        /// ψ.
        rhs: FormulaId,
        /// The user's t*, if given.
        deadline: Option<f64>,
    },
    /// `O[a,b] φ`: φ at some sample of the past window.
    Once {
        /// The window, measured back from the current sample.
        interval: Interval,
        /// φ.
        body: FormulaId,
    },
    /// `H[a,b] φ`: φ at every sample of the past window.
    Historically {
        /// The window, measured back from the current sample.
        interval: Interval,
        /// φ.
        body: FormulaId,
    },
    /// `φ S[a,b] ψ`: ψ at some sample of the past window, φ from there to now.
    Since {
        /// The window, measured back from the current sample.
        interval: Interval,
        /// φ.
        lhs: FormulaId,
        /// ψ.
        rhs: FormulaId,
    },
    /// `prev φ`: φ at the previous sample (`+∞` at the first).
    Prev(FormulaId),
    /// `next φ`: φ at the next sample (`+∞` at the last).
    Next(FormulaId),
    /// `rise φ`: φ now and not at the previous sample.
    Rise(FormulaId),
    /// `fall φ`: not φ now and φ at the previous sample.
    Fall(FormulaId),
    /// φ ↔ ψ.
    Iff(FormulaId, FormulaId),
    /// φ ⊕ ψ.
    Xor(FormulaId, FormulaId),
}

impl Op {
    /// The node's direct children, in order.
    pub fn children(&self) -> Vec<FormulaId> {
        self.operands().collect()
    }

    /// The operands in [`Op::children`]'s order, without allocating (the streaming monitor walks
    /// them once per sample).
    pub fn operands(&self) -> impl Iterator<Item = FormulaId> + '_ {
        let (many, few): (&[FormulaId], [Option<FormulaId>; 2]) = match self {
            Op::True | Op::False | Op::Compare { .. } | Op::Region { .. } => (&[], [None, None]),
            Op::Not(a) | Op::Prev(a) | Op::Next(a) | Op::Rise(a) | Op::Fall(a) => (&[], [Some(*a), None]),
            Op::And(v) | Op::Or(v) => (v, [None, None]),
            Op::Implies(a, b) | Op::Iff(a, b) | Op::Xor(a, b) => (&[], [Some(*a), Some(*b)]),
            Op::Always { body, .. } | Op::Eventually { body, .. } | Op::Once { body, .. } | Op::Historically { body, .. } => {
                (&[], [Some(*body), None])
            }
            Op::Until { lhs, rhs, .. } | Op::Since { lhs, rhs, .. } => (&[], [Some(*lhs), Some(*rhs)]),
        };
        many.iter().copied().chain(few.into_iter().flatten())
    }

    /// Whether the operator looks into the past or at neighbouring samples (`O`, `H`, `S`,
    /// `prev`, `next`, `rise`, `fall`): monitoring only, outside the synthesisable fragment.
    pub fn is_past_or_step(&self) -> bool {
        matches!(self, Op::Once { .. } | Op::Historically { .. } | Op::Since { .. } | Op::Prev(_) | Op::Next(_) | Op::Rise(_) | Op::Fall(_))
    }
}
