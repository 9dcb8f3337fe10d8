//! The front end on hostile and degenerate input: nothing may panic or overflow the stack, and
//! every failure is a coded diagnostic with a span inside the file.
//!
//! These run on the test harness's threads (2 MiB stacks by default), stricter than the CLI's
//! main thread.

use std::time::Instant;

use ergc::check::CheckOptions;
use ergc::diagnostics::{Code, Files, MessageFormat, Severity};
use ergc::pipeline::{front_end_bytes, FrontEnd};
use ergc::syntax::{self, print::print_file};

const PLANT: &str = "plant double_integrator { kp = -6, kd = -4, start = (0, 0) }\n";

fn run(bytes: &[u8]) -> FrontEnd {
    let fe = front_end_bytes(0, bytes, &CheckOptions::default());
    // Every outcome renders, in every format, with spans inside the (lossy) text.
    let text = String::from_utf8_lossy(bytes).into_owned();
    let mut files = Files::default();
    files.add("input.stl", text.clone());
    for d in &fe.diagnostics {
        for l in &d.labels {
            assert!(l.span.start <= l.span.end && l.span.end as usize <= bytes.len(), "{d:?} points outside the input");
        }
    }
    for format in [MessageFormat::Human, MessageFormat::Short, MessageFormat::Json] {
        let _ = files.render(&fe.diagnostics, format, false);
    }
    assert_eq!(fe.mission.is_some(), !fe.has_errors(), "a mission exactly when there are no errors");
    fe
}

fn codes(fe: &FrontEnd) -> Vec<Code> {
    fe.diagnostics.iter().map(|d| d.code).collect()
}

fn errors(fe: &FrontEnd) -> Vec<Code> {
    fe.diagnostics.iter().filter(|d| d.severity == Severity::Error).map(|d| d.code).collect()
}

#[test]
fn hundred_thousand_nested_parentheses() {
    let n = 100_000;
    let src = format!("{PLANT}region g = circle((1, 1), 1)\nspec F[0, 1] {}in(g){}", "(".repeat(n), ")".repeat(n));
    assert_eq!(errors(&run(src.as_bytes())), [Code::E0103]);
}

#[test]
fn hundred_thousand_nested_arithmetic_parentheses() {
    let n = 100_000;
    let src = format!("signal x\nspec G[0, 1] {}x{} > 0", "(".repeat(n), ")".repeat(n));
    assert_eq!(errors(&run(src.as_bytes())), [Code::E0103]);
}

#[test]
fn hundred_thousand_negations() {
    let src = format!("signal x\nspec {}x > 0", "!".repeat(100_000));
    assert_eq!(errors(&run(src.as_bytes())), [Code::E0103]);
}

#[test]
fn hundred_thousand_always_prefixes() {
    let src = format!("signal x\nspec {}x > 0", "G[0,1] ".repeat(100_000));
    assert_eq!(errors(&run(src.as_bytes())), [Code::E0103]);
}

#[test]
fn hundred_thousand_implications() {
    let src = format!("signal x\nspec {}x > 0", "x > 0 -> ".repeat(100_000));
    assert_eq!(errors(&run(src.as_bytes())), [Code::E0103]);
}

#[test]
fn hundred_thousand_untils() {
    let src = format!("signal x\nspec {}x > 0", "x > 0 U ".repeat(100_000));
    assert_eq!(errors(&run(src.as_bytes())), [Code::E0103]);
}

#[test]
fn hundred_thousand_unary_minus() {
    // An even number of minus signs cancels in the parser, so this is just `x`.
    let src = format!("signal x\nspec G[0, 1] {}x > 0", "-".repeat(100_000));
    let fe = run(src.as_bytes());
    assert!(errors(&fe).is_empty(), "{:?}", fe.diagnostics);
}

#[test]
fn hundred_thousand_term_sum() {
    let src = format!("{PLANT}spec G[0, 1] x{} > 0", " + x".repeat(99_999));
    let fe = run(src.as_bytes());
    assert!(errors(&fe).is_empty(), "{:?}", fe.diagnostics);
    let ast = fe.ast.expect("parsed");
    assert!(syntax::parse(0, &print_file(&ast)).is_ok());
}

/// Inputs just inside the limits parse, check and print on a 2 MiB stack.
#[test]
fn nesting_at_the_limits_is_accepted() {
    let deep = syntax::MAX_NESTING - 1; // the window `[…]` is one level too
    let src = format!("signal x\nspec G[0, 1] {}x > 0{}", "(".repeat(deep), ")".repeat(deep));
    let fe = run(src.as_bytes());
    assert!(errors(&fe).is_empty(), "{:?}", fe.diagnostics);
    assert!(syntax::parse(0, &print_file(fe.ast.as_ref().unwrap())).is_ok());

    let depth = syntax::MAX_FORMULA_DEPTH - 1;
    for src in [
        format!("signal x\nspec {}x > 0", "!".repeat(depth)),
        format!("signal x\nspec {}x > 0", "G[0, 1] ".repeat(depth)),
        format!("signal x\nspec {}x > 0", "x > 0 -> ".repeat(depth - 1)),
    ] {
        let fe = run(src.as_bytes());
        assert!(errors(&fe).is_empty(), "{:?}", fe.diagnostics);
        let printed = print_file(fe.ast.as_ref().unwrap());
        assert_eq!(print_file(&syntax::parse(0, &printed).unwrap()), printed);
    }
}

#[test]
fn two_megabytes_of_conjuncts_check_quickly() {
    let conjuncts = 200_000;
    let mut src = String::from(PLANT);
    src.push_str("region g = circle((3, 3), 1)\nspec F[0, 9] in(g)");
    for i in 0..conjuncts - 1 {
        src.push_str(if i % 2 == 0 { " & G[0,9] x<9" } else { " & F[1,5] y>1" });
    }
    assert!(src.len() > 2_000_000, "{} bytes", src.len());
    let start = Instant::now();
    let fe = run(src.as_bytes());
    let elapsed = start.elapsed();
    eprintln!("{} bytes, {conjuncts} conjuncts: front end in {elapsed:?}", src.len());
    assert!(errors(&fe).is_empty(), "{:?}", &fe.diagnostics[..fe.diagnostics.len().min(3)]);
    let mission = fe.mission.expect("checked");
    assert_eq!(ergc::check::top_conjuncts(&mission.formulas, mission.spec).len(), conjuncts);
    // Generous: this is a debug-ish build on a shared machine; the bench measures properly.
    assert!(elapsed.as_secs() < 60, "front end took {elapsed:?}");
}

#[test]
fn invalid_utf8_and_nul_bytes() {
    let mut bytes = format!("{PLANT}spec G[0, 1] x > 0 // caf").into_bytes();
    bytes.push(0xE9);
    bytes.extend_from_slice(b"\n");
    assert_eq!(codes(&run(&bytes)), [Code::E0104]);
    let bytes = b"signal x\nspec G[0, 1] x > 0\0\n";
    let fe = run(bytes);
    assert_eq!(codes(&fe), [Code::E0104]);
    assert_eq!(fe.diagnostics[0].span().map(|s| s.start), Some(27));
    assert_eq!(codes(&run(&[0xFF, 0xFE, 0x00, 0x73])), [Code::E0104]);
}

#[test]
fn empty_and_comment_only_files_need_a_spec() {
    for src in ["", "\n\n", "// nothing here\n// at all", "// no final newline"] {
        assert_eq!(codes(&run(src.as_bytes())), [Code::E0204], "{src:?}");
    }
}

#[test]
fn crlf_and_byte_order_mark_check_fine() {
    let paper = include_str!("../../../specs/paper/double_integrator.stl");
    let crlf = paper.replace('\n', "\r\n");
    let with_bom = format!("\u{FEFF}{crlf}");
    for src in [crlf.as_str(), with_bom.as_str()] {
        let fe = run(src.as_bytes());
        assert!(fe.diagnostics.is_empty(), "{:?}", fe.diagnostics);
    }
}

#[test]
fn every_prefix_of_the_paper_spec_fails_cleanly() {
    let paper = include_bytes!("../../../specs/paper/double_integrator.stl");
    let mut ok = 0;
    for end in 0..=paper.len() {
        let fe = run(&paper[..end]);
        if fe.mission.is_some() {
            ok += 1;
        } else {
            assert!(!errors(&fe).is_empty(), "prefix of {end} bytes: no mission and no error");
        }
    }
    // The full file checks; so do prefixes that end inside its last line's trailing parts.
    assert!(ok >= 1);
    assert!(run(paper).mission.is_some());
}

#[test]
fn random_byte_soup_never_panics() {
    // A small deterministic fuzz: splices of the paper spec with stray punctuation.
    let paper = include_bytes!("../../../specs/paper/double_integrator.stl");
    let junk: &[&[u8]] = &[b"(", b")", b"[", b"]", b"{", b"}", b"->", b"-", b"@", b"//", b"\n", b"U", b"&", b"1e999", b",", b"=", b":"];
    let mut state: u64 = 0x2545_F491_4F6C_DD1D;
    for _ in 0..400 {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        let at = (state % paper.len() as u64) as usize;
        let piece = junk[(state >> 32) as usize % junk.len()];
        let mut bytes = paper[..at].to_vec();
        bytes.extend_from_slice(piece);
        bytes.extend_from_slice(&paper[at..]);
        run(&bytes);
    }
}
