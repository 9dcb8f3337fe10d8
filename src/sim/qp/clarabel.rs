//! [`ClarabelSolver`]: the QP handed to the Clarabel interior-point solver, as an independent
//! reference for [`super::ExactSolver`] and a fallback for larger problems.
//!
//! Clarabel solves `min ½xᵀPx + qᵀx  s.t.  Ax + s = b, s ∈ K`. Each row `a_iᵀz ≥ b_i` becomes
//! `−a_iᵀz + s = −b_i`, a finite lower bound `−z_j + s = −lo_j` and a finite upper bound
//! `z_j + s = hi_j`, all in one nonnegative cone; infinite bounds are left out rather than passed as
//! huge numbers. Clarabel's dual variable of each of these rows is then exactly the multiplier of
//! this module's convention (`Px + q = −Aᵀy`).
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
    /// A solver with [`ClarabelSolver::default_settings`].
    pub fn new() -> Self {
        ClarabelSolver {
            settings: Self::default_settings(),
            drop_box_implied_rows: true,
            chol: Vec::new(),
        }
    }

    /// The settings ergc uses: quiet, equilibration off, tolerances 1e-10, 200 iterations.
    ///
    /// Why (measured by the ignored test `clarabel_settings_survey`, 1000 problems per family):
    /// with equilibration on, governor-like QPs whose inactive rows have right-hand sides of 1e3
    /// and more (far obstacles, `−α·b_obs`) end at `NumericalError`, `AlmostSolved` or
    /// `MaxIterations` although they are feasible — 410 of 1000 at tolerance 1e-10, and from 1e6 on
    /// even at Clarabel's default 1e-8; with it off, 1 of 1000. The wrapper already normalises every
    /// row and the cost (and drops rows the box implies), which is the scaling equilibration would
    /// have supplied on these problems. Tolerances 1e-10 (default 1e-8) bring the solution within
    /// ~1e-7 of the exact one on well-posed problems (1e-8 gives ~1e-5); 1e-12 makes Clarabel
    /// stop short (`AlmostSolved`) far more often.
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
}

/// Clarabel's status as a [`QpStatus`], literally: `Solved`/`AlmostSolved` as such, primal
/// infeasibility (also reduced-accuracy) as `Infeasible`, the iteration or time budget as
/// `MaxIterations`, and everything else — lack of progress, numerical error, a dual infeasibility
/// certificate (impossible with `H` positive definite), or no solve at all — as `NumericalError`.
pub fn map_status(status: SolverStatus) -> QpStatus {
    match status {
        SolverStatus::Solved => QpStatus::Solved,
        SolverStatus::AlmostSolved => QpStatus::AlmostSolved,
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            QpStatus::Infeasible
        }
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
        let mut kinds: Vec<RowKind> = (0..m)
            .filter(|&i| !(self.drop_box_implied_rows && implied_by_box(p, i)))
            .map(RowKind::General)
            .collect();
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
                    let norm = p.a[i * n..(i + 1) * n]
                        .iter()
                        .map(|v| v * v)
                        .sum::<f64>()
                        .sqrt();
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
        let mut solver =
            match DefaultSolver::new(&hess, &q, &a, &rhs, &cones, self.settings.clone()) {
                Ok(s) => s,
                Err(_) => {
                    // Our validation should have caught anything Clarabel rejects.
                    out.reset(n, m, QpStatus::InvalidData);
                    return QpStatus::InvalidData;
                }
            };
        solver.solve();
        let sol = &solver.solution;
        let status = map_status(sol.status);

        out.reset(n, m, status);
        if sol.x.len() == n {
            out.z.copy_from_slice(&sol.x);
        }
        out.objective = p.objective(&out.z);
        out.iterations = sol.iterations as usize;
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
                            out.active_bounds.push(ActiveBound {
                                index: j,
                                side: BoundSide::Lower,
                            });
                        }
                    }
                    RowKind::Upper(j) => {
                        out.upper_multipliers[j] = y;
                        if active {
                            out.active_bounds.push(ActiveBound {
                                index: j,
                                side: BoundSide::Upper,
                            });
                        }
                    }
                }
            }
        }
        out.active_bounds
            .sort_unstable_by_key(|b| (b.index, b.side == BoundSide::Upper));
        status
    }
}
