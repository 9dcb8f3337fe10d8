//! What the checker can find wrong. Errors are data; wording lives in [`crate::diagnostics`].

use crate::span::Span;

/// The kind of thing a name was declared as.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Sort {
    /// `region` or `obstacle`.
    Region,
    /// `let`.
    Let,
    /// `signal` or a plant output.
    Signal,
    /// `param`.
    Param,
}

/// Why a formula is outside the synthesisable fragment (docs/method.md#the-synthesisable-fragment).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FragmentViolation {
    /// A disjunction `|` (E0301).
    Disjunction,
    /// A negation of something other than a predicate (E0302).
    NegatedNonPredicate,
    /// A temporal operator inside another one (E0303).
    NestedTemporal,
    /// An implication `->` (E0304).
    Implication,
    /// A state formula where a task is needed: the spec, or a conjunct beside tasks (E0305).
    StateWhereTaskNeeded,
    /// A temporal operator without a window (E0308).
    Unbounded,
    /// A past-time or sample-step operator: `O`, `H`, `S`, `prev`, `next`, `rise`, `fall` (E0313).
    PastTime,
    /// A predicate no barrier encodes: `==`, `!=` or `abs(…)` (E0314).
    NoBarrier,
}

/// One problem found by the checker (errors and warnings).
#[derive(Clone, Debug, PartialEq)]
pub enum CheckError {
    /// A name used but never declared (E0201).
    UnknownName {
        /// The use.
        span: Span,
        /// The name.
        name: String,
        /// What kind of thing was expected there.
        expected: Sort,
        /// Declared names of that kind close to it ("did you mean").
        candidates: Vec<String>,
    },
    /// A name declared twice (E0202).
    Duplicate {
        /// The second declaration.
        span: Span,
        /// The name.
        name: String,
        /// The first declaration.
        first: Span,
    },
    /// `param`s that depend on each other in a cycle (E0203).
    Cycle {
        /// One declaration in the cycle.
        span: Span,
        /// The names in the cycle.
        names: Vec<String>,
    },
    /// A `let` used before (or inside) its own definition (E0203).
    LetBeforeDefinition {
        /// The use.
        span: Span,
        /// The name.
        name: String,
        /// The definition.
        definition: Span,
    },
    /// No `spec` item (E0204).
    MissingSpec {
        /// The whole file.
        span: Span,
    },
    /// A second `spec`, `plant` or settings block (E0204).
    DuplicateItem {
        /// The second one.
        span: Span,
        /// What it is (`spec`, `plant`, `governor`, …).
        what: String,
        /// The first one.
        first: Span,
    },
    /// A value of the wrong shape for its key (E0205).
    WrongValue {
        /// The value.
        span: Span,
        /// What the key takes ("a number", "a tuple of 2 numbers", …).
        expected: String,
        /// What was written.
        found: String,
    },
    /// A key the block does not take (E0206).
    UnknownKey {
        /// The key.
        span: Span,
        /// The key's text.
        key: String,
        /// The block (`plant double_integrator`, `governor`, …).
        block: String,
        /// Keys the block does take, closest first.
        candidates: Vec<String>,
    },
    /// A required key that is missing (E0207).
    MissingKey {
        /// The block.
        span: Span,
        /// The key.
        key: String,
        /// The block's name.
        block: String,
    },
    /// A key written twice in one block (E0208).
    DuplicateKey {
        /// The second entry.
        span: Span,
        /// The key.
        key: String,
        /// The first entry.
        first: Span,
    },
    /// An unknown plant kind, shape constructor, settings word (E0209).
    UnknownWord {
        /// The word.
        span: Span,
        /// Its text.
        word: String,
        /// What it should name ("plant kind", "shape", "solver", …).
        what: String,
        /// The accepted words, closest first.
        candidates: Vec<String>,
    },
    /// A comparison that is not affine in the signals (E0210).
    NotAffine {
        /// The offending product or division.
        span: Span,
        /// What made it non-affine.
        reason: String,
    },
    /// A dimension that does not match (E0211).
    DimensionMismatch {
        /// The offending value.
        span: Span,
        /// What it is.
        what: String,
        /// The expected dimension.
        expected: usize,
        /// The dimension found.
        found: usize,
        /// Where the expected dimension comes from (the plant), if anywhere.
        origin: Option<Span>,
    },
    /// A name of one sort used where another is needed (E0212).
    WrongSort {
        /// The use.
        span: Span,
        /// The name.
        name: String,
        /// What was needed.
        expected: Sort,
        /// What the name is.
        found: Sort,
        /// Its declaration.
        declared: Span,
    },
    /// Arithmetic that does not give a finite number, such as a division by zero (E0214).
    NonFinite {
        /// The expression.
        span: Span,
    },
    /// `in(R)`/`out(R)` in a file with no position signals (E0215).
    NoPosition {
        /// The predicate.
        span: Span,
    },
    /// A `signal` item in a mission, whose signals are the plant's outputs (E0216).
    SignalInMission {
        /// The `signal` item.
        span: Span,
        /// The plant.
        plant: Span,
    },
    /// A `--param` override naming no `param` (E0217).
    UnknownOverride {
        /// The override's name.
        name: String,
        /// The declared params, closest first.
        candidates: Vec<String>,
    },
    /// A formula outside the synthesisable fragment in a mission spec (E0301–E0305, E0308).
    Fragment {
        /// The offending operator.
        span: Span,
        /// Which rule it breaks.
        violation: FragmentViolation,
        /// The spec.
        spec: Span,
    },
    /// An interval with a > b, a < 0, or not finite (E0306).
    BadInterval {
        /// The interval.
        span: Span,
        /// Lower bound in seconds.
        lo: f64,
        /// Upper bound in seconds.
        hi: f64,
    },
    /// A task window that ends after the simulation horizon (E0307).
    BeyondHorizon {
        /// The interval.
        span: Span,
        /// Its end.
        end: f64,
        /// The horizon.
        horizon: f64,
        /// Where the horizon is set, if it is written.
        horizon_span: Option<Span>,
    },
    /// A deadline `@ t` outside its window (E0309).
    BadDeadline {
        /// The deadline.
        span: Span,
        /// Its value.
        deadline: f64,
        /// The window.
        lo: f64,
        /// The window.
        hi: f64,
    },
    /// `false` inside a task: no controller can satisfy it (E0310).
    FalseInTask {
        /// The `false`.
        span: Span,
    },
    /// A radius that is not positive (E0401).
    BadRadius {
        /// The radius.
        span: Span,
        /// Its value.
        radius: f64,
    },
    /// A box whose `lo` is not below `hi` on some axis (E0402).
    BadBox {
        /// The box.
        span: Span,
        /// The axis.
        axis: usize,
        /// Lower value.
        lo: f64,
        /// Upper value.
        hi: f64,
    },
    /// A polygon that is not convex or has fewer than three vertices (E0403).
    BadPolygon {
        /// The polygon.
        span: Span,
        /// Number of vertices.
        vertices: usize,
        /// What is wrong with it.
        defect: crate::geometry::PolygonDefect,
        /// The vertex argument the defect is at, when it is at one (for a repeated closing
        /// vertex: the last argument).
        vertex: Option<Span>,
    },
    /// The start lies inside an obstacle (E0404).
    StartInObstacle {
        /// The plant's `start`.
        span: Span,
        /// The obstacle's name.
        obstacle: String,
        /// The obstacle's declaration.
        declared: Span,
        /// Signed distance of the start from the (inflated) obstacle, < 0.
        distance: f64,
        /// The inflation (the quadrotor's arm), 0 otherwise.
        inflation: f64,
    },
    /// `(A, B)` is not controllable (E0405).
    NotControllable {
        /// The plant.
        span: Span,
        /// Rank of the controllability matrix.
        rank: usize,
        /// State dimension.
        n: usize,
    },
    /// `A + BK` is not Hurwitz (E0406).
    NotHurwitz {
        /// The gains.
        span: Span,
        /// Real part of the offending eigenvalue.
        re: f64,
        /// Imaginary part.
        im: f64,
    },
    /// Matrix sizes that do not fit together (E0407).
    MatrixShape {
        /// The matrix.
        span: Span,
        /// Its name.
        name: String,
        /// Expected rows × cols (None = any).
        expected: (Option<usize>, Option<usize>),
        /// Found rows × cols.
        found: (usize, usize),
    },
    /// A parameter outside its range (E0408).
    OutOfRange {
        /// The value.
        span: Span,
        /// The key.
        key: String,
        /// The allowed range, in words.
        allowed: String,
        /// The value.
        value: f64,
    },
    /// The governor's distance-term weight would make the QP non-convex (E0409).
    NonConvexQp {
        /// The `clearance` value.
        span: Span,
        /// Its value.
        clearance: f64,
    },
    /// The LQR request has no stabilising solution (E0410).
    LqrFailed {
        /// The `lqr` block.
        span: Span,
        /// Why.
        reason: String,
    },
    /// The plant cannot hold every output at rest: no (x̄, ū) with A x̄ + B ū = 0, C x̄ = g (E0411).
    NoEquilibrium {
        /// The plant.
        span: Span,
    },
    /// Warning: a non-concave predicate inside a task (W0301).
    NonConcavePredicate {
        /// The predicate.
        span: Span,
        /// The predicate is on the left side of an until: a keep-out that ends when the right
        /// side is done, which an `obstacle` cannot say.
        until: bool,
    },
    /// Warning: a region never used (W0201).
    UnusedRegion {
        /// The declaration's name.
        span: Span,
        /// The name.
        name: String,
    },
}

impl CheckError {
    /// Whether this is a warning (exit status 0) rather than an error.
    pub fn is_warning(&self) -> bool {
        matches!(self, CheckError::NonConcavePredicate { .. } | CheckError::UnusedRegion { .. })
    }

    /// The primary span, for sorting (an override error has none and sorts first).
    pub fn span(&self) -> Option<Span> {
        use CheckError::*;
        match self {
            UnknownOverride { .. } => None,
            UnknownName { span, .. }
            | Duplicate { span, .. }
            | Cycle { span, .. }
            | LetBeforeDefinition { span, .. }
            | MissingSpec { span }
            | DuplicateItem { span, .. }
            | WrongValue { span, .. }
            | UnknownKey { span, .. }
            | MissingKey { span, .. }
            | DuplicateKey { span, .. }
            | UnknownWord { span, .. }
            | NotAffine { span, .. }
            | DimensionMismatch { span, .. }
            | WrongSort { span, .. }
            | NonFinite { span }
            | NoPosition { span }
            | SignalInMission { span, .. }
            | Fragment { span, .. }
            | BadInterval { span, .. }
            | BeyondHorizon { span, .. }
            | BadDeadline { span, .. }
            | FalseInTask { span }
            | BadRadius { span, .. }
            | BadBox { span, .. }
            | BadPolygon { span, .. }
            | StartInObstacle { span, .. }
            | NotControllable { span, .. }
            | NotHurwitz { span, .. }
            | MatrixShape { span, .. }
            | OutOfRange { span, .. }
            | NonConvexQp { span, .. }
            | LqrFailed { span, .. }
            | NoEquilibrium { span }
            | NonConcavePredicate { span, .. }
            | UnusedRegion { span, .. } => Some(*span),
        }
    }

    /// Whether this problem of a file's items that parse may only follow from its `broken`
    /// items (see [`crate::syntax::parse_recovering`]), so that reporting it beside their syntax
    /// errors would be noise: a name a broken item declares, the plant's outputs and what needs
    /// a position when the plant is broken, the missing `spec` when a `spec` is broken, a region
    /// "unused" when a formula that may use it is broken. Conservative the other way: a problem
    /// inside one item that no other item can cause is kept.
    pub fn may_follow_from(&self, broken: &[crate::syntax::BrokenItem]) -> bool {
        use CheckError::*;
        let is_broken = |keyword: &str| broken.iter().any(|b| b.keyword == Some(keyword));
        let declares = |name: &str| broken.iter().any(|b| b.names.iter().any(|n| n == name));
        match self {
            UnknownName { name, .. } | UnknownOverride { name, .. } => {
                declares(name) || (is_broken("plant") && ["x", "y", "z"].contains(&name.as_str()))
            }
            MissingSpec { .. } => is_broken("spec"),
            NoPosition { .. } | DimensionMismatch { origin: None, .. } => is_broken("plant"),
            UnusedRegion { .. } => is_broken("spec") || is_broken("let"),
            _ => false,
        }
    }
}
