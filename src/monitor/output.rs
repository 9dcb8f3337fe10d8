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
