//! A checked real Schur decomposition `A = U T Uᵀ` and the quasi-triangular Sylvester solve it
//! enables (Bartels–Stewart), the `O(n³)` core of [`lyapunov`](super::lyapunov).
//!
//! nalgebra's `Schur` (Francis double-shift QR, 0.34) has no exceptional shifts: on some
//! structured matrices (the cyclic permutations, some companion matrices) it stalls and returns
//! `None` after its iteration budget, and its documented history includes wrong factors on
//! degenerate input. So a decomposition is used only after it is checked: `U` orthogonal and
//! `U T Uᵀ = A` to `1000 n ε ‖A‖_max`, `T` quasi-triangular (1×1 and 2×2 diagonal blocks, no
//! two consecutive non-zero subdiagonal entries). A stalled or rejected attempt is retried on
//! `H A H` for two fixed Householder reflectors `H` (an orthogonal similarity, so `A = (HU) T
//! (HU)ᵀ`), as [`eigenvalues`](super::eigenvalues) does.

use nalgebra::{DMatrix, DVector, Schur};

use super::{max_abs, LinalgError};

/// `A = U T Uᵀ` with `U` orthogonal and `T` upper quasi-triangular.
#[derive(Clone, Debug)]
pub(super) struct RealSchur {
    /// The orthogonal factor.
    pub u: DMatrix<f64>,
    /// The quasi-triangular factor: zero below the subdiagonal, and below the diagonal except
    /// inside the 2×2 blocks listed in `blocks`.
    pub t: DMatrix<f64>,
    /// The diagonal blocks `(first row, size)`, size 1 or 2, in order.
    pub blocks: Vec<(usize, usize)>,
}

impl RealSchur {
    /// The largest real part of an eigenvalue of `T` (the diagonal entries and the 2×2 blocks'
    /// eigenvalues `(a + d)/2 ± √(((a − d)/2)² + bc)`), `−∞` for a 0×0 matrix.
    pub fn spectral_abscissa(&self) -> f64 {
        let t = &self.t;
        self.blocks
            .iter()
            .map(|&(s, size)| {
                if size == 1 {
                    return t[(s, s)];
                }
                let (a, b, c, d) = (t[(s, s)], t[(s, s + 1)], t[(s + 1, s)], t[(s + 1, s + 1)]);
                let half = 0.5 * (a - d);
                let disc = half * half + b * c;
                0.5 * (a + d) + if disc > 0.0 { disc.sqrt() } else { 0.0 }
            })
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

/// Iteration budget of the QR algorithm on an `n × n` matrix.
fn iteration_budget(n: usize) -> usize {
    1000 + 100 * n
}

/// The real Schur decomposition of a finite square `a` (see the module documentation for the
/// checks). `what` names the matrix in errors.
///
/// Errors: [`LinalgError::NoConvergence`] when no attempt converges and passes the checks.
pub(super) fn real_schur(what: &'static str, a: &DMatrix<f64>) -> Result<RealSchur, LinalgError> {
    let n = a.nrows();
    if n == 0 {
        return Ok(RealSchur { u: DMatrix::zeros(0, 0), t: DMatrix::zeros(0, 0), blocks: Vec::new() });
    }
    let iterations = iteration_budget(n);
    let mut attempts: Vec<Option<DMatrix<f64>>> = vec![None];
    for seed in [0.618_033_988_749_895, 0.414_213_562_373_095] {
        // v_i = frac((i + 1)·seed) − 1/2: a fixed, generic direction.
        let v = DVector::from_fn(n, |i, _| ((i + 1) as f64 * seed).fract() - 0.5);
        let vv = v.norm_squared();
        if vv > 0.0 {
            attempts.push(Some(DMatrix::identity(n, n) - (&v * v.transpose()) * (2.0 / vv)));
        }
    }
    for h in attempts {
        let m = match &h {
            Some(h) => h * a * h,
            None => a.clone(),
        };
        let Some(schur) = Schur::try_new(m.clone(), f64::EPSILON, iterations) else {
            continue;
        };
        let (u, t) = schur.unpack();
        let Some(checked) = checked(u, t, &m) else {
            continue;
        };
        return Ok(match h {
            Some(h) => RealSchur { u: h * checked.u, ..checked },
            None => checked,
        });
    }
    Err(LinalgError::NoConvergence { what, iterations })
}

/// `(U, T)` as a [`RealSchur`] of `m` if it passes the checks: `T` cleaned to exact quasi-
/// triangular form, then `U` orthogonal and `U T Uᵀ = m` to `1000 n ε` (relative to
/// `max(1, max|m|)` for `U` and `max|m|` for the product).
fn checked(u: DMatrix<f64>, mut t: DMatrix<f64>, m: &DMatrix<f64>) -> Option<RealSchur> {
    let n = m.nrows();
    if u.shape() != (n, n) || t.shape() != (n, n) || !u.iter().chain(t.iter()).all(|x| x.is_finite()) {
        return None;
    }
    let mut blocks = Vec::new();
    let mut i = 0;
    while i < n {
        let two = i + 1 < n && t[(i + 1, i)] != 0.0;
        if two && i + 2 < n && t[(i + 2, i + 1)] != 0.0 {
            // Two consecutive subdiagonal entries: the QR iteration did not converge here.
            return None;
        }
        let size = if two { 2 } else { 1 };
        blocks.push((i, size));
        i += size;
    }
    // Exactly zero below the blocks (nalgebra leaves rounding-level bulge entries behind).
    let mut in_block = vec![false; n];
    for &(s, size) in &blocks {
        if size == 2 {
            in_block[s] = true;
        }
    }
    for j in 0..n {
        for r in (j + 1)..n {
            if !(r == j + 1 && in_block[j]) {
                t[(r, j)] = 0.0;
            }
        }
    }
    let tol = 1e3 * n as f64 * f64::EPSILON;
    let orthogonality = max_abs(&(u.transpose() * &u - DMatrix::<f64>::identity(n, n)));
    let backward = max_abs(&(&u * &t * u.transpose() - m));
    if !(orthogonality <= tol && backward <= tol * max_abs(m)) {
        return None;
    }
    Some(RealSchur { u, t, blocks })
}

/// The solution `Y` of `T_kᵀ Y + Y T_l = R` for diagonal blocks `T_k` (`p × p`) and `T_l`
/// (`q × q`), `p, q ∈ {1, 2}`: the `pq × pq` Kronecker system
/// `(I_q ⊗ T_kᵀ + T_lᵀ ⊗ I_p) vec(Y) = vec(R)` (column-major `vec`) by Gaussian elimination with
/// complete pivoting. `None` when a pivot is below `4 ε` times the largest entry (the blocks
/// have eigenvalues `λ + μ ≈ 0`).
fn small_sylvester(tk: &[[f64; 2]; 2], p: usize, tl: &[[f64; 2]; 2], q: usize, r: &[[f64; 2]; 2]) -> Option<[[f64; 2]; 2]> {
    let size = p * q;
    // Row and column u = a + p·b of the Kronecker matrix belong to the unknown Y[a][b].
    let index = |u: usize| (u % p, u / p);
    let mut m = [[0.0f64; 4]; 4];
    let mut rhs = [0.0f64; 4];
    for (row, m_row) in m.iter_mut().enumerate().take(size) {
        let (a, b) = index(row);
        for (col, v) in m_row.iter_mut().enumerate().take(size) {
            let (aa, bb) = index(col);
            // (T_kᵀ)[a][aa] when the columns match, T_l[bb][b] when the rows match.
            *v = if bb == b { tk[aa][a] } else { 0.0 } + if aa == a { tl[bb][b] } else { 0.0 };
        }
        rhs[row] = r[a][b];
    }
    let scale = m.iter().flatten().fold(0.0f64, |s, v| s.max(v.abs()));
    if !(scale > 0.0 && scale.is_finite()) {
        return None;
    }
    // Gaussian elimination with complete pivoting; perm[k] = the unknown in column k.
    let mut perm = [0usize, 1, 2, 3];
    for k in 0..size {
        let (mut pi, mut pj, mut best) = (k, k, 0.0);
        for (i, row) in m.iter().enumerate().take(size).skip(k) {
            for (j, v) in row.iter().enumerate().take(size).skip(k) {
                if v.abs() > best {
                    (pi, pj, best) = (i, j, v.abs());
                }
            }
        }
        if best <= 4.0 * f64::EPSILON * scale {
            return None;
        }
        m.swap(k, pi);
        rhs.swap(k, pi);
        for row in m.iter_mut() {
            row.swap(k, pj);
        }
        perm.swap(k, pj);
        let (pivot_row, pivot_rhs) = (m[k], rhs[k]);
        for (row, b) in m.iter_mut().zip(rhs.iter_mut()).take(size).skip(k + 1) {
            let f = row[k] / pivot_row[k];
            for (x, y) in row.iter_mut().zip(pivot_row).skip(k) {
                *x -= f * y;
            }
            *b -= f * pivot_rhs;
        }
    }
    let mut z = [0.0f64; 4];
    for k in (0..size).rev() {
        let done: f64 = m[k].iter().zip(&z).take(size).skip(k + 1).map(|(a, b)| a * b).sum();
        z[k] = (rhs[k] - done) / m[k][k];
    }
    let mut y = [[0.0f64; 2]; 2];
    for (k, &unknown) in perm.iter().enumerate().take(size) {
        let (a, b) = index(unknown);
        y[a][b] = z[k];
    }
    y.iter().flatten().all(|v| v.is_finite()).then_some(y)
}

/// The symmetric `X` with `Tᵀ X + X T = C` for the quasi-triangular `T` of `s` and a symmetric
/// `C` (Bartels–Stewart, the symmetric case): block `(k, l)`, `k ≥ l`, of `X` solves
/// `T_kkᵀ X_kl + X_kl T_ll = C_kl − Σ_{i<k} T_ikᵀ X_il − Σ_{j<l} X_kj T_jl`, taken column block
/// by column block; `X_lk = X_klᵀ`. `O(n³)` operations, `O(n²)` memory.
///
/// Errors: [`LinalgError::Singular`] when a block equation is singular to working precision
/// (`T` has eigenvalues `λ_k + λ_l ≈ 0`, impossible for a Hurwitz matrix).
pub(super) fn symmetric_sylvester(s: &RealSchur, c: &DMatrix<f64>) -> Result<DMatrix<f64>, LinalgError> {
    let n = s.t.nrows();
    let t = &s.t;
    let mut x = DMatrix::<f64>::zeros(n, n);
    let block = |start: usize, size: usize| {
        let mut b = [[0.0f64; 2]; 2];
        for (a, row) in b.iter_mut().enumerate().take(size) {
            for (bb, v) in row.iter_mut().enumerate().take(size) {
                *v = t[(start + a, start + bb)];
            }
        }
        b
    };
    for (li, &(sl, q)) in s.blocks.iter().enumerate() {
        let tl = block(sl, q);
        for &(sk, p) in &s.blocks[li..] {
            let tk = block(sk, p);
            let mut r = [[0.0f64; 2]; 2];
            for (a, row) in r.iter_mut().enumerate().take(p) {
                let ra = sk + a;
                for (b, v) in row.iter_mut().enumerate().take(q) {
                    let cb = sl + b;
                    // Σ_{i<sk} T[i][ra] X[i][cb]: columns ra of T and cb of X.
                    let t_col = t.column(ra);
                    let x_col = x.column(cb);
                    let mut acc = c[(ra, cb)];
                    for i in 0..sk {
                        acc -= t_col[i] * x_col[i];
                    }
                    // Σ_{j<sl} X[ra][j] T[j][cb] = Σ X[j][ra] T[j][cb] (X symmetric).
                    let x_row = x.column(ra);
                    let t_col = t.column(cb);
                    for j in 0..sl {
                        acc -= x_row[j] * t_col[j];
                    }
                    *v = acc;
                }
            }
            let y = small_sylvester(&tk, p, &tl, q, &r)
                .ok_or(LinalgError::Singular { what: "Lyapunov equation (a diagonal block of the Schur form)" })?;
            for (a, row) in y.iter().enumerate().take(p) {
                for (b, v) in row.iter().enumerate().take(q) {
                    x[(sk + a, sl + b)] = *v;
                    x[(sl + b, sk + a)] = *v;
                }
            }
        }
    }
    Ok(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Matrices on which a plain Francis QR is known to struggle, all checked as decomposed.
    fn hard_cases() -> Vec<(String, DMatrix<f64>)> {
        let mut out = Vec::new();
        for n in [1usize, 2, 3, 4, 5, 8, 12, 20, 50] {
            out.push((format!("cyclic permutation {n}"), DMatrix::from_fn(n, n, |i, j| if (i + 1) % n == j { 1.0 } else { 0.0 })));
            out.push((format!("zero {n}"), DMatrix::zeros(n, n)));
            out.push((format!("nilpotent Jordan block {n}"), DMatrix::from_fn(n, n, |i, j| if j == i + 1 { 1.0 } else { 0.0 })));
            // Tridiagonal with a zero diagonal (deflation by a relative test alone never triggers).
            out.push((format!("zero-diagonal tridiagonal {n}"), DMatrix::from_fn(n, n, |i, j| if i.abs_diff(j) == 1 { 0.5 } else { 0.0 })));
            // Companion matrix of (s + 1)^n (a Jordan block at −1 in disguise).
            let mut comp = DMatrix::from_fn(n, n, |i, j| if j == i + 1 { 1.0 } else { 0.0 });
            let mut binom = 1.0;
            for k in 0..n {
                // coefficient of s^k in (s + 1)^n is C(n, k)
                comp[(n - 1, k)] = -binom;
                binom = binom * (n - k) as f64 / (k + 1) as f64;
            }
            out.push((format!("companion (s+1)^{n}"), comp));
        }
        // The companion matrix of −770.97 + 434.396 s^10, on which a QR without exceptional
        // shifts cycles.
        let mut m = DMatrix::zeros(10, 10);
        for i in 1..10 {
            m[(i, i - 1)] = 1.0;
        }
        m[(0, 9)] = 770.970_005_929_470_1 / 434.395_990_908_145_9;
        out.push(("companion of 434.396 s^10 − 770.97".into(), m));
        out.push(("2×2 nearly symmetric".into(), DMatrix::from_row_slice(2, 2, &[2.5000002, -1.4999999, -1.4999999, 2.4999998])));
        out.push(("2×2 with complex eigenvalues".into(), DMatrix::from_row_slice(2, 2, &[2.78, 12.89, -6.97, 3.15])));
        out
    }

    #[test]
    fn hard_matrices_decompose_or_fail_cleanly() {
        for (name, a) in hard_cases() {
            let s = real_schur("test", &a).unwrap_or_else(|e| panic!("{name}: {e}"));
            let n = a.nrows();
            let back = max_abs(&(&s.u * &s.t * s.u.transpose() - &a));
            assert!(back <= 1e3 * n as f64 * f64::EPSILON * max_abs(&a).max(1.0), "{name}: backward error {back:e}");
            assert_eq!(s.blocks.iter().map(|b| b.1).sum::<usize>(), n, "{name}");
        }
    }

    #[test]
    fn small_sylvester_matches_the_definition() {
        let tk = [[-1.0, 2.0], [-3.0, -1.5]];
        let tl = [[-2.0, 0.5], [-1.0, -0.25]];
        let r = [[1.0, -2.0], [0.5, 3.0]];
        for (p, q) in [(1, 1), (1, 2), (2, 1), (2, 2)] {
            let y = small_sylvester(&tk, p, &tl, q, &r).unwrap();
            for a in 0..p {
                for b in 0..q {
                    let mut lhs = 0.0;
                    for i in 0..p {
                        lhs += tk[i][a] * y[i][b];
                    }
                    for j in 0..q {
                        lhs += y[a][j] * tl[j][b];
                    }
                    assert!((lhs - r[a][b]).abs() < 1e-14, "{p}×{q}: {lhs} vs {}", r[a][b]);
                }
            }
        }
        // λ + μ = 0: singular.
        assert!(small_sylvester(&[[1.0, 0.0], [0.0, 0.0]], 1, &[[-1.0, 0.0], [0.0, 0.0]], 1, &r).is_none());
    }
}
