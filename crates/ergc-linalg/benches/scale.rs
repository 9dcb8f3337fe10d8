//! How the solvers behind `ergc check` and `ergc compile` scale with the number of states n:
//! the Lyapunov equation (Bartels–Stewart), the CARE (sign iteration + Newton–Kleinman), the
//! controllability staircase and the spectrum, on random stable systems with two inputs
//! (seeded, so every run solves the same systems). Target: every solve at n = 200 under 1 s on
//! one core of the shared 2-core machine (the Kronecker Lyapunov solve took 33 s in `ergc check`
//! at n = 60 and could not allocate its 12.8 GB system at n = 200). Run with
//! `cargo bench -p ergc-linalg --bench scale`; measured figures are in docs/reliability.md.

use divan::{black_box, Bencher};
use ergc_linalg::{care, controllability_rank, eigenvalues, lyapunov, spectral_abscissa};
use nalgebra::DMatrix;
use rand_chacha::ChaCha8Rng;
use rand_core::{Rng, SeedableRng};

fn main() {
    divan::main();
}

const SIZES: [usize; 4] = [20, 60, 100, 200];

/// Entries uniform in `[-1, 1)`.
fn random(rng: &mut ChaCha8Rng, rows: usize, cols: usize) -> DMatrix<f64> {
    DMatrix::from_fn(rows, cols, |_, _| (rng.next_u64() >> 11) as f64 / (1u64 << 52) as f64 - 1.0)
}

/// A random `(A, B)` with `A` shifted to spectral abscissa −0.5, and two inputs.
fn system(n: usize) -> (DMatrix<f64>, DMatrix<f64>) {
    let mut rng = ChaCha8Rng::seed_from_u64(n as u64);
    let m = random(&mut rng, n, n);
    let alpha = spectral_abscissa(&m).map(|e| e.0).unwrap_or(0.0);
    let a = &m - DMatrix::identity(n, n) * (alpha + 0.5);
    (a, random(&mut rng, n, 2))
}

#[divan::bench(args = SIZES, sample_count = 5, sample_size = 1)]
fn lyapunov_solve(b: Bencher, n: usize) {
    let (a, _) = system(n);
    let q = DMatrix::identity(n, n);
    b.bench(|| lyapunov(black_box(&a), black_box(&q)));
}

#[divan::bench(args = SIZES, sample_count = 5, sample_size = 1)]
fn care_solve(b: Bencher, n: usize) {
    let (a, bm) = system(n);
    let (q, r) = (DMatrix::identity(n, n), DMatrix::identity(2, 2));
    b.bench(|| care(black_box(&a), black_box(&bm), &q, &r));
}

#[divan::bench(args = SIZES, sample_count = 5, sample_size = 1)]
fn controllability(b: Bencher, n: usize) {
    let (a, bm) = system(n);
    b.bench(|| controllability_rank(black_box(&a), black_box(&bm)));
}

#[divan::bench(args = SIZES, sample_count = 5, sample_size = 1)]
fn spectrum(b: Bencher, n: usize) {
    let (a, _) = system(n);
    b.bench(|| eigenvalues(black_box(&a)));
}
