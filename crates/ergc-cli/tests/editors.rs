//! The editor files in `editors/` are valid JSON, and the VS Code grammar colours exactly the
//! language's reserved words (those of `crates/ergc-syntax/grammar/ergc.pest`'s `keyword` rule).

use std::collections::BTreeSet;
use std::path::Path;

fn read(relative: &str) -> String {
    std::fs::read_to_string(Path::new(env!("CARGO_MANIFEST_DIR")).join("../..").join(relative)).unwrap()
}

fn json(relative: &str) -> serde_json::Value {
    serde_json::from_str(&read(relative)).unwrap_or_else(|e| panic!("{relative} is not JSON: {e}"))
}

/// The reserved words, as listed above the pest `keyword` rule (the syntax tests check the rule
/// against the list).
fn reserved_words() -> BTreeSet<String> {
    let pest = read("crates/ergc-syntax/grammar/ergc.pest");
    let line = pest.lines().find_map(|l| l.strip_prefix("/// words: ")).expect("a reserved-word list");
    line.split_whitespace().map(str::to_string).collect()
}

/// The words in the grammar's `\b(a|b|c)\b` keyword patterns.
fn coloured_words(grammar: &serde_json::Value) -> BTreeSet<String> {
    let repo = &grammar["repository"];
    let mut patterns: Vec<&str> = repo["keyword"]["patterns"].as_array().unwrap().iter().map(|p| p["match"].as_str().unwrap()).collect();
    patterns.push(repo["temporal"]["match"].as_str().unwrap());
    patterns
        .iter()
        .flat_map(|m| {
            let inner = m.trim_start_matches("\\b(").trim_end_matches(")\\b");
            inner.split('|').map(str::to_string).collect::<Vec<_>>()
        })
        .collect()
}

#[test]
fn the_vscode_grammar_colours_every_reserved_word() {
    let grammar = json("editors/vscode/syntaxes/ergc.tmLanguage.json");
    let reserved = reserved_words();
    assert!(reserved.len() > 20, "{reserved:?}");
    assert_eq!(coloured_words(&grammar), reserved);
}

#[test]
fn the_vscode_extension_starts_ergc_lsp_for_stl_files() {
    let package = json("editors/vscode/package.json");
    assert_eq!(package["contributes"]["languages"][0]["extensions"], serde_json::json!([".stl"]));
    assert_eq!(package["contributes"]["grammars"][0]["path"], "./syntaxes/ergc.tmLanguage.json");
    json("editors/vscode/language-configuration.json");
    let client = read("editors/vscode/extension.js");
    assert!(client.contains(r#"args: ["lsp"]"#));
}
