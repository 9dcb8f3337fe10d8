//! Truncated Taylor series ("jets") of order at most [`MAX_ORDER`]: the arithmetic the HOCBF
//! baseline differentiates its barriers with (`compile::hocbf`, `sim::hocbf`) and the smooth
//! minimum's jet (`smooth::jet`). A leaf: it uses nothing else of the crate
//! (docs/ARCHITECTURE.md#module-layering).

// Coefficient recurrences index several jets at once (`c[j]`, `c[k - j]`).
#![allow(clippy::needless_range_loop)]

/// Largest supported relative degree: the HOCBF's largest chain order, which the checker
/// accepts for an `integrator_chain` baseline (`check::plants`).
pub const MAX_ORDER: usize = 8;
const JET: usize = MAX_ORDER + 1;

/// A truncated Taylor series `Σ_{k ≤ d} c_k τ^k` (d ≤ [`MAX_ORDER`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Jet {
    /// Coefficients; entries above `d` are zero.
    pub c: [f64; JET],
    /// Degree.
    pub d: usize,
}

impl Jet {
    /// The constant `v`.
    pub fn constant(v: f64, d: usize) -> Jet {
        let mut c = [0.0; JET];
        c[0] = v;
        Jet { c, d }
    }

    /// `self + k·other`.
    pub fn add_scaled(mut self, other: &Jet, k: f64) -> Jet {
        for i in 0..=self.d {
            self.c[i] += k * other.c[i];
        }
        self
    }

    /// `k·self`.
    pub fn scale(mut self, k: f64) -> Jet {
        for i in 0..=self.d {
            self.c[i] *= k;
        }
        self
    }

    /// The product (Cauchy product, truncated).
    pub fn mul(&self, o: &Jet) -> Jet {
        let mut out = Jet::constant(0.0, self.d);
        for k in 0..=self.d {
            out.c[k] = (0..=k).map(|j| self.c[j] * o.c[k - j]).sum();
        }
        out
    }

    /// exp: `e₀ = exp(a₀)`, `e_k = (1/k) Σ_{j=1}^{k} j a_j e_{k−j}`.
    pub fn exp(&self) -> Jet {
        let mut e = Jet::constant(self.c[0].exp(), self.d);
        for k in 1..=self.d {
            e.c[k] = (1..=k).map(|j| j as f64 * self.c[j] * e.c[k - j]).sum::<f64>() / k as f64;
        }
        e
    }

    /// ln (a₀ > 0): `l_k = (a_k − (1/k) Σ_{j=1}^{k−1} j l_j a_{k−j}) / a₀`.
    pub fn ln(&self) -> Jet {
        let mut l = Jet::constant(self.c[0].ln(), self.d);
        for k in 1..=self.d {
            let s: f64 = (1..k).map(|j| j as f64 * l.c[j] * self.c[k - j]).sum();
            l.c[k] = (self.c[k] - s / k as f64) / self.c[0];
        }
        l
    }

    /// sqrt (a₀ > 0): `s_k = (a_k − Σ_{j=1}^{k−1} s_j s_{k−j}) / (2 s₀)`.
    pub fn sqrt(&self) -> Jet {
        let mut s = Jet::constant(self.c[0].sqrt(), self.d);
        for k in 1..=self.d {
            let sum: f64 = (1..k).map(|j| s.c[j] * s.c[k - j]).sum();
            s.c[k] = (self.c[k] - sum) / (2.0 * s.c[0]);
        }
        s
    }

    /// The derivatives `f^{(k)}(0) = k! c_k`, k = 0..=d, into `out`.
    pub fn derivatives(&self, out: &mut [f64]) {
        let mut fact = 1.0;
        for k in 0..=self.d {
            if k > 0 {
                fact *= k as f64;
            }
            out[k] = fact * self.c[k];
        }
    }
}
