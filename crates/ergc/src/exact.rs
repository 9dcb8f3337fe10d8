//! Exact sums of products of doubles, rounded once: the value of an affine predicate
//! `Σ cᵢ·xᵢ + Σ wⱼ·|inner_j| + constant` without cancellation or intermediate overflow
//! (docs/semantics.md#space-robustness-donzémaler-discrete-time,
//! docs/reliability.md#distances-and-affine-predicates-without-cancellation-or-overflow).
//!
//! Every product is split exactly into `p + e` (`e = fma(a, b, −p)`), and every number is added
//! to a list of non-overlapping partial sums (Shewchuk 1997, the algorithm of Python's
//! `math.fsum`), whose sum is the exact sum of everything added; the result is that sum rounded
//! to nearest (ties to even). When a product or a partial sum overflows, the sum is computed
//! again with every product scaled by 2⁻⁶⁴ (exact for powers of two) and scaled back, and if
//! that overflows too (a product beyond 2¹⁰⁸⁸), with both factors scaled by 2⁻⁵⁵⁰; so a sum whose
//! terms exceed `f64::MAX` but whose value does not (`1e308 + 1e308 − 1e308 − 1e308`) is still
//! exact, and a value beyond `±f64::MAX` is `±∞` with its sign exact. Inexact cases: at scale 1,
//! a product below 2⁻⁹⁶⁹ in magnitude, whose error term may underflow (an absolute error under
//! 2⁻¹⁰⁷⁴); in a scaled retry, factors or products that underflow there — the value is then
//! kept only if it exceeds 2⁵³ times a bound on what was lost (so it is within an ulp), and is
//! otherwise NaN, "out of reach", which callers refuse with a diagnostic (E0609), never a
//! finite wrong value.

/// Partial sums held inline before spilling to the heap: a sum of n numbers holds at most n
/// partials, and predicates have a few terms.
const INLINE: usize = 32;

/// 2⁻⁶⁴: the scale of the first retry after an overflow.
const SCALE: f64 = f64::from_bits((1023 - 64) << 52);

/// 2⁻¹⁰⁷⁴, the smallest subnormal.
const TINY: f64 = f64::from_bits(1);

/// Below 2⁻⁹⁶⁹ a product's rounding error `fma(a, b, −p)` may underflow.
const ERROR_TERM_EXACT: f64 = f64::MIN_POSITIVE / f64::EPSILON;

/// 2⁻⁵⁵⁰: the last retry scales both factors of every product by it.
const DEEP: f64 = f64::from_bits((1023 - 550) << 52);

/// A running exact sum (see the module documentation).
#[derive(Clone, Debug)]
pub struct ExactSum {
    inline: [f64; INLINE],
    len: usize,
    spill: Vec<f64>,
    /// The factors the larger and the smaller factor of every product are multiplied by:
    /// `(1, 1)`, `(2⁻⁶⁴, 1)` in the retry, `(2⁻⁵⁵⁰, 2⁻⁵⁵⁰)` in the last one.
    scale: (f64, f64),
    overflow: bool,
    /// A bound on what scaling lost (factors or error terms that underflowed), in the sum's
    /// units; 0 at scale 1.
    lost: f64,
}

impl Default for ExactSum {
    fn default() -> Self {
        ExactSum::new()
    }
}

impl ExactSum {
    /// An empty sum (0).
    pub fn new() -> Self {
        ExactSum { inline: [0.0; INLINE], len: 0, spill: Vec::new(), scale: (1.0, 1.0), overflow: false, lost: 0.0 }
    }

    fn scaled(scale: (f64, f64)) -> Self {
        ExactSum { scale, ..ExactSum::new() }
    }

    /// An empty sum at this sum's scale: for an inner sum added back with [`ExactSum::add_abs`].
    pub fn nested(&self) -> Self {
        ExactSum::scaled(self.scale)
    }

    /// Whether an addition overflowed (the sum is then meaningless; [`dot`] retries scaled).
    pub fn overflowed(&self) -> bool {
        self.overflow
    }

    fn partials(&self) -> &[f64] {
        if self.spill.is_empty() {
            &self.inline[..self.len]
        } else {
            &self.spill
        }
    }

    /// Adds `x` exactly (non-finite `x`, or an overflowing partial, sets [`Self::overflowed`]).
    pub fn add(&mut self, x: f64) {
        if !x.is_finite() {
            self.overflow = true;
            return;
        }
        if !self.spill.is_empty() || self.len == INLINE {
            if self.spill.is_empty() {
                self.spill.extend_from_slice(&self.inline);
            }
            let mut partials = std::mem::take(&mut self.spill);
            let kept = grow(&mut partials, x, &mut self.overflow);
            partials.truncate(kept.0);
            partials.push(kept.1);
            self.spill = partials;
            return;
        }
        let mut x = x;
        let mut i = 0;
        for j in 0..self.len {
            let mut y = self.inline[j];
            if x.abs() < y.abs() {
                std::mem::swap(&mut x, &mut y);
            }
            let hi = x + y;
            if !hi.is_finite() {
                self.overflow = true;
                return;
            }
            let lo = y - (hi - x);
            if lo != 0.0 {
                self.inline[i] = lo;
                i += 1;
            }
            x = hi;
        }
        self.inline[i] = x;
        self.len = i + 1;
    }

    /// Adds `a · b` (times the scale) exactly: the product and its rounding error.
    pub fn add_product(&mut self, a: f64, b: f64) {
        let (a, b) = if self.scale != (1.0, 1.0) {
            // Scale the larger factor first: exact unless a factor falls below 2⁻¹⁰²².
            let (large, small) = if a.abs() >= b.abs() { (a, b) } else { (b, a) };
            let (l, s) = (large * self.scale.0, small * self.scale.1);
            // A factor that fell below the normal range lost up to 2⁻¹⁰⁷⁴ of itself.
            let lost = |before: f64, after: f64| before != 0.0 && after.abs() < f64::MIN_POSITIVE;
            if lost(large, l) || lost(small, s) {
                self.lost += (l.abs() + s.abs() + 1.0) * TINY;
            }
            (l, s)
        } else {
            (a, b)
        };
        let p = a * b;
        if !p.is_finite() {
            self.overflow = true;
            return;
        }
        if self.scale != (1.0, 1.0) && p.abs() < ERROR_TERM_EXACT && a != 0.0 && b != 0.0 {
            self.lost += TINY;
        }
        self.add(p);
        let e = a.mul_add(b, -p);
        if e != 0.0 {
            self.add(e);
        }
    }

    /// Adds `w · |s|` for another exact sum `s` (taken at the same scale): its sign is the sign
    /// of its largest partial, and each partial is multiplied exactly.
    pub fn add_abs(&mut self, w: f64, s: &ExactSum) {
        if s.overflow {
            self.overflow = true;
            return;
        }
        let partials = s.partials();
        let negative = partials.last().is_some_and(|&top| top < 0.0);
        let sign = if negative { -1.0 } else { 1.0 };
        // The partials of `s` already carry its scale; multiply by w without scaling again.
        let scale = std::mem::replace(&mut self.scale, (1.0, 1.0));
        for &x in partials {
            self.add_product(w, sign * x);
        }
        self.scale = scale;
    }

    /// The exact sum rounded to nearest, ties to even (NaN after an overflow).
    pub fn value(&self) -> f64 {
        if self.overflow {
            return f64::NAN;
        }
        round(self.partials())
    }
}

/// One step of the partials update on a heap list; returns (partials kept, the new top).
fn grow(partials: &mut [f64], x: f64, overflow: &mut bool) -> (usize, f64) {
    let mut x = x;
    let mut i = 0;
    for j in 0..partials.len() {
        let mut y = partials[j];
        if x.abs() < y.abs() {
            std::mem::swap(&mut x, &mut y);
        }
        let hi = x + y;
        if !hi.is_finite() {
            *overflow = true;
            return (partials.len(), 0.0);
        }
        let lo = y - (hi - x);
        if lo != 0.0 {
            partials[i] = lo;
            i += 1;
        }
        x = hi;
    }
    (i, x)
}

/// The correctly rounded sum of non-overlapping partials in increasing magnitude (CPython's
/// `math.fsum` finish, with its half-way correction).
fn round(partials: &[f64]) -> f64 {
    let Some((&top, rest)) = partials.split_last() else {
        return 0.0;
    };
    let mut hi = top;
    let mut lo = 0.0;
    let mut n = rest.len();
    while n > 0 {
        let x = hi;
        n -= 1;
        let y = partials[n];
        hi = x + y;
        let yr = hi - x;
        lo = y - yr;
        if lo != 0.0 {
            break;
        }
    }
    if n > 0 && ((lo < 0.0 && partials[n - 1] < 0.0) || (lo > 0.0 && partials[n - 1] > 0.0)) {
        let y = lo * 2.0;
        let x = hi + y;
        let yr = x - hi;
        if y == yr {
            hi = x;
        }
    }
    hi
}

/// Runs `fill` on a sum at scale 1 and, if it overflowed, again with every product scaled by
/// 2⁻⁶⁴ (exact): the exact value rounded once, `±∞` beyond `±f64::MAX`. If that overflows too
/// (a product beyond 2¹⁰⁸⁸), once more with both factors scaled by 2⁻⁵⁵⁰: a value beyond
/// `±f64::MAX` is then `±∞`, and one within range, which this scale no longer computes exactly
/// (the small terms underflow), is NaN: refused, never a finite wrong value.
pub fn with_retry(fill: impl Fn(&mut ExactSum)) -> f64 {
    let mut sum = ExactSum::new();
    fill(&mut sum);
    if !sum.overflowed() {
        return sum.value();
    }
    // Scaled: exact unless a factor or an error term underflowed; then the value is kept only
    // when it dwarfs what was lost (2⁵³ times: within an ulp), else it is out of reach (NaN).
    let within_reach = |sum: &ExactSum| {
        let v = sum.value();
        (sum.lost == 0.0 || v.abs() >= sum.lost * 9007199254740992.0).then_some(v)
    };
    let mut scaled = ExactSum::scaled((SCALE, 1.0));
    fill(&mut scaled);
    if !scaled.overflowed() {
        // × 2⁶⁴ in two exact steps (2³² each) so that only the final value can overflow.
        return within_reach(&scaled).map_or(f64::NAN, |v| v * 4_294_967_296.0 * 4_294_967_296.0);
    }
    let mut deep = ExactSum::scaled((DEEP, DEEP));
    fill(&mut deep);
    if deep.overflowed() {
        return f64::NAN;
    }
    within_reach(&deep).map_or(f64::NAN, |v| v / DEEP / DEEP)
}

/// `Σ aᵢ·bᵢ + constant` exactly, rounded once to nearest; `±∞` when the exact value is beyond
/// `±f64::MAX`, NaN when a product is beyond about 2¹⁰⁸⁸ or an input is not finite.
pub fn dot(terms: impl Iterator<Item = (f64, f64)> + Clone, constant: f64) -> f64 {
    with_retry(|sum| {
        for (a, b) in terms.clone() {
            sum.add_product(a, b);
        }
        sum.add_product(constant, 1.0);
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::check::typed::Affine;
    use proptest::prelude::*;

    fn affine(f: &Affine, x: &impl Fn(usize) -> f64) -> f64 {
        f.eval(x)
    }

    /// A number as an exact binary fraction `m · 2^e` with `m` an i128 and a common exponent:
    /// the sum of products of doubles of bounded exponent range, computed exactly in integers.
    fn exact(terms: &[(f64, f64)], constant: f64) -> (i128, i32) {
        // Every double here is k · 2^q with |k| < 2^20 and q in [−30, 10) (`small`): a product
        // is below 2^58 with its lowest bit at 2^−60 or above, so at the common exponent −64
        // each term is below 2^122 and nine of them fit an i128.
        let parts = |x: f64| -> (i128, i32) {
            if x == 0.0 {
                return (0, 0);
            }
            let bits = x.to_bits();
            let exponent = ((bits >> 52) & 0x7ff) as i32;
            let mantissa = (bits & ((1u64 << 52) - 1)) | (1u64 << 52);
            let sign = if x < 0.0 { -1 } else { 1 };
            let zeros = mantissa.trailing_zeros();
            (sign * (mantissa >> zeros) as i128, exponent - 1075 + zeros as i32)
        };
        let mut acc = 0i128;
        let base = -64;
        let mut add = |m: i128, e: i32| {
            assert!(e >= base, "exponent {e}");
            acc += m << (e - base);
        };
        for &(a, b) in terms {
            let (ma, ea) = parts(a);
            let (mb, eb) = parts(b);
            add(ma * mb, ea + eb);
        }
        let (mc, ec) = parts(constant);
        add(mc, ec);
        (acc, base)
    }

    /// A double `k · 2^q`, |k| < 2^20, q in [−30, 10): products stay within i128 at exponent −64.
    fn small() -> impl Strategy<Value = f64> {
        (-(1i64 << 20)..(1i64 << 20), -30i32..10).prop_map(|(k, q)| k as f64 * 2f64.powi(q))
    }

    #[test]
    fn huge_terms_that_cancel_are_exact() {
        assert_eq!(dot([(1.0, 1e308), (1.0, 1e308), (-1.0, 1e308), (-1.0, 1e308)].into_iter(), 0.0), 0.0);
        assert_eq!(dot([(2.0, 1e308), (-1.0, 1e308)].into_iter(), -1e308), 0.0);
        assert_eq!(dot([(1.0, 1e16), (1.0, 1.0), (-1.0, 1e16)].into_iter(), 0.0), 1.0);
        assert_eq!(dot([(0.1, 3.0)].into_iter(), -0.3), 0.1f64.mul_add(3.0, -0.3));
        assert_eq!(dot([(1e300, 1e300)].into_iter(), 0.0), f64::INFINITY);
        assert_eq!(dot([(1e300, 1e300), (-1e300, 1e300)].into_iter(), 0.0), 0.0);
        assert!(dot([(1e300, 1e300), (1e300, 1e300)].into_iter(), 0.0).is_infinite());
        // Beyond the retry's range: ±∞ when the value is, else refused (NaN), never a finite
        // wrong value; one product is fma's correctly rounded value either way.
        assert_eq!(dot([(1e308, 1e308), (-1e308, 1e308)].into_iter(), 0.0), 0.0);
        assert_eq!(dot([(1e308, 1e308), (-1e308, 1e308), (3.0, 1e270)].into_iter(), 0.0), 3.0 * 1e270);
        // The products cancel and a small term underflows at the scale that holds them.
        assert!(dot([(1e300, 1e300), (-1e300, 1e300)].into_iter(), 1e-300).is_nan());
        assert_eq!(dot([(1e308, 1e308), (1.0, -1e308)].into_iter(), 0.0), f64::INFINITY);
        assert_eq!(dot([(-1e300, 1e300)].into_iter(), 5.0), 1e300f64.mul_add(-1e300, 5.0));
        assert_eq!((DEEP, SCALE, TINY), (2f64.powi(-550), 2f64.powi(-64), 2f64.powi(-1074)));
        assert!(dot([(1.0, f64::NAN)].into_iter(), 0.0).is_nan());
        // |a| + |b| − |c| − |c| with every cell 1e308: exactly 0 (left to right: +∞).
        let abs = |signal: usize, weight: f64| (Affine::linear(vec![(signal, 1.0)], 0.0), weight);
        let f = Affine { terms: vec![], abs: vec![abs(0, 1.0), abs(1, 1.0), abs(2, -1.0), abs(2, -1.0)], constant: 0.0 };
        assert_eq!(affine(&f, &|_| 1e308), 0.0);
        assert_eq!(affine(&f, &|s| [1e308, -1e308, 1e308][s]), 0.0);
        // a + b − c − c: exactly 0 (left to right: NaN).
        let g = Affine::linear(vec![(0, 1.0), (1, 1.0), (2, -2.0)], 0.0);
        assert_eq!(affine(&g, &|_| 1e308), 0.0);
    }

    #[test]
    fn many_partials_spill_to_the_heap_exactly() {
        // 2^k for k = 0, 60, 120, …: every partial is kept; the sum of them and their negatives is 0.
        let mut sum = ExactSum::new();
        for k in 0..40 {
            sum.add(2f64.powi(k * 25 - 500));
        }
        for k in 0..40 {
            sum.add(-(2f64.powi(k * 25 - 500)));
        }
        assert_eq!(sum.value(), 0.0);
        sum.add(3.0);
        assert_eq!(sum.value(), 3.0);
    }

    proptest! {
        /// The result is the exact sum (computed in i128 on inputs of bounded exponent range),
        /// rounded to nearest: it equals the double nearest the exact value, so its sign and
        /// every digit are right, where the left-to-right sum is wrong under cancellation.
        #[test]
        fn dot_is_the_exact_sum_rounded_once(terms in prop::collection::vec((small(), small()), 0..8), constant in small()) {
            let (m, e) = exact(&terms, constant);
            let got = dot(terms.iter().copied(), constant);
            // m · 2^e as a double, rounded once: i128 → f64 rounds to nearest even, and the
            // power of two is exact.
            let expected = m as f64 * 2f64.powi(e);
            prop_assert_eq!(got, expected, "{:?} + {}", terms, constant);
        }

        /// Scaled by 2^k up to the edge of the range: the same digits (the overflow retry).
        #[test]
        fn dot_scales_exactly_to_the_edge_of_the_range(terms in prop::collection::vec((small(), small()), 1..6), k in 900i32..994) {
            let s = 2f64.powi(k);
            let base = dot(terms.iter().copied(), 0.0);
            let scaled = dot(terms.iter().map(|&(a, b)| (a * s, b)), 0.0);
            let expected = base * s;
            prop_assert_eq!(scaled, expected, "{:e} vs {:e}", scaled, expected);
        }
    }
}
