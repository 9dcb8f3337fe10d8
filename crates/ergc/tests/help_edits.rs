//! Help texts that suggest an edit: the edit, applied to the spec that gets the help, gives a
//! file that checks (and compiles). A help that is advice which does not work is a bug.

use ergc::diagnostics::Diagnostic;
use ergc::pipeline::{front_end, load};

fn spec(path: &str) -> String {
    std::fs::read_to_string(format!("{}/../../{path}", env!("CARGO_MANIFEST_DIR"))).unwrap()
}

fn helps(text: &str) -> Vec<(String, String)> {
    let fe = front_end(0, text, &Default::default());
    fe.diagnostics.iter().map(|d: &Diagnostic| (d.code.to_string(), d.help.clone().unwrap_or_default())).collect()
}

/// `text` checks without errors (and, with a plant, compiles).
fn accepted(text: &str) -> bool {
    let fe = front_end(0, text, &Default::default());
    if fe.has_errors() {
        return false;
    }
    !text.contains("plant ") || load(0, text, &Default::default()).is_ok()
}

#[test]
fn a_region_used_as_a_formula_is_fixed_by_in() {
    let text = spec("specs/errors/E0212-region-as-formula.stl");
    let h = helps(&text);
    assert!(h.iter().any(|(c, help)| c == "E0212" && help.contains("`in(goal)`")), "{h:?}");
    assert!(accepted(&text.replace("F[5, 30] goal", "F[5, 30] in(goal)")));
}

#[test]
fn a_bare_signal_is_fixed_by_the_comparison_suggested() {
    let text = spec("specs/errors/E0212-bare-signal.stl");
    let h = helps(&text);
    assert!(h.iter().any(|(c, help)| c == "E0212" && help.contains("`x > 0`")), "{h:?}");
    assert!(accepted(&text.replace("spec x until[0:1] y", "spec (x > 0) until[0:1] (y > 0)")));
}

#[test]
fn a_hash_comment_is_fixed_by_slashes() {
    let text = spec("specs/errors/E0101-hash-comment.stl");
    let h = helps(&text);
    assert!(h.iter().any(|(c, help)| c == "E0101" && help.contains("`//`")), "{h:?}");
    assert!(accepted(&text.replacen('#', "//", 1)));
    // No such help where `#` is not the problem.
    assert!(helps("signal x\nspec G[0, 1] (x > )\n").iter().all(|(_, help)| !help.contains("comments")));
}

#[test]
fn an_unreachable_deadline_is_fixed_by_the_window_end_suggested() {
    let text = spec("specs/errors/W0311-unreachable-deadline.stl");
    let loaded = load(0, &text, &Default::default()).expect("it compiles, with a warning");
    let w: Vec<Diagnostic> = loaded.warnings.iter().filter(|d| d.code.to_string() == "W0311").cloned().collect();
    assert_eq!(w.len(), 1, "{w:?}");
    assert!(w[0].message.contains("cannot be completed by t = 3 s"), "{}", w[0].message);
    let help = w[0].help.clone().unwrap();
    // The help's example window end, `[…, N]`.
    let end: f64 = help.split("[…, ").nth(1).and_then(|r| r.split(']').next()).and_then(|n| n.parse().ok()).expect("an example window");
    let edited = text.replace("spec F[0, 3] in(goal)", &format!("spec F[0, {end}] in(goal)"));
    let loaded = load(0, &edited, &Default::default()).expect("the edited file compiles");
    assert!(loaded.warnings.iter().all(|d| d.code.to_string() != "W0311"), "{:?}", loaded.warnings);
}

#[test]
fn an_unclosed_brace_is_pointed_at_and_closing_it_fixes_the_file() {
    let text = spec("specs/errors/E0101-unclosed-brace.stl");
    let fe = front_end(0, &text, &Default::default());
    let d = fe.diagnostics.iter().find(|d| d.code.to_string() == "E0101").expect("E0101");
    assert!(d.help.as_deref().is_some_and(|h| h.contains("close the block with `}`")), "{d:?}");
    let brace = text.find("double_integrator {").unwrap() + "double_integrator ".len();
    assert!(d.labels.iter().any(|l| l.span.start as usize == brace && l.message.contains("not closed")), "{d:?}");
    assert!(accepted(&text.replace("\nregion goal", "}\nregion goal")));
}

#[test]
fn conflicting_funnels_are_fixed_by_either_edit_the_help_names() {
    // E0312: "move the reach task's window outside the `G`'s …, or make the regions overlap".
    let text = spec("specs/errors/E0312-disjoint-regions.stl");
    let Err(errors) = load(0, &text, &Default::default()) else { panic!("the compiler must refuse it") };
    let e = errors.iter().find(|d| d.code.to_string() == "E0312").expect("E0312");
    assert!(e.help.as_deref().is_some_and(|h| h.contains("outside the `G`'s") && h.contains("overlap")), "{e:?}");
    assert_eq!(e.labels.len(), 2, "both spans: {e:?}");
    assert!(!accepted(&text));
    // Disjoint windows: the hold starts after the reach task's window.
    assert!(accepted(&text.replace("G[0, 20] in(right)", "G[12, 20] in(right)")));
    // Overlapping regions: `right` grown to contain `left` (and the start, which G[0, …] needs).
    assert!(accepted(&text.replace("region right = circle((3, 0), 1)", "region right = circle((-2.5, 0), 3)")));
}

#[test]
fn e0311_with_eta_given_is_fixed_by_letting_the_compiler_choose_eta() {
    let text = spec("specs/errors/E0311-eta-too-small.stl");
    let Err(errors) = load(0, &text, &Default::default()) else { panic!("the compiler must refuse it") };
    let e = errors.iter().find(|d| d.code.to_string() == "E0311").expect("E0311");
    assert!(e.help.as_deref().is_some_and(|h| h.contains("remove `eta = 1`")), "{e:?}");
    assert!(!accepted(&text));
    assert!(accepted(&text.replace("governor { eta = 1 }\n", "")));
}

#[test]
fn e0311_without_eta_is_fixed_by_widening_the_region() {
    let text = spec("specs/errors/E0311-shallow-start.stl");
    let Err(errors) = load(0, &text, &Default::default()) else { panic!("the compiler must refuse it") };
    let help = errors.iter().find(|d| d.code.to_string() == "E0311").and_then(|d| d.help.clone()).expect("E0311 with a help");
    // No η helps (the compiler tried them all): the help says so and points at the region.
    assert!(help.contains("no η in the range works") && help.contains("widen the region"), "{help}");
    assert!(accepted(&text.replace("circle((0.05, 0), 0.1)", "circle((0.05, 0), 0.5)")));
}

#[test]
fn overlapping_dwells_are_fixed_by_either_edit_the_help_names() {
    // E0312 for two `G`: "give the two `G` tasks windows that do not overlap, or make their
    // regions overlap".
    let text = spec("specs/errors/E0312-overlapping-dwells.stl");
    let Err(errors) = load(0, &text, &Default::default()) else { panic!("the compiler must refuse it") };
    let e = errors.iter().find(|d| d.code.to_string() == "E0312").expect("E0312");
    assert!(e.message.contains("[20, 30]"), "the interval is named: {e:?}");
    assert_eq!(e.labels.len(), 2, "both spans: {e:?}");
    assert!(e.help.as_deref().is_some_and(|h| h.contains("do not overlap") && h.contains("regions overlap")), "{e:?}");
    // Windows that do not overlap: the charger after the bay.
    assert!(accepted(&text.replace("G[20, 30] in(charger)", "G[40, 50] in(charger)")));
    // Regions that overlap: the charger moved onto the bay's edge.
    assert!(accepted(&text.replace("region charger = circle((5, -3), 0.8)", "region charger = circle((5, 2), 0.8)")));
}

/// What a newcomer types first: `;` between entries. The help names the comma, and the comma
/// fixes the file.
#[test]
fn a_semicolon_between_entries_is_fixed_by_a_comma() {
    let text = "plant double_integrator { kp = -4; kd = -4; start = (0, 0) }\nregion goal = circle((3, 4), 0.5)\nspec F[5, 30] in(goal)\n";
    let h = helps(text);
    assert!(h.iter().any(|(c, help)| c == "E0101" && help.contains("replace `;` by `,`")), "{h:?}");
    // No "this `{` is not closed": the block is closed, the `;` is the problem.
    let fe = front_end(0, text, &Default::default());
    assert!(fe.diagnostics.iter().all(|d| d.labels.len() == 1), "{:?}", fe.diagnostics);
    assert!(accepted(&text.replace(';', ",")));
    // The spec file of it too.
    let text = spec("specs/errors/E0101-semicolon-entries.stl");
    assert!(helps(&text).iter().any(|(c, help)| c == "E0101" && help.contains("replace `;` by `,`")));
    assert!(accepted(&text.replace("-6; kd", "-6, kd")));
}

/// Named shape arguments are accepted as written, in any order, and mean the same shape.
#[test]
fn shapes_take_named_arguments() {
    let plain = "plant double_integrator { kp = -4, kd = -4, start = (0, 0) }\nregion goal = circle((5, 3), 0.6)\nobstacle rock = box((1, 1), (2, 2))\nspec F[5, 30] in(goal)\n";
    let named = plain
        .replace("circle((5, 3), 0.6)", "circle(radius = 0.6, center = (5, 3))")
        .replace("box((1, 1), (2, 2))", "box(min = (1, 1), max = (2, 2))");
    let a = front_end(0, plain, &Default::default()).mission.expect("checks");
    let b = front_end(0, &named, &Default::default()).mission.expect("checks");
    assert_eq!(
        format!("{:?}", a.regions.iter().map(|r| &r.shape).collect::<Vec<_>>()),
        format!("{:?}", b.regions.iter().map(|r| &r.shape).collect::<Vec<_>>())
    );
    // Mixed: unnamed first.
    assert!(accepted(&plain.replace("circle((5, 3), 0.6)", "circle((5, 3), radius = 0.6)")));
    // A misspelt name gets E0206 with the name it meant, and the suggested name fixes it.
    let typo = plain.replace("circle((5, 3), 0.6)", "circle(center = (5, 3), radus = 0.6)");
    let h = helps(&typo);
    assert!(h.iter().any(|(c, help)| c == "E0206" && help.contains("`radius`")), "{h:?}");
    assert!(accepted(&typo.replace("radus", "radius")));
    // Given twice, left out, unnamed after named: E0208, E0207, E0205.
    for (shape, code) in [
        ("circle(center = (5, 3), center = (5, 3), radius = 0.6)", "E0208"),
        ("circle(center = (5, 3))", "E0207"),
        ("circle(center = (5, 3), 0.6)", "E0205"),
        ("polygon(a = (0, 0), (1, 0), (0, 1))", "E0205"),
    ] {
        let h = helps(&plain.replace("circle((5, 3), 0.6)", shape));
        assert!(h.iter().any(|(c, _)| c == code), "{shape}: {h:?}");
    }
}

/// The spec files that parse, as (path, text).
fn parsing_specs() -> Vec<(String, String)> {
    let root = format!("{}/../../specs", env!("CARGO_MANIFEST_DIR"));
    let mut out = Vec::new();
    let mut stack = vec![std::path::PathBuf::from(root)];
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else if let Ok(text) = std::fs::read_to_string(&path) {
                if path.extension().is_some_and(|e| e == "stl") && ergc::syntax::parse(0, &text).is_ok() {
                    out.push((path.display().to_string(), text));
                }
            }
        }
    }
    out.sort();
    out
}

/// Every E0101 carries a help, and a help that names an insertion ("insert `X` before …") is
/// an edit that gets the parser further: applied at the error, the file parses or its first
/// syntax error is past the one fixed. Checked on every single-character deletion of the
/// punctuation (and of `=`) of every spec file that parses, and on the E0101 specs.
#[test]
fn every_syntax_error_has_a_help_and_insertions_get_the_parser_further() {
    let mut errors = 0;
    let mut insertions = 0;
    let mut failures = Vec::new();
    let mut check = |text: &str, origin: &str| {
        let Err(e) = ergc::syntax::parse(0, text) else { return };
        let d = Diagnostic::from(&e);
        if d.code.to_string() != "E0101" {
            return;
        }
        errors += 1;
        let help = d.help.clone().unwrap_or_else(|| panic!("{origin}: E0101 without a help: {d:?}"));
        let Some(rest) = help.strip_prefix("insert `") else { return };
        let token = rest.split('`').next().unwrap();
        let at = e.span().start as usize;
        let edited = format!("{}{token}{}", &text[..at], &text[at..]);
        insertions += 1;
        if let Err(again) = ergc::syntax::parse(0, &edited) {
            let moved = again.span().start as usize;
            if moved <= at + token.len() {
                let line = |t: &str, at: usize| t[t[..at].rfind('\n').map_or(0, |n| n + 1)..].lines().next().unwrap_or("").to_string();
                failures.push(format!(
                    "{origin}: `{help}` does not get the parser further: `{}` → `{}`",
                    line(text, at),
                    line(&edited, at)
                ));
            }
        }
    };
    for (path, text) in parsing_specs() {
        for (i, c) in text.char_indices().filter(|(_, c)| ",()[]{}=".contains(*c)) {
            // Deletions inside comments change nothing.
            let line_start = text[..i].rfind('\n').map_or(0, |n| n + 1);
            if text[line_start..i].contains("//") {
                continue;
            }
            let mutated = format!("{}{}", &text[..i], &text[i + c.len_utf8()..]);
            check(&mutated, &format!("{path} without byte {i} (`{c}`)"));
        }
    }
    for name in [
        "E0101-missing-equals",
        "E0101-unclosed-brace",
        "E0101-unclosed-window",
        "E0101-hash-comment",
        "E0101-three-broken-items",
        "E0101-semicolon-entries",
    ] {
        check(&spec(&format!("specs/errors/{name}.stl")), name);
    }
    assert!(failures.is_empty(), "{} of {insertions} insertions:\n{}", failures.len(), failures.join("\n"));
    assert!(errors > 1000 && insertions > 500, "{errors} errors, {insertions} insertions");
}

#[test]
fn slack_under_the_minimum_norm_governor_is_fixed_by_removing_guide_none() {
    // W0311 "removing `guide = none` … lets the compiler add a guide": on the paper's first
    // mission with the guide turned off, the edit gives the paper mission, which runs without slack.
    let text = spec("specs/examples/double_integrator_min_norm.stl");
    let loaded = load(0, &text, &Default::default()).expect("it compiles, with a warning");
    let w: Vec<&Diagnostic> = loaded.warnings.iter().filter(|d| d.code.to_string() == "W0311").collect();
    assert!(!w.is_empty(), "{:?}", loaded.warnings);
    assert!(w.iter().all(|d| d.help.as_deref().is_some_and(|h| h.contains("removing `guide = none`"))), "{w:?}");
    let line = text.lines().find(|l| l.trim_start().starts_with("guide")).expect("the guide line");
    let edited = text.replacen(&format!("{line}\n"), "", 1);
    assert!(edited.lines().all(|l| !l.trim_start().starts_with("guide")), "the entry removed");
    let loaded = load(0, &edited, &Default::default()).expect("the edited file compiles");
    assert!(loaded.warnings.iter().all(|d| d.code.to_string() != "W0311"), "{:?}", loaded.warnings);
    // And the lever is not offered where the guide is on.
    let paper = spec("specs/paper/double_integrator.stl");
    let loaded = load(0, &paper, &Default::default()).expect("the paper mission compiles");
    assert!(loaded.warnings.iter().all(|d| !d.help.as_deref().unwrap_or("").contains("guide = none")));
}

#[test]
fn reaches_too_far_apart_are_fixed_by_the_window_end_named() {
    // E0312 "no window of the second task ending before N s can work: end it later (e.g. `…, M]`)":
    // the example end removes the refusal, and one before N keeps it.
    let text = spec("specs/errors/E0312-too-far-reaches.stl");
    let Err(errors) = load(0, &text, &Default::default()) else { panic!("the compiler must refuse it") };
    let d = errors.iter().find(|d| d.code.to_string() == "E0312").expect("E0312");
    assert_eq!(d.labels.len(), 2, "both spans: {d:?}");
    let help = d.help.clone().unwrap();
    let end: f64 = help.split("(e.g. `…, ").nth(1).and_then(|r| r.split(']').next()).and_then(|n| n.parse().ok()).expect("an example end");
    let need: f64 = help.split("ending before ").nth(1).and_then(|r| r.split(' ').next()).and_then(|n| n.parse().ok()).expect("the bound");
    assert!(end >= need);
    assert!(accepted(&text.replace("F[30, 32] in(charger)", &format!("F[30, {end}] in(charger)"))));
    let short = text.replace("F[30, 32] in(charger)", &format!("F[30, {}] in(charger)", need - 0.01));
    assert!(load(0, &short, &Default::default()).is_err_and(|e| e.iter().any(|d| d.code.to_string() == "E0312")));
    // Putting the regions closer works too.
    assert!(accepted(&text.replace("circle((14, 0), 1)", "circle((8, 0), 1)")));
}

/// The narrow passage with `lyapunov = optimized`, the compiler choosing η, and a 0.5 m gap: its
/// construction leans on slack, and W0311 names three levers (a longer window, the governor's
/// `u_max`, its `gain`) while saying that none is sure to help. Each one, applied alone, removes
/// the slack on this mission.
#[test]
fn slack_with_eta_chosen_names_levers_that_each_remove_it_here() {
    let base = spec("specs/examples/narrow_passage_optimized.stl");
    let eta = base.lines().find(|l| l.trim_start().starts_with("eta")).expect("the eta line");
    let text = base.replacen(&format!("{eta}\n"), "", 1).replace("param gap  = 0.6", "param gap  = 0.5");
    let loaded = load(0, &text, &Default::default()).expect("it compiles, with a warning");
    let w: Vec<&Diagnostic> = loaded.warnings.iter().filter(|d| d.code.to_string() == "W0311").collect();
    assert_eq!(w.len(), 1, "{:?}", loaded.warnings);
    assert!(w[0].message.contains("relies on slack"), "{}", w[0].message);
    let help = w[0].help.as_deref().unwrap_or("");
    assert!(help.contains("a longer window") && help.contains("`u_max` or `gain`"), "{help}");
    let u_max = text.lines().find(|l| l.trim_start().starts_with("u_max     = 3.0")).expect("the governor's u_max");
    for (lever, edited) in [
        ("a longer window", text.replace("F[5, 30] in(goal1)", "F[5, 40] in(goal1)")),
        ("the governor's u_max ×2", text.replace(u_max, &u_max.replace("3.0", "6.0"))),
        ("the governor's gain ×2", text.replace("param kg   = 1.0", "param kg   = 2.0")),
    ] {
        assert_ne!(edited, text, "{lever}: the edit applies");
        let loaded = load(0, &edited, &Default::default()).unwrap_or_else(|e| panic!("{lever}: {e:?}"));
        assert!(loaded.warnings.iter().all(|d| d.code.to_string() != "W0311"), "{lever}: {:?}", loaded.warnings);
    }
}

/// W0311 "removing `eta` … lets the compiler search its range": on the optimized-P narrow passage
/// (η = 1 given), the edit removes the slack.
#[test]
fn slack_with_eta_given_is_fixed_here_by_removing_eta() {
    let text = spec("specs/examples/narrow_passage_optimized.stl");
    let loaded = load(0, &text, &Default::default()).expect("it compiles, with a warning");
    let w: Vec<&Diagnostic> = loaded.warnings.iter().filter(|d| d.code.to_string() == "W0311").collect();
    assert_eq!(w.len(), 1, "{:?}", loaded.warnings);
    assert!(w[0].help.as_deref().is_some_and(|h| h.contains("removing `eta`")), "{w:?}");
    let eta = text.lines().find(|l| l.trim_start().starts_with("eta")).expect("the eta line");
    let edited = text.replacen(&format!("{eta}\n"), "", 1);
    let loaded = load(0, &edited, &Default::default()).expect("the edited file compiles");
    assert!(loaded.warnings.iter().all(|d| d.code.to_string() != "W0311"), "{:?}", loaded.warnings);
}

/// docs/errors/W0504.md's fix for the pen (widen the slit to a way the planner accepts): the
/// stalled governor's mission with the page's two wall lines runs safe and satisfied, without W0504.
#[test]
fn a_stalled_governor_is_fixed_by_the_explain_pages_edit() {
    let text = spec("specs/examples/stalled_governor.stl");
    let page = spec("docs/errors/W0504.md");
    let fix = page.split("A fix:").nth(1).expect("the page's fix");
    let block = fix.split("```stl\n").nth(1).and_then(|b| b.split("```").next()).expect("the fix's code block");
    let mut edited = text.clone();
    for line in block.lines().filter(|l| l.starts_with("obstacle ")) {
        let name = line.split_whitespace().nth(1).unwrap();
        let old = text.lines().find(|l| l.split_whitespace().nth(1) == Some(name)).expect("the obstacle in the spec");
        edited = edited.replace(old, line);
    }
    assert_ne!(edited, text);
    let stalled = |t: &str| {
        let loaded = load(0, t, &Default::default()).expect("it compiles");
        let run = ergc::pipeline::simulate(&loaded, ergc::check::typed::Controller::Erg).expect("it runs");
        (run.report.events.iter().any(|e| e.code.to_string() == "W0504"), run.success())
    };
    assert_eq!(stalled(&text), (true, false), "the spec as shipped stalls");
    assert_eq!(stalled(&edited), (false, true), "the page's fix runs safe and satisfied");
}

#[test]
fn a_window_shorter_than_the_planned_route_is_fixed_by_the_window_end_named() {
    // E0312 from the start, along the planned route: "no window of this task ending before N s
    // can work: end it later (e.g. `…, M]`)". The example end removes the refusal, one before N
    // keeps it, and the straight distance alone (the wall removed) would not refuse the window.
    let text = spec("specs/errors/E0312-route-too-long.stl");
    let Err(errors) = load(0, &text, &Default::default()) else { panic!("the compiler must refuse it") };
    let d = errors.iter().find(|d| d.code.to_string() == "E0312").expect("E0312");
    assert!(d.notes.iter().any(|n| n.contains("along the shortest route")), "{d:?}");
    let help = d.help.clone().unwrap();
    let end: f64 = help.split("(e.g. `…, ").nth(1).and_then(|r| r.split(']').next()).and_then(|n| n.parse().ok()).expect("an example end");
    let need: f64 = help.split("ending before ").nth(1).and_then(|r| r.split(' ').next()).and_then(|n| n.parse().ok()).expect("the bound");
    assert!(end >= need);
    let edited = text.replace("F[0, 2] in(dock)", &format!("F[0, {end}] in(dock)"));
    assert!(load(0, &edited, &Default::default()).is_ok_or_no_e0312());
    let short = text.replace("F[0, 2] in(dock)", &format!("F[0, {}] in(dock)", need - 0.01));
    assert!(load(0, &short, &Default::default()).is_err_and(|e| e.iter().any(|d| d.code.to_string() == "E0312")));
    let open = text.replace("obstacle wall = box((1.4, -6), (1.6, 6))", "");
    assert!(load(0, &open, &Default::default()).is_ok_or_no_e0312());
}

/// Whether a load result has no E0312 (it may still fail to meet the window, W0311).
trait NoE0312 {
    fn is_ok_or_no_e0312(&self) -> bool;
}

impl<T> NoE0312 for Result<T, Vec<ergc::diagnostics::Diagnostic>> {
    fn is_ok_or_no_e0312(&self) -> bool {
        match self {
            Ok(_) => true,
            Err(e) => e.iter().all(|d| d.code.to_string() != "E0312"),
        }
    }
}
