//! Numbers, tuples, matrices and `{ key = value }` blocks: evaluating what settings say.

use std::collections::HashMap;

use super::error::{CheckError, Sort};
use super::typed::Matrix;
use crate::span::Span;
use crate::syntax::ast::{ArithOp, Block, Entry, Expr, Value};

/// Evaluates number expressions against the evaluated `param`s.
pub(crate) struct Numbers<'a> {
    /// Param values by name.
    pub params: &'a HashMap<String, f64>,
    /// Names that exist but are not numbers (signals, regions, lets), with their sort and span.
    pub others: &'a HashMap<String, (Sort, Span)>,
}

impl Numbers<'_> {
    /// The value of `e`, or the problems that prevent it (unknown names, non-finite results).
    pub fn eval(&self, e: &Expr, problems: &mut Vec<CheckError>) -> Option<f64> {
        let v = match e {
            Expr::Number(v, _) => *v,
            Expr::Name(id) => {
                if let Some(v) = self.params.get(&id.name) {
                    *v
                } else if let Some((sort, declared)) = self.others.get(&id.name) {
                    if *sort == Sort::Param {
                        // A param whose own value failed: that error is reported already.
                        return None;
                    }
                    problems.push(CheckError::WrongSort {
                        span: id.span,
                        name: id.name.clone(),
                        expected: Sort::Param,
                        found: *sort,
                        declared: *declared,
                    });
                    return None;
                } else {
                    let candidates = did_you_mean(&id.name, self.params.keys().map(String::as_str));
                    problems.push(CheckError::UnknownName { span: id.span, name: id.name.clone(), expected: Sort::Param, candidates });
                    return None;
                }
            }
            Expr::Neg(inner, _) => -self.eval(inner, problems)?,
            Expr::Call { name, arg, .. } => {
                let v = self.eval(arg, problems);
                if !known_function(name, problems) {
                    return None;
                }
                v?.abs()
            }
            Expr::Paren(inner, _) => self.eval(inner, problems)?,
            Expr::Chain { first, rest, .. } => {
                let mut acc = self.eval(first, problems);
                for (op, operand) in rest {
                    let rhs = self.eval(operand, problems);
                    acc = match (acc, rhs) {
                        (Some(a), Some(b)) => Some(apply(*op, a, b)),
                        _ => None,
                    };
                }
                acc?
            }
        };
        if v.is_finite() {
            Some(v)
        } else {
            problems.push(CheckError::NonFinite { span: e.span() });
            None
        }
    }
}

/// Whether an expression may call `name` (only `abs`); otherwise reports it (an unknown word of
/// kind "function", with `abs` as the candidate) and returns `false`.
pub(crate) fn known_function(name: &crate::syntax::ast::Ident, problems: &mut Vec<CheckError>) -> bool {
    if name.name == "abs" {
        return true;
    }
    problems.push(CheckError::UnknownWord {
        span: name.span,
        word: name.name.clone(),
        what: "function".into(),
        candidates: vec!["abs".into()],
    });
    false
}

/// `a op b`.
pub(crate) fn apply(op: ArithOp, a: f64, b: f64) -> f64 {
    match op {
        ArithOp::Add => a + b,
        ArithOp::Sub => a - b,
        ArithOp::Mul => a * b,
        ArithOp::Div => a / b,
    }
}

/// Names within a small edit distance of `name`, closest first (then alphabetical).
pub(crate) fn did_you_mean<'a>(name: &str, known: impl Iterator<Item = &'a str>) -> Vec<String> {
    let limit = (name.chars().count() / 3).max(1);
    let mut scored: Vec<(usize, &str)> = known
        .filter_map(|k| {
            let d = edit_distance(name, k);
            (d <= limit && d > 0).then_some((d, k))
        })
        .collect();
    scored.sort();
    scored.dedup();
    scored.into_iter().take(3).map(|(_, k)| k.to_string()).collect()
}

/// Edit distance between two strings, by characters: insertions, deletions, substitutions and
/// swaps of two adjacent characters (`gaol` → `goal`) each cost 1 — the optimal string
/// alignment distance (`strsim::osa_distance`), so `ca` → `abc` is 3, not 2.
pub(crate) fn edit_distance(a: &str, b: &str) -> usize {
    strsim::osa_distance(a, b)
}

/// A short description of a value's shape, for "found …".
pub(crate) fn describe(v: &Value) -> String {
    match v {
        Value::Expr(Expr::Name(id)) => format!("the word `{}`", id.name),
        Value::Expr(_) => "a number".into(),
        Value::Time(b) => format!("a time in {}", b.unit.map_or("s", |u| u.as_str())),
        Value::Tuple(items, _) => format!("a tuple of {}", items.len()),
        Value::List(items, _) => format!("a list of {}", items.len()),
        Value::Block(_) => "a block".into(),
        Value::Call(c) => format!("`{}(…)`", c.name.name),
    }
}

/// Reads typed values out of a block, remembering which keys were used.
pub(crate) struct Entries<'b> {
    block: &'b Block,
    /// The block's name for messages (`plant double_integrator`, `governor`).
    name: String,
    used: Vec<bool>,
    /// Keys [`Entries::require`] found missing (reported as E0207 at once).
    missing: Vec<String>,
}

impl<'b> Entries<'b> {
    /// Starts reading `block`; reports keys written twice.
    pub fn new(block: &'b Block, name: impl Into<String>, problems: &mut Vec<CheckError>) -> Self {
        let mut first: HashMap<&str, Span> = HashMap::new();
        for e in &block.entries {
            if let Some(prev) = first.get(e.key.name.as_str()) {
                problems.push(CheckError::DuplicateKey { span: e.key.span, key: e.key.name.clone(), first: *prev });
            } else {
                first.insert(&e.key.name, e.key.span);
            }
        }
        Entries { block, name: name.into(), used: vec![false; block.entries.len()], missing: Vec::new() }
    }

    /// The entry for `key`, if written; marks it used.
    pub fn get(&mut self, key: &str) -> Option<&'b Entry> {
        let i = self.block.entries.iter().position(|e| e.key.name == key)?;
        self.used[i] = true;
        Some(&self.block.entries[i])
    }

    /// The entry for `key`, or a [`CheckError::MissingKey`].
    pub fn require(&mut self, key: &str, problems: &mut Vec<CheckError>) -> Option<&'b Entry> {
        let e = self.get(key);
        if e.is_none() {
            problems.push(CheckError::MissingKey { span: self.block.span, key: key.into(), block: self.name.clone() });
            self.missing.push(key.into());
        }
        e
    }

    /// Reports every key not read, with the closest allowed keys. A misspelling of a required
    /// key (`kpp` for a missing `kp`: the unknown key's single closest candidate) is one error,
    /// E0206 with the suggestion, not that and E0207 "needs `kp`" besides.
    pub fn finish(mut self, allowed: &[&str], problems: &mut Vec<CheckError>) {
        for (e, used) in self.block.entries.iter().zip(&self.used) {
            if !used && !allowed.contains(&e.key.name.as_str()) {
                let mut candidates = did_you_mean(&e.key.name, allowed.iter().copied());
                let closest_unique = candidates.len() == 1
                    || (candidates.len() > 1 && edit_distance(&e.key.name, &candidates[0]) < edit_distance(&e.key.name, &candidates[1]));
                if closest_unique {
                    if let Some(i) = self.missing.iter().position(|m| *m == candidates[0]) {
                        let key = self.missing.remove(i);
                        let span = self.block.span;
                        problems.retain(|p| !matches!(p, CheckError::MissingKey { span: s, key: k, .. } if *s == span && *k == key));
                    }
                }
                if candidates.is_empty() {
                    candidates = allowed.iter().map(|s| s.to_string()).collect();
                }
                problems.push(CheckError::UnknownKey { span: e.key.span, key: e.key.name.clone(), block: self.name.clone(), candidates });
            }
        }
    }
}

/// Typed readers for values; each reports what is wrong and returns `None` on failure.
impl Numbers<'_> {
    /// A single number.
    pub fn number(&self, v: &Value, problems: &mut Vec<CheckError>) -> Option<f64> {
        match v {
            Value::Expr(e) => self.eval(e, problems),
            Value::Time(b) => {
                problems.push(CheckError::WrongValue {
                    span: b.span,
                    expected: "a number without a unit (units go on times: `dt`, `horizon` and interval bounds)".into(),
                    found: describe(v),
                });
                None
            }
            other => {
                problems.push(CheckError::WrongValue { span: other.span(), expected: "a number".into(), found: describe(other) });
                None
            }
        }
    }

    /// A time in seconds: a number (seconds) or a number with a unit (`10ms` is 0.01), as on
    /// interval bounds.
    pub fn time(&self, v: &Value, problems: &mut Vec<CheckError>) -> Option<f64> {
        match v {
            Value::Time(b) => Some(self.eval(&b.value, problems)? * b.unit.map_or(1.0, |u| u.seconds())),
            other => self.number(other, problems),
        }
    }

    /// A number that must be a whole number ≥ 0.
    pub fn integer(&self, v: &Value, problems: &mut Vec<CheckError>) -> Option<usize> {
        let x = self.number(v, problems)?;
        if x >= 0.0 && x.fract() == 0.0 && x <= 1e9 {
            Some(x as usize)
        } else {
            problems.push(CheckError::WrongValue { span: v.span(), expected: "a whole number".into(), found: format!("{x}") });
            None
        }
    }

    /// A tuple (or list) of numbers, of length `len` when given. A bare number is a 1-tuple.
    pub fn numbers(&self, v: &Value, len: Option<usize>, problems: &mut Vec<CheckError>) -> Option<Vec<f64>> {
        let items: Vec<&Value> = match v {
            Value::Tuple(items, _) | Value::List(items, _) => items.iter().collect(),
            Value::Expr(_) if len == Some(1) => vec![v],
            other => {
                let expected = match len {
                    Some(n) => format!("a tuple of {n} numbers"),
                    None => "a tuple of numbers".into(),
                };
                problems.push(CheckError::WrongValue { span: other.span(), expected, found: describe(other) });
                return None;
            }
        };
        if let Some(n) = len {
            if items.len() != n {
                problems.push(CheckError::WrongValue {
                    span: v.span(),
                    expected: format!("a tuple of {n} numbers"),
                    found: format!("{} numbers", items.len()),
                });
                return None;
            }
        }
        let mut out = Vec::with_capacity(items.len());
        let mut ok = true;
        for item in items {
            match self.number(item, problems) {
                Some(x) => out.push(x),
                None => ok = false,
            }
        }
        ok.then_some(out)
    }

    /// A matrix written as a list of rows `[[…], […]]`.
    pub fn matrix(&self, v: &Value, problems: &mut Vec<CheckError>) -> Option<Matrix> {
        let Value::List(rows, span) = v else {
            problems.push(CheckError::WrongValue { span: v.span(), expected: "a matrix `[[…], …]`".into(), found: describe(v) });
            return None;
        };
        let mut data = Vec::new();
        let mut cols = None;
        let mut ok = true;
        for row in rows {
            let Some(r) = self.numbers(row, None, problems) else {
                ok = false;
                continue;
            };
            match cols {
                None => cols = Some(r.len()),
                Some(c) if c != r.len() => {
                    problems.push(CheckError::WrongValue {
                        span: row.span(),
                        expected: format!("a row of {c} numbers"),
                        found: format!("{} numbers", r.len()),
                    });
                    ok = false;
                }
                _ => {}
            }
            data.extend(r);
        }
        let cols = cols.unwrap_or(0);
        if rows.is_empty() || cols == 0 {
            problems.push(CheckError::WrongValue { span: *span, expected: "a non-empty matrix".into(), found: "an empty list".into() });
            return None;
        }
        ok.then_some(Matrix { rows: rows.len(), cols, data })
    }

    /// A bare word such as `exact`, checked against `allowed`.
    pub fn word(&self, v: &Value, what: &str, allowed: &[&str], problems: &mut Vec<CheckError>) -> Option<String> {
        let Value::Expr(Expr::Name(id)) = v else {
            problems.push(CheckError::WrongValue {
                span: v.span(),
                expected: format!("a {what}: {}", allowed.join(", ")),
                found: describe(v),
            });
            return None;
        };
        if allowed.contains(&id.name.as_str()) {
            Some(id.name.clone())
        } else {
            problems.push(CheckError::UnknownWord {
                span: id.span,
                word: id.name.clone(),
                what: what.into(),
                candidates: ranked(&id.name, allowed),
            });
            None
        }
    }
}

/// `allowed`, closest to `word` first.
pub(crate) fn ranked(word: &str, allowed: &[&str]) -> Vec<String> {
    let mut v: Vec<(usize, &str)> = allowed.iter().map(|a| (edit_distance(word, a), *a)).collect();
    v.sort();
    v.into_iter().map(|(_, a)| a.to_string()).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn edit_distances() {
        assert_eq!(edit_distance("goal1", "goal2"), 1);
        assert_eq!(edit_distance("", "abc"), 3);
        assert_eq!(edit_distance("kitten", "sitting"), 3);
        assert_eq!(edit_distance("gaol", "goal"), 1);
        assert_eq!(edit_distance("ab", "ba"), 1);
        assert_eq!(edit_distance("ca", "abc"), 3);
        assert_eq!(did_you_mean("gaol", ["goal", "arena"].into_iter()), vec!["goal"]);
        assert_eq!(did_you_mean("goall", ["goal1", "goal2", "arena"].into_iter()), vec!["goal1", "goal2"]);
    }
}
