//! The QP layer alone (`cargo bench --bench qp_solver`): ergc's exact Goldfarb–Idnani solver
//! and the Clarabel wrapper on the problems the control loop solves.
//!
//! * `filter_*`: the point-mass CBF safety filter of `bench/run.sh` (2 variables, the paper's
//!   8 wall discs as rows, |u_i| ≤ 3), at x = (0, 0) (a box bound and no row active: the
//!   nominal input is clipped) and at x = (2.0, 1.0) beside the wall (an obstacle row active);
//! * `governor`: a governor QP of the paper's shape in z = (u_g, s): H = diag(I − c∇d∇dᵀ, 2ρ),
//!   two obstacle rows, the soft task row, |u_g,i| ≤ 3, s ≥ 0, with the task row active.

use divan::{black_box, Bencher};
use ergc::sim::qp::{ClarabelSolver, ExactSolver, QpProblem, QpSolution, QpSolver};

fn main() {
    divan::main();
}

const CENTERS: [[f64; 2]; 8] = [[3.0, 1.6], [3.0, 2.72], [3.0, 3.84], [3.0, 4.96], [3.0, -0.6], [3.0, -1.72], [3.0, -2.84], [3.0, -3.96]];

/// The safety-filter QP at `x`: min ½‖u‖² − u_nomᵀu, ∇h_jᵀu ≥ −h_j, |u_i| ≤ 3.
fn filter(x: [f64; 2]) -> QpProblem {
    let mut qp = QpProblem::with_capacity(2, CENTERS.len());
    qp.q = vec![-(5.5 - x[0]), -(2.0 - x[1])];
    qp.lo = vec![-3.0; 2];
    qp.hi = vec![3.0; 2];
    for c in CENTERS {
        let (dx, dy) = (x[0] - c[0], x[1] - c[1]);
        let norm = (dx * dx + dy * dy).sqrt();
        qp.push_row(&[dx / norm, dy / norm], -(norm - 0.8));
    }
    qp
}

fn governor() -> QpProblem {
    let (c, grad) = (0.05, [-0.6, 0.8]);
    let mut qp = QpProblem::with_capacity(3, 3);
    qp.h = vec![
        1.0 - c * grad[0] * grad[0],
        -c * grad[0] * grad[1],
        0.0,
        -c * grad[0] * grad[1],
        1.0 - c * grad[1] * grad[1],
        0.0,
        0.0,
        0.0,
        2e3,
    ];
    qp.q = vec![-c * 0.5 * grad[0], -c * 0.5 * grad[1], 0.0];
    qp.lo = vec![-3.0, -3.0, 0.0];
    qp.hi = vec![3.0, 3.0, f64::INFINITY];
    qp.push_row(&[-0.6, 0.8, 0.0], -0.5);
    qp.push_row(&[-0.7, -0.71, 0.0], -0.9);
    qp.push_row(&[0.02, 0.004, 1.0], 0.3);
    qp
}

fn solve<S: QpSolver>(bencher: Bencher, mut solver: S, qp: QpProblem) {
    let mut out = QpSolution::new();
    assert!(solver.solve(&qp, &mut out).is_solved());
    bencher.bench_local(|| {
        solver.solve(black_box(&qp), &mut out);
        black_box(out.z[0])
    });
}

#[divan::bench]
fn exact_filter_box_active(b: Bencher) {
    solve(b, ExactSolver::new(), filter([0.0, 0.0]));
}

#[divan::bench]
fn exact_filter_row_active(b: Bencher) {
    solve(b, ExactSolver::new(), filter([2.0, 1.0]));
}

#[divan::bench]
fn exact_governor(b: Bencher) {
    solve(b, ExactSolver::new(), governor());
}

#[divan::bench]
fn clarabel_filter_row_active(b: Bencher) {
    solve(b, ClarabelSolver::new(), filter([2.0, 1.0]));
}

#[divan::bench]
fn clarabel_governor(b: Bencher) {
    solve(b, ClarabelSolver::new(), governor());
}
