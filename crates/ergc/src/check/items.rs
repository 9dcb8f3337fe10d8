//! Plants, shapes and settings blocks.

use super::error::CheckError;
use super::plants::{self, Parsed, PLANT_KINDS};
use super::typed::*;
use super::values::{describe, ranked, Entries, Numbers};
use crate::geometry::{convexity, PolygonDefect, Shape};
use crate::span::Span;
use crate::syntax::ast::{Arg, Block, Call, Ident, Value};

/// Reads a positive number for `key`, with a default when absent.
pub(super) fn positive(n: &Numbers, entries: &mut Entries, key: &str, default: f64, problems: &mut Vec<CheckError>) -> f64 {
    match entries.get(key) {
        None => default,
        Some(e) => match n.number(&e.value, problems) {
            Some(v) if v > 0.0 => v,
            Some(v) => {
                problems.push(CheckError::OutOfRange { span: e.value.span(), key: key.into(), allowed: "> 0".into(), value: v });
                default
            }
            None => default,
        },
    }
}

/// An optional positive `u_max`.
fn u_max(n: &Numbers, entries: &mut Entries, problems: &mut Vec<CheckError>) -> Option<f64> {
    let e = entries.get("u_max")?;
    match n.number(&e.value, problems)? {
        v if v > 0.0 => Some(v),
        v => {
            problems.push(CheckError::OutOfRange { span: e.value.span(), key: "u_max".into(), allowed: "> 0".into(), value: v });
            None
        }
    }
}

/// The `plant KIND { … }` item. Returns the plant and the span of its `start` entry.
pub(crate) fn plant(n: &Numbers, kind: &Ident, body: &Block, span: Span, problems: &mut Vec<CheckError>) -> Option<(Plant, Span)> {
    let name = format!("plant {}", kind.name);
    let mut entries = Entries::new(body, name, problems);
    let Some(Parsed { kind: plant_kind, start_span, keys: allowed, auto_gains }) =
        plants::parse(&kind.name, n, &mut entries, body, problems)
    else {
        problems.push(CheckError::UnknownWord {
            span: kind.span,
            word: kind.name.clone(),
            what: "plant kind".into(),
            candidates: ranked(&kind.name, PLANT_KINDS),
        });
        return None;
    };
    let u_max = u_max(n, &mut entries, problems);
    entries.finish(allowed, problems);
    // A refused u_max leaves nothing to choose `auto` gains for (its own error says why).
    let plant_kind = plant_kind.filter(|_| !auto_gains || u_max.is_some())?;
    Some((Plant { kind: plant_kind, u_max, span, closed_loop: None, auto_gains, gain_design: None }, start_span))
}

/// The shape constructors of the language.
pub(crate) const SHAPES: &[&str] = &["circle", "ball", "box", "polygon"];

/// The parameter names of the shapes with a fixed argument list, in order
/// (docs/language.md#6-shapes-numbers-and-params); a polygon's vertices are not named.
pub(crate) const SHAPE_PARAMS: &[(&str, [&str; 2])] =
    &[("circle", ["center", "radius"]), ("ball", ["center", "radius"]), ("box", ["min", "max"])];

/// The arguments of `call` in the order of `params`: unnamed arguments fill the parameters in
/// order, `name = value` fills its own. `None` (with the problems pushed) for an unnamed
/// argument after a named one, a name `params` does not have (E0206), a parameter given twice
/// (E0208) or left out (E0207), or, without names, a count other than `params.len()` (E0205).
fn arguments<'c>(call: &'c Call, params: &[&str], problems: &mut Vec<CheckError>) -> Option<Vec<&'c Value>> {
    let before = problems.len();
    let shape = &call.name.name;
    if call.args.iter().all(|a| a.label.is_none()) {
        if call.args.len() != params.len() {
            problems.push(CheckError::WrongValue {
                span: call.span,
                expected: format!("`{shape}` with {} arguments", params.len()),
                found: format!("{} arguments", call.args.len()),
            });
            return None;
        }
        return Some(call.args.iter().map(|a| &a.value).collect());
    }
    let mut slots: Vec<Option<&Arg>> = vec![None; params.len()];
    let mut named = false;
    let mut unnamed = 0;
    for a in &call.args {
        match &a.label {
            None if named => problems.push(CheckError::WrongValue {
                span: a.span(),
                expected: format!(
                    "a named argument (`{} = …`), as an unnamed one cannot follow a named one",
                    params[unnamed.min(params.len() - 1)]
                ),
                found: "an unnamed argument".into(),
            }),
            None => {
                match slots.get_mut(unnamed) {
                    Some(slot) => *slot = Some(a),
                    None => problems.push(CheckError::WrongValue {
                        span: a.span(),
                        expected: format!("`{shape}` with {} arguments", params.len()),
                        found: "one more".into(),
                    }),
                }
                unnamed += 1;
            }
            Some(label) => {
                named = true;
                match params.iter().position(|p| *p == label.name) {
                    None => problems.push(CheckError::UnknownKey {
                        span: label.span,
                        key: label.name.clone(),
                        block: format!("{shape}(…)"),
                        candidates: ranked(&label.name, params),
                    }),
                    Some(i) => match slots[i] {
                        Some(first) => {
                            problems.push(CheckError::DuplicateKey { span: a.span(), key: label.name.clone(), first: first.span() })
                        }
                        None => slots[i] = Some(a),
                    },
                }
            }
        }
    }
    for (slot, param) in slots.iter().zip(params) {
        if slot.is_none() && problems.len() == before {
            problems.push(CheckError::MissingKey { span: call.span, key: (*param).into(), block: format!("{shape}(…)") });
        }
    }
    if problems.len() != before {
        return None;
    }
    Some(slots.into_iter().flatten().map(|a| &a.value).collect())
}

/// A shape constructor call, validated; `dim` is the plant's output dimension if known.
pub(crate) fn shape(n: &Numbers, call: &Call, dim: Option<(usize, Span)>, problems: &mut Vec<CheckError>) -> Option<Shape> {
    let before = problems.len();
    let params = |name: &str| SHAPE_PARAMS.iter().find(|(s, _)| *s == name).map(|(_, p)| p);
    let shape = match call.name.name.as_str() {
        "circle" | "ball" => {
            let [center, radius] = arguments(call, params(&call.name.name)?, problems)?[..] else { return None };
            let want = if call.name.name == "circle" { 2 } else { 3 };
            let center = n.numbers(center, Some(want), problems);
            let radius_value = n.number(radius, problems);
            if let Some(r) = radius_value {
                if r <= 0.0 {
                    problems.push(CheckError::BadRadius { span: radius.span(), radius: r });
                }
            }
            Shape::Ball { center: center?, radius: radius_value? }
        }
        "box" => {
            let [min, max] = arguments(call, params("box")?, problems)?[..] else { return None };
            let lo = n.numbers(min, None, problems)?;
            let hi = n.numbers(max, Some(lo.len()), problems)?;
            if !(2..=3).contains(&lo.len()) {
                problems.push(CheckError::WrongValue {
                    span: min.span(),
                    expected: "a 2-D or 3-D corner".into(),
                    found: format!("{} numbers", lo.len()),
                });
                return None;
            }
            for axis in 0..lo.len() {
                if lo[axis] >= hi[axis] {
                    problems.push(CheckError::BadBox { span: call.span, axis, lo: lo[axis], hi: hi[axis] });
                }
            }
            Shape::Box { lo, hi }
        }
        "polygon" => {
            let mut vertices = Vec::new();
            for a in &call.args {
                if let Some(label) = &a.label {
                    problems.push(CheckError::WrongValue {
                        span: label.span,
                        expected: "a vertex `(x, y)`".into(),
                        found: "a named argument (a polygon's vertices are not named)".into(),
                    });
                    continue;
                }
                if let Some(v) = n.numbers(&a.value, Some(2), problems) {
                    vertices.push([v[0], v[1]]);
                }
            }
            if problems.len() != before {
                return None;
            }
            match convexity(&vertices) {
                Ok(true) => {}
                Ok(false) => vertices.reverse(),
                Err(defect) => {
                    let vertex = |i: usize| call.args.get(i).map(|a| a.span());
                    let at = match defect {
                        PolygonDefect::TooFewVertices | PolygonDefect::SelfIntersecting => None,
                        PolygonDefect::RepeatedVertex { index: 0 } => vertex(vertices.len() - 1),
                        PolygonDefect::RepeatedVertex { index }
                        | PolygonDefect::CollinearVertex { index, .. }
                        | PolygonDefect::Reflex { index } => vertex(index),
                    };
                    problems.push(CheckError::BadPolygon { span: call.span, vertices: vertices.len(), defect, vertex: at });
                    return None;
                }
            }
            Shape::Polygon { vertices }
        }
        other => {
            problems.push(CheckError::UnknownWord {
                span: call.name.span,
                word: other.into(),
                what: "shape".into(),
                candidates: ranked(other, SHAPES),
            });
            return None;
        }
    };
    if let Some((d, origin)) = dim {
        if shape.dim() != d {
            problems.push(CheckError::DimensionMismatch {
                span: call.span,
                what: format!("`{}`", call.name.name),
                expected: d,
                found: shape.dim(),
                origin: Some(origin),
            });
            return None;
        }
    }
    (problems.len() == before).then_some(shape)
}

/// The `governor { … }` block.
pub(crate) fn governor(n: &Numbers, body: &Block, problems: &mut Vec<CheckError>) -> Governor {
    let d = Governor::default();
    let mut e = Entries::new(body, "governor", problems);
    let mut g = Governor {
        alpha: positive(n, &mut e, "alpha", d.alpha, problems),
        u_max: positive(n, &mut e, "u_max", d.u_max, problems),
        gain: positive(n, &mut e, "gain", d.gain, problems),
        gain_span: e.get("gain").map(|entry| entry.value.span()),
        clearance: d.clearance,
        clearance_range: positive(n, &mut e, "clearance_range", d.clearance_range, problems),
        eta: positive(n, &mut e, "eta", d.eta, problems),
        eta_span: e.get("eta").map(|entry| entry.value.span()),
        slack_weight: positive(n, &mut e, "slack_weight", d.slack_weight, problems),
        solver: d.solver,
        lyapunov: d.lyapunov,
        lyapunov_span: e.get("lyapunov").map(|entry| entry.value.span()),
        guide: d.guide,
        guide_span: e.get("guide").map(|entry| entry.span),
        input_margin: d.input_margin,
        span: Some(body.span),
    };
    if let Some(entry) = e.get("clearance") {
        if let Some(c) = n.number(&entry.value, problems) {
            if c < 0.0 {
                problems.push(CheckError::OutOfRange {
                    span: entry.value.span(),
                    key: "clearance".into(),
                    allowed: "≥ 0".into(),
                    value: c,
                });
            } else if c >= 1.0 {
                problems.push(CheckError::NonConvexQp { span: entry.value.span(), clearance: c });
            } else {
                g.clearance = c;
            }
        }
    }
    if let Some(entry) = e.get("solver") {
        if let Some(w) = n.word(&entry.value, "solver", &["exact", "clarabel"], problems) {
            g.solver = if w == "exact" { Solver::Exact } else { Solver::Clarabel };
        }
    }
    if let Some(entry) = e.get("lyapunov") {
        if let Some(w) = n.word(&entry.value, "`lyapunov` choice", &["identity", "optimized"], problems) {
            g.lyapunov = if w == "identity" { Lyapunov::Identity } else { Lyapunov::Optimized };
        }
    }
    if let Some(entry) = e.get("guide") {
        if let Some(w) = n.word(&entry.value, "`guide` choice", &["auto", "none"], problems) {
            g.guide = if w == "auto" { GuideMode::Auto } else { GuideMode::None };
        }
    }
    if let Some(entry) = e.get("input_margin") {
        if let Some(w) = n.word(&entry.value, "`input_margin` choice", &["family", "ellipsoid"], problems) {
            g.input_margin = if w == "family" { InputMargin::Family } else { InputMargin::Ellipsoid };
        }
    }
    e.finish(
        &["alpha", "u_max", "gain", "clearance", "clearance_range", "eta", "slack_weight", "solver", "lyapunov", "guide", "input_margin"],
        problems,
    );
    g
}

/// The `hocbf { … }` block.
pub(crate) fn hocbf(n: &Numbers, body: &Block, problems: &mut Vec<CheckError>) -> Hocbf {
    let mut e = Entries::new(body, "hocbf", problems);
    let h = Hocbf {
        alpha1: positive(n, &mut e, "alpha1", 1.0, problems),
        alpha2: positive(n, &mut e, "alpha2", 1.0, problems),
        u_max: u_max(n, &mut e, problems),
        span: body.span,
    };
    e.finish(&["alpha1", "alpha2", "u_max"], problems);
    h
}

/// The E0408 for a horizon of `horizon` seconds at step `dt` (written in the `simulate` block,
/// or `implied` by the spec's last deadline) unless it is positive, at least one step, and at
/// most [`crate::limits::MAX_STEPS`] steps ([`crate::limits::steps`]).
pub(crate) fn horizon_problem(dt: f64, horizon: f64, span: Span, implied: bool) -> Option<CheckError> {
    use crate::limits::StepsError;
    let key = if implied { "the horizon implied by the spec's last deadline" } else { "horizon" };
    let allowed = if horizon.is_nan() || horizon <= 0.0 {
        "> 0".to_string()
    } else {
        match crate::limits::steps(dt, horizon) {
            Ok(_) => return None,
            Err(StepsError::ShorterThanStep) => format!("at least one step, dt = {}", crate::number::Plain(dt)),
            Err(StepsError::TooMany(count)) => {
                format!("at most 10⁸ steps of dt = {} (it is {} steps)", crate::number::Plain(dt), crate::number::human(count))
            }
        }
    };
    Some(CheckError::OutOfRange { span, key: key.into(), allowed, value: horizon })
}

/// The `simulate { … }` block.
pub(crate) fn simulate(n: &Numbers, body: &Block, problems: &mut Vec<CheckError>) -> (Simulate, Option<Span>) {
    let mut e = Entries::new(body, "simulate", problems);
    // Times: a number of seconds, or with a unit (`dt = 10ms`, `horizon = 20 s`).
    let dt = match e.get("dt") {
        None => 0.01,
        Some(entry) => match n.time(&entry.value, problems) {
            Some(v) if v > 0.0 => v,
            Some(v) => {
                problems.push(CheckError::OutOfRange { span: entry.value.span(), key: "dt".into(), allowed: "> 0".into(), value: v });
                0.01
            }
            None => 0.01,
        },
    };
    let horizon_entry = e.get("horizon");
    let horizon = horizon_entry.and_then(|h| {
        let v = n.time(&h.value, problems)?;
        match horizon_problem(dt, v, h.value.span(), false) {
            None => Some(v),
            Some(p) => {
                problems.push(p);
                None
            }
        }
    });
    let mut controller = Controller::Erg;
    if let Some(entry) = e.get("controller") {
        let names = Controller::ALL.map(Controller::name);
        // `word` reports any other word (E0209), so the parse of what it returns succeeds.
        if let Some(c) = n.word(&entry.value, "controller", &names, problems).and_then(|w| w.parse().ok()) {
            controller = c;
        }
    }
    e.finish(&["dt", "horizon", "controller"], problems);
    (Simulate { dt, horizon, controller, span: Some(body.span) }, horizon_entry.map(|h| h.value.span()))
}

/// The `tune { … }` block; `params` are checked against the plant later.
pub(crate) fn tune(n: &Numbers, body: &Block, problems: &mut Vec<CheckError>) -> Tune {
    let mut e = Entries::new(body, "tune", problems);
    let mut params = vec!["kp".to_string(), "kd".to_string()];
    if let Some(entry) = e.get("params") {
        let items: Vec<&Value> = match &entry.value {
            Value::Tuple(v, _) | Value::List(v, _) => v.iter().collect(),
            other => vec![other],
        };
        let mut names = Vec::new();
        for item in items {
            match item {
                Value::Expr(crate::syntax::ast::Expr::Name(id)) => names.push(id.name.clone()),
                other => problems.push(CheckError::WrongValue {
                    span: other.span(),
                    expected: "a plant parameter name".into(),
                    found: describe(other),
                }),
            }
        }
        params = names;
    }
    let iterations = e.get("iterations").and_then(|entry| n.integer(&entry.value, problems)).unwrap_or(20);
    let step = positive(n, &mut e, "step", 0.05, problems);
    e.finish(&["params", "iterations", "step"], problems);
    Tune { params, iterations, step, span: body.span }
}

#[cfg(test)]
mod tests {
    use crate::check::typed::Lyapunov;
    use crate::check::CheckOptions;

    fn governor_with(entry: &str) -> crate::pipeline::FrontEnd {
        let text = format!(
            "plant double_integrator {{ kp = -6  kd = -4  start = (0, 0)  u_max = 3 }}\ngovernor {{ {entry} }}\nregion goal = circle((3, 4), 0.5)\nspec F[5, 30] in(goal)\n"
        );
        crate::pipeline::front_end(0, &text, &CheckOptions::default())
    }

    /// `simulate { controller }` is read by `Controller`'s one parser: each name gives its
    /// controller, and any other word is E0209 (never a default), with the closest first.
    #[test]
    fn the_controller_key() {
        use crate::check::typed::Controller;
        let controller = |entry: &str| {
            let text = format!(
                "plant double_integrator {{ kp = -6  kd = -4  start = (0, 0) }}\nsimulate {{ {entry} }}\nhocbf {{}}\nregion goal = circle((3, 4), 0.5)\nspec F[5, 30] in(goal)\n"
            );
            crate::pipeline::front_end(0, &text, &CheckOptions::default())
        };
        for c in Controller::ALL {
            assert_eq!(c.name().parse::<Controller>(), Ok(c));
            assert_eq!(controller(&format!("controller = {}", c.name())).mission.map(|m| m.simulate.controller), Some(c));
        }
        assert_eq!(controller("dt = 0.01").mission.map(|m| m.simulate.controller), Some(Controller::Erg));
        for word in ["hocbff", "lqr", "HOCBF"] {
            assert!(word.parse::<Controller>().is_err(), "{word}");
            let fe = controller(&format!("controller = {word}"));
            assert!(fe.mission.is_none(), "{word}");
            let d = &fe.diagnostics[0];
            assert_eq!(d.code.to_string(), "E0209", "{word}: {d:?}");
        }
        assert!(controller("controller = hocbff").diagnostics[0].notes[0].starts_with("expected one of `hocbf`"));
    }

    /// `lyapunov` is `identity` unless the file says `optimized`; anything else is a coded
    /// error at the value (a misspelled word E0209 with the closest word first, a number E0205).
    #[test]
    fn the_lyapunov_key() {
        let lyapunov = |entry: &str| governor_with(entry).mission.map(|m| m.governor.lyapunov);
        assert_eq!(lyapunov("alpha = 1"), Some(Lyapunov::Identity));
        assert_eq!(lyapunov("lyapunov = identity"), Some(Lyapunov::Identity));
        assert_eq!(lyapunov("lyapunov = optimized"), Some(Lyapunov::Optimized));
        let fe = governor_with("lyapunov = optimised");
        assert!(fe.mission.is_none());
        let codes: Vec<&str> = fe.diagnostics.iter().map(|d| d.code.as_str()).collect();
        assert_eq!(codes, ["E0209"]);
        assert!(fe.diagnostics[0].notes.iter().any(|n| n.starts_with("expected one of `optimized`")), "{:?}", fe.diagnostics[0]);
        let fe = governor_with("lyapunov = 1");
        assert_eq!(fe.diagnostics.iter().map(|d| d.code.as_str()).collect::<Vec<_>>(), ["E0205"]);
    }

    /// `guide` is `auto` unless the file says `none`; anything else is E0209 at the value.
    #[test]
    fn the_guide_key() {
        use crate::check::typed::GuideMode;
        let guide = |entry: &str| governor_with(entry).mission.map(|m| (m.governor.guide, m.governor.guide_span.is_some()));
        assert_eq!(guide("alpha = 1"), Some((GuideMode::Auto, false)));
        assert_eq!(guide("guide = auto"), Some((GuideMode::Auto, true)));
        assert_eq!(guide("guide = none"), Some((GuideMode::None, true)));
        let fe = governor_with("guide = off");
        assert!(fe.mission.is_none());
        assert_eq!(fe.diagnostics.iter().map(|d| d.code.as_str()).collect::<Vec<_>>(), ["E0209"]);
        assert!(fe.diagnostics[0].notes.iter().any(|n| n.contains("`none`")), "{:?}", fe.diagnostics[0]);
    }
}
