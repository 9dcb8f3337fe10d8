//! The complete examples in docs/language.md (```stl blocks with a `spec`) check cleanly, and
//! every code the reference mentions exists.

use ergc::check::CheckOptions;
use ergc::diagnostics::Code;
use ergc::pipeline::front_end;

const LANGUAGE: &str = include_str!("../../../docs/language.md");

#[test]
fn language_reference_examples_check() {
    let mut blocks = 0;
    let mut rest = LANGUAGE;
    while let Some(start) = rest.find("```stl\n") {
        let body = &rest[start + 7..];
        let end = body.find("```").expect("closed code block");
        let block = &body[..end];
        rest = &body[end + 3..];
        if !block.contains("spec ") {
            continue;
        }
        blocks += 1;
        let fe = front_end(0, block, &CheckOptions::default());
        assert!(fe.diagnostics.is_empty(), "docs/language.md example does not check:\n{block}\n{:?}", fe.diagnostics);
    }
    assert!(blocks >= 2);
}

#[test]
fn codes_mentioned_exist() {
    let bytes = LANGUAGE.as_bytes();
    let mut seen = 0;
    for i in 0..bytes.len().saturating_sub(4) {
        let word = &bytes[i..i + 5];
        let boundary = i == 0 || !bytes[i - 1].is_ascii_alphanumeric();
        if boundary && matches!(word[0], b'E' | b'W') && word[1..].iter().all(u8::is_ascii_digit) {
            let code = std::str::from_utf8(word).unwrap();
            assert!(code.parse::<Code>().is_ok(), "docs/language.md mentions {code}, which is not a code");
            seen += 1;
        }
    }
    assert!(seen > 20);
}

/// Every code the front end can report has a file under specs/errors/ that expects it.
#[test]
fn every_front_end_code_has_an_error_spec() {
    // Not the front end's: E0105 and E0106 (the CLI cannot read the input or write the outputs,
    // tested in tests/cli.rs and tests/reliability.rs; E0107, a closed standard output, in
    // tests/cli.rs), the compiler's E0311, E0312, E0412, E0413, E0414 (tested in tests/reliability.rs)
    // and W0311, W0412, W0413 (the HOCBF's, tested in src/sim/hocbf.rs, tests/compare.rs and by
    // the `// hocbf-expect:` headers of tests/specs.rs), the sweep's E0415, the
    // tuner's E0420, E0422–E0429, W0420–W0425, W0429 (tested in src/tune/, tests/tune.rs and, E0428,
    // tests/lyapunov.rs), and the
    // run-time, trace and sweep-shard ranges (E07xx: crates/ergc-cli/tests/sweep_shards.rs,
    // pipeline/shard.rs).
    let elsewhere = [
        "E0105", "E0106", "E0107", "E0311", "E0312", "E0412", "E0413", "E0414", "E0415", "W0311", "W0412", "W0413", "E0420", "E0422",
        "E0423", "E0424", "E0425", "E0426", "E0427", "E0428", "E0429", "W0420", "W0421", "W0422", "W0423", "W0424", "W0425", "W0429",
    ];
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../specs/errors");
    let mut expected = std::collections::BTreeSet::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let bytes = std::fs::read(entry.unwrap().path()).unwrap();
        for line in String::from_utf8_lossy(&bytes).lines() {
            if let Some(rest) = line.strip_prefix("// expect:") {
                expected.insert(rest.split('@').next().unwrap().trim().to_string());
            }
        }
    }
    for code in Code::ALL {
        let c = code.as_str();
        if elsewhere.contains(&c) || c.starts_with("E05") || c.starts_with("W05") || c.starts_with("E06") || c.starts_with("E07") {
            continue;
        }
        assert!(expected.contains(c), "no spec under specs/errors/ expects {c}");
    }
}

// ---- links, anchors and paths ------------------------------------------------------------------

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").canonicalize().unwrap()
}

/// Every file of the repository with one of `exts` (build outputs, virtual environments and
/// git's own files skipped), relative to the root.
fn files(exts: &[&str]) -> Vec<PathBuf> {
    let root = root();
    let mut out = Vec::new();
    let mut stack = vec![root.clone()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            let name = path.file_name().unwrap().to_string_lossy().to_string();
            if path.is_dir() {
                let hidden = name.starts_with('.') && name != ".ci";
                let generated = ["target", "node_modules", "corpus", "artifacts"].contains(&name.as_str());
                if !hidden && !generated {
                    stack.push(path);
                }
            } else if exts.iter().any(|e| name.ends_with(e)) {
                out.push(path.strip_prefix(&root).unwrap().to_path_buf());
            }
        }
    }
    out.sort();
    out
}

/// GitHub's anchor for a heading: of its text (a link `[text](url)` counts as `text`), lower
/// case, punctuation other than `-` and `_` removed, spaces become `-`.
fn slug(heading: &str) -> String {
    let mut text = String::new();
    let mut rest = heading;
    while let Some(i) = rest.find("](") {
        let close = rest[i..].find(')').map_or(rest.len(), |j| i + j + 1);
        text.push_str(&rest[..i]);
        rest = &rest[close..];
    }
    text.push_str(rest);
    text.trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || *c == '-' || *c == '_' || *c == ' ')
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

/// The anchors of a Markdown file: its headings' slugs (a repeated slug gets `-1`, `-2`, …),
/// outside fenced code blocks.
fn anchors(text: &str) -> BTreeSet<String> {
    let mut seen: BTreeMap<String, usize> = BTreeMap::new();
    let mut out = BTreeSet::new();
    let mut fenced = false;
    for line in text.lines() {
        if line.trim_start().starts_with("```") {
            fenced = !fenced;
            continue;
        }
        if fenced {
            continue;
        }
        let hashes = line.chars().take_while(|c| *c == '#').count();
        if (1..=6).contains(&hashes) && line[hashes..].starts_with(' ') {
            let s = slug(&line[hashes..]);
            let n = seen.entry(s.clone()).or_insert(0);
            out.insert(if *n == 0 { s.clone() } else { format!("{s}-{n}") });
            *n += 1;
        }
    }
    out
}

/// Where a cited path points, if it exists: relative to the citing file's directory, to the
/// repository root, or (for `src/…` and `tests/…`, the crate-relative paths of comments and
/// the crate docs) to one of the crates.
fn resolve(citing: &Path, target: &str) -> Option<PathBuf> {
    let root = root();
    let mut candidates = vec![root.join(citing.parent().unwrap()).join(target), root.join(target)];
    if target.starts_with("src/") || target.starts_with("tests/") || target.starts_with("benches/") || target.starts_with("examples/") {
        for krate in std::fs::read_dir(root.join("crates")).unwrap() {
            candidates.push(krate.unwrap().path().join(target));
        }
    }
    candidates.into_iter().find(|p| p.exists())
}

/// Anchors of sections that other work in progress adds to docs/method.md (its citations may
/// merge before its sections): `(file name, anchor)`. Remove an entry once its heading exists.
const PENDING_ANCHORS: &[(&str, &str)] = &[];

/// The citations of `text` (from file `citing`): Markdown link targets `](…)`, and in prose,
/// shell blocks or comments the words that look like repository paths (`docs/x.md#y`,
/// `crates/…/file.rs`, `specs/…`, `src/…`, `tests/…`), each with its line number.
fn citations(citing: &Path, text: &str) -> Vec<(usize, String)> {
    let md = citing.extension().is_some_and(|e| e == "md");
    let mut out = Vec::new();
    // Inside a fenced block: `Some(whether it is a shell block)`, whose paths count.
    let mut fenced: Option<bool> = None;
    for (n, line) in text.lines().enumerate() {
        if md && line.trim_start().starts_with("```") {
            let info = line.trim_start().trim_start_matches('`').trim();
            fenced = match fenced {
                Some(_) => None,
                None => Some(["sh", "bash", "console", "shell"].contains(&info)),
            };
            continue;
        }
        match fenced {
            Some(false) => continue,
            Some(true) => {
                for word in line.split_whitespace() {
                    if ["docs/", "specs/", "crates/", "bench/", "editors/"].iter().any(|p| word.starts_with(p)) && !word.contains('*') {
                        out.push((n + 1, word.trim_end_matches(['"', '\'']).to_string()));
                    }
                }
                continue;
            }
            None => {}
        }
        // In Rust and TOML files, only comments cite.
        let line = if md {
            line
        } else {
            match line.find("//").or_else(|| if citing.extension().is_some_and(|e| e == "toml") { line.find('#') } else { None }) {
                Some(i) => &line[i..],
                None => continue,
            }
        };
        if md {
            let mut rest = line;
            while let Some(i) = rest.find("](") {
                let after = &rest[i + 2..];
                let end = after.find(')').unwrap_or(after.len());
                let target = after[..end].split_whitespace().next().unwrap_or("");
                // (`F[5,30](r1 > 0)` in a table is a formula, not a link.)
                let path_like = target.starts_with('#') || target.contains('.') || target.contains('/');
                if path_like && !target.contains("://") && !target.starts_with("mailto:") {
                    out.push((n + 1, target.to_string()));
                }
                rest = &after[end..];
            }
        }
        for word in line.split(|c: char| c.is_whitespace() || "`()<>\"',;[]*".contains(c)) {
            let word = word.split("::").next().unwrap_or("").trim_end_matches(['.', ':', '!', '?']);
            // Placeholders (`docs/errors/EXXXX.md`, `specs/errors/x.stl`) and what runs write
            // (ignored by git, not committed).
            let placeholder = ["EXXXX", "/CODE.", "/x.", "/NAME"].iter().any(|p| word.contains(p)) || word.ends_with('_');
            let generated = ["bench/out/", "bench/.venv", "runs/", "target/"].iter().any(|p| word.starts_with(p));
            if placeholder || generated {
                continue;
            }
            let prefixes = ["docs/", "crates/", "specs/", "editors/", "bench/", "fuzz/", "src/", "tests/", ".ci/"];
            if prefixes.iter().any(|p| word.starts_with(p) && word.len() > p.len())
                && !word.contains('*')
                && !word.contains('{')
                && !word.contains('…')
                && !word.contains("://")
                && !word.ends_with('-')
            {
                out.push((n + 1, word.to_string()));
            }
        }
    }
    out
}

/// Every relative path and `#anchor` that the documentation and the code's comments cite
/// exists: Markdown links and path-like words of README, CONTRIBUTING, docs/, editors/,
/// bench/, and the comments of every `.rs` and `Cargo.toml` file.
#[test]
fn cited_paths_and_anchors_exist() {
    let root = root();
    let mut problems = Vec::new();
    let mut checked = 0;
    let mut anchor_cache: BTreeMap<PathBuf, BTreeSet<String>> = BTreeMap::new();
    for file in files(&[".md", ".rs", "Cargo.toml"]) {
        if file.starts_with("CHANGELOG.md") || file.components().any(|c| c.as_os_str() == "snapshots") {
            // The changelog records what was, by design.
            continue;
        }
        let Ok(text) = std::fs::read_to_string(root.join(&file)) else { continue };
        for (line, cited) in citations(&file, &text) {
            let (path, anchor) = match cited.split_once('#') {
                Some((p, a)) => (p, Some(a)),
                None => (cited.as_str(), None),
            };
            let target = if path.is_empty() { Some(root.join(&file)) } else { resolve(&file, path) };
            checked += 1;
            let Some(target) = target else {
                problems.push(format!("{}:{line}: `{cited}` does not exist", file.display()));
                continue;
            };
            if let Some(anchor) = anchor.filter(|a| !a.is_empty()) {
                if target.extension().is_some_and(|e| e == "md") {
                    let anchors = anchor_cache.entry(target.clone()).or_insert_with(|| anchors(&std::fs::read_to_string(&target).unwrap()));
                    let name = target.file_name().unwrap().to_string_lossy().to_string();
                    let pending = PENDING_ANCHORS.iter().any(|(f, a)| *f == name && *a == anchor);
                    if !anchors.contains(anchor) && !pending {
                        problems.push(format!("{}:{line}: `{cited}`: no heading has the anchor `#{anchor}`", file.display()));
                    }
                }
            }
        }
    }
    assert!(problems.is_empty(), "{} stale citations:\n{}", problems.len(), problems.join("\n"));
    assert!(checked > 200, "only {checked} citations found");
}

#[test]
fn slugs_are_githubs() {
    assert_eq!(slug(" 8. Limits"), "8-limits");
    assert_eq!(slug(" `governor { … }` — the explicit reference governor"), "governor-----the-explicit-reference-governor");
    assert_eq!(slug(" What the compiler chooses"), "what-the-compiler-chooses");
    assert_eq!(slug(" Space robustness (Donzé–Maler), discrete time"), "space-robustness-donzémaler-discrete-time");
    assert_eq!(
        slug(" The quadrotor (the paper's Figure 3) — [results-quadrotor.md](results-quadrotor.md)"),
        "the-quadrotor-the-papers-figure-3--results-quadrotormd"
    );
    let a = anchors("# A\n## Notes\n```\n# not a heading\n```\n## Notes\n");
    assert_eq!(a.into_iter().collect::<Vec<_>>(), ["a", "notes", "notes-1"]);
}

/// docs/errors/README.md lists every registered code, each with its page, and nothing else.
#[test]
fn the_error_index_lists_every_code() {
    let index = std::fs::read_to_string(root().join("docs/errors/README.md")).unwrap();
    let listed: BTreeSet<String> =
        index.lines().filter_map(|l| l.strip_prefix("- [")).filter_map(|l| l.split(']').next()).map(str::to_string).collect();
    let registered: BTreeSet<String> = Code::ALL.iter().map(|c| c.as_str().to_string()).collect();
    let missing: Vec<_> = registered.difference(&listed).collect();
    let extra: Vec<_> = listed.difference(&registered).collect();
    assert!(missing.is_empty() && extra.is_empty(), "not listed: {missing:?}; listed but not registered: {extra:?}");
    for code in &registered {
        assert!(root().join(format!("docs/errors/{code}.md")).exists(), "no page for {code}");
    }
}
