//! The smooth minimum, in all its forms: value, softmax weights, gradient, Hessian, weight
//! derivatives and Taylor jets. Every barrier that combines several pieces by a smooth minimum —
//! a state formula's atoms (`compile::StateFunction`), the ERG's task barrier, the HOCBF's task
//! jet, the tuner's Hessians and sensitivities — calls this module (docs/method.md#funnel-construction).
//!
//! For values `b_1 … b_n` and a sharpness `η > 0`,
//!
//! ```text
//! smin_η(b) = −(1/η) ln Σ_j exp(−η b_j)
//!           = m − (1/η) ln S,   m = min_j b_j,   S = Σ_j exp(−η (b_j − m)) ∈ [1, n],
//! ```
//!
//! the second form being the one computed: every exponent is ≤ 0, so nothing overflows whatever
//! the spread of the values or the size of η, and `ln S ∈ [0, ln n]` gives the bound
//!
//! ```text
//! min_j b_j − ln(n)/η  ≤  smin_η(b)  ≤  min_j b_j          (see [`gap`]).
//! ```
//!
//! The weights are the softmax of `−η b`, `w_j = exp(−η (b_j − m)) / S` (`Σ_j w_j = 1`), and for
//! `b_j` depending on x,
//!
//! ```text
//! ∇smin   = Σ_j w_j ∇b_j
//! ∇²smin  = Σ_j w_j (∇²b_j − η ∇b_j ∇b_jᵀ) + η ∇smin ∇sminᵀ
//! ∂w_j    = −η w_j (∂b_j − ∂smin).
//! ```
//!
//! With one value, `smin = b_1` exactly (`S = 1`, `w_1 = 1`). With no value, or when every value
//! is +∞, `smin = +∞` and every weight is 0 (nothing constrains).

use crate::jet::Jet;

/// The smooth minimum of a set of values, kept as `m = min_j b_j` and `S = Σ_j exp(−η (b_j − m))`
/// so that its value, weights and derivatives all follow one rule (the module's formulas).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SmoothMin {
    /// `m = min_j b_j` (+∞ for no value).
    pub min: f64,
    /// `S = Σ_j exp(−η (b_j − m))`, in `[1, n]` when `m` is finite.
    pub sum: f64,
    /// The sharpness η > 0.
    pub eta: f64,
}

impl SmoothMin {
    /// `m` and `S` of `values` (two passes over the iterator).
    pub fn of<I>(values: I, eta: f64) -> SmoothMin
    where
        I: IntoIterator<Item = f64>,
        I::IntoIter: Clone,
    {
        let it = values.into_iter();
        let min = it.clone().fold(f64::INFINITY, f64::min);
        let sum = if min == f64::INFINITY { 0.0 } else { it.map(|b| (-eta * (b - min)).exp()).sum() };
        SmoothMin { min, sum, eta }
    }

    /// [`SmoothMin::of`] over the values `b_j` where `mask[j]` holds, with each exponential
    /// computed once: `weights[j] = e_j = exp(−η (b_j − m))` ([`SmoothMin::exp_weight`]'s value,
    /// bit for bit) and 0 where the mask is false. `m`, `S` are the same numbers as `of`'s (the
    /// sum is taken in the same order). The three slices have one length.
    pub fn of_masked(values: &[f64], mask: &[bool], eta: f64, weights: &mut [f64]) -> SmoothMin {
        debug_assert!(values.len() == mask.len() && values.len() == weights.len());
        let min = values.iter().zip(mask).filter(|(_, m)| **m).fold(f64::INFINITY, |a, (b, _)| a.min(*b));
        weights.iter_mut().for_each(|w| *w = 0.0);
        SmoothMin::each_weight(values, mask, min, eta, |j, e| weights[j] = e)
    }

    /// The smooth minimum of the values `b_j` where `mask[j]` holds, given their minimum `min`
    /// (a caller that computed the values has it for free), calling `f(j, e_j)` with each
    /// unnormalised weight `e_j = exp(−η (b_j − m))` in index order as it is computed — one pass,
    /// one exponential per value, for callers that accumulate `Σ e_j v_j` and divide by
    /// [`SmoothMin::sum`] once. The same `m`, `S` and `e_j` as [`SmoothMin::of`] and
    /// [`SmoothMin::exp_weight`], bit for bit; with `min = +∞` (no value) `f` is not called.
    pub fn each_weight(values: &[f64], mask: &[bool], min: f64, eta: f64, mut f: impl FnMut(usize, f64)) -> SmoothMin {
        let mut sum = 0.0;
        if min != f64::INFINITY {
            for (j, (b, m)) in values.iter().zip(mask).enumerate() {
                if *m {
                    let e = (-eta * (b - min)).exp();
                    sum += e;
                    f(j, e);
                }
            }
        }
        SmoothMin { min, sum, eta }
    }

    /// `smin_η(b) = m − ln(S)/η` (+∞ for no value or all values +∞).
    pub fn value(&self) -> f64 {
        if self.min == f64::INFINITY {
            return f64::INFINITY;
        }
        self.min - self.sum.ln() / self.eta
    }

    /// The weight `w = exp(−η (b − m)) / S` of a value `b` of the set (0 when `m` = +∞).
    pub fn weight(&self, b: f64) -> f64 {
        if self.min == f64::INFINITY {
            return 0.0;
        }
        self.exp_weight(b) / self.sum
    }

    /// The unnormalised weight `e = exp(−η (b − m)) ∈ (0, 1]` (so `w = e / S`), for callers
    /// that accumulate `Σ e_j v_j` and divide by [`SmoothMin::sum`] once; 0 when `m` = +∞.
    pub fn exp_weight(&self, b: f64) -> f64 {
        if self.min == f64::INFINITY {
            return 0.0;
        }
        (-self.eta * (b - self.min)).exp()
    }

    /// `∂w = −η w (∂b − ∂smin)`: the change of a weight `w` when its value changes by `db` and the
    /// smooth minimum by `dsmin`.
    pub fn weight_derivative(&self, w: f64, db: f64, dsmin: f64) -> f64 {
        -self.eta * w * (db - dsmin)
    }

    /// Adds `w ∇b` into `grad` (the gradient's term of one value; `w` from [`Self::weight`]).
    pub fn add_gradient(w: f64, grad_b: &[f64], grad: &mut [f64]) {
        for (g, d) in grad.iter_mut().zip(grad_b) {
            *g += w * d;
        }
    }

    /// Adds `w (∇²b − η ∇b ∇bᵀ)` into `hess` (row-major `p × p`, `p = grad_b.len()`): the Hessian's
    /// term of one value. Finish with [`Self::finish_hessian`] once every term is in.
    pub fn add_hessian(&self, w: f64, grad_b: &[f64], hess_b: &[f64], hess: &mut [f64]) {
        let p = grad_b.len();
        for i in 0..p {
            for j in 0..p {
                hess[i * p + j] += w * (hess_b[i * p + j] - self.eta * grad_b[i] * grad_b[j]);
            }
        }
    }

    /// Adds `η ∇smin ∇sminᵀ` into `hess` (`p = grad.len()`, `grad` the finished gradient).
    pub fn finish_hessian(&self, grad: &[f64], hess: &mut [f64]) {
        let p = grad.len();
        for i in 0..p {
            for j in 0..p {
                hess[i * p + j] += self.eta * grad[i] * grad[j];
            }
        }
    }
}

/// `smin_η(values)` (see the module's formula).
pub fn smooth_min(values: &[f64], eta: f64) -> f64 {
    SmoothMin::of(values.iter().copied(), eta).value()
}

/// The largest gap between the minimum and the smooth minimum of `n` values,
/// `min b − smin_η(b) ≤ ln(n)/η` (0 for n ≤ 1).
pub fn gap(n: usize, eta: f64) -> f64 {
    (n.max(1) as f64).ln() / eta
}

/// The smooth minimum of Taylor jets `a_j(τ)`: `−(1/η) ln Σ_j exp(−η (a_j − m))` with
/// `m = min_j a_j(0)`, by exact truncated series arithmetic (exp, ln), plus m; one jet is itself;
/// None for no jet. Its constant term is `smin_η(a(0))` up to rounding.
pub fn jet(jets: &[Jet], eta: f64) -> Option<Jet> {
    let first = jets.first()?;
    if jets.len() == 1 {
        return Some(*first);
    }
    let m = jets.iter().map(|j| j.c[0]).fold(f64::INFINITY, f64::min);
    let d = first.d;
    let mut sum = Jet::constant(0.0, d);
    for j in jets {
        let shifted = j.add_scaled(&Jet::constant(m, d), -1.0).scale(-eta);
        sum = sum.add_scaled(&shifted.exp(), 1.0);
    }
    let mut out = sum.ln().scale(-1.0 / eta);
    out.c[0] += m;
    Some(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Test barriers `b_j(x) = c_j + a_jᵀx + ½ xᵀ Q_j x` with a diagonal-plus-coupling Q_j, and
    /// their exact gradient and Hessian.
    #[derive(Clone, Debug)]
    struct Quad {
        c: f64,
        a: [f64; 2],
        q: [f64; 3],
    }

    impl Quad {
        fn value(&self, x: &[f64; 2]) -> f64 {
            let [q11, q12, q22] = self.q;
            self.c + self.a[0] * x[0] + self.a[1] * x[1] + 0.5 * (q11 * x[0] * x[0] + 2.0 * q12 * x[0] * x[1] + q22 * x[1] * x[1])
        }
        fn grad(&self, x: &[f64; 2]) -> [f64; 2] {
            let [q11, q12, q22] = self.q;
            [self.a[0] + q11 * x[0] + q12 * x[1], self.a[1] + q12 * x[0] + q22 * x[1]]
        }
        fn hess(&self) -> [f64; 4] {
            let [q11, q12, q22] = self.q;
            [q11, q12, q12, q22]
        }
    }

    fn quad() -> impl Strategy<Value = Quad> {
        (-3.0..3.0f64, prop::array::uniform2(-2.0..2.0f64), prop::array::uniform3(-1.0..1.0f64)).prop_map(|(c, a, q)| Quad { c, a, q })
    }

    fn smin_at(qs: &[Quad], x: &[f64; 2], eta: f64) -> f64 {
        SmoothMin::of(qs.iter().map(|q| q.value(x)), eta).value()
    }

    /// Gradient and Hessian by the module's streaming rule.
    fn derivatives(qs: &[Quad], x: &[f64; 2], eta: f64) -> (f64, [f64; 2], [f64; 4]) {
        let s = SmoothMin::of(qs.iter().map(|q| q.value(x)), eta);
        let mut grad = [0.0; 2];
        let mut hess = [0.0; 4];
        for q in qs {
            let w = s.weight(q.value(x));
            SmoothMin::add_gradient(w, &q.grad(x), &mut grad);
            s.add_hessian(w, &q.grad(x), &q.hess(), &mut hess);
        }
        s.finish_hessian(&grad, &mut hess);
        (s.value(), grad, hess)
    }

    proptest! {
        #[test]
        fn gradient_and_hessian_match_finite_differences(
            qs in prop::collection::vec(quad(), 1..6),
            x in prop::array::uniform2(-1.5..1.5f64),
            eta in 0.5..8.0f64,
        ) {
            let (_, grad, hess) = derivatives(&qs, &x, eta);
            let eps = 1e-5;
            for j in 0..2 {
                let (mut a, mut b) = (x, x);
                a[j] += eps;
                b[j] -= eps;
                let fd = (smin_at(&qs, &a, eta) - smin_at(&qs, &b, eta)) / (2.0 * eps);
                prop_assert!((grad[j] - fd).abs() < 1e-6 * (1.0 + fd.abs()), "grad {j}: {} vs {fd}", grad[j]);
                let (ga, gb) = (derivatives(&qs, &a, eta).1, derivatives(&qs, &b, eta).1);
                for i in 0..2 {
                    let fd = (ga[i] - gb[i]) / (2.0 * eps);
                    prop_assert!((hess[i * 2 + j] - fd).abs() < 1e-5 * (1.0 + fd.abs()), "hess ({i},{j}): {} vs {fd}", hess[i * 2 + j]);
                }
            }
            prop_assert!((hess[1] - hess[2]).abs() < 1e-12 * (1.0 + hess[1].abs()));
        }

        #[test]
        fn bounded_by_min_and_min_minus_gap(
            values in prop::collection::vec(-1e3..1e3f64, 1..20),
            eta in 1e-3..1e3f64,
        ) {
            let s = SmoothMin::of(values.iter().copied(), eta);
            let m = values.iter().copied().fold(f64::INFINITY, f64::min);
            let v = s.value();
            let slack = 4.0 * f64::EPSILON * (1.0 + m.abs() + gap(values.len(), eta));
            prop_assert!(v <= m + slack, "{v} > min {m}");
            prop_assert!(v >= m - gap(values.len(), eta) - slack, "{v} below min − ln(n)/η");
            let total: f64 = values.iter().map(|b| s.weight(*b)).sum();
            prop_assert!((total - 1.0).abs() < 1e-12, "weights sum to {total}");
            prop_assert!(values.iter().all(|b| (0.0..=1.0).contains(&s.weight(*b))));
        }

        #[test]
        fn no_overflow_at_extreme_values_and_sharpness(
            values in prop::collection::vec(-1e300..1e300f64, 1..8),
            eta in prop::sample::select(vec![1e-300, 1e-3, 1.0, 1e3, 1e300]),
        ) {
            let s = SmoothMin::of(values.iter().copied(), eta);
            let m = values.iter().copied().fold(f64::INFINITY, f64::min);
            prop_assert!(s.sum >= 1.0 && s.sum <= values.len() as f64);
            let v = s.value();
            prop_assert!(v.is_finite() || (eta < 1e-200 && v == f64::NEG_INFINITY), "smin = {v} (η = {eta})");
            prop_assert!(v <= m);
            prop_assert!(values.iter().all(|b| s.weight(*b).is_finite()));
        }

        #[test]
        fn jet_matches_value_and_time_differences(
            cs in prop::collection::vec(prop::array::uniform3(-2.0..2.0f64), 1..5),
            eta in 0.5..6.0f64,
        ) {
            // a_j(τ) = c0 + c1 τ + c2 τ², as jets of degree 2.
            let jets: Vec<Jet> = cs.iter().map(|c| {
                let mut j = Jet::constant(c[0], 2);
                j.c[1] = c[1];
                j.c[2] = c[2];
                j
            }).collect();
            let at = |tau: f64| smooth_min(&cs.iter().map(|c| c[0] + c[1] * tau + c[2] * tau * tau).collect::<Vec<_>>(), eta);
            let out = jet(&jets, eta).unwrap();
            prop_assert!((out.c[0] - at(0.0)).abs() < 1e-12 * (1.0 + at(0.0).abs()));
            let eps = 1e-4;
            let d1 = (at(eps) - at(-eps)) / (2.0 * eps);
            let d2 = (at(eps) - 2.0 * at(0.0) + at(-eps)) / (eps * eps);
            prop_assert!((out.c[1] - d1).abs() < 1e-6 * (1.0 + d1.abs()), "{} vs {d1}", out.c[1]);
            prop_assert!((2.0 * out.c[2] - d2).abs() < 1e-3 * (1.0 + d2.abs()), "{} vs {d2}", 2.0 * out.c[2]);
        }

        #[test]
        fn weight_derivative_matches_differences(
            values in prop::collection::vec(-2.0..2.0f64, 2..6),
            dirs in prop::collection::vec(-1.0..1.0f64, 6),
            eta in 0.5..6.0f64,
        ) {
            // b_j(s) = b_j + s d_j: ∂b_j = d_j, ∂smin = Σ w_j d_j.
            let s = SmoothMin::of(values.iter().copied(), eta);
            let dsmin: f64 = values.iter().zip(&dirs).map(|(b, d)| s.weight(*b) * d).sum();
            let eps = 1e-6;
            let at = |e: f64| {
                let moved: Vec<f64> = values.iter().zip(&dirs).map(|(b, d)| b + e * d).collect();
                let sm = SmoothMin::of(moved.iter().copied(), eta);
                moved.iter().map(|b| sm.weight(*b)).collect::<Vec<_>>()
            };
            let (wa, wb) = (at(eps), at(-eps));
            for (j, b) in values.iter().enumerate() {
                let fd = (wa[j] - wb[j]) / (2.0 * eps);
                let dw = s.weight_derivative(s.weight(*b), dirs[j], dsmin);
                prop_assert!((dw - fd).abs() < 1e-6, "w_{j}: {dw} vs {fd}");
            }
        }
    }

    #[test]
    fn masked_weights_are_of_and_exp_weight_bit_for_bit() {
        let values = [0.3, -1.2, f64::INFINITY, 2.5, -0.7, 40.0];
        let masks = [[true; 6], [false, true, false, true, true, false], [false; 6], [false, false, true, false, false, false]];
        for mask in masks {
            for eta in [0.5, 1.0, 37.0] {
                let mut w = [f64::NAN; 6];
                let m = SmoothMin::of_masked(&values, &mask, eta, &mut w);
                let reference = SmoothMin::of(values.iter().zip(&mask).filter(|(_, k)| **k).map(|(b, _)| *b), eta);
                assert_eq!((m.min.to_bits(), m.sum.to_bits()), (reference.min.to_bits(), reference.sum.to_bits()), "{mask:?} {eta}");
                for j in 0..6 {
                    let e = if mask[j] { reference.exp_weight(values[j]) } else { 0.0 };
                    assert_eq!(w[j].to_bits(), e.to_bits(), "{mask:?} {eta} {j}");
                }
            }
        }
    }

    #[test]
    fn one_value_is_itself_and_none_is_infinite() {
        for b in [-3.25, 0.0, 7.5e10] {
            assert_eq!(smooth_min(&[b], 4.0), b);
            assert_eq!(SmoothMin::of([b], 4.0).weight(b), 1.0);
        }
        assert_eq!(smooth_min(&[], 4.0), f64::INFINITY);
        let all_inf = SmoothMin::of([f64::INFINITY, f64::INFINITY], 4.0);
        assert_eq!(all_inf.value(), f64::INFINITY);
        assert_eq!(all_inf.weight(f64::INFINITY), 0.0);
        // An infinite value among finite ones takes no weight.
        let s = SmoothMin::of([1.0, f64::INFINITY], 4.0);
        assert_eq!(s.value(), 1.0);
        assert_eq!(s.weight(f64::INFINITY), 0.0);
        assert_eq!(gap(1, 2.0), 0.0);
        assert_eq!(gap(4, 2.0), 4f64.ln() / 2.0);
        assert!(jet(&[], 1.0).is_none());
    }
}
