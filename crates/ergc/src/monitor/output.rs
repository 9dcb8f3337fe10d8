//! What `ergc monitor` (and the run report) shows: robustness, satisfaction, per-conjunct
//! results, witness times and requested robustness signals. Numbers follow [`crate::number`].

use serde::Serialize;

use crate::check::typed::FormulaId;
use crate::span::Span;

/// The result of monitoring a formula on a trace.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Evaluation {
    /// The time of the first sample, at which the formula is evaluated.
    pub start_time: f64,
    /// The number of samples in the trace.
    pub samples: usize,
    /// Robustness of the formula at `start_time` (±∞ possible, never NaN).
    #[serde(serialize_with = "crate::number::json::f64")]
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
    #[serde(serialize_with = "crate::number::json::f64")]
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
    #[serde(serialize_with = "crate::number::json::f64s")]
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

impl Evaluation {
    /// The monitor's text summary: the verdict, then one line per top-level conjunct (its source
    /// text from `source`, robustness, verdict and witness time).
    pub fn summary(&self, label: &str, source: &str) -> String {
        use std::fmt::Write;
        let mut s = String::new();
        let verdict = if self.satisfied { "satisfied" } else { "violated" };
        let _ = writeln!(s, "{label}: {verdict} (robustness {})", crate::number::human(self.robustness));
        for c in &self.conjuncts {
            let when = c.witness_time.map(|t| format!(", first at {} s", crate::number::human(t))).unwrap_or_default();
            let _ = writeln!(
                s,
                "  {:<40} {:>12}  {}{}",
                source.get(c.span.range()).unwrap_or(""),
                crate::number::human(c.robustness),
                if c.satisfied { "ok" } else { "VIOLATED" },
                when
            );
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn infinities_serialise_as_strings() {
        let signal = NodeSignal {
            node: 0,
            span: Span::default(),
            robustness: vec![f64::INFINITY, -1.5, f64::NEG_INFINITY, f64::NAN],
            satisfied: vec![true, false, false, false],
        };
        let json = serde_json::to_string(&signal).unwrap();
        assert!(json.contains(r#""robustness":["inf",-1.5,"-inf","nan"]"#), "{json}");
    }
}
