//! `ergc fmt`: the one canonical layout of a mission file, comments kept.
//!
//! The layout is [`crate::syntax::print::format_file`]'s: one item per line, one block entry per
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
use crate::syntax::{self, SyntaxError};

/// Formats `text` (file `file`), or returns why it does not parse.
pub fn format(file: FileId, text: &str) -> Result<String, SyntaxError> {
    let ast = syntax::parse(file, text)?;
    Ok(syntax::print::format_file(&ast, text))
}

/// Whether `text` is already in the canonical layout (`false` also when it does not parse).
pub fn is_formatted(file: FileId, text: &str) -> bool {
    format(file, text).is_ok_and(|formatted| formatted == text)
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
    fn unparsable_text_is_an_error() {
        assert!(format(0, "spec F[0, 1").is_err());
        assert!(!is_formatted(0, "spec F[0, 1"));
        assert!(is_formatted(0, "spec true\n"));
    }
}
