//! `ergc tune --write FILE`: the mission's own source with the tuned gains written in.
//!
//! The gains are written where the file sets them (the plant's `kp`, `kd`, an element of
//! `gains = (…)` or of `K = [[…], …]`), each literal replaced in place; a gain the file leaves at
//! its default is added to the plant block (on a line of its own, indented as the block's last
//! entry, when the block is written one entry per line). Nothing else of the text changes: no
//! formatter runs, so the user's layout, alignment, number spellings and comments are kept and a
//! diff of the file shows the tuned numbers only. The result is checked before it is returned:
//! parsed and checked again, its tuned parameters must equal the given values bit for bit.

use crate::check::{self, CheckOptions};
use crate::diagnostics::{Code, Diagnostic};
use crate::span::{FileId, Span};
use crate::syntax;
use crate::syntax::ast::{ItemKind, Value};

use super::Parameters;

/// `source` with each parameter `names[i]` (as [`Parameters::names`] spells them) set to
/// `values[i]`, and nothing else changed. Errors (E0427): the file does not parse, has no plant block, writes a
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
    // Elements of a tuple the file leaves to the checker (`gains = auto`, or left out with
    // `u_max`): written as the whole tuple once every element is known.
    let mut tuples: Vec<AutoTuple> = Vec::new();
    for (name, &v) in names.iter().zip(values) {
        if !v.is_finite() {
            return Err(fail(format!("`{name}` = {v} is not a finite number")));
        }
        let literal = format!("{v:?}");
        let (key, path) = split(name).ok_or_else(|| fail(format!("`{name}` is not a gain name")))?;
        let entry = body.entries.iter().rev().find(|e| e.key.name == key);
        let auto =
            |e: &syntax::ast::Entry| matches!(&e.value, Value::Expr(syntax::ast::Expr::Name(id)) if id.name == check::plants::gains::AUTO);
        if let ([i], true) = (path.as_slice(), entry.is_none_or(auto)) {
            let slot = match tuples.iter().position(|t| t.0 == key) {
                Some(j) => j,
                None => {
                    tuples.push((key, entry.map(|e| e.value.span()), vec![]));
                    tuples.len() - 1
                }
            };
            let elements = &mut tuples[slot].2;
            if elements.len() <= *i {
                elements.resize(i + 1, None);
            }
            elements[*i] = Some(v);
            continue;
        }
        match entry {
            Some(entry) if !auto(entry) || path.is_empty() => {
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
            _ => return Err(fail(format!("the plant block does not write `{key}`"))),
        }
    }
    for (key, span, elements) in tuples {
        let Some(elements) = elements.into_iter().collect::<Option<Vec<f64>>>() else {
            return Err(fail(format!("`{key}` is left to the checker (`auto`), and only some of its elements are tuned")));
        };
        let tuple = elements.iter().map(|v| format!("{v:?}")).collect::<Vec<_>>().join(", ");
        let tuple = if elements.len() == 1 { tuple } else { format!("({tuple})") };
        match span {
            Some(span) => edits.push((span, tuple)),
            None => added.push(format!("{key} = {tuple}")),
        }
    }
    if !added.is_empty() {
        match body.entries.last() {
            // No entry: inside the braces.
            None => {
                let close = body.span.end as usize - 1;
                edits.push((Span::new(file, close, close), format!(" {} ", added.join(", "))));
            }
            Some(last) => {
                let end = last.span.end as usize;
                let close = body.span.end as usize - 1;
                let multi_line = source.get(end..close).is_some_and(|gap| gap.contains('\n'));
                if multi_line {
                    // At the end of the last entry's line (after its comment), one line per gain,
                    // indented as that entry.
                    let line_start = source[..last.span.start as usize].rfind('\n').map_or(0, |k| k + 1);
                    let indent: String = source[line_start..].chars().take_while(|c| *c == ' ' || *c == '\t').collect();
                    let eol = end + source[end..].find('\n').unwrap_or(source.len() - end);
                    let lines: String = added.iter().map(|a| format!("\n{indent}{a}")).collect();
                    edits.push((Span::new(file, eol, eol), lines));
                } else {
                    edits.push((Span::new(file, end, end), format!(", {}", added.join(", "))));
                }
            }
        }
    }
    edits.sort_by_key(|(s, _)| std::cmp::Reverse(s.start));
    let mut text = source.to_string();
    for (span, literal) in &edits {
        text.replace_range(span.start as usize..span.end as usize, literal);
    }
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

/// A tuple key the file leaves to the checker, the span of its `auto` (None: left out), and the
/// tuned elements found so far.
type AutoTuple<'a> = (&'a str, Option<Span>, Vec<Option<f64>>);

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

    /// A file in the user's own layout: aligned entries and items, number spellings the
    /// formatter would change (`0.0820`, `2.0`), a one-line block, a multi-line spec.
    const LAID_OUT: &str = "// tuned by hand first\nparam mass = 4.34         // kg\n\nplant double_integrator {\n    kp    = -6.0          // stiff\n    start = (0.0, 0.0)    // at rest\n}\n\nsimulate { dt = 0.01, horizon = 20 }\n\nobstacle rock_a  = circle((2.0, 0.0820), 0.3)\nobstacle rock_bb = circle((3.0, 1.0), 0.3)\n\nregion goal = circle((4.0, 0.0), 0.5)\n\nspec F[5, 15] in(goal)\n   & G[0, 20] out(rock_a)\n";

    #[test]
    fn only_the_tuned_numbers_change() {
        let out = with_gains(0, LAID_OUT, &["kp".into(), "kd".into()], &[-5.123456789012345, -3.25]).unwrap();
        let (before, after): (Vec<&str>, Vec<&str>) = (LAID_OUT.lines().collect(), out.lines().collect());
        // kp's line changes in its number only; kd, left at its default, is one new line after
        // the block's last entry, indented as it; every other line is the user's.
        assert_eq!(after.len(), before.len() + 1, "{out}");
        let kp = before.iter().position(|l| l.contains("kp")).unwrap();
        assert_eq!(after[kp], before[kp].replace("-6.0", "-5.123456789012345"));
        let last = before.iter().position(|l| l.contains("start")).unwrap();
        assert_eq!(after[last + 1], "    kd = -3.25");
        for (k, line) in before.iter().enumerate() {
            if k == kp {
                continue;
            }
            let shifted = if k > last { k + 1 } else { k };
            assert_eq!(after[shifted], *line, "line {} changed:\n{out}", k + 1);
        }
        // A gain written on a one-line block goes on that line.
        let one_line = LAID_OUT.replace(
            "plant double_integrator {\n    kp    = -6.0          // stiff\n    start = (0.0, 0.0)    // at rest\n}",
            "plant double_integrator { kp = -6.0, start = (0.0, 0.0) }",
        );
        let out = with_gains(0, &one_line, &["kp".into(), "kd".into()], &[-5.5, -2.75]).unwrap();
        assert!(out.contains("plant double_integrator { kp = -5.5, start = (0.0, 0.0), kd = -2.75 }"), "{out}");
        assert_eq!(out.lines().count(), one_line.lines().count());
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

    /// Gains the file leaves to the checker (`auto`, or left out with `u_max`) are written as
    /// numbers: `kp = auto` in place, a left-out `kd` added, `gains = auto` as the whole tuple.
    #[test]
    fn writes_over_auto_gains() {
        let di =
            "plant double_integrator { kp = auto, start = (0, 0), u_max = 1 }\nregion goal = circle((3, 0), 0.5)\nspec F[0, 30] in(goal)\n";
        let out = with_gains(0, di, &["kp".into(), "kd".into()], &[-1.5, -2.25]).unwrap();
        assert!(out.contains("kp = -1.5") && out.contains("kd = -2.25") && !out.contains("auto"), "{out}");
        let chain = "plant integrator_chain { order = 2, gains = auto, start = (0, 0), u_max = 1 }\nregion goal = circle((3, 0), 0.5)\nspec F[0, 30] in(goal)\n";
        let out = with_gains(0, chain, &["gains[0]".into(), "gains[1]".into()], &[-1.5, -2.25]).unwrap();
        assert!(out.contains("gains = (-1.5, -2.25)"), "{out}");
        let out = with_gains(0, &chain.replace("gains = auto, ", ""), &["gains[0]".into(), "gains[1]".into()], &[-1.5, -2.25]).unwrap();
        assert!(out.contains("gains = (-1.5, -2.25)"), "{out}");
    }
}
