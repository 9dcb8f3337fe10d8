//! The exact dense dual active-set solver of Goldfarb & Idnani (1983), "A numerically stable dual
//! method for solving strictly convex quadratic programs", Math. Programming 27.
//!
//! The method starts at the unconstrained minimiser `−H⁻¹q` and repeatedly adds the most violated
//! constraint (dropping constraints whose multipliers would turn negative), so every iterate is
//! dual feasible and the objective rises monotonically. It terminates finitely at the exact optimum
//! (up to rounding), or with a certificate of infeasibility: a violated constraint whose normal is a
//! non-positive combination of the active normals. The factorisation is kept as `J = L⁻ᵀQ` and the
//! upper triangular `R` with `L⁻¹N = Q [R; 0]` (`N` the active normals, `H = LLᵀ`), updated by
//! Givens reflections, as in the original paper and Di Gaspero's QuadProg++.
//!
//! Two safeguards against rounding, beyond the original method: after each added constraint the
//! point and multipliers are recomputed from the factorisation (so x does not drift off the active
//! planes), and "infeasible" is decided from the certificate's margin on the data
//! (`b_p − Σ r_i b_i`, see [`ExactSettings::certificate_tol`]) rather than from the slack at x; a
//! violated constraint whose margin is rounding is implied by the active ones and is set aside.
//! Without the second, degenerate vertices with cond(H) ≥ 1e4 were reported infeasible.
//!
//! Box bounds are handled as the rows `e_jᵀz ≥ lo_j` and `−e_jᵀz ≥ −hi_j` (skipped when infinite),
//! without being stored. All workspace lives in [`ExactSolver`] and only grows, so once it has seen
//! the largest problem a solve performs no allocation.

// Dense linear algebra on small row-major matrices reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

use super::{validate, ActiveBound, BoundSide, QpProblem, QpSolution, QpSolver, QpStatus};

/// Tolerances and limits of [`ExactSolver`]; all tolerances are relative, so the solver behaves the
/// same on a problem and on any positive rescaling of it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExactSettings {
    /// A constraint counts as violated when its slack `a_kᵀz − b_k` is below
    /// `−feasibility_tol · (|b_k| + Σ_j |a_kj z_j|)`, i.e. beyond rounding of the product.
    pub feasibility_tol: f64,
    /// A new constraint counts as linearly dependent on the active ones when the part of its normal
    /// outside their span (in the `H⁻¹` metric) is below `dependence_tol` times its length (the
    /// sine of the angle between the normal and the span).
    pub dependence_tol: f64,
    /// Infeasibility is reported only when the dual certificate's margin `b_p − Σ r_i b_i`
    /// exceeds `certificate_tol · (|b_p| + Σ |r_i b_i|)`; a smaller margin means the violated
    /// constraint is implied by the active ones up to rounding, and it is set aside instead.
    pub certificate_tol: f64,
    /// Maximum number of active-set changes; 0 means `10 · (m + 2n) + 100`.
    pub max_iterations: usize,
}

impl Default for ExactSettings {
    fn default() -> Self {
        ExactSettings { feasibility_tol: 1e-12, dependence_tol: 1e-10, certificate_tol: 1e-9, max_iterations: 0 }
    }
}

/// The Goldfarb–Idnani dual active-set solver with preallocated workspace.
///
/// Guarantees: on [`QpStatus::Solved`] the returned point satisfies every constraint to the
/// relative [`ExactSettings::feasibility_tol`] — or, for a constraint implied by the active ones,
/// to its certificate margin (relative [`ExactSettings::certificate_tol`]) — the multipliers are
/// ≥ 0 and stationarity holds to rounding; [`QpStatus::Infeasible`] is only reported with a dual
/// certificate whose margin exceeds [`ExactSettings::certificate_tol`];
/// a solve never panics and, after the workspace has grown to the problem size, never allocates.
#[derive(Clone, Debug, Default)]
pub struct ExactSolver {
    /// Tolerances and iteration limit.
    pub settings: ExactSettings,
    /// Cholesky factor of H (n × n).
    chol: Vec<f64>,
    /// `J = L⁻ᵀQ` (n × n, row-major); its first `iq` columns span the active normals.
    j: Vec<f64>,
    /// Upper triangular `R` (n × n, row-major), leading iq × iq block in use.
    r: Vec<f64>,
    /// Current primal iterate.
    x: Vec<f64>,
    /// Primal step direction.
    step: Vec<f64>,
    /// `d = Jᵀ n_p`.
    d: Vec<f64>,
    /// Normal of the constraint being added.
    normal: Vec<f64>,
    /// Dual step direction `R⁻¹ d₁`.
    dual_step: Vec<f64>,
    /// Multipliers of the active constraints (first iq entries).
    u: Vec<f64>,
    /// Active constraint ids (first iq entries).
    active: Vec<usize>,
    /// State of constraint k ([`FREE`], [`ACTIVE`] or [`REDUNDANT`]), for k in 0..m + 2n.
    state: Vec<u8>,
}

/// A constraint that is neither active nor set aside.
const FREE: u8 = 0;
/// A constraint in the active (working) set.
const ACTIVE: u8 = 1;
/// A constraint found implied by the active ones at the current point (its violation is
/// rounding); set aside until the point moves.
const REDUNDANT: u8 = 2;

/// How a run of the active-set loop ended.
enum Outcome {
    Optimal,
    Infeasible,
    MaxIterations,
    Breakdown,
}

impl ExactSolver {
    /// A solver with default settings and empty workspace (it grows on first use).
    pub fn new() -> Self {
        Self::default()
    }

    /// A solver with default settings and workspace for `n` variables and `rows` general rows, so
    /// that problems up to that size never allocate.
    pub fn with_capacity(n: usize, rows: usize) -> Self {
        let mut s = Self::new();
        s.prepare(n, rows + 2 * n);
        s
    }

    /// Sizes the workspace for `n` variables and `total` constraints (rows plus bound rows): grows
    /// vectors that are too short (never shrinks them), zeroes the lower triangle of J and clears
    /// the active flags. Everything else is written before it is read.
    fn prepare(&mut self, n: usize, total: usize) {
        fn at_least<T: Clone>(v: &mut Vec<T>, len: usize, fill: T) {
            if v.len() < len {
                v.resize(len, fill);
            }
        }
        at_least(&mut self.j, n * n, 0.0);
        at_least(&mut self.r, n * n, 0.0);
        for v in [&mut self.x, &mut self.step, &mut self.d, &mut self.normal, &mut self.dual_step, &mut self.u] {
            at_least(v, n, 0.0);
        }
        at_least(&mut self.active, n, 0);
        at_least(&mut self.state, total, FREE);
        self.j[..n * n].iter_mut().for_each(|v| *v = 0.0);
        self.state[..total].iter_mut().for_each(|v| *v = FREE);
        if self.chol.capacity() < n * n {
            self.chol.reserve(n * n - self.chol.len());
        }
    }

    /// The Goldfarb–Idnani iteration on a validated problem (Cholesky factor in `self.chol`).
    /// Returns the outcome, the number of active constraints and the iteration count.
    fn run(&mut self, p: &QpProblem) -> (Outcome, usize, usize) {
        let n = p.n;
        let m = p.rows();
        let total = m + 2 * n;
        let tol = self.settings.feasibility_tol;
        let dep2 = self.settings.dependence_tol * self.settings.dependence_tol;
        let cert_tol = self.settings.certificate_tol;
        let max_iter = match self.settings.max_iterations {
            0 => 10 * total + 100,
            k => k,
        };
        let ExactSolver { chol, j, r, x, step, d, normal, dual_step, u, active, state, .. } = self;

        // J = L⁻ᵀ: row c of J is column c of L⁻¹ (forward substitution on e_c).
        for c in 0..n {
            for i in c..n {
                let mut s = if i == c { 1.0 } else { 0.0 };
                for k in c..i {
                    s -= chol[i * n + k] * j[c * n + k];
                }
                j[c * n + i] = s / chol[i * n + i];
            }
        }
        // Unconstrained minimiser x = −H⁻¹q = −J Jᵀ q.
        for c in 0..n {
            d[c] = (0..n).map(|k| j[k * n + c] * p.q[k]).sum();
        }
        for i in 0..n {
            x[i] = -(0..n).map(|c| j[i * n + c] * d[c]).sum::<f64>();
        }

        let mut iq = 0;
        let mut iterations = 0;
        let mut redundant = 0;
        'outer: loop {
            // Step 1: the most violated constraint, if any, by distance to its hyperplane
            // (s / ‖a‖ < 0, compared as s² / ‖a‖² to avoid square roots; zero rows by s²). The
            // slack is computed first, its rounding scale and the norm only for candidates.
            let mut chosen = None;
            let mut worst = 0.0;
            for (k, (row, &b)) in p.a.chunks_exact(n).zip(&p.b).enumerate() {
                let s = dot(row, x) - b;
                if s < 0.0 && state[k] == FREE {
                    let norm2 = dot(row, row);
                    let v = if norm2 > 0.0 { s * s / norm2 } else { s * s };
                    if v > worst && s < -tol * rounding_scale(row, b, x) {
                        worst = v;
                        chosen = Some(k);
                    }
                }
            }
            // Bounds: constraint m + j is z_j ≥ lo_j, m + n + j is −z_j ≥ −hi_j (slacks +∞
            // when the bound is infinite, so those never qualify).
            for (jj, ((&xj, &lo), &hi)) in x[..n].iter().zip(&p.lo).zip(&p.hi).enumerate() {
                for (k, s, bound) in [(m + jj, xj - lo, lo), (m + n + jj, hi - xj, hi)] {
                    if s < 0.0 && s * s > worst && state[k] == FREE && s < -tol * (bound.abs() + xj.abs()) {
                        worst = s * s;
                        chosen = Some(k);
                    }
                }
            }
            let Some(kp) = chosen else {
                return (Outcome::Optimal, iq, iterations);
            };
            fill_normal(p, kp, normal);
            let mut sp = slack(p, kp, x).0;
            let mut up = 0.0;

            // Step 2: move until constraint kp is satisfied (full step) or proven infeasible.
            loop {
                iterations += 1;
                if iterations > max_iter {
                    return (Outcome::MaxIterations, iq, iterations - 1);
                }
                for c in 0..n {
                    d[c] = (0..n).map(|k| j[k * n + c] * normal[k]).sum();
                }
                for i in 0..n {
                    step[i] = (iq..n).map(|c| j[i * n + c] * d[c]).sum();
                }
                for i in (0..iq).rev() {
                    let mut s = d[i];
                    for k in i + 1..iq {
                        s -= r[i * n + k] * dual_step[k];
                    }
                    dual_step[i] = s / r[i * n + i];
                }
                let outside: f64 = d[iq..n].iter().map(|v| v * v).sum();
                let inside: f64 = d[..iq].iter().map(|v| v * v).sum();
                // Written so that a NaN counts as dependent (never a primal step).
                let independent = outside > dep2 * (outside + inside);
                let dependent = !independent;

                // Partial (dual) step: the first active multiplier to reach zero.
                let mut t1 = f64::INFINITY;
                let mut leaving = 0;
                for i in 0..iq {
                    if dual_step[i] > 0.0 {
                        let ratio = u[i] / dual_step[i];
                        if ratio < t1 {
                            t1 = ratio;
                            leaving = i;
                        }
                    }
                }
                // Full (primal) step: zᵀn_p = ‖d₂‖².
                let t2 = if dependent { f64::INFINITY } else { -sp / outside };
                if t1 == f64::INFINITY && t2 == f64::INFINITY {
                    // n_p = Σ r_i n_i with r ≤ 0, so every feasible z has n_pᵀz ≤ Σ r_i b_i:
                    // the problem is infeasible iff b_p exceeds that. Decide it from the data,
                    // not from the slack at x (which carries x's rounding, large when H is
                    // ill-conditioned or many rows meet at a vertex).
                    let b_p = rhs(p, kp);
                    let mut implied = 0.0;
                    let mut magnitude = b_p.abs();
                    for i in 0..iq {
                        let term = dual_step[i] * rhs(p, active[i]);
                        implied += term;
                        magnitude += term.abs();
                    }
                    if b_p - implied > cert_tol * magnitude {
                        return (Outcome::Infeasible, iq, iterations);
                    }
                    // Implied by the active constraints up to rounding: set it aside. Fold the
                    // multiplier it has taken back onto the active rows (Σ u_i n_i + u_p n_p =
                    // Σ (u_i + u_p r_i) n_i), which leaves Hx + q unchanged.
                    for i in 0..iq {
                        u[i] = (u[i] + up * dual_step[i]).max(0.0);
                    }
                    state[kp] = REDUNDANT;
                    redundant += 1;
                    continue 'outer;
                }
                let t = t1.min(t2);
                if !dependent && t != 0.0 {
                    for i in 0..n {
                        x[i] += t * step[i];
                    }
                    // The point moved: constraints set aside are candidates again.
                    if redundant > 0 {
                        for v in state[..total].iter_mut() {
                            if *v == REDUNDANT {
                                *v = FREE;
                            }
                        }
                        redundant = 0;
                    }
                }
                for i in 0..iq {
                    u[i] = (u[i] - t * dual_step[i]).max(0.0);
                }
                up += t;
                if t2 <= t1 {
                    if !add_constraint(j, r, d, n, iq) {
                        return (Outcome::Breakdown, iq, iterations);
                    }
                    active[iq] = kp;
                    u[iq] = up;
                    state[kp] = ACTIVE;
                    iq += 1;
                    // Recompute x and u from the factorisation instead of trusting the
                    // accumulated steps, so rounding does not drift x off the active planes.
                    refresh_point(p, j, r, active, iq, x, u, d, dual_step);
                    break;
                }
                u[leaving] = 0.0;
                state[active[leaving]] = FREE;
                drop_constraint(j, r, u, active, n, iq, leaving);
                iq -= 1;
                sp = slack(p, kp, x).0;
            }
        }
    }
}

impl QpSolver for ExactSolver {
    fn solve(&mut self, p: &QpProblem, out: &mut QpSolution) -> QpStatus {
        if let Err(e) = validate(p, &mut self.chol) {
            out.set_invalid(e);
            return QpStatus::InvalidData;
        }
        let n = p.n;
        let m = p.rows();
        self.prepare(n, m + 2 * n);
        let (outcome, iq, iterations) = self.run(p);
        let status = match outcome {
            Outcome::Optimal => QpStatus::Solved,
            Outcome::Infeasible => QpStatus::Infeasible,
            Outcome::MaxIterations => QpStatus::MaxIterations,
            Outcome::Breakdown => QpStatus::NumericalError,
        };
        out.reset(n, m, status);
        out.z.copy_from_slice(&self.x[..n]);
        out.objective = p.objective(&out.z);
        out.iterations = iterations;
        for i in 0..iq {
            let k = self.active[i];
            let ui = self.u[i];
            if k < m {
                out.row_multipliers[k] = ui;
                out.active_rows.push(k);
            } else if k < m + n {
                out.lower_multipliers[k - m] = ui;
                out.active_bounds.push(ActiveBound { index: k - m, side: BoundSide::Lower });
            } else {
                out.upper_multipliers[k - m - n] = ui;
                out.active_bounds.push(ActiveBound { index: k - m - n, side: BoundSide::Upper });
            }
        }
        out.active_rows.sort_unstable();
        out.active_bounds.sort_unstable_by_key(|b| (b.index, b.side == BoundSide::Upper));
        out.check_finite()
    }
}

/// Slack `n_kᵀx − b_k` of constraint k (rows, then lower bounds, then upper bounds) and the scale
/// `|b_k| + Σ|n_kj x_j|` of its rounding error; an infinite bound has slack +∞.
#[inline]
fn slack(p: &QpProblem, k: usize, x: &[f64]) -> (f64, f64) {
    let n = p.n;
    let m = p.rows();
    if k < m {
        let row = &p.a[k * n..(k + 1) * n];
        let mut s = -p.b[k];
        let mut scale = p.b[k].abs();
        for (a, xi) in row.iter().zip(x) {
            let t = a * xi;
            s += t;
            scale += t.abs();
        }
        (s, scale)
    } else if k < m + n {
        let i = k - m;
        let lo = p.lo[i];
        if lo == f64::NEG_INFINITY {
            (f64::INFINITY, 0.0)
        } else {
            (x[i] - lo, lo.abs() + x[i].abs())
        }
    } else {
        let i = k - m - n;
        let hi = p.hi[i];
        if hi == f64::INFINITY {
            (f64::INFINITY, 0.0)
        } else {
            (hi - x[i], hi.abs() + x[i].abs())
        }
    }
}

/// Sets `x` and `u` to the exact minimiser and multipliers on the working set `active[..iq]`:
/// with `w = R⁻ᵀ b_A`, `x = J₁ w − J₂ J₂ᵀ q` and `u = R⁻¹ (w + J₁ᵀ q)` (clamped at 0; a negative
/// value can only be rounding, as the method keeps `u ≥ 0`). `w` and `v` are scratch.
#[allow(clippy::too_many_arguments)]
fn refresh_point(
    p: &QpProblem,
    j: &[f64],
    r: &[f64],
    active: &[usize],
    iq: usize,
    x: &mut [f64],
    u: &mut [f64],
    w: &mut [f64],
    v: &mut [f64],
) {
    let n = p.n;
    for i in 0..iq {
        let mut s = rhs(p, active[i]);
        for k in 0..i {
            s -= r[k * n + i] * w[k];
        }
        w[i] = s / r[i * n + i];
    }
    // v = Jᵀ q.
    for c in 0..n {
        v[c] = (0..n).map(|k| j[k * n + c] * p.q[k]).sum();
    }
    for i in 0..n {
        let along: f64 = (0..iq).map(|c| j[i * n + c] * w[c]).sum();
        let free: f64 = (iq..n).map(|c| j[i * n + c] * v[c]).sum();
        x[i] = along - free;
    }
    for c in 0..iq {
        w[c] += v[c];
    }
    for i in (0..iq).rev() {
        let mut s = w[i];
        for k in i + 1..iq {
            s -= r[i * n + k] * u[k];
        }
        u[i] = s / r[i * n + i];
    }
    for ui in u[..iq].iter_mut() {
        *ui = ui.max(0.0);
    }
}

/// Right-hand side of constraint k in the form `n_kᵀz ≥ rhs`: `b_k`, `lo_j` or `−hi_j`
/// (infinite bounds are never active, so their value is not used).
#[inline]
fn rhs(p: &QpProblem, k: usize) -> f64 {
    let n = p.n;
    let m = p.rows();
    if k < m {
        p.b[k]
    } else if k < m + n {
        p.lo[k - m]
    } else {
        -p.hi[k - m - n]
    }
}

/// `aᵀx`.
#[inline]
fn dot(a: &[f64], x: &[f64]) -> f64 {
    a.iter().zip(x).map(|(a, x)| a * x).sum()
}

/// `|b| + Σ_j |a_j x_j|`, the magnitude that rounds in `aᵀx − b`.
#[inline]
fn rounding_scale(a: &[f64], b: f64, x: &[f64]) -> f64 {
    b.abs() + a.iter().zip(x).map(|(a, x)| (a * x).abs()).sum::<f64>()
}

/// Writes the normal of constraint k (`a_k`, `e_j` or `−e_j`) into `out`.
#[inline]
fn fill_normal(p: &QpProblem, k: usize, out: &mut [f64]) {
    let n = p.n;
    let m = p.rows();
    if k < m {
        out[..n].copy_from_slice(&p.a[k * n..(k + 1) * n]);
    } else {
        out[..n].iter_mut().for_each(|v| *v = 0.0);
        if k < m + n {
            out[k - m] = 1.0;
        } else {
            out[k - m - n] = -1.0;
        }
    }
}

/// Givens reflection `(a, b) ← (c·a + s·b, s·a − c·b)` written in the cancellation-free form of
/// Goldfarb–Idnani (`ν = s / (1 + c)`, `b ← ν·(a + a') − b`).
#[inline]
fn reflect(a: &mut f64, b: &mut f64, c: f64, s: f64, nu: f64) {
    let (t1, t2) = (*a, *b);
    *a = t1 * c + t2 * s;
    *b = nu * (t1 + *a) - t2;
}

/// Coefficients `(c, s, ν, a')` of the reflection mapping `(a, b)` to `(a', 0)`, normalised to
/// `c ≥ 0` (so `a' = sign(a)·hypot(a, b)`), or `None` when both are zero.
#[inline]
fn reflection(a: f64, b: f64) -> Option<(f64, f64, f64, f64)> {
    let h = a.hypot(b);
    if h == 0.0 {
        return None;
    }
    let (c, s) = (a / h, b / h);
    if c < 0.0 {
        Some((-c, -s, -s / (1.0 - c), -h))
    } else {
        Some((c, s, s / (1.0 + c), h))
    }
}

/// Adds a constraint with `d = Jᵀn` to the factorisation with `iq` active constraints: reflects
/// columns iq..n of J so that `d[iq+1..] = 0`, and stores `d[..=iq]` as column iq of R. Returns
/// false if the new column is numerically zero (the constraint is dependent).
fn add_constraint(j: &mut [f64], r: &mut [f64], d: &mut [f64], n: usize, iq: usize) -> bool {
    for col in (iq + 1..n).rev() {
        let Some((c, s, nu, head)) = reflection(d[col - 1], d[col]) else {
            continue;
        };
        d[col - 1] = head;
        d[col] = 0.0;
        for k in 0..n {
            let (left, right) = pair(j, k * n + col - 1, k * n + col);
            reflect(left, right, c, s, nu);
        }
    }
    for i in 0..=iq {
        r[i * n + iq] = d[i];
    }
    d[iq] != 0.0 && d[iq].is_finite()
}

/// Removes active constraint `leaving` (of `iq`) and restores R to upper triangular form with
/// reflections applied to rows of R and columns of J.
fn drop_constraint(j: &mut [f64], r: &mut [f64], u: &mut [f64], active: &mut [usize], n: usize, iq: usize, leaving: usize) {
    for i in leaving..iq - 1 {
        active[i] = active[i + 1];
        u[i] = u[i + 1];
        for row in 0..n {
            r[row * n + i] = r[row * n + i + 1];
        }
    }
    for row in 0..n {
        r[row * n + iq - 1] = 0.0;
    }
    let iq = iq - 1;
    for col in leaving..iq {
        let Some((c, s, nu, head)) = reflection(r[col * n + col], r[(col + 1) * n + col]) else {
            continue;
        };
        r[col * n + col] = head;
        r[(col + 1) * n + col] = 0.0;
        for k in col + 1..iq {
            let (top, bottom) = pair(r, col * n + k, (col + 1) * n + k);
            reflect(top, bottom, c, s, nu);
        }
        for k in 0..n {
            let (left, right) = pair(j, k * n + col, k * n + col + 1);
            reflect(left, right, c, s, nu);
        }
    }
}

/// Two distinct mutable entries `v[a]`, `v[b]` with `a < b`.
#[inline]
fn pair(v: &mut [f64], a: usize, b: usize) -> (&mut f64, &mut f64) {
    let (lo, hi) = v.split_at_mut(b);
    (&mut lo[a], &mut hi[0])
}

#[cfg(test)]
mod tests {
    use super::super::tests::{kkt_residuals, random_qp, relative_distance, Family, Rng};
    use super::super::{ClarabelSolver, QpDataError};
    use super::*;

    #[test]
    fn workspace_is_reused_across_sizes() {
        let mut rng = Rng::new(42);
        let problems: Vec<QpProblem> = (0..200).map(|i| random_qp(&mut rng, [Family::Feasible, Family::Degenerate][i % 2]).0).collect();
        let mut shared = ExactSolver::new();
        let mut a = QpSolution::new();
        let mut b = QpSolution::new();
        for p in &problems {
            shared.solve(p, &mut a);
            ExactSolver::new().solve(p, &mut b);
            assert_eq!(a, b, "{p:?}");
        }
    }

    #[test]
    fn iteration_cap_gives_max_iterations() {
        let mut p = QpProblem::new(3);
        p.q = vec![-10.0, -10.0, -10.0];
        p.hi = vec![1.0, 2.0, 3.0];
        let mut solver = ExactSolver::new();
        let mut out = QpSolution::new();
        assert_eq!(solver.solve(&p, &mut out), QpStatus::Solved);
        assert_eq!(out.iterations, 3);
        solver.settings.max_iterations = 2;
        assert_eq!(solver.solve(&p, &mut out), QpStatus::MaxIterations);
        assert_eq!(out.iterations, 2);
    }

    #[test]
    fn solutions_are_invariant_under_scaling() {
        let mut rng = Rng::new(7);
        let mut solver = ExactSolver::new();
        let (mut base, mut out) = (QpSolution::new(), QpSolution::new());
        for case in 0..500 {
            let (p, _) = random_qp(&mut rng, [Family::Feasible, Family::Degenerate][case % 2]);
            assert_eq!(solver.solve(&p, &mut base), QpStatus::Solved);
            for s in [1e-12, 1e-6, 1e6, 1e12] {
                // Uniform scaling of the data: same minimiser, same active set.
                let mut q = p.clone();
                for v in q.h.iter_mut().chain(&mut q.q).chain(&mut q.a).chain(&mut q.b) {
                    *v *= s;
                }
                assert_eq!(solver.solve(&q, &mut out), QpStatus::Solved, "case {case}, s {s}");
                assert!(relative_distance(&base.z, &out.z) < 1e-10, "case {case}, s {s}");
                // At a degenerate vertex several working sets are valid; rounding picks one.
                if case % 2 == 0 {
                    assert_eq!(base.active_rows, out.active_rows, "case {case}, s {s}");
                }
                // Change of variables z = s·y: H → s²H, q → s·q, a → s·a, bounds → bounds / s.
                let mut q = p.clone();
                q.h.iter_mut().for_each(|v| *v *= s * s);
                q.q.iter_mut().for_each(|v| *v *= s);
                q.a.iter_mut().for_each(|v| *v *= s);
                q.lo.iter_mut().for_each(|v| *v /= s);
                q.hi.iter_mut().for_each(|v| *v /= s);
                assert_eq!(solver.solve(&q, &mut out), QpStatus::Solved, "case {case}, s {s}");
                let y: Vec<f64> = out.z.iter().map(|v| v * s).collect();
                assert!(relative_distance(&base.z, &y) < 1e-9, "case {case}, s {s}");
                let kkt = kkt_residuals(&q, &out);
                assert!(kkt.iter().all(|r| *r <= 1e-9), "case {case}, s {s}: {kkt:?}");
            }
        }
    }

    #[test]
    fn many_rows_agree_with_clarabel() {
        // m = 1000 rows (one per obstacle), n = 2..=4, feasible at a known point.
        let mut rng = Rng::new(1000);
        let mut exact = ExactSolver::new();
        let mut clarabel = ClarabelSolver::new();
        let (mut se, mut sc) = (QpSolution::new(), QpSolution::new());
        for case in 0..10 {
            let n = 2 + case % 3;
            let mut p = QpProblem::with_capacity(n, 1000);
            p.q.iter_mut().for_each(|v| *v = rng.range(-20.0, 20.0));
            for _ in 0..1000 {
                let a: Vec<f64> = (0..n).map(|_| rng.range(-1.0, 1.0)).collect();
                p.push_row(&a, -rng.range(0.5, 3.0));
            }
            assert_eq!(exact.solve(&p, &mut se), QpStatus::Solved, "case {case}");
            assert_eq!(clarabel.solve(&p, &mut sc), QpStatus::Solved, "case {case}");
            let kkt = kkt_residuals(&p, &se);
            assert!(kkt.iter().all(|r| *r <= 1e-9), "case {case}: {kkt:?}");
            assert!(relative_distance(&se.z, &sc.z) < 1e-6, "case {case}");
            assert!(!se.active_rows.is_empty() && se.active_rows.len() <= n);
        }
    }

    #[test]
    fn nearly_parallel_rows() {
        // z0 ≥ 1 and (1, ε)·z ≥ 1 + δ for shrinking ε: a vertex far out, then dependence.
        let mut solver = ExactSolver::new();
        let mut out = QpSolution::new();
        for k in 1..=15 {
            let eps = 10f64.powi(-k);
            let mut p = QpProblem::new(2);
            p.push_row(&[1.0, 0.0], 1.0);
            p.push_row(&[1.0, eps], 1.0 + eps);
            let status = solver.solve(&p, &mut out);
            assert_eq!(status, QpStatus::Solved, "eps {eps:e}");
            let kkt = kkt_residuals(&p, &out);
            assert!(kkt.iter().all(|r| *r <= 1e-9), "eps {eps:e}: {kkt:?} {out:?}");
        }
    }

    /// `p.h` replaced by `Qᵀ diag(1 … 10^-decades) Q` for a random rotation Q.
    fn ill_conditioned(rng: &mut Rng, p: &mut QpProblem, decades: f64) {
        let n = p.n;
        let mut q: Vec<f64> = (0..n * n).map(|_| rng.range(-1.0, 1.0)).collect();
        for i in 0..n {
            for k in 0..i {
                let d: f64 = (0..n).map(|t| q[i * n + t] * q[k * n + t]).sum();
                for t in 0..n {
                    q[i * n + t] -= d * q[k * n + t];
                }
            }
            let norm = (0..n).map(|t| q[i * n + t].powi(2)).sum::<f64>().sqrt();
            for t in 0..n {
                q[i * n + t] /= norm;
            }
        }
        let diag: Vec<f64> = (0..n).map(|i| 10f64.powf(-decades * i as f64 / (n - 1) as f64)).collect();
        for i in 0..n {
            for k in 0..=i {
                let v: f64 = (0..n).map(|t| q[t * n + i] * diag[t] * q[t * n + k]).sum();
                p.h[i * n + k] = v;
                p.h[k * n + i] = v;
            }
        }
    }

    #[test]
    fn ill_conditioned_hessians() {
        // Degenerate vertices with cond(H) up to 1e8: never a false "infeasible" (the
        // certificate is checked on the data), KKT residuals within ~cond·ε.
        let mut rng = Rng::new(5);
        let mut solver = ExactSolver::new();
        let mut out = QpSolution::new();
        let families = [Family::Feasible, Family::Degenerate, Family::Infeasible];
        for decades in [4.0, 6.0, 8.0] {
            for case in 0..900 {
                let family = families[case % 3];
                let (mut p, _) = random_qp(&mut rng, family);
                ill_conditioned(&mut rng, &mut p, decades);
                let expected = match family {
                    Family::Infeasible => QpStatus::Infeasible,
                    _ => QpStatus::Solved,
                };
                let label = format!("cond 1e{decades}, case {case}");
                assert_eq!(solver.solve(&p, &mut out), expected, "{label}\n{p:?}");
                if expected == QpStatus::Solved {
                    let kkt = kkt_residuals(&p, &out);
                    assert!(kkt.iter().all(|r| *r <= 1e-8), "{label}: {kkt:?}");
                }
            }
        }
    }

    #[test]
    fn invalid_data_leaves_empty_solution() {
        let mut p = QpProblem::new(2);
        p.h[1] = 5.0;
        let mut out = QpSolution::new();
        assert_eq!(ExactSolver::new().solve(&p, &mut out), QpStatus::InvalidData);
        assert_eq!(out.data_error, Some(QpDataError::NotSymmetric));
        assert!(out.z.is_empty() && out.row_multipliers.is_empty());
    }
}
