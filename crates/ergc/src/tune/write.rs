//! `ergc tune --write FILE`: the mission's own source with the tuned gains written in.
//!
//! The gains are written where the file sets them (the plant's `kp`, `kd`, an element of
//! `gains = (…)` or of `K = [[…], …]`); a gain the file leaves at its default is added to the
//! plant block. Nothing else of the text changes before the formatter (`ergc fmt`) lays the
//! result out, so comments are kept. The result is checked before it is returned: parsed and
//! checked again, its tuned parameters must equal the given values bit for bit.

use crate::check::{self, CheckOptions};
use crate::diagnostics::{Code, Diagnostic};
use crate::span::{FileId, Span};
use crate::syntax;
use crate::syntax::ast::{ItemKind, Value};

use super::Parameters;

/// `source` with each parameter `names[i]` (as [`Parameters::names`] spells them) set to
/// `values[i]`, formatted. Errors (E0427): the file does not parse, has no plant block, writes a
/// gain in a shape the name does not index (a `K` that is not a list of rows), a value is not
/// finite, or the rewritten file does not give back exactly `values`.
pub fn with_gains(file: FileId, source: &str, names: &[String], values: &[f64]) -> Result<String, Diagnostic> {
    let fail = |why: String| Diagnostic::error(Code::E0427, format!("the tuned gains cannot be written into the file: {why}"));
    let ast = syntax::parse(file, source).map_err(|e| fail(format!("the file does not parse ({e:?})")))?;
    let Some(body) = ast.items.iter().find_map(|i| match &i.kind {
        ItemKind::Plant { body, .. } => Some(body),
        _ => None,
    }) else {
        return Err(fail("it has no `plant` block".into()));
    };
    // (span to replace, text); an empty span is an insertion.
    let mut edits: Vec<(Span, String)> = Vec::new();
    let mut added: Vec<String> = Vec::new();
    for (name, &v) in names.iter().zip(values) {
        if !v.is_finite() {
            return Err(fail(format!("`{name}` = {v} is not a finite number")));
        }
        let literal = format!("{v:?}");
        let (key, path) = split(name).ok_or_else(|| fail(format!("`{name}` is not a gain name")))?;
        match body.entries.iter().rev().find(|e| e.key.name == key) {
            Some(entry) => {
                let mut value = &entry.value;
                for &i in &path {
                    value = match value {
                        Value::Tuple(items, _) | Value::List(items, _) => {
                            items.get(i).ok_or_else(|| fail(format!("`{key}` has no element {i} for `{name}`")))?
                        }
                        _ => return Err(fail(format!("`{key}` is not written element by element, so `{name}` has no place in it"))),
                    };
                }
                edits.push((value.span(), literal));
            }
            None if path.is_empty() => added.push(format!("{key} = {literal}")),
            None => return Err(fail(format!("the plant block does not write `{key}`"))),
        }
    }
    if !added.is_empty() {
        // Before the closing brace, after a separating comma when the block has entries.
        let close = body.span.end as usize - 1;
        let sep = if body.entries.is_empty() { " " } else { ", " };
        edits.push((Span::new(file, close, close), format!("{sep}{} ", added.join(", "))));
    }
    edits.sort_by_key(|(s, _)| std::cmp::Reverse(s.start));
    let mut text = source.to_string();
    for (span, literal) in &edits {
        text.replace_range(span.start as usize..span.end as usize, literal);
    }
    let text = crate::fmt::format(file, &text).map_err(|e| fail(format!("the rewritten file does not parse ({e:?})")))?;
    // The guarantee: the new file's tuned parameters are exactly `values`.
    let reparsed = syntax::parse(file, &text).map_err(|e| fail(format!("the rewritten file does not parse ({e:?})")))?;
    let checked = check::check(&reparsed, &CheckOptions::default());
    let mission = checked.mission.ok_or_else(|| fail("the rewritten file does not check".into()))?;
    let params = Parameters::of(&mission).map_err(|e| fail(format!("the rewritten file's gains cannot be read back ({e})")))?;
    for (name, &v) in names.iter().zip(values) {
        let got = params.names.iter().position(|n| n == name).map(|i| params.values[i]);
        if got.map(f64::to_bits) != Some(v.to_bits()) {
            return Err(fail(format!("`{name}` reads back as {got:?}, not {v:?}")));
        }
    }
    Ok(text)
}

/// `kp` → (`kp`, []); `gains[2]` → (`gains`, [2]); `K[1,3]` → (`K`, [1, 3]).
fn split(name: &str) -> Option<(&str, Vec<usize>)> {
    let Some((key, rest)) = name.split_once('[') else {
        return Some((name, vec![]));
    };
    let inner = rest.strip_suffix(']')?;
    let path = inner.split(',').map(|s| s.trim().parse().ok()).collect::<Option<Vec<usize>>>()?;
    Some((key, path))
}

#[cfg(test)]
mod tests {
    use super::*;

    const DI: &str = "// a mission\nplant double_integrator {\n    kp = -6.0 // stiff\n    kd = -4\n    start = (0, 0)\n}\nregion goal = circle((3, 0), 0.5)\nspec F[5, 10] in(goal)\n";

    #[test]
    fn writes_kp_kd_keeping_comments() {
        let out = with_gains(0, DI, &["kp".into(), "kd".into()], &[-5.123456789012345, -3.25]).unwrap();
        let words = out.split_whitespace().collect::<Vec<_>>().join(" ");
        assert!(words.contains("kp = -5.123456789012345 // stiff"), "{out}");
        assert!(words.contains("kd = -3.25 start"), "{out}");
        assert!(out.contains("// a mission"), "{out}");
        // A gain the file leaves at its default is added to the plant block.
        let bare = "plant double_integrator { kp = -6, start = (0, 0) }\nregion goal = circle((3, 0), 0.5)\nspec F[5, 10] in(goal)\n";
        let out = with_gains(0, bare, &["kp".into(), "kd".into()], &[-5.5, -2.75]).unwrap();
        let words = out.split_whitespace().collect::<Vec<_>>().join(" ");
        assert!(words.contains("kp = -5.5") && words.contains("kd = -2.75"), "{out}");
    }

    #[test]
    fn writes_chain_and_matrix_elements() {
        let chain = "plant integrator_chain { order = 3, dim = 2, gains = (-6, -11, -6), start = (0, 0) }\nregion goal = circle((1, 0), 0.5)\nspec F[5, 10] in(goal)\n";
        let names: Vec<String> = (0..3).map(|i| format!("gains[{i}]")).collect();
        match with_gains(0, chain, &names, &[-6.5, -11.25, -6.125]) {
            Ok(out) => assert!(out.contains("(-6.5, -11.25, -6.125)"), "{out}"),
            // A chain spec this test wrote wrongly must fail loudly, not pass.
            Err(d) => panic!("{}", d.message),
        }
        assert_eq!(split("K[1,3]"), Some(("K", vec![1, 3])));
        assert_eq!(split("kp"), Some(("kp", vec![])));
        assert_eq!(split("K[x]"), None);
    }

    #[test]
    fn refuses_what_it_cannot_write() {
        let e = with_gains(0, DI, &["kp".into()], &[f64::NAN]).unwrap_err();
        assert_eq!(e.code, Code::E0427);
        let e = with_gains(0, "region goal = circle((3, 0), 0.5)\n", &["kp".into()], &[-1.0]).unwrap_err();
        assert_eq!(e.code, Code::E0427);
    }
}
