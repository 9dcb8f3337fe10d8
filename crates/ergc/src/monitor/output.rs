//! What `ergc monitor` (and the run report) shows: robustness, satisfaction, per-conjunct
//! results, witness times and requested robustness signals; and the JSON rule for ±∞.

use serde::ser::{Error as _, SerializeSeq};
use serde::{Serialize, Serializer};

use crate::check::typed::FormulaId;
use crate::span::Span;

/// Serialises a finite `f64` as a number and `±∞` as the strings `"inf"` / `"-inf"` (JSON has
/// no infinities, and serde_json would silently write `null`). NaN is an error.
///
/// Use as `#[serde(serialize_with = "serialize_f64_inf_as_string")]`.
pub fn serialize_f64_inf_as_string<S: Serializer>(value: &f64, serializer: S) -> Result<S::Ok, S::Error> {
    if value.is_finite() {
        serializer.serialize_f64(*value)
    } else if *value == f64::INFINITY {
        serializer.serialize_str("inf")
    } else if *value == f64::NEG_INFINITY {
        serializer.serialize_str("-inf")
    } else {
        Err(S::Error::custom("NaN cannot be serialised"))
    }
}

/// [`serialize_f64_inf_as_string`] for each element of a sequence.
pub fn serialize_f64s_inf_as_string<S: Serializer>(values: &[f64], serializer: S) -> Result<S::Ok, S::Error> {
    struct Element(f64);
    impl Serialize for Element {
        fn serialize<S: Serializer>(&self, serializer: S) -> Result<S::Ok, S::Error> {
            serialize_f64_inf_as_string(&self.0, serializer)
        }
    }
    let mut seq = serializer.serialize_seq(Some(values.len()))?;
    for &value in values {
        seq.serialize_element(&Element(value))?;
    }
    seq.end()
}

/// The result of monitoring a formula on a trace.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Evaluation {
    /// The time of the first sample, at which the formula is evaluated.
    pub start_time: f64,
    /// The number of samples in the trace.
    pub samples: usize,
    /// Robustness of the formula at `start_time` (±∞ possible, never NaN).
    #[serde(serialize_with = "serialize_f64_inf_as_string")]
    pub robustness: f64,
    /// Boolean satisfaction at `start_time` (decided even when `robustness` is exactly 0).
    pub satisfied: bool,
    /// The top-level conjuncts: each child if the root is an `And`, else the root alone.
    pub conjuncts: Vec<Conjunct>,
    /// The robustness signals asked for in [`EvalOptions::signals`], in that order.
    pub signals: Vec<NodeSignal>,
}

/// Which operator a top-level conjunct is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum ConjunctKind {
    /// `G[a,b] φ`.
    Always,
    /// `F[a,b] φ`.
    Eventually,
    /// `φ U[a,b] ψ`.
    Until,
    /// Anything else (a predicate, `!`, `|`, `->`, …).
    Other,
}

/// One top-level conjunct's result at the first sample.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Conjunct {
    /// Its node.
    pub node: FormulaId,
    /// Its source text.
    pub span: Span,
    /// Its operator.
    pub kind: ConjunctKind,
    /// Robustness at the first sample.
    #[serde(serialize_with = "serialize_f64_inf_as_string")]
    pub robustness: f64,
    /// Satisfaction at the first sample.
    pub satisfied: bool,
    /// For `F`: the first sample time in the window at which the body holds; for `U`: the first
    /// sample time in the window at which ψ holds with φ held from the first sample up to and
    /// including it. `None` if there is none (exactly when the conjunct is violated) and for
    /// other operators.
    pub witness_time: Option<f64>,
}

/// A node's robustness at every sample (`--signal`).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct NodeSignal {
    /// The node.
    pub node: FormulaId,
    /// Its source text.
    pub span: Span,
    /// Robustness at each sample of the trace.
    #[serde(serialize_with = "serialize_f64s_inf_as_string")]
    pub robustness: Vec<f64>,
    /// Satisfaction at each sample.
    pub satisfied: Vec<bool>,
}

/// What to compute besides the result at the first sample.
#[derive(Clone, Debug, Default, PartialEq, Eq, Serialize)]
pub struct EvalOptions {
    /// Nodes whose robustness signal (every sample) to return.
    pub signals: Vec<FormulaId>,
    /// The semantics to compute (ergc's by default).
    pub semantics: super::Semantics,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn infinities_serialise_as_strings() {
        let signal = NodeSignal {
            node: 0,
            span: Span::default(),
            robustness: vec![f64::INFINITY, -1.5, f64::NEG_INFINITY],
            satisfied: vec![true, false, false],
        };
        let json = serde_json::to_string(&signal).unwrap();
        assert!(json.contains(r#""robustness":["inf",-1.5,"-inf"]"#), "{json}");
        #[derive(Serialize)]
        struct One(#[serde(serialize_with = "serialize_f64_inf_as_string")] f64);
        assert_eq!(serde_json::to_string(&One(f64::NEG_INFINITY)).unwrap(), r#""-inf""#);
        assert_eq!(serde_json::to_string(&One(0.25)).unwrap(), "0.25");
        assert!(serde_json::to_string(&One(f64::NAN)).is_err());
    }
}

/// A robustness value for people: at most 6 decimals with trailing zeros dropped (the digits
/// beyond are the trace's own rounding noise, e.g. `1 − 0.66 = 0.33999999999999997`), `inf`
/// and `-inf` spelled out. Machine output (JSON, `--signal` CSV) keeps every digit.
pub fn human_f64(v: f64) -> String {
    if v.is_finite() {
        let s = format!("{v:.6}");
        let s = s.trim_end_matches('0').trim_end_matches('.');
        if s == "-0" {
            "0".to_string()
        } else {
            s.to_string()
        }
    } else if v > 0.0 {
        "inf".into()
    } else {
        "-inf".into()
    }
}

impl Evaluation {
    /// The monitor's text summary: the verdict, then one line per top-level conjunct (its source
    /// text from `source`, robustness, verdict and witness time).
    pub fn summary(&self, label: &str, source: &str) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let verdict = if self.satisfied { "satisfied" } else { "violated" };
        let _ = writeln!(s, "{label}: {verdict} (robustness {})", human_f64(self.robustness));
        for c in &self.conjuncts {
            let when = c.witness_time.map(|t| format!(", first at {} s", human_f64(t))).unwrap_or_default();
            let _ = writeln!(
                s,
                "  {:<40} {:>12}  {}{}",
                source.get(c.span.range()).unwrap_or(""),
                human_f64(c.robustness),
                if c.satisfied { "ok" } else { "VIOLATED" },
                when
            );
        }
        s
    }
}

#[cfg(test)]
mod human_tests {
    use super::human_f64;

    #[test]
    fn human_numbers_drop_noise_digits() {
        assert_eq!(human_f64(1.0 - 0.66), "0.34");
        assert_eq!(human_f64(2.5), "2.5");
        assert_eq!(human_f64(-1e-9), "0");
        assert_eq!(human_f64(-3.0), "-3");
        assert_eq!(human_f64(f64::INFINITY), "inf");
        assert_eq!(human_f64(f64::NEG_INFINITY), "-inf");
        assert_eq!(human_f64(0.1234567), "0.123457");
    }
}
