//! Robustness values packed with their Boolean verdict, as totally ordered integers.
//!
//! The monitor computes space robustness and Boolean satisfaction in one pass by storing every
//! value as an [`Key`]: the bits of an `f64` mapped so that integer order is the IEEE 754 total
//! order (`−∞ < … < −0 < +0 < … < +∞`). The sign of the value *is* the verdict:
//!
//! * a value is satisfied iff its sign bit is clear (`key ≥ 0`), so `ρ > 0` is satisfied,
//!   `ρ < 0` is not, and a robustness of exactly zero is `+0` (satisfied) or `−0` (violated);
//! * negation of the value is bitwise NOT of the key (`key(−x) = !key(x)`), which also flips the
//!   verdict;
//! * `min`/`max` of keys are the real min/max of the robustness *and* the Boolean and/or of the
//!   verdicts, because `+0` and `−0` are ordered (`−0 < +0`).
//!
//! So the Donzé–Maler robustness computed over keys carries the exact Boolean semantics along:
//! the leaves choose the sign of zero (`e > c` gives `−0` at `e = c`, `e >= c` gives `+0`), and
//! every operator (¬, ∧, ∨, →, G, F, U) is built from min, max and negation only. NaN never
//! enters (leaves reject it), so the order is total.

/// A robustness value with its verdict in the sign (see the module documentation).
pub(crate) type Key = i64;

/// Maps an `f64` (not NaN) to its key; integer order of keys is the IEEE total order.
#[inline(always)]
pub(crate) const fn to_key(x: f64) -> Key {
    let bits = x.to_bits() as i64;
    bits ^ ((((bits >> 63) as u64) >> 1) as i64)
}

/// The inverse of [`to_key`].
#[inline(always)]
pub(crate) const fn from_key(key: Key) -> f64 {
    let bits = key ^ ((((key >> 63) as u64) >> 1) as i64);
    f64::from_bits(bits as u64)
}

/// `+∞`: the value of `true` and of `G` over an empty window (satisfied).
pub(crate) const TOP: Key = to_key(f64::INFINITY);
/// `−∞`: the value of `false` and of `F`/`U` over an empty window (violated).
pub(crate) const BOTTOM: Key = to_key(f64::NEG_INFINITY);

/// The key of a predicate's robustness `rho` (not NaN), with the verdict at `rho == 0` given
/// by `zero_satisfies` (non-strict comparisons and `in(R)` are closed, strict ones and `out(R)`
/// open).
#[inline(always)]
pub(crate) fn leaf_key(rho: f64, zero_satisfies: bool) -> Key {
    let zero = if zero_satisfies { to_key(0.0) } else { to_key(-0.0) };
    // Select rather than branch: predicates on data near a threshold hit zero unpredictably.
    if rho == 0.0 {
        zero
    } else {
        to_key(rho)
    }
}

/// Whether a key's verdict is "satisfied".
#[inline(always)]
pub(crate) const fn is_satisfied(key: Key) -> bool {
    key >= 0
}

/// The robustness of a key as a plain number (`−0` reported as `0`).
#[inline(always)]
pub(crate) fn robustness(key: Key) -> f64 {
    from_key(key) + 0.0
}

/// Negation: robustness `−ρ`, verdict flipped.
#[inline(always)]
pub(crate) const fn negate(key: Key) -> Key {
    !key
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_follow_the_total_order_and_negation_is_not() {
        let xs = [f64::NEG_INFINITY, -1e300, -1.0, -f64::MIN_POSITIVE, -0.0, 0.0, f64::MIN_POSITIVE, 0.5, 1.0, f64::INFINITY];
        for w in xs.windows(2) {
            assert!(to_key(w[0]) < to_key(w[1]), "{} < {}", w[0], w[1]);
        }
        for &x in &xs {
            assert_eq!(from_key(to_key(x)).to_bits(), x.to_bits());
            assert_eq!(negate(to_key(x)), to_key(-x));
            assert_eq!(is_satisfied(to_key(x)), !x.is_sign_negative());
        }
        assert_eq!(TOP, to_key(f64::INFINITY));
        assert_eq!(BOTTOM, negate(TOP));
        assert_eq!(robustness(to_key(-0.0)).to_bits(), 0.0f64.to_bits());
        assert!(is_satisfied(leaf_key(0.0, true)));
        assert!(!is_satisfied(leaf_key(0.0, false)));
        assert!(!is_satisfied(leaf_key(-0.0, false)));
        assert!(is_satisfied(leaf_key(-0.0, true)));
    }
}
