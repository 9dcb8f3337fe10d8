//! Hover text (Markdown): what a name or a formula is, from the AST, the checked mission and,
//! for a task, the compiled barrier.

use std::fmt::Write;

use super::analysis::{Analysis, Decl, DeclKind};
use ergc::check::typed::{Kind, Mission};
use ergc::compile::{Program, TaskKind};
use ergc::geometry::Shape;
use ergc::span::Span;
use ergc::syntax::ast::{Formula, ItemKind, SourceFile};
use ergc::syntax::print;

/// A number for a reader: at most 4 significant digits, no trailing zeros.
fn num(v: f64) -> String {
    if let Some(word) = ergc::number::non_finite(v) {
        return word.into();
    }
    if v == 0.0 {
        return "0".into();
    }
    let digits = (3 - v.abs().log10().floor() as i32).clamp(0, 12) as usize;
    let s = format!("{v:.digits$}");
    let s = if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s };
    if s == "-0" {
        "0".into()
    } else {
        s
    }
}

fn point(p: &[f64]) -> String {
    format!("({})", p.iter().map(|v| num(*v)).collect::<Vec<_>>().join(", "))
}

/// A shape in words: `disc, centre (1, 2), radius 0.5`.
pub fn shape_text(shape: &Shape) -> String {
    match shape {
        Shape::Ball { center, radius } => {
            let what = if center.len() == 2 { "disc" } else { "ball" };
            format!("{what} ({}-D), centre {}, radius {}", center.len(), point(center), num(*radius))
        }
        Shape::Box { lo, hi } => {
            let size: Vec<f64> = lo.iter().zip(hi).map(|(l, h)| h - l).collect();
            let size = size.iter().map(|v| num(*v)).collect::<Vec<_>>().join(" × ");
            format!("box ({}-D) from {} to {}, size {size}", lo.len(), point(lo), point(hi))
        }
        Shape::Polygon { vertices } => {
            let vs: Vec<String> = vertices.iter().map(|v| point(v)).collect();
            format!("convex polygon (2-D), {} vertices {}", vertices.len(), vs.join(", "))
        }
    }
}

fn kind_text(kind: Kind) -> &'static str {
    match kind {
        Kind::State => "**state formula** ψ: no temporal operator; a predicate the governor's barriers can enforce",
        Kind::Task => "**task** φ: in the synthesisable fragment, compiled to time-varying barriers",
        Kind::MonitorOnly => "**monitor-only**: `ergc monitor` evaluates it on a trace; the CBF construction cannot enforce it",
    }
}

/// The kind the checker gave the formula written at `span`, if the file checked.
fn kind_of(mission: Option<&Mission>, span: Span) -> Option<Kind> {
    mission?.formulas.nodes.iter().rev().find(|n| n.span == span).map(|n| n.kind)
}

/// The printed declaration of `decl` (one line, canonical spelling).
fn declaration(file: &SourceFile, decl: &Decl) -> Option<String> {
    let item = file.items.iter().find(|i| i.span == decl.item_span)?;
    Some(match &item.kind {
        ItemKind::Region { obstacle, name, shape } => {
            format!(
                "{} {} = {}",
                if *obstacle { "obstacle" } else { "region" },
                name.name,
                print::print_value(&ergc::syntax::ast::Value::Call(shape.clone()))
            )
        }
        ItemKind::Param { name, value } => format!("param {} = {}", name.name, print::print_expr(value)),
        ItemKind::Let { name, formula } => format!("let {} = {}", name.name, print::print_formula(formula)),
        ItemKind::Signal { names } => format!("signal {}", names.iter().map(|n| n.name.as_str()).collect::<Vec<_>>().join(", ")),
        ItemKind::Plant { kind, .. } => format!("plant {}", kind.name),
        ItemKind::Setting { .. } | ItemKind::Spec { .. } => return None,
    })
}

/// Hover text for a declared name.
pub fn decl_hover(file: &SourceFile, decl: &Decl, mission: Option<&Mission>, program: Option<&Program>) -> String {
    let mut s = String::new();
    if let Some(d) = declaration(file, decl) {
        let _ = writeln!(s, "```ergc\n{d}\n```");
    }
    match decl.kind {
        DeclKind::Region | DeclKind::Obstacle => {
            let region = mission.and_then(|m| m.regions.iter().find(|r| r.name == decl.name));
            match region {
                Some(r) => {
                    let _ = write!(s, "{} `{}`: {}", if r.obstacle { "obstacle" } else { "region" }, r.name, shape_text(&r.shape));
                    if let Some(o) = program.and_then(|p| p.obstacles.iter().find(|o| o.name == decl.name)) {
                        let _ = write!(s, "\n\nbarrier b_obs(g) = sd(g) − {} (inflation)", num(o.inflation));
                    }
                }
                None => s.push_str("(shape unknown: the file does not check)"),
            }
        }
        DeclKind::Param => match mission.and_then(|m| m.params.iter().find(|p| p.name == decl.name)) {
            Some(p) => {
                let _ = write!(s, "param `{}` = {}", p.name, num(p.value));
            }
            None => s.push_str("(value unknown: the file does not check)"),
        },
        DeclKind::Let => {
            let formula = file.items.iter().find_map(|i| match &i.kind {
                ItemKind::Let { name, formula } if name.span == decl.name_span => Some(formula),
                _ => None,
            });
            if let Some(kind) = formula.and_then(|f| kind_of(mission, f.unparen().span())) {
                s.push_str(kind_text(kind));
            }
        }
        DeclKind::Signal => {
            let _ = write!(s, "signal `{}`: a column of the trace `ergc monitor` reads", decl.name);
        }
        DeclKind::PlantOutput => {
            let index = ["x", "y", "z"].iter().position(|n| *n == decl.name).unwrap_or(0);
            let _ = write!(s, "`{}`: component {} of the plant's output y = Cx", decl.name, index + 1);
            if let Some(dim) = mission.and_then(|m| m.plant.as_ref()).map(|p| p.output_dim()) {
                let _ = write!(s, " ({dim}-D)");
            }
        }
    }
    s.trim_end().to_string()
}

/// The longest formula text a hover shows (a 200,000-conjunct spec is cut).
const MAX_FORMULA_CHARS: usize = 400;

/// Hover text for a formula: its canonical text (at most [`MAX_FORMULA_CHARS`] characters), its
/// kind and, for a compiled task, its barrier.
pub fn formula_hover(formula: &Formula, mission: Option<&Mission>, program: Option<&Program>) -> String {
    let mut text = print::print_formula(formula);
    if let Some((cut, _)) = text.char_indices().nth(MAX_FORMULA_CHARS) {
        text.truncate(cut);
        text.push_str(" …");
    }
    let mut s = format!("```ergc\n{text}\n```\n");
    let span = formula.unparen().span();
    match kind_of(mission, span) {
        Some(kind) => s.push_str(kind_text(kind)),
        None if mission.is_none() => s.push_str("(kind unknown: the file does not check)"),
        None => {}
    }
    let task = program.and_then(|p| p.tasks.iter().enumerate().find(|(_, t)| t.origin == span));
    if let Some((i, t)) = task {
        let f = &t.funnel;
        let what = match t.kind {
            TaskKind::Always => "G",
            TaskKind::Eventually => "F",
        };
        let _ = write!(
            s,
            "\n\ncompiled barrier b{i}(x, g, t) = h{i}(g) − λ{i}(t)·L·√(κV + ε²) − γ{i}(t), from `{what}` over [{}, {}] \
             (at the agent's level, docs/method.md#agent-level-task-barriers):\n\n\
             - γ(t) = {} until t = {}, rising {} to {} at t* = {}\n\
             - agent tube: L = {}, λ rising from 0 at t = {} to 1 at t = {}\n\
             - h(g₀) = {} at the start\n\
             - active until t = {}{}",
            num(t.window.0),
            num(t.window.1),
            num(f.gamma0),
            num(f.rise_start),
            if f.profile.is_empty() { "linearly".to_string() } else { format!("along a profile of {} knots", f.profile.len()) },
            num(f.gamma_inf),
            num(f.t_star),
            num(t.tube),
            num(t.tube_ramp.0.min(t.tube_ramp.1)),
            num(t.tube_ramp.1),
            num(t.h0),
            num(t.active_until),
            match &t.feasibility {
                Some(v) if v.verified => "\n- verified on the nominal model: its no-slack run (docs/method.md#claims)",
                Some(_) => "\n- relies on slack in the compiler's nominal run (W0311)",
                None => "",
            },
        );
    }
    // A choice, dwell or patrol the compiler resolved: what it compiled in place of the
    // conjunct this formula belongs to, and why (the monitor still checks what is written).
    if let Some(r) = program.and_then(|p| p.resolution.as_ref()) {
        for w in r.rewrites.iter().filter(|w| w.origin.file == span.file && w.origin.start <= span.start && span.end <= w.origin.end) {
            let kinds: Vec<String> = w.kinds.iter().map(ToString::to_string).collect();
            let _ = write!(
                s,
                "\n\n**compiled as** ({}): `{}`\n\n- because: {}\n- alternative {} of {}: {}\n- the monitor checks the spec as written (docs/method.md#choices)",
                kinds.join(" + "),
                w.tasks.join(" & "),
                w.reason,
                r.chosen + 1,
                r.alternatives.len(),
                r.reason,
            );
        }
    }
    s.trim_end().to_string()
}

/// Hover text at byte `offset`, and the span it is about.
pub fn hover(file: &SourceFile, offset: u32, mission: Option<&Mission>, program: Option<&Program>) -> Option<(String, Span)> {
    let analysis = Analysis::new(file);
    if let Some(u) = analysis.use_at(offset) {
        return match u.decl {
            Some(d) => Some((decl_hover(file, &analysis.decls[d], mission, program), u.span)),
            None => Some((format!("`{}` is not declared in this file", u.name), u.span)),
        };
    }
    if let Some(d) = analysis.decl_at(offset) {
        let decl = &analysis.decls[d];
        return Some((decl_hover(file, decl, mission, program), decl.name_span));
    }
    let formula = analysis.formula_at(offset)?;
    Some((formula_hover(formula, mission, program), formula.span()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_show_their_declaration_and_checked_value() {
        let src = "plant double_integrator { dim = 2, kp = -6, kd = -4, start = (0, 0) }\nparam r = 0.25 * 2\nobstacle rock = box((1, 1), (2, 3))\nregion goal = circle((4, 4), r)\nlet stay = G[0, 10] x < 5\nspec F[0, 10] in(goal) & stay & G[0, 10] in(gaol)\n";
        let ast = ergc::syntax::parse(0, src).unwrap();
        let at = |needle: &str, mission: Option<&Mission>| hover(&ast, src.find(needle).unwrap() as u32 + 1, mission, None).unwrap().0;
        // The file does not check (`gaol`): declarations only.
        assert_eq!(at("r)", None), "```ergc\nparam r = 0.25 * 2\n```\n(value unknown: the file does not check)");
        assert_eq!(at("gaol", None), "`gaol` is not declared in this file");
        let fixed = src.replace("gaol", "goal");
        let ast = ergc::syntax::parse(0, &fixed).unwrap();
        let checked = ergc::check::check(&ast, &ergc::check::CheckOptions::default());
        let mission = checked.mission.as_ref().expect("the fixed file checks");
        let at = |needle: &str| hover(&ast, fixed.find(needle).unwrap() as u32 + 1, Some(mission), None).unwrap().0;
        assert!(at("r)").ends_with("param `r` = 0.5"), "{}", at("r)"));
        assert!(at("rock").ends_with("obstacle `rock`: box (2-D) from (1, 1) to (2, 3), size 1 × 2"), "{}", at("rock"));
        assert!(at("x <").ends_with("`x`: component 1 of the plant's output y = Cx (2-D)"), "{}", at("x <"));
        assert!(at("stay &").contains("**task**"), "{}", at("stay &"));
        assert!(at("F[0, 10]").contains("**task**"), "{}", at("F[0, 10]"));
    }

    #[test]
    fn a_resolved_choice_shows_the_branch_compiled_and_why() {
        let src = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../specs/examples/either_dock.stl")).unwrap();
        let ast = ergc::syntax::parse(0, &src).unwrap();
        let checked = ergc::check::check(&ast, &ergc::check::CheckOptions::default());
        let mission = checked.mission.as_ref().expect("either_dock checks");
        let (program, _) = ergc::compile::compile(mission).expect("either_dock compiles");
        let r = program.resolution.as_ref().expect("a choice was resolved");
        let w = &r.rewrites[0];
        // Hovering on the disjunction itself (inside the conjunct as written).
        let at = src.rfind("in(dock_a) |").expect("the disjunction") as u32 + 1;
        let (text, _) = hover(&ast, at, Some(mission), Some(&program)).unwrap();
        assert!(text.contains(&format!("**compiled as** (choice): `{}`", w.tasks.join(" & "))), "{text}");
        assert!(text.contains(&format!("because: {}", w.reason)), "{text}");
        assert!(text.contains(&format!("alternative {} of {}", r.chosen + 1, r.alternatives.len())), "{text}");
        assert!(text.contains("the monitor checks the spec as written"), "{text}");
        // A spec without choices says nothing of them.
        let plain = src.replace("(in(dock_a) | in(dock_b))", "in(dock_b)");
        let ast = ergc::syntax::parse(0, &plain).unwrap();
        let checked = ergc::check::check(&ast, &ergc::check::CheckOptions::default());
        let mission = checked.mission.as_ref().expect("the plain spec checks");
        let (program, _) = ergc::compile::compile(mission).expect("the plain spec compiles");
        let (text, _) = hover(&ast, plain.rfind("in(dock_b)").unwrap() as u32 + 1, Some(mission), Some(&program)).unwrap();
        assert!(!text.contains("compiled as"), "{text}");
    }

    #[test]
    fn numbers_are_short() {
        assert_eq!(num(0.5), "0.5");
        assert_eq!(num(80.0), "80");
        assert_eq!(num(1.0 / 3.0), "0.3333");
        assert_eq!(num(1234.5678), "1235");
        assert_eq!(num(-0.000012346), "-0.00001235");
        assert_eq!(num(-0.0), "0");
        assert_eq!(num(f64::INFINITY), "inf");
        assert_eq!(num(f64::NEG_INFINITY), "-inf");
        assert_eq!(num(f64::NAN), "nan");
    }
}
