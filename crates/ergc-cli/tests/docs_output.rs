//! The `ergc` output quoted in the documentation is what the current binary prints.
//!
//! A quoted output is a fenced block right after a line `<!-- ergc-output: ARGS -->` (an HTML
//! comment, invisible on GitHub; `ergc explain` leaves it out): the test runs `ergc ARGS` from
//! the repository root without colour and compares its standard output then standard error,
//! trailing blanks aside, with the block. Arguments are split at spaces (no quoting).

use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").canonicalize().unwrap()
}

/// The Markdown files that may quote output: README, CONTRIBUTING, docs/ (recursively), editors/.
fn markdown() -> Vec<PathBuf> {
    let root = root();
    let mut out = vec![root.join("README.md"), root.join("CONTRIBUTING.md"), root.join("editors/README.md")];
    let mut stack = vec![root.join("docs")];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "md") {
                out.push(path);
            }
        }
    }
    out.sort();
    out
}

/// `(line, args, quoted output)` for every marker of `text`.
fn quoted(text: &str) -> Vec<(usize, String, String)> {
    let lines: Vec<&str> = text.lines().collect();
    let mut out = Vec::new();
    for (i, line) in lines.iter().enumerate() {
        let Some(args) = line.trim().strip_prefix("<!-- ergc-output:").and_then(|r| r.strip_suffix("-->")) else { continue };
        assert!(lines.get(i + 1).is_some_and(|l| l.starts_with("```")), "line {}: a marker must precede a fenced block", i + 1);
        let body: Vec<&str> = lines[i + 2..].iter().take_while(|l| !l.starts_with("```")).copied().collect();
        out.push((i + 1, args.trim().to_string(), body.join("\n")));
    }
    out
}

fn normalise(text: &str) -> String {
    text.lines().map(str::trim_end).collect::<Vec<_>>().join("\n").trim_end().to_string()
}

#[test]
fn quoted_output_matches_the_binary() {
    let root = root();
    let mut seen = 0;
    let mut problems = Vec::new();
    for file in markdown() {
        let Ok(text) = std::fs::read_to_string(&file) else { continue };
        for (line, args, expected) in quoted(&text) {
            seen += 1;
            let out = Command::new(env!("CARGO_BIN_EXE_ergc"))
                .args(args.split_whitespace())
                .current_dir(&root)
                .env("NO_COLOR", "1")
                .env_remove("CLICOLOR_FORCE")
                .output()
                .unwrap();
            let actual = normalise(&format!("{}{}", String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr)));
            if actual != normalise(&expected) {
                let shown = file.strip_prefix(&root).unwrap().display().to_string();
                problems.push(format!("{shown}:{line}: `ergc {args}` prints\n{actual}\n--- but the docs quote\n{expected}"));
            }
        }
    }
    assert!(problems.is_empty(), "{}", problems.join("\n\n"));
    assert!(seen >= 3, "only {seen} quoted outputs found");
}

#[test]
fn a_marker_reads_its_block() {
    let q = quoted("x\n<!-- ergc-output: check a.stl -->\n```text\nerror\n  here\n```\n");
    assert_eq!(q, [(2, "check a.stl".to_string(), "error\n  here".to_string())]);
}
