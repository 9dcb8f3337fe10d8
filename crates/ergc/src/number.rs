//! How numbers leave the program: the one rule for text, CSV and JSON.
//!
//! Finite numbers are written as numbers. The three non-finite values are spelled `nan`, `inf`
//! and `-inf`: as bare words in text and CSV, as the strings `"nan"`, `"inf"`, `"-inf"` in JSON
//! (JSON has no such numbers, and `serde_json` would silently write `null`). Every output of
//! ergc — `report.json`, `compare.json`, `ergc monitor --format json`, `ergc compile --emit
//! json`, `trace.csv`, `vehicle.csv`, `sweep.csv`, `tune.csv` and the text summaries — goes
//! through this module, so the rule holds everywhere.
//!
//! Very large and very small magnitudes are written in scientific notation (`1e154`,
//! `2.5e-9`), never as a 150–300-digit decimal: see [`needs_exponent`].

use std::fmt;

use serde::ser::SerializeSeq;
use serde::{Serialize, Serializer};

/// The spelling of a non-finite `v` (`"nan"`, `"inf"`, `"-inf"`), `None` when `v` is finite.
pub fn non_finite(v: f64) -> Option<&'static str> {
    if v.is_finite() {
        None
    } else if v.is_nan() {
        Some("nan")
    } else if v > 0.0 {
        Some("inf")
    } else {
        Some("-inf")
    }
}

/// Whether a finite `v` is written in scientific notation: `|v| ≥ 10¹⁶` (beyond the integers an
/// `f64` holds exactly, where a decimal would print digits that are not there), or
/// `0 < |v| < 10⁻⁷` (a decimal would be mostly leading zeros).
pub fn needs_exponent(v: f64) -> bool {
    let a = v.abs();
    v.is_finite() && (a >= 1e16 || (a != 0.0 && a < 1e-7))
}

/// `v` rounded to `digits` decimals after the point (half away from zero), with −0 written as
/// 0 (for stable summaries). Never overflows: a `v` so large that `v·10^digits` would not be
/// finite has no digits after the point to round (every f64 ≥ 2⁵² is an integer) and is `v`.
pub fn round(v: f64, digits: i32) -> f64 {
    let k = 10f64.powi(digits);
    let scaled = v * k;
    if !scaled.is_finite() {
        return if v == 0.0 { 0.0 } else { v };
    }
    let r = scaled.round() / k;
    if r == 0.0 {
        0.0
    } else {
        r
    }
}

/// A number as machine text (CSV cells, `--signal` rows): Rust's shortest round-trip form when
/// finite (so reading it back gives the same `f64`) — in scientific notation (`{:e}`, also
/// shortest round-trip) when [`needs_exponent`] — else [`non_finite`]'s spelling. −0 is
/// written `0` (it reads back equal). Honours width and alignment (`{:>8}`).
#[derive(Clone, Copy, Debug)]
pub struct Plain(pub f64);

impl fmt::Display for Plain {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        // `+ 0.0` turns −0 into 0 and leaves every other value as it is.
        let v = self.0 + 0.0;
        match non_finite(v) {
            Some(word) => f.pad(word),
            None if needs_exponent(v) => f.pad(&format!("{v:e}")),
            None if f.width().is_some() => f.pad(&v.to_string()),
            None => write!(f, "{v}"),
        }
    }
}

/// A number with exactly `digits` decimals (`{:.digits}`) when finite — for `|v| ≥ 10⁹` (a
/// diverged run), `digits` decimals of scientific notation instead (`{:.digits$e}`) — else [`non_finite`]'s spelling;
/// honours width and alignment. With `rounded`, the value is first [`round`]ed (so
/// −0.0004 prints as `0.000`, not `-0.000`).
#[derive(Clone, Copy, Debug)]
pub struct Fixed {
    /// The value.
    pub value: f64,
    /// Decimals after the point.
    pub digits: usize,
    /// Whether to [`round`] first.
    pub rounded: bool,
}

/// `v` with `digits` decimals: [`Fixed`] without rounding first (`{:.3}` for finite numbers).
pub fn fixed(v: f64, digits: usize) -> Fixed {
    Fixed { value: v, digits, rounded: false }
}

/// `v` [`round`]ed to `digits` decimals and written with exactly that many.
pub fn rounded(v: f64, digits: usize) -> Fixed {
    Fixed { value: v, digits, rounded: true }
}

impl fmt::Display for Fixed {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let text = match non_finite(self.value) {
            Some(word) => return f.pad(word),
            // A magnitude of 1e9 or more (a diverged run) in scientific notation, not as a
            // hundred-digit decimal.
            None if self.value.abs() >= 1e9 => format!("{:.*e}", self.digits, self.value),
            None if self.rounded => format!("{:.*}", self.digits, round(self.value, self.digits as i32)),
            None => format!("{:.*}", self.digits, self.value),
        };
        f.pad(&text)
    }
}

/// `v` in scientific notation with `digits` decimals (`{:.digits$e}`, e.g. `2.4e-13`) when
/// finite, else [`non_finite`]'s spelling.
pub fn scientific(v: f64, digits: usize) -> String {
    match non_finite(v) {
        Some(word) => word.into(),
        None => format!("{v:.digits$e}"),
    }
}

/// A number for people: at most 6 decimals with trailing zeros dropped (the digits beyond are
/// a trace's own rounding noise, e.g. `1 − 0.66 = 0.33999999999999997` prints as `0.34`), −0 as
/// `0`, non-finite values spelled as [`non_finite`] says; for `|v| ≥ 10¹⁶`, 6 significant
/// decimals of scientific notation, trailing zeros dropped (`1e154`, `2.5e300`). Machine output
/// keeps every digit ([`Plain`]).
pub fn human(v: f64) -> String {
    if let Some(word) = non_finite(v) {
        return word.into();
    }
    if v.abs() >= 1e16 {
        let s = format!("{v:.6e}");
        let (mantissa, exponent) = s.split_once('e').unwrap_or((&s, "0"));
        let mantissa = mantissa.trim_end_matches('0').trim_end_matches('.');
        return format!("{mantissa}e{exponent}");
    }
    let s = format!("{v:.6}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".to_string()
    } else {
        s.to_string()
    }
}

/// `serde` helpers for JSON (and YAML): a finite `f64` as a number, a non-finite one as the
/// string [`non_finite`] gives. Use as `#[serde(serialize_with = "crate::number::json::f64")]`.
pub mod json {
    use super::*;

    /// One `f64` (−0 as 0).
    pub fn f64<S: Serializer>(v: &f64, s: S) -> Result<S::Ok, S::Error> {
        match non_finite(*v) {
            Some(word) => s.serialize_str(word),
            None => s.serialize_f64(*v + 0.0),
        }
    }

    /// An optional `f64`: `None` is `null` (an absent value, not a number).
    pub fn opt_f64<S: Serializer>(v: &Option<f64>, s: S) -> Result<S::Ok, S::Error> {
        match v {
            Some(x) => f64(x, s),
            None => s.serialize_none(),
        }
    }

    /// A sequence of `f64`s.
    pub fn f64s<S: Serializer>(values: &[f64], s: S) -> Result<S::Ok, S::Error> {
        let mut seq = s.serialize_seq(Some(values.len()))?;
        for v in values {
            seq.serialize_element(&Json(*v))?;
        }
        seq.end()
    }

    /// An `f64` that serialises by the rule (for building values by hand).
    #[derive(Clone, Copy, Debug, PartialEq)]
    pub struct Json(pub f64);

    impl Serialize for Json {
        fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            f64(&self.0, s)
        }
    }
}

#[cfg(test)]
mod tests {
    #[test]
    fn no_negative_zero_leaves_the_program() {
        assert_eq!(Plain(-0.0).to_string(), "0");
        assert_eq!(format!("{:>4}", Plain(-0.0)), "   0");
        assert_eq!(Plain(-1e-300).to_string(), "-1e-300");
        assert_eq!(serde_json::to_string(&json::Json(-0.0)).unwrap(), "0.0");
    }

    #[test]
    fn round_never_overflows() {
        assert_eq!(round(1.7e308, 4), 1.7e308);
        assert_eq!(round(-1.7e308, 4), -1.7e308);
        assert_eq!(round(0.123456, 4), 0.1235);
        assert_eq!(round(-0.00001, 3).to_bits(), 0.0f64.to_bits());
        assert!(round(f64::NAN, 2).is_nan() && round(f64::INFINITY, 2) == f64::INFINITY);
    }

    use super::*;

    #[test]
    fn one_rule_for_non_finite_numbers() {
        for (v, word) in [(f64::NAN, "nan"), (f64::INFINITY, "inf"), (f64::NEG_INFINITY, "-inf")] {
            assert_eq!(Plain(v).to_string(), word);
            assert_eq!(fixed(v, 3).to_string(), word);
            assert_eq!(rounded(v, 3).to_string(), word);
            assert_eq!(human(v), word);
            assert_eq!(scientific(v, 1), word);
            assert_eq!(serde_json::to_string(&json::Json(v)).unwrap(), format!("\"{word}\""));
        }
        let all = serde_json::to_string(&SeqOf(vec![f64::INFINITY, -1.5, f64::NAN])).unwrap();
        assert_eq!(all, r#"["inf",-1.5,"nan"]"#);
    }

    struct SeqOf(Vec<f64>);
    impl Serialize for SeqOf {
        fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
            json::f64s(&self.0, s)
        }
    }

    #[test]
    fn finite_numbers_keep_their_usual_forms() {
        assert_eq!(Plain(0.1 + 0.2).to_string(), "0.30000000000000004");
        assert_eq!(Plain(2.0).to_string(), "2");
        assert_eq!(format!("{:>6}", Plain(2.5)), "   2.5");
        assert_eq!(format!("{:>6}", Plain(f64::NAN)), "   nan");
        assert_eq!(fixed(-0.0004, 3).to_string(), "-0.000");
        assert_eq!(rounded(-0.0004, 3).to_string(), "0.000");
        assert_eq!(format!("{:>8}", rounded(1.23456, 2)), "    1.23");
        assert_eq!(human(1.0 - 0.66), "0.34");
        assert_eq!(human(-1e-9), "0");
        assert_eq!(human(0.1234567), "0.123457");
        assert_eq!(serde_json::to_string(&json::Json(0.25)).unwrap(), "0.25");
        assert_eq!(round(-0.0001, 3), 0.0);
        assert_eq!(scientific(2.4e-13, 1), "2.4e-13");
    }

    #[test]
    fn huge_and_tiny_numbers_are_written_with_an_exponent() {
        // 1e154 − 1 as the geometry computes it: never a 155-digit decimal.
        let deep = 1.0000000000000002e154;
        assert_eq!(human(deep), "1e154");
        assert_eq!(human(-2.5e300), "-2.5e300");
        assert_eq!(human(f64::MAX), "1.797693e308");
        assert_eq!(human(1e15), "1000000000000000");
        assert_eq!(Plain(deep).to_string(), "1.0000000000000002e154");
        assert_eq!(Plain(deep).to_string().parse::<f64>().unwrap(), deep);
        assert_eq!(Plain(f64::MAX).to_string().parse::<f64>().unwrap(), f64::MAX);
        assert_eq!(Plain(1e-300).to_string(), "1e-300");
        assert_eq!(Plain(-3e-8).to_string(), "-3e-8");
        assert_eq!(Plain(1e-7).to_string(), "0.0000001");
        assert_eq!(Plain(0.0).to_string(), "0");
        assert_eq!(format!("{:>8}", Plain(1e20)), "    1e20");
        assert_eq!(fixed(1e300, 3).to_string(), "1.000e300");
        assert_eq!(rounded(-1e17, 2).to_string(), "-1.00e17");
        // The switch to scientific notation is at 10⁹, as the doc says.
        assert_eq!(fixed(999_999_999.0, 1).to_string(), "999999999.0");
        assert_eq!(fixed(1e9, 1).to_string(), "1.0e9");
        for v in [1e16, 1.5e200, -7e-12, 4.9e-324] {
            assert!(Plain(v).to_string().len() < 30, "{}", Plain(v));
            assert_eq!(Plain(v).to_string().parse::<f64>().unwrap(), v);
        }
    }
}
