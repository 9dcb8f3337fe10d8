//! `ergc fmt`: on every file in `specs/` and on generated missions (proptest), formatting keeps
//! the AST (parse → format → parse gives the same items, spans aside) and every comment, and is
//! idempotent; the command rewrites only the files it is given, and `--check` writes nothing.

use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};

use proptest::prelude::*;
use serde_json::Value;

use ergc::fmt::format;
use ergc::syntax::{self, ast::SourceFile};

/// The AST as JSON with every span removed (spans are the only thing formatting may change).
fn without_spans(file: &SourceFile) -> Value {
    fn strip(v: &mut Value) {
        match v {
            Value::Object(map) => {
                let is_span = map.len() == 3 && ["file", "start", "end"].iter().all(|k| map.contains_key(*k));
                if is_span {
                    *v = Value::Null;
                    return;
                }
                map.remove("op_spans");
                map.values_mut().for_each(strip);
            }
            Value::Array(items) => items.iter_mut().for_each(strip),
            _ => {}
        }
    }
    let mut v = serde_json::to_value(&file.items).unwrap();
    strip(&mut v);
    v
}

/// The comment texts, trailing blanks aside (the formatter trims them).
fn comments(file: &SourceFile) -> Vec<String> {
    file.comments.iter().map(|c| c.text.trim_end().to_string()).collect()
}

/// The three guarantees on one text that parses; returns the formatted text.
fn check_guarantees(name: &str, text: &str) -> Result<String, String> {
    let before = syntax::parse(0, text).map_err(|e| format!("{name}: does not parse: {e:?}"))?;
    let formatted = format(0, text).map_err(|e| format!("{name}: format failed: {e:?}"))?;
    let after = syntax::parse(0, &formatted).map_err(|e| format!("{name}: the formatted text does not parse: {e:?}\n{formatted}"))?;
    if without_spans(&before) != without_spans(&after) {
        return Err(format!("{name}: formatting changed the AST\n--- input\n{text}\n--- formatted\n{formatted}"));
    }
    if comments(&before) != comments(&after) {
        return Err(format!(
            "{name}: formatting lost or reordered comments\n{:?}\n{:?}\n--- formatted\n{formatted}",
            comments(&before),
            comments(&after)
        ));
    }
    let again = format(0, &formatted).unwrap();
    if again != formatted {
        return Err(format!("{name}: not idempotent\n--- once\n{formatted}\n--- twice\n{again}"));
    }
    Ok(formatted)
}

fn spec_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.is_dir() {
            spec_files(&path, out);
        } else if path.extension().is_some_and(|e| e == "stl") {
            out.push(path);
        }
    }
}

#[test]
fn every_spec_keeps_its_ast_and_comments_and_formats_idempotently() {
    let mut files = Vec::new();
    spec_files(&Path::new(env!("CARGO_MANIFEST_DIR")).join("../../specs"), &mut files);
    files.sort();
    let mut formatted = 0;
    for path in &files {
        let bytes = std::fs::read(path).unwrap();
        let name = path.display().to_string();
        let Ok(text) = syntax::decode(0, &bytes) else {
            continue; // E0104: not text, nothing to format
        };
        if syntax::parse(0, text).is_err() {
            assert!(format(0, text).is_err(), "{name}: formatted a file that does not parse");
            continue;
        }
        check_guarantees(&name, text).unwrap();
        formatted += 1;
    }
    assert!(formatted >= 45, "only {formatted} specs formatted");
}

#[test]
fn the_paper_mission_in_the_canonical_layout() {
    let text = std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../specs/paper/double_integrator.stl")).unwrap();
    insta::assert_snapshot!(format(0, &text).unwrap());
}

// ---- generated missions ---------------------------------------------------------------------

/// Blanks between tokens: spaces, tabs, line breaks, blank lines and comments (with non-ASCII
/// text and trailing blanks).
fn ws() -> impl Strategy<Value = String> {
    prop_oneof![
        4 => Just(" ".to_string()),
        1 => Just("  ".to_string()),
        1 => Just("\t".to_string()),
        2 => Just("\n".to_string()),
        1 => Just("\n\n\n".to_string()),
        2 => "[ a-zé😀→]{0,6}".prop_map(|c| format!(" //{c}\n")),
        1 => "[a-z]{0,4}".prop_map(|c| format!("\n// {c}  \n\n")),
    ]
}

/// Blanks, possibly none (only where the next token cannot merge with the previous one).
fn ows() -> impl Strategy<Value = String> {
    prop_oneof![2 => Just(String::new()), 1 => ws()]
}

fn name() -> impl Strategy<Value = String> {
    prop::sample::select(vec!["goal", "rock", "a", "b2", "_t", "reach", "Home", "x", "y", "kp"]).prop_map(str::to_string)
}

fn number() -> impl Strategy<Value = String> {
    prop::sample::select(vec!["0", "1", "2.5", "0.5", "1e-3", "3.", ".5", "1E2", "80", "0.1", "12345.678"]).prop_map(str::to_string)
}

fn expr() -> impl Strategy<Value = String> {
    let leaf = prop_oneof![number(), name()];
    leaf.prop_recursive(3, 12, 3, |inner| {
        prop_oneof![
            (inner.clone(), ws(), prop::sample::select(vec!["+", "-", "*", "/"]), ws(), inner.clone())
                .prop_map(|(a, w1, op, w2, b)| format!("{a}{w1}{op}{w2}{b}")),
            (ows(), inner.clone(), ows()).prop_map(|(w1, e, w2)| format!("({w1}{e}{w2})")),
            inner.prop_map(|e| format!("-{e}")),
        ]
    })
}

fn bound() -> impl Strategy<Value = String> {
    (expr(), prop::sample::select(vec!["", " s", " ms"])).prop_map(|(e, u)| format!("{e}{u}"))
}

fn interval() -> impl Strategy<Value = String> {
    (ows(), bound(), ows(), prop::sample::select(vec![",", ":"]), ows(), bound(), ows())
        .prop_map(|(w1, a, w2, sep, w3, b, w4)| format!("[{w1}{a}{w2}{sep}{w3}{b}{w4}]"))
}

fn deadline() -> impl Strategy<Value = String> {
    prop_oneof![3 => Just(String::new()), 1 => (ows(), bound()).prop_map(|(w, b)| format!(" @{w}{b}"))]
}

fn formula() -> impl Strategy<Value = String> {
    let leaf = prop_oneof![
        Just("true".to_string()),
        Just("false".to_string()),
        (prop::sample::select(vec!["in", "out"]), ows(), name()).prop_map(|(k, w, n)| format!("{k}({w}{n})")),
        // A left side starting with `-` would continue a deadline before it (`@ 3 -x < 1` is
        // `@ (3 - x) < 1`), so it gets parentheses.
        (expr(), ws(), prop::sample::select(vec!["<", "<=", ">", ">="]), ws(), expr()).prop_map(|(a, w1, op, w2, b)| {
            let a = if a.starts_with('-') { format!("({a})") } else { a };
            format!("{a}{w1}{op}{w2}{b}")
        }),
        name(),
    ];
    leaf.prop_recursive(4, 24, 3, |inner| {
        let prefix = prop_oneof![
            Just("!".to_string()),
            Just("not ".to_string()),
            (prop::sample::select(vec!["G", "always"]), prop::option::of(interval()))
                .prop_map(|(k, i)| format!("{k}{} ", i.unwrap_or_default())),
            (prop::sample::select(vec!["F", "eventually"]), prop::option::of(interval()), deadline())
                .prop_map(|(k, i, d)| format!("{k}{}{d} ", i.unwrap_or_default())),
        ];
        let infix = prop_oneof![
            prop::sample::select(vec!["&", "&&", "and", "|", "||", "or", "->", "implies"]).prop_map(str::to_string),
            (prop::sample::select(vec!["U", "until"]), prop::option::of(interval()), deadline())
                .prop_map(|(k, i, d)| format!("{k}{}{d}", i.unwrap_or_default())),
        ];
        prop_oneof![
            (prefix, ows(), inner.clone()).prop_map(|(p, w, f)| format!("{p}{w}{f}")),
            (inner.clone(), ws(), infix, ws(), inner.clone()).prop_map(|(a, w1, op, w2, b)| format!("{a}{w1}{op}{w2}{b}")),
            (ows(), inner, ows()).prop_map(|(w1, f, w2)| format!("({w1}{f}{w2})")),
        ]
    })
}

/// A setting value: a number, a bare word, a tuple, a list, a call or a nested block.
fn value() -> impl Strategy<Value = String> {
    let leaf = prop_oneof![expr(), Just("exact".to_string()), Just("-4".to_string())];
    leaf.prop_recursive(2, 8, 3, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 2..4).prop_map(|v| format!("({})", v.join(", "))),
            prop::collection::vec(inner.clone(), 0..3).prop_map(|v| format!("[{}]", v.join(",\n"))),
            (name(), prop::collection::vec(inner, 1..3)).prop_map(|(n, v)| format!("{n}({})", v.join(", "))),
        ]
    })
}

fn block() -> impl Strategy<Value = String> {
    let entry = prop_oneof![
        4 => (name(), ows(), ows(), value()).prop_map(|(k, w1, w2, v)| format!("{k}{w1}={w2}{v}")),
        1 => (name(), prop::collection::vec((name(), value()), 0..3))
            .prop_map(|(k, es)| format!("{k} {{ {} }}", es.iter().map(|(k, v)| format!("{k} = {v}")).collect::<Vec<_>>().join("\n"))),
    ];
    prop::collection::vec((entry, prop::sample::select(vec![",", "", ","]), ws()), 0..5).prop_map(|es| {
        let body: String = es.into_iter().map(|(e, sep, w)| format!("{e}{sep}{w}")).collect();
        format!("{{ {body}}}")
    })
}

fn item() -> impl Strategy<Value = String> {
    prop_oneof![
        1 => (prop::sample::select(vec!["double_integrator", "linear"]), block()).prop_map(|(k, b)| format!("plant {k} {b}")),
        1 => (prop::sample::select(vec!["governor", "hocbf", "simulate", "tune"]), block()).prop_map(|(k, b)| format!("{k} {b}")),
        2 => (prop::sample::select(vec!["region", "obstacle"]), name(), ows(), value()).prop_map(|(k, n, w, v)| {
            format!("{k} {n} ={w} circle({v}, {v})")
        }),
        1 => prop::collection::vec(name(), 1..4).prop_map(|ns| format!("signal {}", ns.join(" , "))),
        2 => (name(), ws(), expr()).prop_map(|(n, w, e)| format!("param {n} ={w}{e}")),
        2 => (name(), ws(), formula()).prop_map(|(n, w, f)| format!("let {n} ={w}{f}")),
        3 => (ws(), formula()).prop_map(|(w, f)| format!("spec{w}{f}")),
    ]
}

fn mission() -> impl Strategy<Value = String> {
    (ows(), prop::collection::vec((item(), ws()), 0..7)).prop_map(|(lead, items)| {
        let mut s = lead;
        for (item, w) in items {
            s.push_str(&item);
            s.push_str(&w);
        }
        s
    })
}

/// parse → format → parse gives the same AST and comments, and format is idempotent, on 300
/// generated missions. Run on a thread with a 64 MiB stack: proptest's nested tuple strategies
/// (not ergc) need more than the harness's 2 MiB to build their value trees.
#[test]
fn generated_missions_keep_their_ast_and_format_idempotently() {
    let run = || {
        let mut runner = proptest::test_runner::TestRunner::new(ProptestConfig::with_cases(300));
        let result = runner.run(&mission(), |text| {
            prop_assert!(
                syntax::parse(0, &text).is_ok(),
                "the generator made text that does not parse:\n{}\n{:?}",
                text,
                syntax::parse(0, &text).err()
            );
            check_guarantees("generated", &text).map_err(TestCaseError::fail)?;
            Ok(())
        });
        if let Err(e) = result {
            panic!("{e}");
        }
    };
    std::thread::Builder::new().stack_size(64 << 20).spawn(run).unwrap().join().unwrap();
}

/// A case the generator found, kept: two regions whose `=` happen to share a column, the first
/// not starting its line and the second holding comments the printer lifts above it; aligning
/// them was undone on the next format.
#[test]
fn a_found_case_keeps_its_ast_and_formats_idempotently() {
    let text = "let goal = (!0 < 0 +\n0) region x = circle(0, 0) //\nregion goal = circle((0, (0 + //\n0, 0)), (0, (0 + //\n0, 0))) ";
    check_guarantees("found", text).unwrap();
}

// ---- the command ----------------------------------------------------------------------------

fn ergc(args: &[&str], stdin: Option<&str>) -> Output {
    let mut child = Command::new(env!("CARGO_BIN_EXE_ergc"))
        .args(args)
        .env("NO_COLOR", "1")
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("run ergc");
    {
        use std::io::Write;
        let mut input = child.stdin.take().unwrap();
        input.write_all(stdin.unwrap_or("").as_bytes()).unwrap();
    }
    child.wait_with_output().unwrap()
}

fn temp_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fmt").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

const MESSY: &str = "region goal=circle((1,2),0.5)   // the goal\nspec eventually[0:5] in(goal) and always[0,5] !in(goal)\n";
const TIDY: &str = "region goal = circle((1, 2), 0.5)  // the goal\n\nspec F[0, 5] in(goal) & G[0, 5] !in(goal)\n";

#[test]
fn check_prints_a_diff_writes_nothing_and_exits_1() {
    let dir = temp_dir("check");
    let messy = dir.join("messy.stl");
    let tidy = dir.join("tidy.stl");
    std::fs::write(&messy, MESSY).unwrap();
    std::fs::write(&tidy, TIDY).unwrap();
    let out = ergc(&["fmt", "--check", messy.to_str().unwrap(), tidy.to_str().unwrap()], None);
    assert_eq!(out.status.code(), Some(1));
    let stdout = String::from_utf8_lossy(&out.stdout).replace(dir.to_str().unwrap(), "DIR");
    assert_eq!(
        stdout,
        "Diff in DIR/messy.stl:\n@@ -1,2 +1,3 @@\n-region goal=circle((1,2),0.5)   // the goal\n-spec eventually[0:5] in(goal) and always[0,5] !in(goal)\n+region goal = circle((1, 2), 0.5)  // the goal\n+\n+spec F[0, 5] in(goal) & G[0, 5] !in(goal)\n"
    );
    assert!(String::from_utf8_lossy(&out.stderr).contains("1 file is not formatted"));
    assert_eq!(std::fs::read_to_string(&messy).unwrap(), MESSY, "--check must not write");
    // A formatted file passes.
    let out = ergc(&["fmt", "--check", tidy.to_str().unwrap()], None);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stdout));
    assert!(out.stdout.is_empty());
}

#[test]
fn fmt_rewrites_only_the_files_it_is_given_and_never_a_file_that_does_not_parse() {
    let dir = temp_dir("rewrite");
    let given = dir.join("given.stl");
    let other = dir.join("other.stl");
    let broken = dir.join("broken.stl");
    std::fs::write(&given, MESSY).unwrap();
    std::fs::write(&other, MESSY).unwrap();
    std::fs::write(&broken, "spec F[0, 1 in(goal)\n").unwrap();
    let out = ergc(&["fmt", given.to_str().unwrap()], None);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(std::fs::read_to_string(&given).unwrap(), TIDY);
    assert_eq!(std::fs::read_to_string(&other).unwrap(), MESSY);
    // No temporary file is left behind.
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 3);

    let out = ergc(&["fmt", broken.to_str().unwrap(), other.to_str().unwrap()], None);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("error[E0101]"), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(std::fs::read_to_string(&broken).unwrap(), "spec F[0, 1 in(goal)\n");
    // The other file is still formatted.
    assert_eq!(std::fs::read_to_string(&other).unwrap(), TIDY);

    // Two broken items among good ones: both reported, nothing written (formatting the items
    // that parse would drop the broken ones).
    let two = "signal x, y\nregion a = circle((0, 0) 1)\nregion b = circle((1, 1), 1)\nspec F[0, 1 in(b)\n";
    std::fs::write(&broken, two).unwrap();
    let out = ergc(&["fmt", broken.to_str().unwrap()], None);
    assert_eq!(out.status.code(), Some(1));
    assert_eq!(String::from_utf8_lossy(&out.stderr).matches("error[E0101]").count(), 2, "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(std::fs::read_to_string(&broken).unwrap(), two);

    let missing = dir.join("missing.stl");
    let out = ergc(&["fmt", missing.to_str().unwrap()], None);
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("error[E0105]"));
}

#[test]
fn a_dash_formats_standard_input_to_standard_output() {
    let out = ergc(&["fmt", "-"], Some(MESSY));
    assert_eq!(out.status.code(), Some(0));
    assert_eq!(String::from_utf8_lossy(&out.stdout), TIDY);
    let out = ergc(&["fmt", "--check", "-"], Some(TIDY));
    assert_eq!(out.status.code(), Some(0));
}

// ---- the user's layout ----------------------------------------------------------------------

#[test]
fn a_spec_written_one_conjunct_per_line_stays_so() {
    let text = "region a = circle((1, 0), 0.5)\nregion b = circle((2, 0), 0.5)\n\n\
                spec F[0, 10] in(a)\n  and F[10, 20] in(b) &\n  G[0, 20] x <= 4\n";
    let out = check_guarantees("one per line", text).unwrap();
    assert!(out.ends_with("spec F[0, 10] in(a)\n   & F[10, 20] in(b)\n   & G[0, 20] x <= 4\n"), "{out}");
    // Breaks where the user made them, and none elsewhere (the patrol's three per line).
    let patrol = "spec F[0, 10] in(a) & F[10, 20] in(b)\n   & F[20, 30] in(a) & F[30, 40] in(b)\n";
    let out = check_guarantees("patrol", patrol).unwrap();
    assert_eq!(out, patrol);
    // A `let` puts `&` under its first operand; a disjunction breaks as a conjunction does.
    let lets = "let visit = F[0, 10] in(a) |\nF[10, 20] in(b)\nspec visit\n";
    let out = check_guarantees("let", lets).unwrap();
    assert!(out.starts_with("let visit = F[0, 10] in(a)\n          | F[10, 20] in(b)\n"), "{out}");
}

#[test]
fn a_spec_longer_than_the_line_width_gets_one_conjunct_per_line() {
    let clauses: Vec<String> = (0..8).map(|k| format!("F[{}, {}] in(s{})", 10 * k, 10 * k + 10, k % 3 + 1)).collect();
    let text = format!("spec {}\n", clauses.join(" & "));
    assert!(text.len() > ergc::syntax::print::MAX_WIDTH);
    let out = check_guarantees("long", &text).unwrap();
    let want = format!("spec {}\n", clauses.join("\n   & "));
    assert_eq!(out, want);
    assert!(out.lines().all(|l| l.len() <= ergc::syntax::print::MAX_WIDTH));
    // One that fits stays on its line.
    let short = "spec F[0, 10] in(s1) & G[0, 20] x <= 4\n";
    assert_eq!(check_guarantees("short", short).unwrap(), short);
}

#[test]
fn the_users_alignment_of_item_equals_signs_is_kept() {
    let aligned = "obstacle pillar_left  = box((2, -3, 0), (2.6, -0.3, 3))\nobstacle pillar_right = box((2, 1.3, 0), (2.6, 4, 3))\nobstacle boulder      = ball((5.5, 0, 1.2), 0.6)\n\n\
                   region waypoint    = ball((4, 0.5, 1.5), 0.5)\nregion destination = ball((7.5, -1, 1), 0.5)\n\n\
                   spec F[5, 30] in(waypoint) & F[30, 50] in(destination)\n";
    assert_eq!(check_guarantees("aligned", aligned).unwrap(), aligned);
    // Not aligned by the user: one space each, as before.
    let ragged =
        "region waypoint  = ball((4, 0.5, 1.5), 0.5)\nregion destination = ball((7.5, -1, 1), 0.5)\n\nspec F[5, 30] in(waypoint)\n";
    let out = check_guarantees("ragged", ragged).unwrap();
    assert!(out.starts_with("region waypoint = ball((4, 0.5, 1.5), 0.5)\nregion destination = ball"), "{out}");
    // Params aligned, and a blank line ends a run.
    let params = "param gap = 0.6\nparam r   = 0.8\n\nparam long_name = 1\nregion g = circle((gap, r), long_name)\nspec F[0, 1] in(g)\n";
    let out = check_guarantees("params", params).unwrap();
    assert!(out.starts_with("param gap = 0.6\nparam r   = 0.8\n\nparam long_name = 1\n"), "{out}");
}

/// A hard-linked file is formatted in place: every name sees the new text, the inode is the
/// same, and no temporary is left; a file with one name keeps the rename (a new inode).
#[cfg(unix)]
#[test]
fn fmt_keeps_hard_links() {
    use std::os::unix::fs::MetadataExt;
    let dir = temp_dir("hardlink");
    let file = dir.join("mission.stl");
    let link = dir.join("alias.stl");
    std::fs::write(&file, MESSY).unwrap();
    std::fs::hard_link(&file, &link).unwrap();
    let inode = std::fs::metadata(&file).unwrap().ino();
    let out = ergc(&["fmt", file.to_str().unwrap()], None);
    assert_eq!(out.status.code(), Some(0), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(std::fs::read_to_string(&file).unwrap(), TIDY);
    assert_eq!(std::fs::read_to_string(&link).unwrap(), TIDY, "the other name sees the formatted text");
    assert_eq!(std::fs::metadata(&file).unwrap().ino(), inode);
    assert_eq!(std::fs::metadata(&file).unwrap().nlink(), 2);
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 2, "no temporary is left");
    // One name: written through a temporary and a rename, as before.
    let single = dir.join("single.stl");
    std::fs::write(&single, MESSY).unwrap();
    let inode = std::fs::metadata(&single).unwrap().ino();
    assert_eq!(ergc(&["fmt", single.to_str().unwrap()], None).status.code(), Some(0));
    assert_eq!(std::fs::read_to_string(&single).unwrap(), TIDY);
    assert_ne!(std::fs::metadata(&single).unwrap().ino(), inode);
}
