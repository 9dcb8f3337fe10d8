//! `ergc fmt`: the one canonical layout of a mission file, comments kept.
//!
//! The layout is [`crate::print::format_file`]'s: one item per line, one block entry per
//! line with 4-space indentation, the `=` of a block's entries aligned, a blank line between
//! items of different kinds (and around blocks), and the user's own blank lines kept (at most
//! one in a row).
//!
//! Operators get one spelling each, by this rule: **the symbol when the language has one,
//! otherwise the shortest keyword.** So `not`/`and`/`or`/`implies` become `!`, `&`, `|`,
//! `->` (and `&&`/`||` become `&`/`|`), `always`/`eventually`/`until` become `G`, `F`, `U`, and
//! a window `[a:b]` is written `[a, b]`. Parentheses are the user's: none is removed, and one is
//! added only where precedence needs it (which never happens for parsed text).
//!
//! Guarantees (tested over every file in `specs/` and over generated missions): the output
//! parses to the same AST as the input (up to spans, and up to trailing blanks in comments), and
//! formatting it again gives the same text.

use crate::span::FileId;
use crate::{self as syntax, SyntaxError};

/// Formats `text` (file `file`), or returns why it does not parse.
pub fn format(file: FileId, text: &str) -> Result<String, SyntaxError> {
    let ast = syntax::parse(file, text)?;
    Ok(syntax::print::format_file(&ast, text))
}

/// Whether `text` is already in the canonical layout (`false` also when it does not parse).
pub fn is_formatted(file: FileId, text: &str) -> bool {
    format(file, text).is_ok_and(|formatted| formatted == text)
}

/// Lines of context around each change in [`diff`].
const CONTEXT: usize = 2;
/// Above this many (old × new) differing lines, [`diff`] shows the differing region as one
/// replacement instead of computing a longest common subsequence.
const LCS_LIMIT: usize = 4_000_000;

/// A line diff of `old` → `new` in the unified style (`@@ -l,n +l,n @@`, ` ` context, `-`
/// removed, `+` added), empty when they are equal. Lines are compared exactly; the middle part
/// that differs is aligned by a longest common subsequence of its lines (when it is small
/// enough, see `LCS_LIMIT`).
pub fn diff(old: &str, new: &str) -> String {
    let a: Vec<&str> = old.lines().collect();
    let b: Vec<&str> = new.lines().collect();
    if a == b && old != new && old.contains('\r') {
        return "@@ line endings @@\n(only line endings differ: the formatted file uses LF)\n".into();
    }
    if a == b {
        return match (old.ends_with('\n'), new.ends_with('\n'), a.last()) {
            (x, y, Some(last)) if x != y => {
                let (n, marker) = (a.len(), "\\ No newline at end of file\n");
                let (after_old, after_new) = if x { ("", marker) } else { (marker, "") };
                std::format!("@@ -{n},1 +{n},1 @@\n-{last}\n{after_old}+{last}\n{after_new}")
            }
            _ => String::new(),
        };
    }
    // Common prefix and suffix, then an edit script for the middle.
    let prefix = a.iter().zip(&b).take_while(|(x, y)| x == y).count();
    let suffix = a[prefix..].iter().rev().zip(b[prefix..].iter().rev()).take_while(|(x, y)| x == y).count();
    let (am, bm) = (&a[prefix..a.len() - suffix], &b[prefix..b.len() - suffix]);
    let mut ops: Vec<(char, usize, usize)> = (0..prefix).map(|i| (' ', i, i)).collect();
    if am.len() * bm.len() <= LCS_LIMIT {
        // lcs[i][j]: length of the LCS of am[i..] and bm[j..].
        let w = bm.len() + 1;
        let mut lcs = vec![0u32; (am.len() + 1) * w];
        for i in (0..am.len()).rev() {
            for j in (0..bm.len()).rev() {
                lcs[i * w + j] = if am[i] == bm[j] { lcs[(i + 1) * w + j + 1] + 1 } else { lcs[(i + 1) * w + j].max(lcs[i * w + j + 1]) };
            }
        }
        let (mut i, mut j) = (0, 0);
        while i < am.len() || j < bm.len() {
            if i < am.len() && j < bm.len() && am[i] == bm[j] {
                ops.push((' ', prefix + i, prefix + j));
                i += 1;
                j += 1;
            } else if i < am.len() && (j == bm.len() || lcs[(i + 1) * w + j] >= lcs[i * w + j + 1]) {
                ops.push(('-', prefix + i, prefix + j));
                i += 1;
            } else {
                ops.push(('+', prefix + i, prefix + j));
                j += 1;
            }
        }
    } else {
        ops.extend((0..am.len()).map(|i| ('-', prefix + i, prefix)));
        ops.extend((0..bm.len()).map(|j| ('+', prefix + am.len(), prefix + j)));
    }
    ops.extend((0..suffix).map(|k| (' ', a.len() - suffix + k, b.len() - suffix + k)));
    // Group into hunks: changes with CONTEXT lines around them.
    let changed: Vec<usize> = ops.iter().enumerate().filter(|(_, (op, ..))| *op != ' ').map(|(k, _)| k).collect();
    let mut out = String::new();
    let mut k = 0;
    while k < changed.len() {
        let start = changed[k].saturating_sub(CONTEXT);
        let mut end = changed[k];
        while k < changed.len() && changed[k] <= end + 2 * CONTEXT + 1 {
            end = changed[k];
            k += 1;
        }
        let end = (end + CONTEXT + 1).min(ops.len());
        let hunk = &ops[start..end];
        let old_count = hunk.iter().filter(|(op, ..)| *op != '+').count();
        let new_count = hunk.iter().filter(|(op, ..)| *op != '-').count();
        let (old_start, new_start) = (hunk[0].1 + 1, hunk[0].2 + 1);
        out.push_str(&std::format!("@@ -{old_start},{old_count} +{new_start},{new_count} @@\n"));
        for &(op, i, j) in hunk {
            let line = match op {
                '+' => b.get(j).copied().unwrap_or(""),
                _ => a.get(i).copied().unwrap_or(""),
            };
            out.push(op);
            out.push_str(line);
            out.push('\n');
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fmt(text: &str) -> String {
        let once = format(0, text).unwrap();
        assert_eq!(format(0, &once).unwrap(), once, "not idempotent on\n{once}");
        once
    }

    #[test]
    fn comments_are_kept_in_place() {
        let src = "// header\n\n// about the plant\nplant double_integrator { // opening\n  dim = 2 // two\n  kp=-6, kd = -4   // gains\n\n  // start\n  start = (0, 0)\n  // last\n}\nsimulate { dt = 0.01, horizon = 80 } // sim\nregion goal = circle((1, 2), // centre\n  0.5)\nspec F[5, 30] in(goal) // reach\n  and G[0, 80] !in(goal) // stay\n// end\n";
        let want = "\
// header

// about the plant
plant double_integrator {
    // opening
    dim   = 2   // two
    kp    = -6
    kd    = -4  // gains

    // start
    start = (0, 0)
    // last
}

simulate {
    dt      = 0.01
    horizon = 80
}  // sim

// centre
region goal = circle((1, 2), 0.5)

// reach
spec F[5, 30] in(goal) & G[0, 80] !in(goal)  // stay
// end
";
        assert_eq!(fmt(src), want);
    }

    #[test]
    fn operators_get_their_canonical_spelling() {
        let src = "region g = circle((0, 0), 1)\nspec always[0:5] (not in(g) or eventually[1, 2] in(g)) && true implies x < 1 until[0, 1] y > 2\n";
        assert_eq!(fmt(src), "region g = circle((0, 0), 1)\n\nspec G[0, 5] (!in(g) | F[1, 2] in(g)) & true -> x < 1 U[0, 1] y > 2\n");
    }

    #[test]
    fn blank_lines_are_kept_once_and_empty_blocks_stay_empty() {
        let src = "param a = 1\n\n\n\nparam b = 2\nparam c = 3\ntune {}\n";
        assert_eq!(fmt(src), "param a = 1\n\nparam b = 2\nparam c = 3\n\ntune {}\n");
        assert_eq!(fmt("tune { // nothing yet\n}\n"), "tune {\n    // nothing yet\n}\n");
        assert_eq!(fmt(""), "");
        assert_eq!(fmt("// only a comment"), "// only a comment\n");
    }

    #[test]
    fn diff_shows_changed_lines_with_context() {
        assert_eq!(diff("a\nb\n", "a\nb\n"), "");
        let old = "1\n2\n3\n4\nx\n6\n7\n8\n9\n10\n11\ny\n13\n";
        let new = "1\n2\n3\n4\nX\n6\n7\n8\n9\n10\n11\n13\n";
        assert_eq!(diff(old, new), "@@ -3,5 +3,5 @@\n 3\n 4\n-x\n+X\n 6\n 7\n@@ -10,4 +10,3 @@\n 10\n 11\n-y\n 13\n");
        // Only the final line break.
        assert_eq!(diff("a", "a\n"), "@@ -1,1 +1,1 @@\n-a\n\\ No newline at end of file\n+a\n");
        assert!(diff("a\r\nb\r\n", "a\nb\n").contains("only line endings differ"));
        // The middle is aligned, not replaced wholesale.
        assert_eq!(diff("a\nb\nc\n", "a\nB\nb\nc\nd\n"), "@@ -1,3 +1,5 @@\n a\n+B\n b\n c\n+d\n");
    }

    #[test]
    fn unparsable_text_is_an_error() {
        assert!(format(0, "spec F[0, 1").is_err());
        assert!(!is_formatted(0, "spec F[0, 1"));
        assert!(is_formatted(0, "spec true\n"));
    }
}
