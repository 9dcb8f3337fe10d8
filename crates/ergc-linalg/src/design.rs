//! A Lyapunov matrix chosen for the dynamic safety margin's constraints (docs/method.md#optimized-lyapunov-matrix).
//!
//! Every term of the DSM has the form `r_j² − k_j V` with `V = eᵀPe`, `e = x − x̄_g`:
//! `k_obs = κ = λ_max(C P⁻¹ Cᵀ)` for the obstacles and `k_i = K_i P⁻¹ K_iᵀ` for the input rows.
//! `Q_V = I` fixes one P; any P with `A_clᵀP + PA_cl ⪯ 0` keeps V non-increasing along the
//! closed loop with g held, which is all the DSM (and the governor's discrete step rule) needs.
//!
//! What limits the governor is how much of each margin the tracking error uses while g moves:
//! on a ramp `ġ = v d` (‖d‖ = 1) the closed loop settles at `e = v R d`, `R = A_cl⁻¹ M_x`, where
//! `V = v² dᵀRᵀPRd ≤ v² τ`, `τ = λ_max(RᵀPR)`. Term j then needs `v² · k_j τ ≤ r_j²`, so the
//! products `k_j τ` (scale-free: P ↦ sP leaves them unchanged) are the brakes. By
//! Cauchy–Schwarz `k_j τ ≥ max_d (c_jᵀRd)²`, the margin the error really uses; with `Q_V = I`
//! the input products are far above that bound (121.6 · 0.572 = 69.5 against 0 for the paper's
//! double integrator, whose ramp error needs no input at all).
//!
//! With `Y = P⁻¹` and the normalisation `τ ≤ 1` (an LMI by a Schur complement) every product is
//! linear in Y, and the choice is two semidefinite programs solved in turn:
//!
//! 1. `t₁ = min λ_max(C Y Cᵀ)` subject to `[[I, Rᵀ], [R, Y]] ⪰ 0`, `−(A_cl Y + Y A_clᵀ) ⪰ 0`,
//!    `10⁻⁴ Y_start ⪯ Y ⪯ 10⁴ Y_start` and every `K_i Y K_iᵀ ≤ (1 + δ) k_i,I τ_I` (the obstacle
//!    brake, when the mission has obstacles, without making an input brake worse);
//! 2. `min max_i K_i Y K_iᵀ` subject to the shared blocks and `C Y Cᵀ ⪯ (1 + δ) t₁ I` (the input
//!    brakes, when the plant declares `u_max`, without giving back what program 1 won),
//!
//! with δ = 10⁻³. The start `Y = (1 + δ/2) τ_I · P_I⁻¹` (from the reference `P_I`) is strictly
//! feasible for both, so no brake ends more than δ above its `Q_V = I` value. Both are solved
//! by [`crate::sdp::solve`].

use nalgebra::{DMatrix, DVector};

use crate::jacobi::symmetric_eigenvalues;
use crate::sdp::{self, Lmi, Sdp, SdpOptions};
use crate::{check_shape, check_square, symmetrise, LinalgError};

/// The largest state dimension [`optimized_lyapunov`] accepts: its programs have `n(n+1)/2 + 1`
/// variables and a Newton step costs `O(n⁶)`: measured (release, this machine) 6 ms at n = 4, 60 ms
/// at 8, 0.42 s at 12 and 9.4 s at 16 for integrator chains (`timing` test below).
pub const MAX_DESIGN_STATES: usize = 12;

/// δ: a brake held at a bound may exceed it by this fraction (the programs' bounds must be
/// strictly feasible at their starts).
const SLACK: f64 = 1e-3;

/// Y is kept between these multiples of the start: `FLOOR·Y_start ⪯ Y ⪯ CEILING·Y_start`. The
/// ceiling makes the feasible set compact (the barrier's centring problems then have minimisers
/// even where the constraints leave directions of Y free); the floor keeps P bounded.
const FLOOR: f64 = 1e-4;
/// See [`FLOOR`].
const CEILING: f64 = 1e4;

/// A Lyapunov matrix chosen by [`optimized_lyapunov`], with the brakes it removes.
#[derive(Clone, Debug, PartialEq)]
pub struct DesignedLyapunov {
    /// P ≻ 0 with `A_clᵀP + PA_cl ⪯ 0`.
    pub p: DMatrix<f64>,
    /// `κτ` with the reference P and with `p` (the obstacle brake; 0 without obstacles).
    pub obstacle_brake: (f64, f64),
    /// `max_i K_i P⁻¹ K_iᵀ · τ` with the reference P and with `p` (0 without input rows).
    pub input_brake: (f64, f64),
    /// `max_d (C R d)²`, the least any P can give the obstacle brake (Cauchy–Schwarz).
    pub obstacle_floor: f64,
    /// The duality-gap bounds of the programs solved (absolute, in the brake's units).
    pub gaps: Vec<f64>,
}

fn sym_basis(n: usize) -> Vec<(usize, usize)> {
    let mut v = Vec::with_capacity(n * (n + 1) / 2);
    for i in 0..n {
        for j in i..n {
            v.push((i, j));
        }
    }
    v
}

fn basis_matrix(n: usize, (i, j): (usize, usize)) -> DMatrix<f64> {
    let mut e = DMatrix::zeros(n, n);
    e[(i, j)] = 1.0;
    e[(j, i)] = 1.0;
    e
}

fn unpack(n: usize, basis: &[(usize, usize)], y: &DVector<f64>) -> DMatrix<f64> {
    let mut m = DMatrix::zeros(n, n);
    for (a, &(i, j)) in basis.iter().enumerate() {
        m[(i, j)] = y[a];
        m[(j, i)] = y[a];
    }
    m
}

fn pack(basis: &[(usize, usize)], m: &DMatrix<f64>, extra: f64) -> DVector<f64> {
    let mut y = DVector::zeros(basis.len() + 1);
    for (a, &(i, j)) in basis.iter().enumerate() {
        y[a] = m[(i, j)];
    }
    y[basis.len()] = extra;
    y
}

/// `λ_max(RᵀPR)`.
fn ramp_energy(p: &DMatrix<f64>, r: &DMatrix<f64>) -> Result<f64, LinalgError> {
    let m = symmetrise(&(r.transpose() * p * r));
    Ok(symmetric_eigenvalues("eigenvalues of RᵀPR", &m)?.max().max(0.0))
}

/// The blocks every program shares, in the variables `(svec(Y), t)`.
fn shared_blocks(a_cl: &DMatrix<f64>, r: &DMatrix<f64>, y_start: &DMatrix<f64>, basis: &[(usize, usize)]) -> Vec<Lmi> {
    let (n, p) = (a_cl.nrows(), r.ncols());
    let nv = basis.len() + 1;
    let mut schur_constant = DMatrix::zeros(p + n, p + n);
    schur_constant.view_mut((0, 0), (p, p)).fill_with_identity();
    schur_constant.view_mut((p, 0), (n, p)).copy_from(r);
    schur_constant.view_mut((0, p), (p, n)).copy_from(&r.transpose());
    let mut schur = Lmi { constant: schur_constant, coefficients: vec![None; nv] };
    let mut lyap = Lmi { constant: DMatrix::zeros(n, n), coefficients: vec![None; nv] };
    let mut floor = Lmi { constant: -y_start * FLOOR, coefficients: vec![None; nv] };
    let mut ceiling = Lmi { constant: y_start * CEILING, coefficients: vec![None; nv] };
    for (a, &ij) in basis.iter().enumerate() {
        let e = basis_matrix(n, ij);
        let mut big = DMatrix::zeros(p + n, p + n);
        big.view_mut((p, p), (n, n)).copy_from(&e);
        schur.coefficients[a] = Some(big);
        lyap.coefficients[a] = Some(-(a_cl * &e + &e * a_cl.transpose()));
        ceiling.coefficients[a] = Some(-&e);
        floor.coefficients[a] = Some(e);
    }
    vec![schur, lyap, floor, ceiling]
}

/// Chooses P for the DSM's obstacle and input terms (module documentation): the two programs
/// there, from the reference `p_reference` (the `Q_V = I` solution).
///
/// `c` is the output map (p × n), `mx` the equilibrium map `x̄_g = M_x g` (n × p), `inputs` the
/// bounded input rows of K (`None` or 0 rows when the plant declares no `u_max`), `obstacles`
/// whether the mission has obstacles (the κ term exists).
///
/// Guarantees on `Ok`: `p` is symmetric positive definite, `A_clᵀP + PA_cl ⪯ 0` to solver
/// precision, and each brake is at most its reference value (up to the gap).
///
/// Errors: shapes; `n > MAX_DESIGN_STATES` (`InvalidArgument`); `A_cl` singular; a program
/// that does not converge.
pub fn optimized_lyapunov(
    a_cl: &DMatrix<f64>,
    c: &DMatrix<f64>,
    mx: &DMatrix<f64>,
    inputs: Option<&DMatrix<f64>>,
    obstacles: bool,
    p_reference: &DMatrix<f64>,
) -> Result<DesignedLyapunov, LinalgError> {
    let n = check_square("a_cl", a_cl)?;
    check_shape("c", c, usize::MAX, n)?;
    check_shape("mx", mx, n, c.nrows())?;
    check_shape("p_reference", p_reference, n, n)?;
    if let Some(k) = inputs {
        check_shape("inputs", k, usize::MAX, n)?;
    }
    if n > MAX_DESIGN_STATES {
        return Err(LinalgError::InvalidArgument { what: "n (the optimized Lyapunov matrix is computed for at most 12 states)" });
    }
    let r = a_cl.clone().lu().solve(mx).ok_or(LinalgError::Singular { what: "A_cl" })?;
    let y_reference = symmetrise(p_reference).cholesky().ok_or(LinalgError::NotPositiveDefinite { what: "p_reference" })?.inverse();
    let tau_reference = ramp_energy(p_reference, &r)?;
    let obstacle_of = |y: &DMatrix<f64>| -> Result<f64, LinalgError> {
        if c.nrows() == 0 {
            return Ok(0.0);
        }
        Ok(symmetric_eigenvalues("eigenvalues of C Y Cᵀ", &symmetrise(&(c * y * c.transpose())))?.max())
    };
    let input_of = |y: &DMatrix<f64>| -> f64 {
        inputs.map_or(0.0, |k| (0..k.nrows()).map(|i| (k.row(i) * y * k.row(i).transpose())[(0, 0)]).fold(0.0, f64::max))
    };
    let floor_obstacle = if c.nrows() == 0 {
        0.0
    } else {
        symmetric_eigenvalues("eigenvalues of (CR)ᵀCR", &symmetrise(&((c * &r).transpose() * (c * &r))))?.max().max(0.0)
    };
    let has_inputs = inputs.is_some_and(|k| k.nrows() > 0);
    let reference = (if obstacles { obstacle_of(&y_reference)? * tau_reference } else { 0.0 }, input_of(&y_reference) * tau_reference);
    if tau_reference <= 0.0 || (!obstacles && !has_inputs) || c.nrows() == 0 {
        // No ramp error, or no brake to remove: the reference is already optimal.
        return Ok(DesignedLyapunov {
            p: p_reference.clone(),
            obstacle_brake: (reference.0, reference.0),
            input_brake: (reference.1, reference.1),
            obstacle_floor: floor_obstacle,
            gaps: vec![],
        });
    }
    let basis = sym_basis(n);
    let nv = basis.len() + 1;
    let t_index = basis.len();
    // Start: Y = (1 + δ/2) τ_I · P_I⁻¹, so τ(Y) = 1/(1 + δ/2) < 1 and every product is
    // (1 + δ/2) times its reference value: strictly inside the bounds below.
    let y_start = &y_reference * ((1.0 + 0.5 * SLACK) * tau_reference);
    let mut cost = DVector::zeros(nv);
    cost[t_index] = 1.0;
    let options = SdpOptions::default();
    let mut y = y_start.clone();
    let mut gaps = Vec::new();
    // `C Y Cᵀ ⪯ bound·I` (`scale = 0`) or `⪯ scale·t·I`. Each program's t is scaled by its value
    // at the start, so that it starts at 2 with an O(1) optimum: the barrier method then starts
    // near its central path.
    let obstacle_block = |bound: f64, scale: f64| -> Lmi {
        let p = c.nrows();
        let mut lmi = Lmi { constant: DMatrix::identity(p, p) * bound, coefficients: vec![None; nv] };
        for (a, &ij) in basis.iter().enumerate() {
            lmi.coefficients[a] = Some(-(c * basis_matrix(n, ij) * c.transpose()));
        }
        if scale > 0.0 {
            lmi.coefficients[t_index] = Some(DMatrix::identity(p, p) * scale);
        }
        lmi
    };
    // `K_i Y K_iᵀ ≤ bound` (`scale = 0`) or `≤ scale·t`, one 1×1 block per input row.
    let input_blocks = |k: &DMatrix<f64>, bound: f64, scale: f64| -> Vec<Lmi> {
        (0..k.nrows())
            .map(|i| {
                let row = k.rows(i, 1).into_owned();
                let mut lmi = Lmi { constant: DMatrix::from_element(1, 1, bound), coefficients: vec![None; nv] };
                for (a, &ij) in basis.iter().enumerate() {
                    lmi.coefficients[a] = Some(-(&row * basis_matrix(n, ij) * row.transpose()));
                }
                if scale > 0.0 {
                    lmi.coefficients[t_index] = Some(DMatrix::from_element(1, 1, scale));
                }
                lmi
            })
            .collect()
    };
    let inputs = inputs.filter(|_| has_inputs);
    let mut obstacle_bound = None;
    if obstacles {
        // Program 1, with the input brakes held at their reference values (up to δ).
        let scale = obstacle_of(&y)?.max(f64::MIN_POSITIVE);
        let mut lmis = shared_blocks(a_cl, &r, &y_start, &basis);
        lmis.push(obstacle_block(0.0, scale));
        if let Some(k) = inputs {
            lmis.extend(input_blocks(k, (1.0 + SLACK) * reference.1, 0.0));
        }
        let sol = sdp::solve(&Sdp { cost: cost.clone(), lmis }, &pack(&basis, &y, 2.0), &options)?;
        y = unpack(n, &basis, &sol.y);
        gaps.push(sol.gap * scale);
        obstacle_bound = Some((1.0 + SLACK) * sol.objective * scale);
    }
    if let Some(k) = inputs {
        // Program 2, with the obstacle brake held at program 1's optimum (up to δ).
        let mut lmis = shared_blocks(a_cl, &r, &y_start, &basis);
        if let Some(bound) = obstacle_bound {
            lmis.push(obstacle_block(bound, 0.0));
        }
        let scale = input_of(&y).max(f64::MIN_POSITIVE);
        lmis.extend(input_blocks(k, 0.0, scale));
        let sol = sdp::solve(&Sdp { cost, lmis }, &pack(&basis, &y, 2.0), &options)?;
        y = unpack(n, &basis, &sol.y);
        gaps.push(sol.gap * scale);
    }
    let p = symmetrise(&symmetrise(&y).cholesky().ok_or(LinalgError::NotPositiveDefinite { what: "designed P⁻¹" })?.inverse());
    let tau = ramp_energy(&p, &r)?;
    let y = symmetrise(&y);
    Ok(DesignedLyapunov {
        obstacle_brake: (reference.0, if obstacles { obstacle_of(&y)? * tau } else { 0.0 }),
        input_brake: (reference.1, input_of(&y) * tau),
        obstacle_floor: floor_obstacle,
        p,
        gaps,
    })
}

/// The Lyapunov matrix whose sublevel set through `d` fits input row `k` best: with `Y = P⁻¹`,
///
/// ```text
/// minimise K_i Y K_iᵀ  subject to  [[1, dᵀ], [d, Y]] ⪰ 0  (dᵀ P d ≤ 1),  −(A_cl Y + Y A_clᵀ) ⪰ 0,
///          10⁻⁴ Y_start ⪯ Y ⪯ 10⁴ Y_start,
/// ```
///
/// i.e. among the ellipsoids `{eᵀPe ≤ 1}` that are invariant for `ė = A_cl e` and contain `d`, the
/// one on which `max (K_i e)² = K_i P⁻¹ K_iᵀ` is least (docs/method.md#dynamic-safety-margin, the
/// input terms). `Y_start = (1 + δ/2)(dᵀ P_I d) P_I⁻¹` from the reference `p_reference` is strictly
/// feasible. Returns `P = Y⁻¹` (symmetric); the caller certifies `A_clᵀP + PA_cl ≺ 0`.
///
/// Errors: shapes, `n > MAX_DESIGN_STATES`, `d = 0`, a program that does not converge.
pub fn input_lyapunov(
    a_cl: &DMatrix<f64>,
    k: &DMatrix<f64>,
    d: &DVector<f64>,
    p_reference: &DMatrix<f64>,
) -> Result<DMatrix<f64>, LinalgError> {
    let n = check_square("a_cl", a_cl)?;
    check_shape("k", k, 1, n)?;
    check_shape("p_reference", p_reference, n, n)?;
    if d.len() != n {
        return Err(LinalgError::DimensionMismatch { what: "d", expected: (n, 1), found: (d.len(), 1) });
    }
    if n > MAX_DESIGN_STATES {
        return Err(LinalgError::InvalidArgument { what: "n (the optimized Lyapunov matrix is computed for at most 12 states)" });
    }
    let energy = (d.transpose() * p_reference * d)[(0, 0)];
    if !(energy > 0.0 && energy.is_finite()) {
        return Err(LinalgError::InvalidArgument { what: "d (a non-zero direction)" });
    }
    let y_reference = symmetrise(p_reference).cholesky().ok_or(LinalgError::NotPositiveDefinite { what: "p_reference" })?.inverse();
    let y_start = &y_reference * ((1.0 + 0.5 * SLACK) * energy);
    let basis = sym_basis(n);
    let nv = basis.len() + 1;
    let t_index = basis.len();
    let r = DMatrix::from_column_slice(n, 1, d.as_slice());
    let mut lmis = shared_blocks(a_cl, &r, &y_start, &basis);
    let scale = ((k * &y_start * k.transpose())[(0, 0)]).max(f64::MIN_POSITIVE);
    let mut lmi = Lmi { constant: DMatrix::zeros(1, 1), coefficients: vec![None; nv] };
    for (a, &ij) in basis.iter().enumerate() {
        lmi.coefficients[a] = Some(-(k * basis_matrix(n, ij) * k.transpose()));
    }
    lmi.coefficients[t_index] = Some(DMatrix::from_element(1, 1, scale));
    lmis.push(lmi);
    let mut cost = DVector::zeros(nv);
    cost[t_index] = 1.0;
    let sol = sdp::solve(&Sdp { cost, lmis }, &pack(&basis, &y_start, 2.0), &SdpOptions::default())?;
    let y = symmetrise(&unpack(n, &basis, &sol.y));
    Ok(symmetrise(&y.cholesky().ok_or(LinalgError::NotPositiveDefinite { what: "designed P⁻¹" })?.inverse()))
}

/// `λ_max(A_clᵀP + PA_cl)` of the symmetrised matrix.
fn lyapunov_top(a_cl: &DMatrix<f64>, p: &DMatrix<f64>) -> Result<f64, LinalgError> {
    let m = a_cl.transpose() * p + p * a_cl;
    let m = (&m + m.transpose()) * 0.5;
    Ok(crate::jacobi::symmetric_eigen(&m)?.values.max())
}

/// The input terms' family of quadratic forms (docs/method.md#dynamic-safety-margin): per input
/// row i of `k`, the matrices `W_ij = (K_i P_j⁻¹ K_iᵀ) P_j` of a family of Lyapunov matrices
/// `P_j`, `p_matrix` (the DSM's own P, with `input_kappa[i] = K_i P⁻¹ K_iᵀ`) first, so that the
/// term `r_i|r_i| − min_j eᵀW_ij e` is never smaller than the single-ellipsoid term.
///
/// The further `P_j` are [`input_lyapunov`]'s ellipsoids through the directions
/// `d = cos θ·a/‖a‖_P + sin θ·b/‖b‖_P`, `a = M_x w` (the error just after the governor jumps by w
/// from rest), `b = A_cl⁻¹ M_x w` (the error on a ramp along w), θ = jπ/`angles`, with w the
/// output direction `M_xᵀK_iᵀ` that moves input i (every output axis when that is 0). Each is
/// kept only when it passes the certificate (`P ≻ 0`, `λ_max(A_clᵀP + PA_cl) < 0` after adding
/// `(λ_max + μ)·p_reference`, μ = 10⁻⁹‖P‖, when `λ_max > −μ`): a member that fails is left out,
/// which only makes the term more conservative. No member beyond the first for more than
/// [`MAX_DESIGN_STATES`] states.
///
/// Guarantees: for every member, `(K_i e)² ≤ eᵀW_ij e` (Cauchy–Schwarz in the P_j inner
/// product) and `eᵀW_ij e` does not increase along `ė = A_cl e`. The members are those of
/// [`input_family_slots`] that exist, in slot order.
pub fn input_family(
    a_cl: &DMatrix<f64>,
    k: &DMatrix<f64>,
    mx: &DMatrix<f64>,
    p_matrix: &DMatrix<f64>,
    p_reference: &DMatrix<f64>,
    input_kappa: &[f64],
    angles: usize,
) -> Vec<Vec<DMatrix<f64>>> {
    input_family_slots(a_cl, k, mx, p_matrix, p_reference, input_kappa, angles)
        .into_iter()
        .map(|slots| slots.into_iter().flatten().collect())
        .collect()
}

/// [`input_family`] with every candidate in a fixed slot: per input row i, slot 0 is
/// `input_kappa[i]·p_matrix` (always present), and slot `1 + o·angles + j` is the member through
/// output direction o and angle jπ/`angles`, `None` when that candidate is left out (its program
/// fails, or it fails the certificate). Input i has [`input_family_slot_count`] slots; they are
/// the same for every `k` near a given one (the count changes only where `M_xᵀK_iᵀ` passes
/// through 0), so the families at nearby gains can be compared member by member (the tuner
/// differentiates them so: docs/method.md#tuning).
pub fn input_family_slots(
    a_cl: &DMatrix<f64>,
    k: &DMatrix<f64>,
    mx: &DMatrix<f64>,
    p_matrix: &DMatrix<f64>,
    p_reference: &DMatrix<f64>,
    input_kappa: &[f64],
    angles: usize,
) -> Vec<Vec<Option<DMatrix<f64>>>> {
    let r = ramp_directions(a_cl, mx);
    (0..k.nrows())
        .map(|i| {
            let row = k.rows(i, 1).into_owned();
            let mut members = vec![Some(p_matrix * input_kappa[i])];
            let Some(r) = &r else { return members };
            for (a, b) in candidate_axes(&row, mx, r, p_matrix) {
                for j in 0..angles {
                    let theta = std::f64::consts::PI * j as f64 / angles as f64;
                    members.push(family_member(a_cl, &row, p_reference, (&a.0, a.1), (&b.0, b.1), theta));
                }
            }
            members
        })
        .collect()
}

/// Slot `slot` of input `input` of [`input_family_slots`] alone (one semidefinite program at
/// most): `None` when that candidate is left out or the slot does not exist.
#[allow(clippy::too_many_arguments)]
pub fn input_family_slot(
    a_cl: &DMatrix<f64>,
    k: &DMatrix<f64>,
    mx: &DMatrix<f64>,
    p_matrix: &DMatrix<f64>,
    p_reference: &DMatrix<f64>,
    input_kappa: &[f64],
    angles: usize,
    (input, slot): (usize, usize),
) -> Option<DMatrix<f64>> {
    if input >= k.nrows() {
        return None;
    }
    if slot == 0 {
        return input_kappa.get(input).map(|ik| p_matrix * *ik);
    }
    let r = ramp_directions(a_cl, mx)?;
    let row = k.rows(input, 1).into_owned();
    let axes = candidate_axes(&row, mx, &r, p_matrix);
    let (o, j) = ((slot - 1) / angles.max(1), (slot - 1) % angles.max(1));
    let (a, b) = axes.get(o)?;
    let theta = std::f64::consts::PI * j as f64 / angles as f64;
    family_member(a_cl, &row, p_reference, (&a.0, a.1), (&b.0, b.1), theta)
}

/// The number of slots of input `input` in [`input_family_slots`]: 1 (the DSM's own P) plus
/// `angles` per output direction it is built through; 1 for more than [`MAX_DESIGN_STATES`]
/// states or a singular `A_cl`.
pub fn input_family_slot_count(a_cl: &DMatrix<f64>, k: &DMatrix<f64>, mx: &DMatrix<f64>, angles: usize, input: usize) -> usize {
    if input >= k.nrows() || ramp_directions(a_cl, mx).is_none() {
        return 1;
    }
    let w = mx.transpose() * k.rows(input, 1).transpose();
    1 + angles * if w.norm() > 1e-12 { 1 } else { mx.ncols() }
}

/// `A_cl⁻¹ M_x` (the error on a ramp per output direction), `None` for more than
/// [`MAX_DESIGN_STATES`] states or a singular `A_cl`.
fn ramp_directions(a_cl: &DMatrix<f64>, mx: &DMatrix<f64>) -> Option<DMatrix<f64>> {
    if a_cl.nrows() <= MAX_DESIGN_STATES {
        a_cl.clone().lu().solve(mx)
    } else {
        None
    }
}

/// A direction of the error space and its P-norm.
type Axis = (DVector<f64>, f64);

/// Per output direction w that moves the input of gain row `row` (`M_xᵀ rowᵀ` normalised, or
/// every output axis when that is 0): `((a, ‖a‖_P), (b, ‖b‖_P))` with `a = M_x w`, `b = r w`.
fn candidate_axes(row: &DMatrix<f64>, mx: &DMatrix<f64>, r: &DMatrix<f64>, p_matrix: &DMatrix<f64>) -> Vec<(Axis, Axis)> {
    let p_norm = |v: &DVector<f64>| (v.transpose() * p_matrix * v)[(0, 0)].max(0.0).sqrt();
    let w = mx.transpose() * row.transpose();
    let outputs: Vec<DVector<f64>> = if w.norm() > 1e-12 {
        vec![DVector::from_column_slice((&w / w.norm()).as_slice())]
    } else {
        (0..mx.ncols()).map(|l| DVector::from_fn(mx.ncols(), |j, _| if j == l { 1.0 } else { 0.0 })).collect()
    };
    outputs
        .into_iter()
        .map(|w| {
            let (a, b) = (mx * &w, r * &w);
            let (na, nb) = (p_norm(&a), p_norm(&b));
            ((a, na), (b, nb))
        })
        .collect()
}

/// One candidate of [`input_family_slots`]: the certified member through
/// `d = cos θ·a/‖a‖_P + sin θ·b/‖b‖_P`, or `None`.
fn family_member(
    a_cl: &DMatrix<f64>,
    row: &DMatrix<f64>,
    p_reference: &DMatrix<f64>,
    (a, na): (&DVector<f64>, f64),
    (b, nb): (&DVector<f64>, f64),
    theta: f64,
) -> Option<DMatrix<f64>> {
    let n = a_cl.nrows();
    let (c, s) = (theta.cos(), theta.sin());
    let mut d = DVector::zeros(n);
    if na > 1e-12 {
        d += a * (c / na);
    }
    if nb > 1e-12 {
        d += b * (s / nb);
    }
    if d.norm() < 1e-9 {
        return None;
    }
    let p = input_lyapunov(a_cl, row, &d, p_reference).ok()?;
    let mut p = (&p + p.transpose()) * 0.5;
    let mu = 1e-9 * p.norm();
    let top = lyapunov_top(a_cl, &p).ok()?;
    if top > -mu {
        p += p_reference * (top + mu);
    }
    match lyapunov_top(a_cl, &p) {
        Ok(top) if top < 0.0 && p.clone().cholesky().is_some() => {}
        _ => return None,
    }
    let kk = crate::quad_form_inv(&p, &row.transpose().column(0).into_owned()).ok()?;
    (kk.is_finite() && kk > 0.0).then(|| p * kk)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fixtures::{planar_closed_loop, planar_gain, position_output};
    use crate::{kappa, lyapunov, quad_form_inv};

    /// Every slot alone is the slot of the whole family, the slot count is the family's length
    /// when no candidate is left out, and the family is the slots that exist (the paper's gains
    /// and a pair that differs between the axes).
    #[test]
    fn family_slots_one_by_one_are_the_family() {
        for (kp, kd) in [(-6.0, -4.0), (-2.0, -3.0)] {
            let a_cl = planar_closed_loop(kp, kd);
            let mx = position_output().transpose();
            let k = planar_gain(kp, kd);
            let p = lyapunov(&a_cl, &DMatrix::identity(4, 4)).unwrap();
            let ik: Vec<f64> = (0..2).map(|i| quad_form_inv(&p, &k.row(i).transpose().into_owned()).unwrap()).collect();
            let slots = input_family_slots(&a_cl, &k, &mx, &p, &p, &ik, 6);
            let family = input_family(&a_cl, &k, &mx, &p, &p, &ik, 6);
            for i in 0..2 {
                assert_eq!(slots[i].len(), input_family_slot_count(&a_cl, &k, &mx, 6, i));
                assert_eq!(family[i].len(), slots[i].iter().flatten().count());
                for (s, whole) in slots[i].iter().enumerate() {
                    let alone = input_family_slot(&a_cl, &k, &mx, &p, &p, &ik, 6, (i, s));
                    assert_eq!(alone.is_some(), whole.is_some(), "input {i} slot {s}");
                    if let (Some(a), Some(w)) = (alone, whole) {
                        assert_eq!(a, *w, "input {i} slot {s}");
                    }
                }
            }
        }
    }

    /// `(A_cl, C, M_x, K, P_I)` of the paper's double integrator.
    type Plant = (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>);

    fn paper() -> Plant {
        let a_cl = planar_closed_loop(-6.0, -4.0);
        let c = position_output();
        let mx = c.transpose();
        let k = planar_gain(-6.0, -4.0);
        let p = lyapunov(&a_cl, &DMatrix::identity(4, 4)).unwrap();
        (a_cl, c, mx, k, p)
    }

    /// The paper's double integrator: the obstacle brake reaches its Cauchy–Schwarz floor
    /// ((kd/kp)² = 4/9) and the input brake drops from 69.5 to under 2, with V still a
    /// Lyapunov function. The reference values are those printed by `ergc compile`
    /// (κ = 56/65, K_iP⁻¹K_iᵀ = 121.6, τ = 0.5718); the optimum was cross-checked with
    /// cvxpy + Clarabel (κτ = 0.4449, max K_iYK_iᵀτ = 1.845 under the same bound).
    #[test]
    fn the_paper_double_integrator() {
        let (a_cl, c, mx, k, p0) = paper();
        let d = optimized_lyapunov(&a_cl, &c, &mx, Some(&k), true, &p0).unwrap();
        assert!((d.obstacle_brake.0 - 0.4925926).abs() < 1e-6, "{d:?}");
        assert!((d.input_brake.0 - 69.525926).abs() < 1e-4, "{d:?}");
        assert!((d.obstacle_floor - 4.0 / 9.0).abs() < 1e-12);
        assert!(d.obstacle_brake.1 <= 4.0 / 9.0 * (1.0 + 2e-3), "{d:?}");
        assert!(d.input_brake.1 < 1.9, "{d:?}");
        // V is still non-increasing: A_clᵀP + PA_cl ⪯ 0 (up to solver precision).
        let lyap = symmetrise(&(a_cl.transpose() * &d.p + &d.p * &a_cl));
        let top = symmetric_eigenvalues("t", &lyap).unwrap().max();
        assert!(top <= 1e-6 * d.p.norm(), "{top}");
        // The brakes recomputed from P by the simulator's own constants agree.
        let r = a_cl.clone().lu().solve(&mx).unwrap();
        let tau = ramp_energy(&d.p, &r).unwrap();
        assert!((kappa(&d.p, &c).unwrap() * tau - d.obstacle_brake.1).abs() < 1e-9);
        let ku = quad_form_inv(&d.p, &k.row(0).transpose().into_owned()).unwrap();
        assert!((ku * tau - d.input_brake.1).abs() < 1e-6 * d.input_brake.1.max(1.0));
    }

    /// Without obstacles only the input program runs; without inputs only the obstacle one;
    /// with neither the reference comes back unchanged.
    #[test]
    fn each_program_runs_only_for_the_terms_that_exist() {
        let (a_cl, c, mx, k, p0) = paper();
        let inputs_only = optimized_lyapunov(&a_cl, &c, &mx, Some(&k), false, &p0).unwrap();
        assert_eq!(inputs_only.gaps.len(), 1);
        assert_eq!(inputs_only.obstacle_brake, (0.0, 0.0));
        assert!(inputs_only.input_brake.1 < 1.9);
        let obstacles_only = optimized_lyapunov(&a_cl, &c, &mx, None, true, &p0).unwrap();
        assert_eq!(obstacles_only.gaps.len(), 1);
        assert!(obstacles_only.obstacle_brake.1 <= 4.0 / 9.0 * (1.0 + 2e-3));
        let neither = optimized_lyapunov(&a_cl, &c, &mx, None, false, &p0).unwrap();
        assert_eq!(neither.p, p0);
    }

    /// The input ellipsoid through a direction d (the governor's offset, the ramp error, and a
    /// mix): d lies in `{eᵀPe ≤ 1}` (up to δ), V is still a Lyapunov function, and the brake
    /// through d, `(K_i P⁻¹ K_iᵀ)(dᵀPd)` (scale-free), is never above the `Q_V = I` matrix's
    /// and well below it for the offset (the paper's gains: 121.6·(dᵀP_I d) against its value).
    #[test]
    fn the_input_ellipsoid_through_a_direction_fits_the_strip() {
        let (a_cl, _, mx, k, p0) = paper();
        let row = k.rows(0, 1).into_owned();
        let r = a_cl.clone().lu().solve(&mx).unwrap();
        let offset = mx.column(0).into_owned();
        let ramp = r.column(0).into_owned();
        for (what, d) in [("offset", offset.clone()), ("ramp", ramp.clone()), ("mix", &offset + &ramp)] {
            let p = input_lyapunov(&a_cl, &row, &d, &p0).unwrap();
            let brake =
                |p: &DMatrix<f64>| quad_form_inv(p, &row.transpose().column(0).into_owned()).unwrap() * (d.transpose() * p * &d)[(0, 0)];
            let (reference, designed) = (brake(&p0), brake(&p));
            assert!((d.transpose() * &p * &d)[(0, 0)] <= 1.0 + 2e-3, "{what}");
            assert!(designed <= reference * (1.0 + 2e-3), "{what}: {designed} > {reference}");
            let lyap = symmetrise(&(a_cl.transpose() * &p + &p * &a_cl));
            let top = symmetric_eigenvalues("t", &lyap).unwrap().max();
            assert!(top <= 1e-6 * p.norm(), "{what}: {top}");
            if what == "offset" {
                assert!(designed < 0.5 * reference, "offset: {designed} against {reference}");
            }
        }
        assert!(input_lyapunov(&a_cl, &row, &DVector::zeros(4), &p0).is_err());
    }

    #[test]
    fn too_many_states_are_refused() {
        let n = MAX_DESIGN_STATES + 1;
        let a = -DMatrix::identity(n, n);
        let c = DMatrix::from_fn(1, n, |_, j| if j == 0 { 1.0 } else { 0.0 });
        let p = lyapunov(&a, &DMatrix::identity(n, n)).unwrap();
        assert!(matches!(optimized_lyapunov(&a, &c, &c.transpose(), None, true, &p), Err(LinalgError::InvalidArgument { .. })));
    }
}

#[cfg(test)]
mod properties {
    use super::*;
    use crate::{eigenvalues, lyapunov};
    use proptest::prelude::*;

    /// A random Hurwitz `A_cl` (n × n), `C` (p × n), `M_x` (n × p) and input rows `K` (m × n).
    fn system() -> impl Strategy<Value = (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>)> {
        (2usize..=6, 1usize..=2, 1usize..=3).prop_flat_map(|(n, p, m)| {
            let p = p.min(n);
            (
                proptest::collection::vec(-2.0..2.0f64, n * n),
                proptest::collection::vec(-1.0..1.0f64, p * n),
                proptest::collection::vec(-1.0..1.0f64, n * p),
                proptest::collection::vec(-5.0..5.0f64, m * n),
            )
                .prop_map(move |(a, c, mx, k)| {
                    let mut a = DMatrix::from_row_slice(n, n, &a);
                    let top = eigenvalues(&a).unwrap().iter().fold(f64::NEG_INFINITY, |t, (re, _)| t.max(*re));
                    a -= DMatrix::identity(n, n) * (top + 0.5);
                    (a, DMatrix::from_row_slice(p, n, &c), DMatrix::from_row_slice(n, p, &mx), DMatrix::from_row_slice(m, n, &k))
                })
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// On random systems: P ≻ 0, V non-increasing, no brake worse than with Q_V = I, and the
        /// obstacle brake never below its Cauchy–Schwarz floor (which no P can beat).
        #[test]
        fn the_designed_matrix_is_a_lyapunov_matrix_that_brakes_less((a, c, mx, k) in system()) {
            let n = a.nrows();
            let p0 = lyapunov(&a, &DMatrix::identity(n, n)).unwrap();
            let d = match optimized_lyapunov(&a, &c, &mx, Some(&k), true, &p0) {
                Ok(d) => d,
                Err(e) => return Err(TestCaseError::fail(format!("{e:?}"))),
            };
            prop_assert!(d.p.clone().cholesky().is_some());
            let lyap = symmetrise(&(a.transpose() * &d.p + &d.p * &a));
            let top = symmetric_eigenvalues("t", &lyap).unwrap().max();
            prop_assert!(top <= 1e-6 * d.p.norm(), "A_clᵀP + PA_cl has eigenvalue {top}");
            prop_assert!(d.obstacle_brake.1 <= d.obstacle_brake.0 * (1.0 + 2e-3) + 1e-9, "{d:?}");
            prop_assert!(d.obstacle_brake.1 >= d.obstacle_floor * (1.0 - 1e-6) - 1e-12, "{d:?}");
            prop_assert!(d.input_brake.1 <= d.input_brake.0 * (1.0 + 2e-3) + 1e-9, "{d:?}");
        }
    }

    /// How long a design takes: an integrator chain of order r per axis (two axes, n = 2r),
    /// poles at −1 … −r. `cargo test --release -p ergc-linalg -- --ignored --nocapture timing`.
    #[test]
    #[ignore]
    fn timing() {
        for r in [2usize, 4, 6] {
            // Companion form of Π (s + i): the coefficients of the characteristic polynomial.
            let mut poly = vec![1.0];
            for i in 1..=r {
                let mut next = vec![0.0; poly.len() + 1];
                for (j, c) in poly.iter().enumerate() {
                    next[j] += c;
                    next[j + 1] += c * i as f64;
                }
                poly = next;
            }
            let n = 2 * r;
            let mut a = DMatrix::zeros(n, n);
            let mut c = DMatrix::zeros(2, n);
            let mut k = DMatrix::zeros(2, n);
            for axis in 0..2 {
                for d in 0..r - 1 {
                    a[(d * 2 + axis, (d + 1) * 2 + axis)] = 1.0;
                }
                for d in 0..r {
                    a[((r - 1) * 2 + axis, d * 2 + axis)] = -poly[r - d];
                    k[(axis, d * 2 + axis)] = -poly[r - d];
                }
                c[(axis, axis)] = 1.0;
            }
            let p0 = lyapunov(&a, &DMatrix::identity(n, n)).unwrap();
            let t = std::time::Instant::now();
            let d = optimized_lyapunov(&a, &c, &c.transpose(), Some(&k), true, &p0).unwrap();
            eprintln!("n={n}: {:?} obstacle {:?} input {:?}", t.elapsed(), d.obstacle_brake, d.input_brake);
        }
    }
}
