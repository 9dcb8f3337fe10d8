//! What the random-mission property tests share: a seeded generator of numbers.

use rand_chacha::ChaCha8Rng;
use rand_core::{Rng, SeedableRng};

/// Uniform numbers from a seeded ChaCha8 stream (reproducible across platforms).
pub struct Gen(pub ChaCha8Rng);

impl Gen {
    /// The stream of `seed`.
    pub fn seeded(seed: u64) -> Gen {
        Gen(ChaCha8Rng::seed_from_u64(seed))
    }
    /// Uniform in [0, 1) with 53 random bits.
    pub fn unit(&mut self) -> f64 {
        (self.0.next_u64() >> 11) as f64 / (1u64 << 53) as f64
    }
    /// Uniform in [lo, hi).
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
    /// Uniform in 0..n.
    pub fn pick(&mut self, n: usize) -> usize {
        (self.unit() * n as f64) as usize % n
    }
}
