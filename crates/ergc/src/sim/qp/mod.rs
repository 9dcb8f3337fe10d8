//! Small dense strictly convex QPs, solved every control step.
//!
//! Every solver in this module solves
//!
//! ```text
//! minimise    ½ zᵀ H z + qᵀ z
//! subject to  a_iᵀ z ≥ b_i        for i in 0..m   (general rows)
//!             lo_j ≤ z_j ≤ hi_j                   (box bounds; ±∞ allowed)
//! ```
//!
//! with `H` symmetric positive definite, and reports the solution, the active set and the Lagrange
//! multipliers in one convention (see [`QpSolution`]):
//!
//! ```text
//! H z + q = Σ_i λ_i a_i + Σ_j μ_lo,j e_j − Σ_j μ_hi,j e_j,   λ, μ_lo, μ_hi ≥ 0.
//! ```
//!
//! Two solvers implement [`QpSolver`]: [`ExactSolver`], a dense dual active-set method
//! (Goldfarb–Idnani), allocation-free after warm-up and the default; and [`ClarabelSolver`], a
//! wrapper around the Clarabel interior-point solver, kept as an independent reference.
//! [`AnySolver`] picks one from the mission's [`Solver`] setting.
//!
//! Both solvers validate the problem before every solve ([`validate`]); bad data gives
//! [`QpStatus::InvalidData`] with the reason in [`QpSolution::data_error`], never a panic.

pub mod clarabel;
pub mod exact;

pub use self::clarabel::ClarabelSolver;
pub use self::exact::{ExactSettings, ExactSolver};

use serde::Serialize;

use crate::check::typed::Solver;

/// A dense strictly convex QP `min ½ zᵀHz + qᵀz  s.t.  a_iᵀz ≥ b_i, lo ≤ z ≤ hi`.
///
/// The fields are public so a caller can rebuild the data in place every step; a consistent problem
/// has `h.len() == n·n` (row-major, symmetric positive definite), `q.len() == lo.len() == hi.len() ==
/// n`, `a.len() == rows()·n` (row-major, one row per constraint), all entries finite except that
/// `lo` may hold −∞ and `hi` may hold +∞. [`validate`] checks exactly this.
#[derive(Clone, Debug, PartialEq)]
pub struct QpProblem {
    /// Number of decision variables.
    pub n: usize,
    /// Hessian `H`, n × n row-major.
    pub h: Vec<f64>,
    /// Linear cost `q`, length n.
    pub q: Vec<f64>,
    /// General constraint normals `a_i`, m × n row-major.
    pub a: Vec<f64>,
    /// General constraint right-hand sides `b_i`, length m.
    pub b: Vec<f64>,
    /// Lower bounds, length n (−∞ for none).
    pub lo: Vec<f64>,
    /// Upper bounds, length n (+∞ for none).
    pub hi: Vec<f64>,
}

impl QpProblem {
    /// A problem in `n` variables with `H = I`, `q = 0`, no rows and no bounds (`lo = −∞`,
    /// `hi = +∞`).
    pub fn new(n: usize) -> Self {
        Self::with_capacity(n, 0)
    }

    /// Like [`QpProblem::new`], with room for `rows` general rows, so that pushing up to that many
    /// rows does not allocate.
    pub fn with_capacity(n: usize, rows: usize) -> Self {
        let mut h = vec![0.0; n * n];
        for j in 0..n {
            h[j * n + j] = 1.0;
        }
        QpProblem {
            n,
            h,
            q: vec![0.0; n],
            a: Vec::with_capacity(rows * n),
            b: Vec::with_capacity(rows),
            lo: vec![f64::NEG_INFINITY; n],
            hi: vec![f64::INFINITY; n],
        }
    }

    /// Removes every general row, keeping the allocated capacity.
    pub fn clear_rows(&mut self) {
        self.a.clear();
        self.b.clear();
    }

    /// Appends the row `aᵀz ≥ b`. A row whose length is not `n` is stored as given and makes the
    /// problem fail [`validate`] (it does not panic).
    pub fn push_row(&mut self, a: &[f64], b: f64) {
        self.a.extend_from_slice(a);
        self.b.push(b);
    }

    /// Number of general rows `m` (the length of `b`).
    pub fn rows(&self) -> usize {
        self.b.len()
    }

    /// Objective `½ zᵀHz + qᵀz` at `z` (NaN if the lengths do not match the problem).
    pub fn objective(&self, z: &[f64]) -> f64 {
        let n = self.n;
        if z.len() != n || self.h.len() != n * n || self.q.len() != n {
            return f64::NAN;
        }
        let mut f = 0.0;
        for i in 0..n {
            let hz: f64 = (0..n).map(|k| self.h[i * n + k] * z[k]).sum();
            f += z[i] * (0.5 * hz + self.q[i]);
        }
        f
    }
}

/// The outcome of a solve, reported literally (a solver's iteration limit is not "infeasible").
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum QpStatus {
    /// Solved to the solver's full accuracy.
    Solved,
    /// Solved to reduced accuracy (Clarabel's `AlmostSolved`).
    AlmostSolved,
    /// The constraints have no common point (for the exact solver, with a dual certificate).
    Infeasible,
    /// The solver stopped at its iteration (or time) budget without an answer.
    MaxIterations,
    /// The solver failed numerically (lack of progress, a breakdown, an impossible certificate, or
    /// a solution or objective that overflows).
    NumericalError,
    /// The data failed [`validate`]: wrong dimensions, non-finite entries, or `H` not symmetric
    /// positive definite. Also the state of a [`QpSolution`] that has not been solved yet.
    #[default]
    InvalidData,
}

impl QpStatus {
    /// True for [`QpStatus::Solved`] and [`QpStatus::AlmostSolved`]: the solution fields are
    /// meaningful.
    pub fn is_solved(self) -> bool {
        matches!(self, QpStatus::Solved | QpStatus::AlmostSolved)
    }

    /// Whether a controller uses the answer: only [`QpStatus::Solved`] counts
    /// (docs/method.md#qp-answers). A reduced-accuracy `AlmostSolved` is a failure like any
    /// other: the ERG holds g for the step, the HOCBF falls back to its hard-constraint QP (then
    /// to u = 0), the sensitivities differentiate nothing at that step (the simulator held g),
    /// and the run's summary counts it as solver trouble.
    pub fn counts(self) -> bool {
        self == QpStatus::Solved
    }
}

/// Why a problem failed [`validate`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum QpDataError {
    /// `n == 0`, or a vector's length does not match `n` and `rows()`.
    Dimensions,
    /// A NaN or infinity in `h`, `q`, `a` or `b`, a NaN in `lo`/`hi`, `lo = +∞` or `hi = −∞`.
    NonFinite,
    /// `|H_ij − H_ji|` exceeds `1e-10 · max |H|`.
    NotSymmetric,
    /// A Cholesky pivot of `H` is not above `n · ε` times its diagonal entry.
    NotPositiveDefinite,
}

/// Which side of a box bound is meant.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BoundSide {
    /// `z_j ≥ lo_j`.
    Lower,
    /// `z_j ≤ hi_j`.
    Upper,
}

/// An active box bound: variable `index` sits on its `side` bound.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct ActiveBound {
    /// The variable, in `0..n`.
    pub index: usize,
    /// Which bound.
    pub side: BoundSide,
}

/// A solve's result, reused between solves so that the hot path does not allocate.
///
/// When `status` [is solved](QpStatus::is_solved): `z` is the minimiser; the multipliers satisfy
/// `H z + q = Σ λ_i a_i + Σ μ_lo,j e_j − Σ μ_hi,j e_j` with all multipliers ≥ 0 and zero on every
/// inactive constraint; `active_rows` (ascending) and `active_bounds` (ascending by index) list the
/// active constraints. For the exact solver the active set is its final working set: linearly
/// independent normals, every constraint with a positive multiplier included (a weakly active one,
/// multiplier 0, may be included too) — exactly the set for implicit differentiation of the KKT
/// system. For Clarabel it is the set whose slack is below its multiplier (in Clarabel's normalised
/// units), which is the set of strictly active constraints when strict complementarity holds. For
/// `Infeasible`, `MaxIterations` and `NumericalError` the fields hold the solver's last iterate and
/// must not be used as a solution; for `InvalidData` every vector is empty.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct QpSolution {
    /// Outcome of the last solve.
    pub status: QpStatus,
    /// The minimiser, length n.
    pub z: Vec<f64>,
    /// `½ zᵀHz + qᵀz` at `z`.
    pub objective: f64,
    /// Solver iterations (active-set changes for the exact solver, interior-point steps for
    /// Clarabel).
    pub iterations: usize,
    /// Active general rows, ascending.
    pub active_rows: Vec<usize>,
    /// Active box bounds, ascending by variable.
    pub active_bounds: Vec<ActiveBound>,
    /// `λ_i ≥ 0` for each general row, length m.
    pub row_multipliers: Vec<f64>,
    /// `μ_lo,j ≥ 0` for each lower bound, length n.
    pub lower_multipliers: Vec<f64>,
    /// `μ_hi,j ≥ 0` for each upper bound, length n.
    pub upper_multipliers: Vec<f64>,
    /// Why validation failed, when `status` is [`QpStatus::InvalidData`].
    pub data_error: Option<QpDataError>,
}

impl QpSolution {
    /// An empty solution (status [`QpStatus::InvalidData`] until a solve fills it).
    pub fn new() -> Self {
        Self::default()
    }

    /// An empty solution with room for `n` variables and `rows` general rows, so that solves up to
    /// that size never allocate in it.
    pub fn with_capacity(n: usize, rows: usize) -> Self {
        QpSolution {
            z: Vec::with_capacity(n),
            active_rows: Vec::with_capacity(rows.min(n)),
            active_bounds: Vec::with_capacity(n),
            row_multipliers: Vec::with_capacity(rows),
            lower_multipliers: Vec::with_capacity(n),
            upper_multipliers: Vec::with_capacity(n),
            ..Self::default()
        }
    }

    /// Sets every field to its empty state for a problem of `n` variables and `m` rows (vectors
    /// zero-filled to their lengths), reusing capacity.
    pub(crate) fn reset(&mut self, n: usize, m: usize, status: QpStatus) {
        self.status = status;
        self.z.clear();
        self.z.resize(n, 0.0);
        self.objective = f64::NAN;
        self.iterations = 0;
        self.active_rows.clear();
        self.active_bounds.clear();
        self.row_multipliers.clear();
        self.row_multipliers.resize(m, 0.0);
        self.lower_multipliers.clear();
        self.lower_multipliers.resize(n, 0.0);
        self.upper_multipliers.clear();
        self.upper_multipliers.resize(n, 0.0);
        self.data_error = None;
    }

    /// Downgrades a solved status to [`QpStatus::NumericalError`] when the solution, its objective
    /// or a multiplier is not finite (overflow on extreme data), and returns the final status.
    pub(crate) fn check_finite(&mut self) -> QpStatus {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        if self.status.is_solved()
            && !(self.objective.is_finite()
                && finite(&self.z)
                && finite(&self.row_multipliers)
                && finite(&self.lower_multipliers)
                && finite(&self.upper_multipliers))
        {
            self.status = QpStatus::NumericalError;
        }
        self.status
    }

    /// Marks the solution invalid for `error`, with empty vectors.
    pub(crate) fn set_invalid(&mut self, error: QpDataError) {
        self.reset(0, 0, QpStatus::InvalidData);
        self.data_error = Some(error);
    }
}

/// A QP solver: solves `p` into `out` and returns `out.status`.
pub trait QpSolver {
    /// Validates `p` ([`validate`]), solves it and writes the result to `out`; returns the status
    /// also stored in `out.status`. Never panics on any input.
    fn solve(&mut self, p: &QpProblem, out: &mut QpSolution) -> QpStatus;
}

/// Either solver, chosen by the mission's [`Solver`] setting.
// Built once per simulation and never moved on the hot path, so the variants' sizes do not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug)]
pub enum AnySolver {
    /// [`ExactSolver`].
    Exact(ExactSolver),
    /// [`ClarabelSolver`].
    Clarabel(ClarabelSolver),
}

impl AnySolver {
    /// A solver of the given kind with default settings.
    pub fn new(kind: Solver) -> Self {
        match kind {
            Solver::Exact => AnySolver::Exact(ExactSolver::new()),
            Solver::Clarabel => AnySolver::Clarabel(ClarabelSolver::new()),
        }
    }

    /// Which kind this is.
    pub fn kind(&self) -> Solver {
        match self {
            AnySolver::Exact(_) => Solver::Exact,
            AnySolver::Clarabel(_) => Solver::Clarabel,
        }
    }
}

impl QpSolver for AnySolver {
    fn solve(&mut self, p: &QpProblem, out: &mut QpSolution) -> QpStatus {
        match self {
            AnySolver::Exact(s) => s.solve(p, out),
            AnySolver::Clarabel(s) => s.solve(p, out),
        }
    }
}

/// Checks that `p` is a consistent strictly convex QP (see [`QpProblem`]) and writes the lower
/// Cholesky factor `L` (`H = L Lᵀ`, n × n row-major, upper part zero) of the symmetrised Hessian
/// `(H + Hᵀ)/2` into `chol`, resizing it to n·n (no allocation once it has that capacity).
pub fn validate(p: &QpProblem, chol: &mut Vec<f64>) -> Result<(), QpDataError> {
    let n = p.n;
    let m = p.b.len();
    if n == 0 || p.h.len() != n * n || p.q.len() != n || p.lo.len() != n || p.hi.len() != n || Some(p.a.len()) != m.checked_mul(n) {
        return Err(QpDataError::Dimensions);
    }
    // Branch-free (vectorisable) scan; this runs on every solve.
    let all_finite = |v: &[f64]| !v.iter().fold(false, |bad, x| bad | !x.is_finite());
    if !all_finite(&p.h) || !all_finite(&p.q) || !all_finite(&p.a) || !all_finite(&p.b) {
        return Err(QpDataError::NonFinite);
    }
    // Bounds: −∞ ≤ lo < +∞ and −∞ < hi ≤ +∞; lo > hi is an infeasible problem, not bad data.
    if p.lo.iter().any(|&l| l.is_nan() || l == f64::INFINITY) || p.hi.iter().any(|&u| u.is_nan() || u == f64::NEG_INFINITY) {
        return Err(QpDataError::NonFinite);
    }
    let h_max = p.h.iter().fold(0.0_f64, |acc, x| acc.max(x.abs()));
    for i in 0..n {
        for j in 0..i {
            if (p.h[i * n + j] - p.h[j * n + i]).abs() > 1e-10 * h_max {
                return Err(QpDataError::NotSymmetric);
            }
        }
    }
    cholesky(&p.h, n, chol)
}

/// Lower Cholesky factor of `(H + Hᵀ)/2` into `l`; a pivot `≤ n·ε·H_jj` means not (numerically)
/// positive definite. The test is invariant under diagonal scaling `D H D`.
fn cholesky(h: &[f64], n: usize, l: &mut Vec<f64>) -> Result<(), QpDataError> {
    l.clear();
    l.resize(n * n, 0.0);
    let sym = |i: usize, j: usize| 0.5 * (h[i * n + j] + h[j * n + i]);
    for j in 0..n {
        let hjj = h[j * n + j];
        let mut pivot = hjj;
        for k in 0..j {
            pivot -= l[j * n + k] * l[j * n + k];
        }
        if !(hjj > 0.0 && pivot > n as f64 * f64::EPSILON * hjj) {
            return Err(QpDataError::NotPositiveDefinite);
        }
        let ljj = pivot.sqrt();
        l[j * n + j] = ljj;
        for i in j + 1..n {
            let mut s = sym(i, j);
            for k in 0..j {
                s -= l[i * n + k] * l[j * n + k];
            }
            l[i * n + j] = s / ljj;
        }
    }
    Ok(())
}

#[cfg(test)]
#[allow(clippy::needless_range_loop, clippy::vec_init_then_push)]
pub(crate) mod tests {
    use super::*;

    /// Deterministic SplitMix64 generator, so failures reproduce from the printed seed.
    pub(crate) struct Rng(u64);

    impl Rng {
        pub(crate) fn new(seed: u64) -> Self {
            Rng(seed)
        }
        pub(crate) fn next_u64(&mut self) -> u64 {
            self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
            let mut z = self.0;
            z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
            z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
            z ^ (z >> 31)
        }
        /// Uniform in [0, 1).
        pub(crate) fn unit(&mut self) -> f64 {
            (self.next_u64() >> 11) as f64 / (1u64 << 53) as f64
        }
        /// Uniform in [lo, hi).
        pub(crate) fn range(&mut self, lo: f64, hi: f64) -> f64 {
            lo + (hi - lo) * self.unit()
        }
        /// Uniform integer in lo..=hi.
        pub(crate) fn int(&mut self, lo: usize, hi: usize) -> usize {
            lo + (self.next_u64() % (hi - lo + 1) as u64) as usize
        }
    }

    /// The largest relative KKT residuals of `s` on `p`: (primal, dual, complementarity,
    /// stationarity). Each residual is divided by the magnitude of the terms it sums.
    pub(crate) fn kkt_residuals(p: &QpProblem, s: &QpSolution) -> [f64; 4] {
        let n = p.n;
        let z = &s.z;
        let tiny = f64::MIN_POSITIVE;
        let mut primal = 0.0_f64;
        let mut dual = 0.0_f64;
        let mut compl = 0.0_f64;
        let mut grad = vec![0.0; n];
        let mut grad_scale = vec![0.0; n];
        for i in 0..n {
            for k in 0..n {
                grad[i] += p.h[i * n + k] * z[k];
                grad_scale[i] += (p.h[i * n + k] * z[k]).abs();
            }
            grad[i] += p.q[i];
            grad_scale[i] += p.q[i].abs();
        }
        let mult_scale = s.row_multipliers.iter().chain(&s.lower_multipliers).chain(&s.upper_multipliers).fold(tiny, |a, v| a.max(v.abs()));
        // Complementarity as min(λ / max λ, |slack| / scale): zero when either vanishes.
        let mut check = |slack: f64, scale: f64, mult: f64| {
            let scale = scale.max(tiny);
            primal = primal.max(-slack / scale);
            dual = dual.max(-mult);
            if mult > 0.0 {
                compl = compl.max((mult / mult_scale).min(slack.abs() / scale));
            }
        };
        for i in 0..p.rows() {
            let row = &p.a[i * n..(i + 1) * n];
            let mut slack = -p.b[i];
            let mut scale = p.b[i].abs();
            for k in 0..n {
                slack += row[k] * z[k];
                scale += (row[k] * z[k]).abs();
            }
            let l = s.row_multipliers[i];
            check(slack, scale, l);
            for k in 0..n {
                grad[k] -= l * row[k];
                grad_scale[k] += (l * row[k]).abs();
            }
        }
        for j in 0..n {
            let (lo, hi) = (p.lo[j], p.hi[j]);
            let (ml, mh) = (s.lower_multipliers[j], s.upper_multipliers[j]);
            if lo.is_finite() {
                check(z[j] - lo, lo.abs() + z[j].abs(), ml);
            } else {
                assert_eq!(ml, 0.0);
            }
            if hi.is_finite() {
                check(hi - z[j], hi.abs() + z[j].abs(), mh);
            } else {
                assert_eq!(mh, 0.0);
            }
            grad[j] += mh - ml;
            grad_scale[j] += ml + mh;
        }
        let stat = (0..n).map(|j| grad[j].abs() / grad_scale[j].max(tiny)).fold(0.0, f64::max);
        [primal, dual, compl, stat]
    }

    /// Which family of random problem [`random_qp`] builds.
    #[derive(Clone, Copy, Debug)]
    pub(crate) enum Family {
        /// Random rows with a known feasible point, random bounds.
        Feasible,
        /// Duplicate and parallel rows, and many rows through the optimum (a degenerate vertex).
        Degenerate,
        /// A pair of rows, or a row and the box, with a clear gap between them.
        Infeasible,
    }

    /// A random governor-sized QP (n in 2..=4, m in 0..=20) of the given family, with its known
    /// minimiser for the degenerate family.
    pub(crate) fn random_qp(rng: &mut Rng, family: Family) -> (QpProblem, Option<Vec<f64>>) {
        let n = rng.int(2, 4);
        let m = match family {
            Family::Feasible => rng.int(0, 20),
            _ => rng.int(2, 20),
        };
        let mut p = QpProblem::with_capacity(n, m);
        // H = MᵀM + 0.1 I.
        let mm: Vec<f64> = (0..n * n).map(|_| rng.range(-1.0, 1.0)).collect();
        for i in 0..n {
            for j in 0..n {
                let mut v: f64 = (0..n).map(|k| mm[k * n + i] * mm[k * n + j]).sum();
                if i == j {
                    v += 0.1;
                }
                p.h[i * n + j] = v;
            }
        }
        for v in p.q.iter_mut() {
            *v = rng.range(-5.0, 5.0);
        }
        let point: Vec<f64> = (0..n).map(|_| rng.range(-2.0, 2.0)).collect();
        let random_normal = |rng: &mut Rng| -> Vec<f64> { (0..n).map(|_| rng.range(-1.0, 1.0)).collect() };
        let dot = |a: &[f64], b: &[f64]| -> f64 { a.iter().zip(b).map(|(x, y)| x * y).sum() };
        // Bounds around the known point, some infinite.
        for j in 0..n {
            if rng.unit() < 0.5 {
                p.lo[j] = point[j] - rng.range(0.0, 2.0);
            }
            if rng.unit() < 0.5 {
                p.hi[j] = point[j] + rng.range(0.0, 2.0);
            }
        }
        match family {
            Family::Feasible => {
                for _ in 0..m {
                    let a = random_normal(rng);
                    let b = dot(&a, &point) - rng.range(0.0, 1.0);
                    p.push_row(&a, b);
                }
            }
            Family::Degenerate => {
                // The optimum is `point` with k ≥ n rows through it, a positive combination of
                // some of them cancelling the gradient (others weakly active).
                for j in 0..n {
                    p.lo[j] = if rng.unit() < 0.5 { point[j] - 1.0 } else { f64::NEG_INFINITY };
                    p.hi[j] = point[j] + 1.0;
                }
                let through = rng.int(n, m.max(n));
                let mut grad: Vec<f64> = (0..n).map(|i| (0..n).map(|k| p.h[i * n + k] * point[k]).sum()).collect();
                let mut rows: Vec<(Vec<f64>, f64)> = Vec::new();
                for t in 0..through {
                    let a = random_normal(rng);
                    let b = dot(&a, &point);
                    if t < n.min(2) || rng.unit() < 0.3 {
                        let lambda = rng.range(0.1, 2.0);
                        for k in 0..n {
                            grad[k] -= lambda * a[k];
                        }
                    }
                    rows.push((a, b));
                }
                // q with H·point + q = Σ λ a.
                for k in 0..n {
                    p.q[k] = -grad[k];
                }
                // Duplicates and positive multiples, some strictly looser.
                let extra = m.saturating_sub(through);
                for _ in 0..extra {
                    let src = rng.int(0, rows.len() - 1);
                    let (a, b) = rows[src].clone();
                    let c = if rng.unit() < 0.5 { 1.0 } else { rng.range(0.5, 3.0) };
                    let loose = if rng.unit() < 0.5 { 0.0 } else { rng.range(0.0, 1.0) };
                    let a2: Vec<f64> = a.iter().map(|v| c * v).collect();
                    rows.push((a2, c * b - loose));
                }
                // Shuffle.
                for i in (1..rows.len()).rev() {
                    let j = rng.int(0, i);
                    rows.swap(i, j);
                }
                for (a, b) in rows {
                    p.push_row(&a, b);
                }
                return (p, Some(point));
            }
            Family::Infeasible => {
                for _ in 0..m - 2 {
                    let a = random_normal(rng);
                    let b = dot(&a, &point) - rng.range(0.0, 1.0);
                    p.push_row(&a, b);
                }
                let a = random_normal(rng);
                let norm = dot(&a, &a).sqrt().max(0.1);
                let gap = rng.range(0.2, 1.0) * norm;
                let b = dot(&a, &point);
                if rng.unit() < 0.5 {
                    // a·z ≥ b and a·z ≤ b − gap.
                    let neg: Vec<f64> = a.iter().map(|v| -v).collect();
                    let at = rng.int(0, p.rows());
                    insert_row(&mut p, at, &a, b);
                    let at = rng.int(0, p.rows());
                    insert_row(&mut p, at, &neg, -(b - gap));
                } else {
                    // Box [point − 1, point + 1] and e·z ≥ e·point + n + gap.
                    let e: Vec<f64> = (0..n).map(|_| 1.0).collect();
                    for j in 0..n {
                        p.lo[j] = point[j] - 1.0;
                        p.hi[j] = point[j] + 1.0;
                    }
                    let rhs = dot(&e, &point) + n as f64 + gap;
                    let at = rng.int(0, p.rows());
                    insert_row(&mut p, at, &e, rhs);
                }
            }
        }
        (p, None)
    }

    fn insert_row(p: &mut QpProblem, at: usize, a: &[f64], b: f64) {
        let n = p.n;
        let tail_a = p.a.split_off(at * n);
        let tail_b = p.b.split_off(at);
        p.push_row(a, b);
        p.a.extend(tail_a);
        p.b.extend(tail_b);
    }

    /// `max_j |x_j − y_j| / (1 + ‖x‖∞)`.
    pub(crate) fn relative_distance(x: &[f64], y: &[f64]) -> f64 {
        let scale = 1.0 + x.iter().fold(0.0_f64, |a, v| a.max(v.abs()));
        x.iter().zip(y).map(|(a, b)| (a - b).abs() / scale).fold(0.0, f64::max)
    }

    /// Both solvers with their default settings.
    pub(crate) fn both() -> [AnySolver; 2] {
        [AnySolver::new(Solver::Exact), AnySolver::new(Solver::Clarabel)]
    }

    #[test]
    fn exact_and_clarabel_agree_on_random_qps() {
        cross_check(0x5eed_0001, 3000, true);
    }

    /// The cross-check on many more problems: `QP_SOAK=100000 cargo test --release --lib soak --
    /// --ignored` (seed from `QP_SOAK_SEED`).
    #[test]
    #[ignore]
    fn soak_exact_and_clarabel_agree() {
        let count = std::env::var("QP_SOAK").ok().and_then(|v| v.parse().ok());
        let seed = std::env::var("QP_SOAK_SEED").ok().and_then(|v| v.parse().ok());
        cross_check(seed.unwrap_or(0x50a4), count.unwrap_or(100_000), false);
    }

    /// Solves `count` random problems from `seed` with both solvers. The exact solver must get the
    /// family's status (they are built feasible or infeasible), meet KKT to 1e-9 and hit the known
    /// optimum; Clarabel must agree on the status and the solution. With `strict` false,
    /// disagreements by Clarabel are counted and the first few printed instead of failing.
    fn cross_check(seed: u64, count: usize, strict: bool) {
        let mut exact = ExactSolver::new();
        let mut clarabel = ClarabelSolver::new();
        let mut se = QpSolution::new();
        let mut sc = QpSolution::new();
        let mut rng = Rng::new(seed);
        let families = [Family::Feasible, Family::Degenerate, Family::Infeasible];
        let mut worst = [0.0_f64; 3];
        let mut disagreements = 0;
        for case in 0..count {
            let family = families[case % 3];
            let (p, known) = random_qp(&mut rng, family);
            let label = format!("case {case} ({family:?})");
            let status_e = exact.solve(&p, &mut se);
            let status_c = clarabel.solve(&p, &mut sc);
            let expected = match family {
                Family::Infeasible => QpStatus::Infeasible,
                _ => QpStatus::Solved,
            };
            assert_eq!(status_e, expected, "{label}\n{p:?}\n{se:?}");
            let mut problem = None;
            if status_c != status_e {
                problem = Some(format!("Clarabel says {status_c:?}"));
            }
            if status_e == QpStatus::Solved {
                let kkt = kkt_residuals(&p, &se);
                assert!(kkt.iter().all(|r| *r <= 1e-9), "{label}: KKT {kkt:?}\n{p:?}\n{se:?}");
                if let Some(z) = &known {
                    let d = relative_distance(z, &se.z);
                    assert!(d <= 1e-9, "{label}: exact is {d:e} from the known optimum\n{p:?}");
                }
            }
            if status_e == QpStatus::Solved && problem.is_none() {
                let d = relative_distance(&se.z, &sc.z);
                worst[case % 3] = worst[case % 3].max(d);
                // An interior-point method converges to a vertex with weakly active rows (zero
                // multiplier, zero slack) only like √(gap tolerance) = 1e-5, so the degenerate
                // family is compared on the objective (error ~ gap) and, for z, at that accuracy.
                let z_tol = match family {
                    Family::Degenerate => 5e-5,
                    _ => 1e-6,
                };
                let f_gap = (se.objective - sc.objective).abs() / (1.0 + se.objective.abs());
                if d > z_tol || f_gap > 1e-8 {
                    problem = Some(format!("z distance {d:e}, objective gap {f_gap:e}: exact {:?} vs clarabel {:?}", se.z, sc.z));
                }
            }
            if let Some(what) = problem {
                assert!(!strict, "{label}: {what}\n{p:?}\n{se:?}\n{sc:?}");
                disagreements += 1;
                if disagreements <= 5 {
                    eprintln!("{label}: {what}");
                }
            }
        }
        eprintln!(
            "{count} problems: worst relative z distance per family {worst:?}, \
             {disagreements} Clarabel disagreements"
        );
    }

    #[test]
    fn hand_computed_cases() {
        let mut out = QpSolution::new();
        for mut solver in both() {
            let kind = solver.kind();
            // Unconstrained: H = diag(2, 4), q = (−2, −8) → z = (1, 2).
            let mut p = QpProblem::new(2);
            p.h = vec![2.0, 0.0, 0.0, 4.0];
            p.q = vec![-2.0, -8.0];
            assert_eq!(solver.solve(&p, &mut out), QpStatus::Solved, "{kind:?}");
            assert!(relative_distance(&out.z, &[1.0, 2.0]) < 1e-8, "{kind:?} {out:?}");
            assert!(out.active_rows.is_empty() && out.active_bounds.is_empty());
            assert!((out.objective - (-9.0)).abs() < 1e-8);

            // One active row: H = I, q = 0, z0 + z1 ≥ 2 → z = (1, 1), λ = 1.
            let mut p = QpProblem::new(2);
            p.push_row(&[1.0, 1.0], 2.0);
            p.push_row(&[1.0, -1.0], -5.0); // inactive
            assert_eq!(solver.solve(&p, &mut out), QpStatus::Solved, "{kind:?}");
            assert!(relative_distance(&out.z, &[1.0, 1.0]) < 1e-8, "{kind:?} {out:?}");
            assert_eq!(out.active_rows, vec![0], "{kind:?}");
            assert!((out.row_multipliers[0] - 1.0).abs() < 1e-7, "{kind:?} {out:?}");
            assert!(out.row_multipliers[1].abs() < 1e-7, "{kind:?} {out:?}");

            // Bound active: H = I, q = (−3, 0), z0 ≤ 1 → z = (1, 0), μ_hi,0 = 2.
            let mut p = QpProblem::new(2);
            p.q = vec![-3.0, 0.0];
            p.hi[0] = 1.0;
            p.lo[1] = -1.0;
            assert_eq!(solver.solve(&p, &mut out), QpStatus::Solved, "{kind:?}");
            assert!(relative_distance(&out.z, &[1.0, 0.0]) < 1e-8, "{kind:?} {out:?}");
            let upper = ActiveBound { index: 0, side: BoundSide::Upper };
            assert_eq!(out.active_bounds, vec![upper], "{kind:?}");
            assert!((out.upper_multipliers[0] - 2.0).abs() < 1e-7, "{kind:?} {out:?}");
            assert!(out.lower_multipliers.iter().all(|m| m.abs() < 1e-7));

            // Infeasible pair: z0 ≥ 1 and −z0 ≥ 0.
            let mut p = QpProblem::new(2);
            p.push_row(&[1.0, 0.0], 1.0);
            p.push_row(&[-1.0, 0.0], 0.0);
            assert_eq!(solver.solve(&p, &mut out), QpStatus::Infeasible, "{kind:?}");
        }
    }

    #[test]
    fn exact_solutions_satisfy_kkt() {
        let mut exact = ExactSolver::new();
        let mut out = QpSolution::new();
        let mut rng = Rng::new(0x6b6b_7401);
        for case in 0..3000 {
            let family = [Family::Feasible, Family::Degenerate][case % 2];
            let (p, _) = random_qp(&mut rng, family);
            assert_eq!(exact.solve(&p, &mut out), QpStatus::Solved, "case {case}");
            let [primal, dual, compl, stat] = kkt_residuals(&p, &out);
            assert!(primal <= 1e-9, "case {case}: primal {primal:e}");
            assert!(dual <= 0.0, "case {case}: dual {dual:e}");
            assert!(compl <= 1e-9, "case {case}: complementarity {compl:e}");
            assert!(stat <= 1e-9, "case {case}: stationarity {stat:e}");
            // Multipliers vanish off the active set.
            for i in 0..p.rows() {
                if !out.active_rows.contains(&i) {
                    assert_eq!(out.row_multipliers[i], 0.0);
                }
            }
        }
    }

    #[test]
    fn extreme_magnitudes_never_panic_and_never_claim_nan_solutions() {
        let mut out = QpSolution::new();
        let magnitudes = [1e-300, 1e-150, 1e-30, 1.0, 1e30, 1e150, 1e300, f64::MAX];
        for mut solver in both() {
            for &h in &magnitudes {
                for &q in &magnitudes {
                    for &b in &magnitudes {
                        let mut p = QpProblem::new(2);
                        p.h = vec![h, 0.0, 0.0, h];
                        p.q = vec![-q, q];
                        p.push_row(&[1.0, 1.0], b);
                        p.push_row(&[-1.0, 1.0], -b);
                        p.hi[1] = b;
                        let status = solver.solve(&p, &mut out);
                        if status.is_solved() {
                            assert!(
                                out.z.iter().all(|v| v.is_finite()) && out.objective.is_finite(),
                                "{:?}: {status:?} with {out:?} for {p:?}",
                                solver.kind()
                            );
                        }
                    }
                }
            }
        }
    }

    /// A 2-variable problem with H = I and q = (−1, −1) plus the given rows.
    fn two_var(rows: &[([f64; 2], f64)]) -> QpProblem {
        let mut p = QpProblem::new(2);
        p.q = vec![-1.0, -1.0];
        for (a, b) in rows {
            p.push_row(a, *b);
        }
        p
    }

    /// `p` with every entry of H, q, A, b (and the bounds) multiplied by `s`; same minimiser.
    fn scaled(mut p: QpProblem, s: f64) -> QpProblem {
        for v in p.h.iter_mut().chain(&mut p.q).chain(&mut p.a).chain(&mut p.b) {
            *v *= s;
        }
        p
    }

    #[test]
    fn bad_qps_get_named_statuses_from_both_solvers() {
        use QpStatus::*;
        let mut cases: Vec<(&str, QpProblem, QpStatus)> = Vec::new();
        cases.push(("infeasible pair of rows", two_var(&[([1.0, 1.0], 3.0), ([-1.0, -1.0], -2.0)]), Infeasible));
        cases.push(("feasible set unbounded in a direction, H PD", two_var(&[([1.0, 0.0], 5.0)]), Solved));
        cases.push(("duplicate active rows", two_var(&[([1.0, 1.0], 4.0), ([1.0, 1.0], 4.0), ([2.0, 2.0], 8.0)]), Solved));
        cases.push(("zero row, b = 0", two_var(&[([0.0, 0.0], 0.0)]), Solved));
        cases.push(("zero row, b < 0", two_var(&[([0.0, 0.0], -1.0)]), Solved));
        cases.push(("zero row, b > 0", two_var(&[([0.0, 0.0], 1e-3)]), Infeasible));
        let base = two_var(&[([1.0, 2.0], 4.0), ([3.0, -1.0], 1.0), ([-1.0, 0.0], -10.0)]);
        cases.push(("huge scale 1e12", scaled(base.clone(), 1e12), Solved));
        cases.push(("tiny scale 1e-12", scaled(base.clone(), 1e-12), Solved));
        let mut p = base.clone();
        p.h[0] = f64::NAN;
        cases.push(("NaN in H", p, InvalidData));
        let mut p = base.clone();
        p.b[1] = f64::NAN;
        cases.push(("NaN in b", p, InvalidData));
        let mut p = base.clone();
        p.q[0] = f64::INFINITY;
        cases.push(("infinite q", p, InvalidData));
        let mut p = base.clone();
        p.a[0] = f64::NEG_INFINITY;
        cases.push(("infinite entry in A", p, InvalidData));
        let mut p = base.clone();
        p.push_row(&[1.0, 2.0, 3.0], 0.0);
        cases.push(("row of the wrong length", p, InvalidData));
        let mut p = base.clone();
        p.q.push(0.0);
        cases.push(("q of the wrong length", p, InvalidData));
        let mut p = base.clone();
        p.n = 0;
        cases.push(("n = 0", p, InvalidData));
        let mut p = base.clone();
        p.h = vec![1.0, 2.0, 2.0, 1.0];
        cases.push(("H indefinite", p, InvalidData));
        let mut p = base.clone();
        p.h = vec![1.0, 1.0, 1.0, 1.0];
        cases.push(("H singular (PSD)", p, InvalidData));
        let mut p = base.clone();
        p.h = vec![2.0, 1.0, 0.0, 2.0];
        cases.push(("H not symmetric", p, InvalidData));
        let mut p = base.clone();
        p.h = vec![-1.0, 0.0, 0.0, -1.0];
        cases.push(("H negative definite", p, InvalidData));
        let mut p = base.clone();
        p.lo[0] = 2.0;
        p.hi[0] = 1.0;
        cases.push(("inverted bounds lo > hi", p, Infeasible));
        let mut p = base.clone();
        p.lo[0] = f64::INFINITY;
        cases.push(("lo = +∞", p, InvalidData));
        let mut p = base.clone();
        p.hi[1] = f64::NAN;
        cases.push(("NaN bound", p, InvalidData));
        let mut p = base.clone();
        p.lo[0] = 2.0;
        p.hi[0] = 2.0;
        cases.push(("equal bounds lo = hi", p, Solved));
        let mut p = two_var(&[([1.0, 1.0], 5.0)]);
        p.hi = vec![2.0, 2.0];
        cases.push(("row infeasible against the box", p, Infeasible));
        // Six rows through the optimum (1, 1) of q = (−3, −3), two of them carrying it.
        let mut p = QpProblem::new(2);
        p.q = vec![-3.0, -3.0];
        for a in [[1.0, 0.0], [0.0, 1.0], [-1.0, -1.0], [-1.0, -2.0], [-2.0, -1.0]] {
            p.push_row(&a, a[0] + a[1]);
        }
        p.push_row(&[-1.0, -1.0], -2.0);
        cases.push(("many rows active at one vertex", p, Solved));
        let mut p = QpProblem::new(3);
        p.h[8] = 1e4;
        p.q = vec![-1.0, 0.5, 0.0];
        p.lo = vec![-3.0, -3.0, 0.0];
        p.hi = vec![3.0, 3.0, f64::INFINITY];
        for k in 0..15 {
            let angle = k as f64;
            p.push_row(&[angle.cos(), angle.sin(), 0.0], -1e8 * (1.0 + angle));
        }
        p.push_row(&[1.0, 1.0, 1.0], 4.0);
        cases.push(("governor with huge inactive right-hand sides", p, Solved));
        cases.push(("no rows and no bounds", QpProblem::new(3), Solved));
        cases.push(("empty problem n = 0", QpProblem::new(0), InvalidData));

        assert!(cases.len() >= 12);
        let mut out = QpSolution::new();
        for mut solver in both() {
            for (name, p, expected) in &cases {
                let status = solver.solve(p, &mut out);
                assert_eq!(status, *expected, "{:?} on {name}: {out:?}", solver.kind());
                assert_eq!(out.status, status);
                assert_eq!(out.data_error.is_some(), status == InvalidData, "{name}");
                if status == Solved {
                    let kkt = kkt_residuals(p, &out);
                    let tol = if solver.kind() == Solver::Exact { 1e-9 } else { 1e-6 };
                    assert!(kkt.iter().all(|r| *r <= tol), "{name}: KKT {kkt:?} {out:?}");
                }
            }
        }
    }
}
