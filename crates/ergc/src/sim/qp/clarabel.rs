//! [`ClarabelSolver`]: the QP handed to the Clarabel interior-point solver, as an independent
//! reference for [`super::ExactSolver`] and a fallback for larger problems.
//!
//! Clarabel solves `min ½xᵀPx + qᵀx  s.t.  Ax + s = b, s ∈ K`. Each row `a_iᵀz ≥ b_i` becomes
//! `−a_iᵀz + s = −b_i`, a finite lower bound `−z_j + s = −lo_j` and a finite upper bound
//! `z_j + s = hi_j`, all in one nonnegative cone; infinite bounds are left out rather than passed as
//! huge numbers. Clarabel's dual variable of each of these rows is the multiplier of this module's
//! convention (`Px + q = −Aᵀy`), once the wrapper's own scaling is undone.
//!
//! Before Clarabel sees the problem the wrapper (1) leaves out general rows that the finite box
//! implies (they are inactive at every optimum and get multiplier 0; with huge right-hand sides
//! they are what makes Clarabel fail), (2) divides the cost by `min_j H_jj` and each general row by
//! `‖a_i‖`, so Clarabel's absolute tolerances are scale-free, and (3) if the solve ends at
//! `MaxIterations` or `NumericalError`, solves once more with
//! [`ClarabelSolver::fallback_settings`]. The reasons and measurements are on
//! [`ClarabelSolver::default_settings`].
//!
//! This path allocates on every solve (Clarabel builds its own KKT system); use the exact solver on
//! the hot path.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, NonnegativeConeT, SolverStatus};

use super::{validate, ActiveBound, BoundSide, QpProblem, QpSolution, QpSolver, QpStatus};

/// Wraps Clarabel's `DefaultSolver` for [`QpProblem`]s.
///
/// Guarantees: the same validation as the exact solver ([`validate`]); Clarabel's statuses mapped
/// literally (see [`map_status`]); never panics.
#[derive(Clone, Debug)]
pub struct ClarabelSolver {
    /// Settings passed to Clarabel on every solve (see [`ClarabelSolver::default_settings`]).
    pub settings: DefaultSettings<f64>,
    /// Settings for a second solve when the first ends without an answer (`MaxIterations` or
    /// `NumericalError`); the second solve's status is reported, and `iterations` counts both.
    /// `None` disables the retry.
    pub fallback_settings: Option<DefaultSettings<f64>>,
    /// Leave out rows that the box bounds already imply (default true; see `implied_by_box`).
    pub drop_box_implied_rows: bool,
    /// Cholesky workspace for validation.
    chol: Vec<f64>,
}

impl Default for ClarabelSolver {
    fn default() -> Self {
        Self::new()
    }
}

impl ClarabelSolver {
    /// A solver with [`ClarabelSolver::default_settings`], falling back to
    /// [`ClarabelSolver::default_fallback_settings`].
    pub fn new() -> Self {
        ClarabelSolver {
            settings: Self::default_settings(),
            fallback_settings: Some(Self::default_fallback_settings()),
            drop_box_implied_rows: true,
            chol: Vec::new(),
        }
    }

    /// The settings ergc uses first: quiet, equilibration off, tolerances 1e-10, 200 iterations.
    ///
    /// Why (see the ignored test `clarabel_settings_survey`; 2000 problems per family, counts of
    /// status disagreements with the exact solver):
    /// - With equilibration on, governor-like QPs without a box on the inputs whose inactive rows
    ///   have right-hand sides of 1e3 and more (far obstacles, `−α·b_obs`) end at
    ///   `NumericalError`, `AlmostSolved` or `MaxIterations` although they are feasible: 97 of 2000
    ///   with rhs up to 1e3, 1047 of 2000 up to 1e9 (296 even with Clarabel's default settings).
    ///   With it off: 0 and 277 (all `AlmostSolved`). This is the failure the mission design warns
    ///   about. The wrapper normalises rows and cost itself, which is most of what equilibration
    ///   would supply, and drops rows the box implies, so the governor QP (which has `|u| ≤ u_max`)
    ///   never shows such rows to Clarabel at all.
    /// - With equilibration off, Clarabel very rarely stalls on an ordinary small problem (about 1
    ///   in 10⁴–10⁵: the iterates cycle, `MaxIterations`); with it on the same problem solves in 10
    ///   iterations. Hence [`ClarabelSolver::fallback_settings`] (equilibration on) for a second
    ///   attempt after `MaxIterations` or `NumericalError`.
    /// - Tolerances 1e-10 (Clarabel's default is 1e-8) bring solutions within ~3e-8 of the exact
    ///   ones on well-posed problems (1e-8: ~6e-6); 1e-12 makes `AlmostSolved` common (689 of 2000
    ///   governor problems).
    pub fn default_settings() -> DefaultSettings<f64> {
        DefaultSettings {
            verbose: false,
            equilibrate_enable: false,
            max_iter: 200,
            tol_gap_abs: 1e-10,
            tol_gap_rel: 1e-10,
            tol_feas: 1e-10,
            ..DefaultSettings::default()
        }
    }

    /// The settings of the second attempt: [`ClarabelSolver::default_settings`] with
    /// equilibration on.
    pub fn default_fallback_settings() -> DefaultSettings<f64> {
        DefaultSettings { equilibrate_enable: true, ..Self::default_settings() }
    }
}

/// Clarabel's status as a [`QpStatus`], literally: `Solved`/`AlmostSolved` as such, primal
/// infeasibility (also reduced-accuracy) as `Infeasible`, the iteration or time budget as
/// `MaxIterations`, and everything else — lack of progress, numerical error, a dual infeasibility
/// certificate (impossible with `H` positive definite), or no solve at all — as `NumericalError`.
pub fn map_status(status: SolverStatus) -> QpStatus {
    match status {
        SolverStatus::Solved => QpStatus::Solved,
        SolverStatus::AlmostSolved => QpStatus::AlmostSolved,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => QpStatus::Infeasible,
        SolverStatus::MaxIterations | SolverStatus::MaxTime => QpStatus::MaxIterations,
        SolverStatus::DualInfeasible
        | SolverStatus::AlmostDualInfeasible
        | SolverStatus::NumericalError
        | SolverStatus::InsufficientProgress
        | SolverStatus::CallbackTerminated
        | SolverStatus::Unsolved => QpStatus::NumericalError,
    }
}

/// True when row i, `a_iᵀz ≥ b_i`, holds at every point of the box `lo ≤ z ≤ hi`, that is
/// `b_i ≤ Σ_j min(a_ij lo_j, a_ij hi_j)` (terms with `a_ij = 0` count 0, an infinite bound on the
/// side that matters makes the sum −∞, and the sum is taken with a relative margin of 1e-9 so that
/// rounding never drops a row that could be active).
#[allow(clippy::needless_range_loop)]
fn implied_by_box(p: &QpProblem, i: usize) -> bool {
    let n = p.n;
    let row = &p.a[i * n..(i + 1) * n];
    let mut lowest = 0.0;
    let mut scale = p.b[i].abs();
    for j in 0..n {
        let a = row[j];
        if a == 0.0 {
            continue;
        }
        let bound = if a > 0.0 { p.lo[j] } else { p.hi[j] };
        if !bound.is_finite() {
            return false;
        }
        lowest += a * bound;
        scale += (a * bound).abs();
    }
    p.b[i] < lowest - 1e-9 * scale
}

/// Which of this module's constraints a Clarabel row is.
#[derive(Clone, Copy)]
enum RowKind {
    General(usize),
    Lower(usize),
    Upper(usize),
}

impl QpSolver for ClarabelSolver {
    fn solve(&mut self, p: &QpProblem, out: &mut QpSolution) -> QpStatus {
        if let Err(e) = validate(p, &mut self.chol) {
            out.set_invalid(e);
            return QpStatus::InvalidData;
        }
        let n = p.n;
        let m = p.rows();

        // Which rows Clarabel sees, in order: general rows, then finite lower, then finite upper.
        // A row implied by the box (see `implied_by_box`) is left out: its multiplier is zero at
        // every optimum, and keeping it with a huge right-hand side is what degrades Clarabel.
        let mut kinds: Vec<RowKind> =
            (0..m).filter(|&i| !(self.drop_box_implied_rows && implied_by_box(p, i))).map(RowKind::General).collect();
        kinds.extend((0..n).filter(|&j| p.lo[j].is_finite()).map(RowKind::Lower));
        kinds.extend((0..n).filter(|&j| p.hi[j].is_finite()).map(RowKind::Upper));
        let rows = kinds.len();

        // Scaling (undone on the multipliers): the cost by 1 / min_j H_jj and each general row by
        // 1 / ‖a_i‖, so that Clarabel's absolute tolerances mean the same on a problem and on any
        // positive multiple of it (a 1e-12-scaled QP would otherwise "converge" at iteration 0).
        let cost_scale = (0..n).fold(f64::INFINITY, |acc, j| acc.min(p.h[j * n + j]));
        let row_scale: Vec<f64> = kinds
            .iter()
            .map(|kind| match *kind {
                RowKind::General(i) => {
                    let norm = p.a[i * n..(i + 1) * n].iter().map(|v| v * v).sum::<f64>().sqrt();
                    if norm > 0.0 && norm.is_finite() {
                        norm
                    } else {
                        1.0
                    }
                }
                _ => 1.0,
            })
            .collect();
        let q: Vec<f64> = p.q.iter().map(|v| v / cost_scale).collect();
        let rhs: Vec<f64> = kinds
            .iter()
            .zip(&row_scale)
            .map(|(kind, scale)| match *kind {
                RowKind::General(i) => -p.b[i] / scale,
                RowKind::Lower(j) => -p.lo[j],
                RowKind::Upper(j) => p.hi[j],
            })
            .collect();

        // A, column by column (CSC, row indices ascending).
        let mut colptr = Vec::with_capacity(n + 1);
        let mut rowval = Vec::new();
        let mut nzval = Vec::new();
        colptr.push(0);
        for j in 0..n {
            for (row, kind) in kinds.iter().enumerate() {
                let value = match *kind {
                    RowKind::General(i) => -p.a[i * n + j] / row_scale[row],
                    RowKind::Lower(jj) if jj == j => -1.0,
                    RowKind::Upper(jj) if jj == j => 1.0,
                    _ => 0.0,
                };
                if value != 0.0 {
                    rowval.push(row);
                    nzval.push(value);
                }
            }
            colptr.push(rowval.len());
        }
        let a = CscMatrix::new(rows, n, colptr, rowval, nzval);

        // P: the upper triangle of (H + Hᵀ)/2, scaled.
        let mut colptr = Vec::with_capacity(n + 1);
        let mut rowval = Vec::new();
        let mut nzval = Vec::new();
        colptr.push(0);
        for j in 0..n {
            for i in 0..=j {
                let value = 0.5 * (p.h[i * n + j] + p.h[j * n + i]) / cost_scale;
                if value != 0.0 {
                    rowval.push(i);
                    nzval.push(value);
                }
            }
            colptr.push(rowval.len());
        }
        let hess = CscMatrix::new(n, n, colptr, rowval, nzval);

        let cones = [NonnegativeConeT(rows)];
        let run = |settings: &DefaultSettings<f64>| {
            let mut solver = DefaultSolver::new(&hess, &q, &a, &rhs, &cones, settings.clone()).ok()?;
            solver.solve();
            Some(solver.solution)
        };
        let Some(mut sol) = run(&self.settings) else {
            // Our validation should have caught anything Clarabel rejects.
            out.reset(n, m, QpStatus::InvalidData);
            return QpStatus::InvalidData;
        };
        let mut iterations = sol.iterations as usize;
        let no_answer = matches!(map_status(sol.status), QpStatus::MaxIterations | QpStatus::NumericalError);
        if let (true, Some(fallback)) = (no_answer, &self.fallback_settings) {
            if let Some(second) = run(fallback) {
                iterations += second.iterations as usize;
                sol = second;
            }
        }
        let status = map_status(sol.status);

        out.reset(n, m, status);
        if sol.x.len() == n {
            out.z.copy_from_slice(&sol.x);
        }
        out.objective = p.objective(&out.z);
        out.iterations = iterations;
        if sol.z.len() == rows && sol.s.len() == rows {
            for (row, kind) in kinds.iter().enumerate() {
                let y = sol.z[row].max(0.0) * cost_scale / row_scale[row];
                let active = sol.s[row] < sol.z[row];
                match *kind {
                    RowKind::General(i) => {
                        out.row_multipliers[i] = y;
                        if active {
                            out.active_rows.push(i);
                        }
                    }
                    RowKind::Lower(j) => {
                        out.lower_multipliers[j] = y;
                        if active {
                            out.active_bounds.push(ActiveBound { index: j, side: BoundSide::Lower });
                        }
                    }
                    RowKind::Upper(j) => {
                        out.upper_multipliers[j] = y;
                        if active {
                            out.active_bounds.push(ActiveBound { index: j, side: BoundSide::Upper });
                        }
                    }
                }
            }
        }
        out.active_bounds.sort_unstable_by_key(|b| (b.index, b.side == BoundSide::Upper));
        out.check_finite()
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::{random_qp, relative_distance, Family, Rng};
    use super::super::ExactSolver;
    use super::*;

    /// A governor-like QP: `(u_x, u_y, slack)`, obstacle rows `∇bᵀu ≥ −α b` whose right-hand
    /// sides reach `−10^decades` (far obstacles), a task row with the slack, `|u| ≤ 3` if `boxed`.
    pub(crate) fn governor_qp(rng: &mut Rng, boxed: bool, decades: f64) -> QpProblem {
        let mut p = QpProblem::new(3);
        p.h[8] = 1e3 * rng.range(0.1, 10.0);
        p.q[0] = rng.range(-1.0, 1.0);
        p.q[1] = rng.range(-1.0, 1.0);
        if boxed {
            p.lo[..2].copy_from_slice(&[-3.0, -3.0]);
            p.hi[..2].copy_from_slice(&[3.0, 3.0]);
        }
        p.lo[2] = 0.0;
        let far = 10f64.powf(rng.range(0.0, decades));
        for _ in 0..rng.int(1, 20) {
            let a = [rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), 0.0];
            let b_obs = if rng.unit() < 0.8 { far * rng.range(0.5, 2.0) } else { rng.range(0.0, 2.0) };
            p.push_row(&a, -b_obs);
        }
        let g = [rng.range(-5.0, 5.0), rng.range(-5.0, 5.0), 1.0];
        p.push_row(&g, rng.range(-5.0, 5.0));
        p
    }

    /// A random feasible QP with all of H, q, A, b multiplied by `10^[-12, 12]`.
    fn scaled_qp(rng: &mut Rng) -> QpProblem {
        let (mut p, _) = random_qp(rng, Family::Feasible);
        let s = 10f64.powf(rng.range(-12.0, 12.0));
        for v in p.h.iter_mut().chain(&mut p.q).chain(&mut p.a).chain(&mut p.b) {
            *v *= s;
        }
        p
    }

    /// How the settings were chosen: for several configurations and problem families, the number
    /// of problems (of 2000) where Clarabel's status differs from the exact solver's, and the
    /// worst relative distance of the solutions otherwise. Run with
    /// `cargo test --release --lib clarabel_settings_survey -- --ignored --nocapture`.
    #[test]
    #[ignore]
    fn clarabel_settings_survey() {
        let tight = |equilibrate: bool, tol: f64| DefaultSettings {
            equilibrate_enable: equilibrate,
            tol_gap_abs: tol,
            tol_gap_rel: tol,
            tol_feas: tol,
            ..ClarabelSolver::default_settings()
        };
        type Config = (&'static str, DefaultSettings<f64>, Option<DefaultSettings<f64>>);
        let configs: Vec<Config> = vec![
            ("clarabel defaults", DefaultSettings { verbose: false, ..DefaultSettings::default() }, None),
            ("eq on, 1e-10", tight(true, 1e-10), None),
            ("eq off, 1e-10", tight(false, 1e-10), None),
            ("on -> off, 1e-10", tight(true, 1e-10), Some(tight(false, 1e-10))),
            ("off -> on, 1e-10", tight(false, 1e-10), Some(tight(true, 1e-10))),
            ("on -> off, 1e-12", tight(true, 1e-12), Some(tight(false, 1e-12))),
        ];
        let families = ["feasible", "degenerate", "infeasible", "governor", "unboxed 1e3", "unboxed 1e9", "scaled"];
        eprintln!("{:18} {}", "config", families.map(|f| format!("{f:>19}")).join(""));
        for (name, settings, fallback) in configs {
            let mut line = format!("{name:18}");
            for (f, family) in families.iter().enumerate() {
                let mut clarabel = ClarabelSolver::new();
                clarabel.settings = settings.clone();
                clarabel.fallback_settings = fallback.clone();
                let mut exact = ExactSolver::new();
                let (mut se, mut sc) = (QpSolution::new(), QpSolution::new());
                let mut rng = Rng::new(1000 + f as u64);
                let (mut mismatches, mut worst) = (0, 0.0_f64);
                for _ in 0..2000 {
                    let p = match *family {
                        "feasible" => random_qp(&mut rng, Family::Feasible).0,
                        "degenerate" => random_qp(&mut rng, Family::Degenerate).0,
                        "infeasible" => random_qp(&mut rng, Family::Infeasible).0,
                        "governor" => governor_qp(&mut rng, true, 9.0),
                        "unboxed 1e3" => governor_qp(&mut rng, false, 3.0),
                        "unboxed 1e9" => governor_qp(&mut rng, false, 9.0),
                        _ => scaled_qp(&mut rng),
                    };
                    let status = exact.solve(&p, &mut se);
                    if clarabel.solve(&p, &mut sc) != status {
                        mismatches += 1;
                    } else if status == QpStatus::Solved {
                        worst = worst.max(relative_distance(&se.z, &sc.z));
                    }
                }
                line += &format!("   {mismatches:5} / {worst:8.1e}");
            }
            eprintln!("{line}");
        }
    }
}
