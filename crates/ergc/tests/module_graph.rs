//! The modules of the `ergc` crate form no dependency cycle beyond the one by design
//! (docs/ARCHITECTURE.md#module-layering): the compiler simulates to verify its funnels and to
//! build profile funnels (`compile` ↔ `sim`).
//!
//! The graph: an edge `a → b` for every `crate::b` path (`use crate::b::…`, `crate::{b, …}`,
//! `crate::b::f(…)`) outside comments in the non-test code of a module (`src/NAME.rs` and the
//! files under `src/NAME/`; `tests.rs` files and `#[cfg(test)] mod tests` blocks are left out:
//! tests sit above everything). Edges that close a cycle today and are being removed are listed in
//! [`KNOWN`]; any other cycle fails the test.

use std::collections::{BTreeMap, BTreeSet};
use std::path::Path;

/// Edges that close a cycle today, each with why it exists and how it goes away. The test
/// fails when one of them no longer exists, so that the list only shrinks.
const KNOWN: &[(&str, &str, &str)] = &[];

/// The loop by design: the compiler simulates (verification runs, profile funnels).
const BY_DESIGN: &[(&str, &str)] = &[("compile", "sim"), ("sim", "compile")];

type Graph = BTreeMap<String, BTreeSet<String>>;

/// The top-level module of `src/<path>`.
fn module_of(path: &Path) -> String {
    let first = path.components().next().unwrap().as_os_str().to_string_lossy().to_string();
    first.strip_suffix(".rs").unwrap_or(&first).to_string()
}

/// The `crate::x` module names in `text`'s code (comments and test modules removed).
fn crate_paths(text: &str, modules: &BTreeSet<String>) -> BTreeSet<String> {
    let code = match text.find("#[cfg(test)]\nmod tests") {
        Some(i) => &text[..i],
        None => text,
    };
    let mut out = BTreeSet::new();
    for line in code.lines() {
        let line = line.split("//").next().unwrap_or("");
        let mut rest = line;
        while let Some(i) = rest.find("crate::") {
            let after = &rest[i + "crate::".len()..];
            let names: Vec<&str> = if let Some(group) = after.strip_prefix('{') {
                // `crate::{a::X, b}` (one line): the first segment of each member.
                let group = group.split('}').next().unwrap_or("");
                group.split(',').map(|m| m.trim().split("::").next().unwrap_or("").trim()).collect()
            } else {
                vec![after.split(|c: char| !(c.is_alphanumeric() || c == '_')).next().unwrap_or("")]
            };
            out.extend(names.into_iter().filter(|n| modules.contains(*n)).map(str::to_string));
            rest = after;
        }
    }
    out
}

/// The module graph of the crate's `src/`.
fn graph() -> Graph {
    let src = Path::new(env!("CARGO_MANIFEST_DIR")).join("src");
    let modules: BTreeSet<String> =
        std::fs::read_dir(&src).unwrap().map(|e| module_of(Path::new(&e.unwrap().file_name()))).filter(|m| m != "lib").collect();
    let mut g: Graph = modules.iter().map(|m| (m.clone(), BTreeSet::new())).collect();
    let mut stack = vec![src.clone()];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            let name = path.file_name().unwrap().to_string_lossy().to_string();
            if path.is_dir() {
                if name != "tests" {
                    stack.push(path);
                }
                continue;
            }
            if !name.ends_with(".rs") || name == "tests.rs" {
                continue;
            }
            let relative = path.strip_prefix(&src).unwrap();
            let from = module_of(relative);
            if from == "lib" {
                continue;
            }
            for to in crate_paths(&std::fs::read_to_string(&path).unwrap(), &modules) {
                if to != from {
                    g.get_mut(&from).unwrap().insert(to);
                }
            }
        }
    }
    g
}

/// The strongly connected components with more than one module (Tarjan's algorithm).
fn cycles(g: &Graph) -> Vec<BTreeSet<String>> {
    struct State<'a> {
        g: &'a Graph,
        index: BTreeMap<&'a str, usize>,
        low: BTreeMap<&'a str, usize>,
        stack: Vec<&'a str>,
        on_stack: BTreeSet<&'a str>,
        out: Vec<BTreeSet<String>>,
    }
    fn visit<'a>(s: &mut State<'a>, v: &'a str) {
        let n = s.index.len();
        s.index.insert(v, n);
        s.low.insert(v, n);
        s.stack.push(v);
        s.on_stack.insert(v);
        for w in &s.g[v] {
            let w = w.as_str();
            if !s.index.contains_key(w) {
                visit(s, w);
                let lw = s.low[w];
                let lv = s.low.get_mut(v).unwrap();
                *lv = (*lv).min(lw);
            } else if s.on_stack.contains(w) {
                let iw = s.index[w];
                let lv = s.low.get_mut(v).unwrap();
                *lv = (*lv).min(iw);
            }
        }
        if s.low[v] == s.index[v] {
            let mut component = BTreeSet::new();
            while let Some(w) = s.stack.pop() {
                s.on_stack.remove(w);
                component.insert(w.to_string());
                if w == v {
                    break;
                }
            }
            if component.len() > 1 {
                s.out.push(component);
            }
        }
    }
    let mut s = State { g, index: BTreeMap::new(), low: BTreeMap::new(), stack: vec![], on_stack: BTreeSet::new(), out: vec![] };
    for v in g.keys() {
        if !s.index.contains_key(v.as_str()) {
            visit(&mut s, v);
        }
    }
    s.out
}

/// `g` without the edges of `remove`.
fn without(g: &Graph, remove: impl Iterator<Item = (&'static str, &'static str)>) -> Graph {
    let mut g = g.clone();
    for (a, b) in remove {
        if let Some(e) = g.get_mut(a) {
            e.remove(b);
        }
    }
    g
}

fn describe(g: &Graph, component: &BTreeSet<String>) -> String {
    let edges: Vec<String> =
        component.iter().flat_map(|a| g[a].iter().filter(|b| component.contains(*b)).map(move |b| format!("{a} → {b}"))).collect();
    format!("{{{}}}: {}", component.iter().cloned().collect::<Vec<_>>().join(", "), edges.join(", "))
}

#[test]
fn no_module_cycle_but_the_verification_loop_and_the_known_edges() {
    let g = graph();
    assert!(g.len() > 10 && g["pipeline"].contains("compile"), "the graph was not read: {g:?}");
    for (a, b, why) in KNOWN {
        assert!(g[*a].contains(*b), "`{a} → {b}` ({why}) is gone: remove it from KNOWN");
    }
    let rest = without(&g, KNOWN.iter().map(|(a, b, _)| (*a, *b)).chain(BY_DESIGN.iter().copied()));
    let found: Vec<String> = cycles(&rest).iter().map(|c| describe(&rest, c)).collect();
    assert!(found.is_empty(), "module cycles (docs/ARCHITECTURE.md#module-layering):\n{}", found.join("\n"));
    // The loop by design is there, and only it once the known edges are gone.
    assert!(g["compile"].contains("sim") && g["sim"].contains("compile"));
}

/// The planner is a stage of layer 1: it uses only the leaves, and the compiler uses it
/// (docs/ARCHITECTURE.md#module-layering).
#[test]
fn the_planner_uses_only_the_leaves_and_the_compiler_uses_it() {
    let g = graph();
    let leaves = ["number", "geometry", "limits", "jet", "smooth"];
    assert!(g["plan"].iter().all(|m| leaves.contains(&m.as_str())), "plan uses {:?}", g["plan"]);
    assert!(g["plan"].contains("geometry") && g["compile"].contains("plan"), "{:?} / {:?}", g["plan"], g["compile"]);
}

#[test]
fn only_the_verification_loop_is_a_cycle() {
    let g = graph();
    let found: Vec<String> =
        cycles(&g).iter().filter(|c| **c != BTreeSet::from(["compile".into(), "sim".into()])).map(|c| describe(&g, c)).collect();
    assert!(found.is_empty(), "module cycles:\n{}", found.join("\n"));
}

#[test]
fn the_reader_finds_grouped_and_inline_paths() {
    let modules: BTreeSet<String> = ["check", "sim", "report", "number"].iter().map(|s| s.to_string()).collect();
    let text = "use crate::{check::X, sim};\nfn f() { crate::number::human(1.0); }\n// crate::report in a comment\n#[cfg(test)]\nmod tests {\n    use crate::report;\n}\n";
    assert_eq!(crate_paths(text, &modules).into_iter().collect::<Vec<_>>(), ["check", "number", "sim"]);
    let g: Graph = [("a", vec!["b"]), ("b", vec!["c"]), ("c", vec!["a"]), ("d", vec!["a"])]
        .into_iter()
        .map(|(k, v)| (k.to_string(), v.into_iter().map(str::to_string).collect()))
        .collect();
    assert_eq!(cycles(&g), [BTreeSet::from(["a".to_string(), "b".to_string(), "c".to_string()])]);
}
