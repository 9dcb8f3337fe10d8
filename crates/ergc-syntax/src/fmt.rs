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

use std::time::{Duration, Instant};

use similar::{Algorithm, ChangeTag};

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
/// How long [`diff`] may spend aligning lines; past it the rest of the difference is shown as
/// one replacement (still a correct diff, only a coarser one). Reached only by huge rewrites.
const DIFF_DEADLINE: Duration = Duration::from_secs(2);

/// A line diff of `old` → `new` in the unified style (`@@ -l,n +l,n @@`, ` ` context, `-`
/// removed, `+` added; changes at most `2·CONTEXT` lines apart share a hunk), empty when they
/// are equal. Lines are compared exactly (without their line ends) and aligned by Myers' diff
/// (`similar`). When only the line ends or the final line break differ, that is said instead.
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
    let ops = similar::capture_diff_slices_deadline(Algorithm::Myers, &a, &b, Instant::now().checked_add(DIFF_DEADLINE));
    let mut out = String::new();
    for hunk in similar::group_diff_ops(ops, CONTEXT) {
        let (Some(first), Some(last)) = (hunk.first(), hunk.last()) else { continue };
        let (old_start, new_start) = (first.old_range().start, first.new_range().start);
        let (old_count, new_count) = (last.old_range().end - old_start, last.new_range().end - new_start);
        out.push_str(&std::format!("@@ -{},{old_count} +{},{new_count} @@\n", old_start + 1, new_start + 1));
        for op in &hunk {
            for change in op.iter_changes(&a, &b) {
                out.push(match change.tag() {
                    ChangeTag::Equal => ' ',
                    ChangeTag::Delete => '-',
                    ChangeTag::Insert => '+',
                });
                out.push_str(change.value());
                out.push('\n');
            }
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
spec F[5, 30] in(goal)
   & G[0, 80] !in(goal)  // stay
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
