//! The `check` stage: names, kinds, dimensions and plant checks → a typed [`Mission`].
//!
//! [`check`] collects every problem of a file (sorted by position) rather than stopping at
//! the first; the mission is returned only when there are no errors (warnings allowed).

#![warn(missing_docs)]

pub mod error;
mod formula;
mod items;
pub mod model;
pub mod plants;
pub mod typed;
mod values;

use std::collections::HashMap;

pub use error::{CheckError, FragmentViolation, Sort};
pub use typed::Mission;

use crate::span::Span;
use crate::syntax::ast::{self, Expr, ItemKind, SourceFile};
use formula::{Decl, Lowering};
use typed::*;
use values::{did_you_mean, Numbers};

/// What the caller tells the checker besides the file.
#[derive(Clone, Debug, Default)]
pub struct CheckOptions {
    /// The mission's name (usually the file stem).
    pub name: String,
    /// `param` values that replace the file's (`ergc sweep`, `--param NAME=VALUE`).
    pub overrides: Vec<(String, f64)>,
}

/// The checker's result: the mission when there are no errors, and every problem found.
#[derive(Clone, Debug)]
pub struct Checked {
    /// The typed mission, `None` when any error was found.
    pub mission: Option<Mission>,
    /// Errors and warnings, sorted by position.
    pub problems: Vec<CheckError>,
}

/// Checks a parsed file.
///
/// Guarantees: never panics; `mission` is `Some` exactly when no problem is an error; every
/// number in the mission is finite; every formula node's children precede it.
pub fn check(file: &SourceFile, options: &CheckOptions) -> Checked {
    let mut problems = Vec::new();
    let mission = Checker::default().run(file, options, &mut problems);
    problems.sort_by_key(|p| p.span().map(|s| (s.file, s.start, s.end)));
    let has_errors = problems.iter().any(|p| !p.is_warning());
    Checked { mission: if has_errors { None } else { mission }, problems }
}

/// Checks a formula on its own as a monitor spec over the given signals (`signal a, b, …` then
/// `spec FORMULA`): the front end of `ergc monitor --formula` and of the library's
/// `pipeline::monitor::formula_monitor`. The signals' declarations have empty spans in the formula's file.
pub fn check_formula(formula: &ast::Formula, signals: &[&str], options: &CheckOptions) -> Checked {
    let span = formula.span();
    let at_start = Span { end: span.start, ..span };
    let names = signals.iter().map(|name| ast::Ident { name: name.to_string(), span: at_start }).collect();
    let file = SourceFile {
        items: vec![
            ast::Item { kind: ItemKind::Signal { names }, span: at_start },
            ast::Item { kind: ItemKind::Spec { formula: formula.clone() }, span },
        ],
        comments: Vec::new(),
    };
    check(&file, options)
}

#[derive(Default)]
struct Checker {
    decls: HashMap<String, Decl>,
}

impl Checker {
    fn declare(&mut self, id: &ast::Ident, sort: Sort, problems: &mut Vec<CheckError>) -> bool {
        if let Some(first) = self.decls.get(&id.name) {
            problems.push(CheckError::Duplicate { span: id.span, name: id.name.clone(), first: first.span });
            false
        } else {
            self.decls.insert(id.name.clone(), Decl { sort, span: id.span });
            true
        }
    }

    fn run(&mut self, file: &SourceFile, options: &CheckOptions, problems: &mut Vec<CheckError>) -> Option<Mission> {
        // 1. Items and names.
        let mut plant_item = None;
        let mut settings: HashMap<&str, (&ast::Block, Span)> = HashMap::new();
        let mut spec = None;
        // Specs after the first are an error, but their names are still checked.
        let mut extra_specs = Vec::new();
        let mut params = Vec::new();
        let mut region_items = Vec::new();
        let mut signal_items = Vec::new();
        let mut lets = Vec::new();
        for item in &file.items {
            match &item.kind {
                ItemKind::Plant { kind, body } => match plant_item {
                    Some((_, _, first)) => problems.push(CheckError::DuplicateItem { span: item.span, what: "plant".into(), first }),
                    None => plant_item = Some((kind, body, item.span)),
                },
                ItemKind::Setting { keyword, body } => match settings.get(keyword.name.as_str()) {
                    Some((_, first)) => problems.push(CheckError::DuplicateItem {
                        span: item.span,
                        what: format!("`{}` block", keyword.name),
                        first: *first,
                    }),
                    None => {
                        settings.insert(keyword.name.as_str(), (body, item.span));
                    }
                },
                ItemKind::Spec { formula } => match spec {
                    Some((_, first)) => {
                        problems.push(CheckError::DuplicateItem { span: item.span, what: "spec".into(), first });
                        extra_specs.push(formula);
                    }
                    None => spec = Some((formula, item.span)),
                },
                ItemKind::Param { name, value } => {
                    if self.declare(name, Sort::Param, problems) {
                        params.push((name, value));
                    }
                }
                ItemKind::Region { obstacle, name, shape } => {
                    if self.declare(name, Sort::Region, problems) {
                        region_items.push((*obstacle, name, shape, item.span));
                    }
                }
                ItemKind::Signal { names } => {
                    for n in names {
                        if self.declare(n, Sort::Signal, problems) {
                            signal_items.push((n, item.span));
                        }
                    }
                }
                ItemKind::Let { name, formula } => {
                    if self.declare(name, Sort::Let, problems) {
                        lets.push((name, formula));
                    }
                }
            }
        }

        // 2. Params, in dependency order.
        let param_values = self.eval_params(&params, options, problems);
        // Names that are not numbers, and params whose value failed (reported already).
        let others: HashMap<String, (Sort, Span)> = self
            .decls
            .iter()
            .filter(|(k, d)| d.sort != Sort::Param || !param_values.contains_key(*k))
            .map(|(k, d)| (k.clone(), (d.sort, d.span)))
            .collect();
        let numbers = Numbers { params: &param_values, others: &others };

        // 3. Plant and signals.
        let mut plant = None;
        let mut start_span = None;
        let mut output_dim = None;
        let mut signals = Vec::new();
        if let Some((kind, body, span)) = plant_item {
            if let Some((p, s)) = items::plant(&numbers, kind, body, span, problems) {
                output_dim = Some((p.output_dim(), span));
                start_span = Some(s);
                plant = Some(p);
            } else if let Some(dim) = fallback_dim(kind, body) {
                output_dim = Some((dim, span));
            }
            let dim = output_dim.map_or(2, |d| d.0);
            for name in ["x", "y", "z"].iter().take(dim) {
                signals.push(Signal { name: name.to_string(), span });
            }
            for (_, item_span) in &signal_items {
                problems.push(CheckError::SignalInMission { span: *item_span, plant: span });
            }
        } else {
            for (n, _) in &signal_items {
                signals.push(Signal { name: n.name.clone(), span: n.span });
            }
        }
        let signal_ids: HashMap<String, SignalId> = signals.iter().enumerate().map(|(i, s)| (s.name.clone(), i)).collect();
        let position: Option<Vec<SignalId>> = match output_dim {
            Some((d, _)) => Some((0..d).collect()),
            None => {
                let pos: Vec<SignalId> = ["x", "y", "z"].iter().map_while(|n| signal_ids.get(*n).copied()).collect();
                (pos.len() >= 2).then_some(pos)
            }
        };
        if plant_item.is_some() {
            for name in ["x", "y", "z"] {
                if let Some(d) = self.decls.get(name).filter(|d| d.sort != Sort::Signal) {
                    if signal_ids.contains_key(name) {
                        problems.push(CheckError::Duplicate { span: d.span, name: name.into(), first: plant_item.map_or(d.span, |p| p.2) });
                    }
                }
            }
        }

        // 4. Regions.
        let mut regions = Vec::new();
        let mut region_ids = HashMap::new();
        for (obstacle, name, call, span) in &region_items {
            if let Some(shape) = items::shape(&numbers, call, output_dim, problems) {
                if let Some(pos) = &position {
                    if plant_item.is_none() && shape.dim() != pos.len() {
                        problems.push(CheckError::DimensionMismatch {
                            span: call.span,
                            what: format!("`{}`", call.name.name),
                            expected: pos.len(),
                            found: shape.dim(),
                            origin: None,
                        });
                        continue;
                    }
                }
                region_ids.insert(name.name.clone(), (regions.len(), *obstacle));
                regions.push(Region { name: name.name.clone(), obstacle: *obstacle, shape, span: *span, name_span: name.span });
            }
        }

        // 5. Settings blocks.
        let mut governor = Governor::default();
        let mut hocbf = None;
        let mut simulate = Simulate::default();
        let mut horizon_span = None;
        let mut tune = None;
        let mut setting_names: Vec<&&str> = settings.keys().collect();
        setting_names.sort();
        for key in setting_names {
            let (body, _) = settings[*key];
            match *key {
                "governor" => governor = items::governor(&numbers, body, problems),
                "hocbf" => hocbf = Some(items::hocbf(&numbers, body, problems)),
                "simulate" => {
                    let (s, h) = items::simulate(&numbers, body, problems);
                    simulate = s;
                    horizon_span = h;
                }
                "tune" => tune = Some(items::tune(&numbers, body, problems)),
                other => unreachable!("grammar guarantees a settings keyword, found {other}"),
            }
        }

        // 6. Formulas.
        let mut lowering = Lowering {
            numbers: &numbers,
            decls: &self.decls,
            signals: &signal_ids,
            regions: &region_ids,
            has_position: position.is_some(),
            lets: HashMap::new(),
            all_lets: lets.iter().map(|(n, _)| (n.name.clone(), n.span)).collect(),
            failed_lets: Default::default(),
            formulas: Formulas::default(),
            used_regions: vec![false; regions.len()],
        };
        for (name, formula) in &lets {
            if let Some(id) = lowering.lower(formula, problems) {
                lowering.lets.insert(name.name.clone(), (id, name.span));
            } else {
                lowering.failed_lets.insert(name.name.clone());
            }
        }
        let spec_id = match spec {
            Some((formula, _)) => lowering.lower(formula, problems),
            None => {
                // Point after the last item, where the spec would go.
                let end = file.items.last().map_or(Span::new(file_id(file), 0, 0), |i| Span { start: i.span.end, ..i.span });
                problems.push(CheckError::MissingSpec { span: end });
                None
            }
        };
        for formula in &extra_specs {
            lowering.lower(formula, problems);
        }
        let used_regions = lowering.used_regions;
        let formulas = lowering.formulas;

        // 7. Whole-mission checks.
        for (r, used) in regions.iter().zip(&used_regions) {
            if !r.obstacle && !used {
                problems.push(CheckError::UnusedRegion { span: r.name_span, name: r.name.clone() });
            }
        }
        if let (Some(p), Some(start_span)) = (&mut plant, start_span) {
            start_outside_obstacles(p, start_span, &regions, problems);
            if p.auto_gains {
                choose_gains(p, &regions, &used_regions, &governor, simulate.dt);
            }
            p.closed_loop = dynamics(p, problems);
            if let Some(t) = &tune {
                tune_params(p, t, problems);
            }
        }
        let spec_id = spec_id?;
        if let Some((_, _, plant_span)) = plant_item {
            let spec_span = spec.map_or(plant_span, |s| s.1);
            fragment(&formulas, spec_id, spec_span, problems);
            let formula_horizon = horizon(&formulas, spec_id);
            match simulate.horizon {
                Some(h) => windows_within(&formulas, spec_id, h, horizon_span, problems),
                // A written horizon that was refused is not replaced by the implied one.
                None if horizon_span.is_none() && formula_horizon.is_finite() && formula_horizon > 0.0 => {
                    match items::horizon_problem(simulate.dt, formula_horizon, spec_span, true) {
                        None => simulate.horizon = Some(formula_horizon),
                        Some(p) => problems.push(p),
                    }
                }
                None => {}
            }
            task_warnings(&formulas, spec_id, problems);
        }

        Some(Mission {
            name: options.name.clone(),
            plant,
            governor,
            hocbf,
            simulate,
            tune,
            regions,
            signals,
            position,
            params: params
                .iter()
                .filter_map(|(n, _)| param_values.get(&n.name).map(|v| Param { name: n.name.clone(), value: *v, span: n.span }))
                .collect(),
            formulas,
            spec: spec_id,
        })
    }

    /// Evaluates params in dependency order (Kahn's algorithm; no recursion).
    fn eval_params(&self, params: &[(&ast::Ident, &Expr)], options: &CheckOptions, problems: &mut Vec<CheckError>) -> HashMap<String, f64> {
        let mut values: HashMap<String, f64> = HashMap::new();
        for (name, _) in &options.overrides {
            if !params.iter().any(|(p, _)| &p.name == name) {
                problems.push(CheckError::UnknownOverride {
                    name: name.clone(),
                    candidates: did_you_mean(name, params.iter().map(|(p, _)| p.name.as_str())),
                });
            }
        }
        let index: HashMap<&str, usize> = params.iter().enumerate().map(|(i, (n, _))| (n.name.as_str(), i)).collect();
        let mut deps: Vec<Vec<usize>> = vec![Vec::new(); params.len()];
        let mut dependents: Vec<Vec<usize>> = vec![Vec::new(); params.len()];
        for (i, (name, expr)) in params.iter().enumerate() {
            if options.overrides.iter().any(|(n, _)| n == &name.name) {
                continue;
            }
            let mut names = Vec::new();
            expr_names(expr, &mut names);
            for n in names {
                if let Some(&j) = index.get(n.as_str()) {
                    if !deps[i].contains(&j) {
                        deps[i].push(j);
                        dependents[j].push(i);
                    }
                }
            }
        }
        // Every other name: a param without a value here failed (and was reported), anything
        // else is the wrong sort.
        let others: HashMap<String, (Sort, Span)> = self.decls.iter().map(|(k, d)| (k.clone(), (d.sort, d.span))).collect();
        let mut remaining: Vec<usize> = deps.iter().map(Vec::len).collect();
        let mut ready: Vec<usize> = (0..params.len()).filter(|i| remaining[*i] == 0).collect();
        let mut done = vec![false; params.len()];
        while let Some(i) = ready.pop() {
            done[i] = true;
            let (name, expr) = params[i];
            let value = match options.overrides.iter().rev().find(|(n, _)| n == &name.name) {
                Some((_, v)) => Some(*v),
                None => Numbers { params: &values, others: &others }.eval(expr, problems),
            };
            if let Some(v) = value {
                values.insert(name.name.clone(), v);
            }
            for &d in &dependents[i] {
                remaining[d] -= 1;
                if remaining[d] == 0 {
                    ready.push(d);
                }
            }
        }
        let cyclic: Vec<usize> = (0..params.len()).filter(|i| !done[*i]).collect();
        if let Some(&first) = cyclic.first() {
            problems
                .push(CheckError::Cycle { span: params[first].0.span, names: cyclic.iter().map(|i| params[*i].0.name.clone()).collect() });
        }
        values
    }
}

fn file_id(file: &SourceFile) -> crate::span::FileId {
    file.items.first().map_or(0, |i| i.span.file)
}

/// Every name mentioned in an expression.
fn expr_names(e: &Expr, out: &mut Vec<String>) {
    match e {
        Expr::Number(..) => {}
        Expr::Name(id) => out.push(id.name.clone()),
        Expr::Neg(inner, _) | Expr::Paren(inner, _) | Expr::Call { arg: inner, .. } => expr_names(inner, out),
        Expr::Chain { first, rest, .. } => {
            expr_names(first, out);
            for (_, o) in rest {
                expr_names(o, out);
            }
        }
    }
}

/// The output dimension a plant block declares, even when the plant has other errors (so the
/// shapes can still be checked against it).
fn fallback_dim(kind: &ast::Ident, body: &ast::Block) -> Option<usize> {
    match kind.name.as_str() {
        "quadrotor" => Some(3),
        "double_integrator" | "integrator_chain" => {
            let dim = body.entries.iter().find(|e| e.key.name == "dim");
            match dim.map(|e| &e.value) {
                None => Some(2),
                Some(ast::Value::Expr(Expr::Number(v, _))) if *v == 2.0 || *v == 3.0 => Some(*v as usize),
                _ => None,
            }
        }
        _ => None,
    }
}

/// Where [`fragment`] is in a mission spec's formula.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Level {
    /// Conjunctions and disjunctions of temporal operators.
    Task,
    /// The body of a task's operator: a state formula, a disjunction of state formulas (a
    /// choice, docs/method.md#choices), or — when `nest` says so — one temporal operator of the
    /// kind the rewrites of docs/method.md#dwell-and-patrol-rewrites handle.
    Body(Option<Nest>),
    /// Predicates, negated predicates, conjunctions.
    State,
}

/// The nested operator a task's body may hold.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Nest {
    /// Inside `F[a, b]`: `G[c, d] ψ` (get there and stay).
    Dwell,
    /// Inside `G[a, b]`: `F[c, d] ψ` with `c < d` (a patrol).
    Patrol,
}

/// Reports every place where a mission spec leaves the synthesisable fragment.
///
/// The fragment accepted here is the one the compiler lowers (docs/method.md#the-synthesisable-fragment):
/// conjunctions and disjunctions of `G`, `F` and `U` over state formulas, a disjunction of state
/// formulas as the body of a `G` or an `F`, `F[a, b] G[c, d] ψ` and `G[a, b] F[c, d] ψ` (c < d).
/// Disjunctions are resolved and nested shapes rewritten by the compiler (compile::rewrite).
fn fragment(f: &Formulas, root: FormulaId, spec: Span, problems: &mut Vec<CheckError>) {
    let mut report = |span: Span, violation: FragmentViolation| problems.push(CheckError::Fragment { span, violation, spec });
    // A barrier encodes an affine comparison with an interior (`e > c`, `e <= c`, …) or a region.
    let barrier_predicate = |op: &Op| match op {
        Op::Compare { diff, op } => diff.is_affine() && !matches!(op, CmpOp::Eq | CmpOp::Ne),
        _ => true,
    };
    let mut stack = vec![(root, Level::Task)];
    while let Some((id, level)) = stack.pop() {
        let node = f.node(id);
        if level == Level::Task {
            match &node.op {
                Op::And(children) | Op::Or(children) if node.kind != Kind::State || matches!(node.op, Op::Or(_)) => {
                    for c in children.iter().rev() {
                        stack.push((*c, Level::Task));
                    }
                }
                Op::Always { interval, body } | Op::Eventually { interval, body, .. } => {
                    if !interval.hi.is_finite() {
                        report(node.span, FragmentViolation::Unbounded);
                    }
                    let nest = if matches!(node.op, Op::Always { .. }) { Nest::Patrol } else { Nest::Dwell };
                    stack.push((*body, Level::Body(Some(nest))));
                }
                Op::Until { interval, lhs, rhs, .. } => {
                    if !interval.hi.is_finite() {
                        report(node.span, FragmentViolation::Unbounded);
                    }
                    stack.push((*rhs, Level::State));
                    stack.push((*lhs, Level::State));
                }
                Op::Xor(..) => report(node.span, FragmentViolation::Disjunction),
                Op::Implies(..) | Op::Iff(..) => report(node.span, FragmentViolation::Implication),
                op if op.is_past_or_step() => report(node.span, FragmentViolation::PastTime),
                Op::Not(inner) if !matches!(f.node(*inner).op, Op::True | Op::False | Op::Compare { .. } | Op::Region { .. }) => {
                    report(node.span, FragmentViolation::NegatedNonPredicate)
                }
                _ => report(node.span, FragmentViolation::StateWhereTaskNeeded),
            }
            continue;
        }
        if let Level::Body(nest) = level {
            match (&node.op, nest) {
                (Op::Or(children), _) => {
                    for c in children.iter().rev() {
                        stack.push((*c, Level::State));
                    }
                    continue;
                }
                (Op::Always { interval, body }, Some(Nest::Dwell)) => {
                    if !interval.hi.is_finite() {
                        report(node.span, FragmentViolation::Unbounded);
                    }
                    stack.push((*body, Level::Body(None)));
                    continue;
                }
                (Op::Eventually { interval, body, deadline: None }, Some(Nest::Patrol)) if interval.lo < interval.hi => {
                    if !interval.hi.is_finite() {
                        report(node.span, FragmentViolation::Unbounded);
                    }
                    stack.push((*body, Level::Body(None)));
                    continue;
                }
                _ => {}
            }
        }
        // State level: predicates, negated predicates, conjunctions.
        match &node.op {
            op @ Op::Compare { .. } if !barrier_predicate(op) => report(node.span, FragmentViolation::NoBarrier),
            Op::True | Op::False | Op::Compare { .. } | Op::Region { .. } => {}
            Op::Not(inner) => match &f.node(*inner).op {
                op @ Op::Compare { .. } if !barrier_predicate(op) => report(f.node(*inner).span, FragmentViolation::NoBarrier),
                Op::True | Op::False | Op::Compare { .. } | Op::Region { .. } => {}
                _ => report(node.span, FragmentViolation::NegatedNonPredicate),
            },
            Op::And(children) => {
                for c in children.iter().rev() {
                    stack.push((*c, Level::State));
                }
            }
            Op::Or(_) | Op::Xor(..) => report(node.span, FragmentViolation::Disjunction),
            Op::Implies(..) | Op::Iff(..) => report(node.span, FragmentViolation::Implication),
            Op::Always { .. } | Op::Eventually { .. } | Op::Until { .. } => report(node.span, FragmentViolation::NestedTemporal),
            Op::Once { .. } | Op::Historically { .. } | Op::Since { .. } | Op::Prev(_) | Op::Next(_) | Op::Rise(_) | Op::Fall(_) => {
                report(node.span, FragmentViolation::PastTime)
            }
        }
    }
}

/// The time the formula looks ahead: the largest `b` summed along nested operators.
pub fn horizon(f: &Formulas, root: FormulaId) -> f64 {
    let mut h = vec![0.0f64; root + 1];
    for id in 0..=root {
        let node = f.node(id);
        h[id] = match &node.op {
            Op::True | Op::False | Op::Compare { .. } | Op::Region { .. } => 0.0,
            // Past operators and the sample steps look no further ahead than their operands
            // (`next` looks one sample ahead, which has no length in seconds here).
            Op::Not(a) | Op::Prev(a) | Op::Next(a) | Op::Rise(a) | Op::Fall(a) => h[*a],
            Op::Once { body, .. } | Op::Historically { body, .. } => h[*body],
            Op::Since { lhs, rhs, .. } => h[*lhs].max(h[*rhs]),
            Op::And(v) | Op::Or(v) => v.iter().map(|c| h[*c]).fold(0.0, f64::max),
            Op::Implies(a, b) | Op::Iff(a, b) | Op::Xor(a, b) => h[*a].max(h[*b]),
            Op::Always { interval, body } | Op::Eventually { interval, body, .. } => interval.hi + h[*body],
            Op::Until { interval, lhs, rhs, .. } => interval.hi + h[*lhs].max(h[*rhs]),
        };
    }
    h[root]
}

/// Every top-level task window must end by the horizon.
fn windows_within(f: &Formulas, root: FormulaId, horizon: f64, horizon_span: Option<Span>, problems: &mut Vec<CheckError>) {
    for id in top_conjuncts(f, root) {
        let node = f.node(id);
        if let Op::Always { interval, .. } | Op::Eventually { interval, .. } | Op::Until { interval, .. } = &node.op {
            if interval.hi.is_finite() && interval.hi > horizon * (1.0 + 1e-12) {
                problems.push(CheckError::BeyondHorizon { span: node.span, end: interval.hi, horizon, horizon_span });
            }
        }
    }
}

/// The conjuncts of the root (the root itself when it is not a conjunction).
pub fn top_conjuncts(f: &Formulas, root: FormulaId) -> Vec<FormulaId> {
    match &f.node(root).op {
        Op::And(children) if f.node(root).kind != Kind::State => children.clone(),
        _ => vec![root],
    }
}

/// Warnings (and the `false` error) inside the tasks of a mission.
fn task_warnings(f: &Formulas, root: FormulaId, problems: &mut Vec<CheckError>) {
    // (formula, whether it lies on the left side of an until)
    let mut stack = vec![(root, false)];
    let mut seen = vec![false; root + 1];
    while let Some((id, until)) = stack.pop() {
        if std::mem::replace(&mut seen[id], true) {
            continue;
        }
        let node = f.node(id);
        match &node.op {
            Op::False => problems.push(CheckError::FalseInTask { span: node.span }),
            // `out(R)` = sd_R(p) ≥ 0 is convex, not concave, in p for every convex R: the set
            // it allows is not convex, so the CBF condition may be infeasible.
            Op::Region { negated: true, .. } => problems.push(CheckError::NonConcavePredicate { span: node.span, until }),
            Op::Not(inner) => {
                if let Op::Region { negated: false, .. } = f.node(*inner).op {
                    problems.push(CheckError::NonConcavePredicate { span: node.span, until });
                    continue;
                }
                stack.push((*inner, until));
            }
            Op::Until { lhs, rhs, .. } => {
                stack.push((*rhs, until));
                stack.push((*lhs, true));
            }
            other => stack.extend(other.children().into_iter().map(|c| (c, until))),
        }
    }
}

/// The start must not lie inside an obstacle (inflated by the quadrotor's arm).
/// `auto` gains (docs/method.md#automatic-gains): the move the prediction is for goes from the
/// start to the deepest point of the farthest region the spec names (its centre for a ball or a
/// box, the middle of its bounds otherwise), and ends within that region's depth; without such a
/// region, a move of one output unit within 0.1. The governor gain is the one the compiler will
/// use (`compile::governor_gain`: the file's, else `1/u_max²`), and its box bound is the
/// governor's `u_max`. When no candidate completes the move within the search's limit, the
/// record says so and the gains are the critically damped ones at `ω = √(u_max/d)`.
fn choose_gains(p: &mut Plant, regions: &[Region], used: &[bool], governor: &Governor, dt: f64) {
    use plants::gains;
    let (Some(order), Some(u_max)) = (p.kind.auto_gain_order(), p.u_max) else { return };
    let start = p.kind.start_output();
    let mut target: Option<(f64, f64, &str)> = None;
    for (r, _) in regions.iter().zip(used).filter(|(r, u)| !r.obstacle && **u && r.shape.dim() == start.len()) {
        let (lo, hi) = r.shape.bounds();
        let d = lo.iter().zip(&hi).zip(&start).map(|((l, h), s)| (0.5 * l + 0.5 * h - s).powi(2)).sum::<f64>().sqrt();
        if d.is_finite() && d > 1e-9 && target.is_none_or(|t| d > t.0) {
            target = Some((d, r.shape.max_depth(), r.name.as_str()));
        }
    }
    let (distance, tolerance, source) = match target {
        Some((d, depth, name)) => {
            (d, depth.clamp(1e-3, d), format!("the start to the middle of region `{name}`, the farthest the spec names, within its depth"))
        }
        None => (1.0, 0.1, "no region away from the start: a move of one output unit within 0.1".to_string()),
    };
    let k_g = if governor.gain_span.is_some() { governor.gain } else { 1.0 / (u_max * u_max) };
    let model = gains::MoveModel { order, u_max, k_g, box_speed: governor.u_max, dt, distance, tolerance };
    let design = gains::design(&model, &source).unwrap_or_else(|| {
        let omega = (u_max / distance).sqrt();
        gains::GainDesign {
            gains: gains::pole_placement(order, omega, 1.0),
            omega,
            zeta: 1.0,
            criterion: "no candidate completed the predicted move within the search's limit: the critically damped poles at ω = √(u_max/d)"
                .into(),
            distance,
            tolerance,
            move_source: source,
            predicted_time: f64::NAN,
            bang_bang: (order == 2).then(|| 2.0 * (distance / u_max).sqrt()),
            candidates: 0,
            per_damping: vec![],
        }
    });
    p.kind.set_gains(&design.gains);
    p.gain_design = Some(design);
}

fn start_outside_obstacles(p: &Plant, start_span: Span, regions: &[Region], problems: &mut Vec<CheckError>) {
    let (position, inflation) = (p.kind.start_output(), p.kind.inflation());
    for r in regions.iter().filter(|r| r.obstacle) {
        if r.shape.dim() != position.len() {
            continue;
        }
        let d = r.shape.signed_distance(&position) - inflation;
        if d < 0.0 {
            problems.push(CheckError::StartInObstacle {
                span: start_span,
                obstacle: r.name.clone(),
                declared: r.span,
                distance: d,
                inflation,
            });
        }
    }
}

/// `(A, B)` controllable, an LQR request solvable, `A + BK` Hurwitz, and an equilibrium for
/// every output; returns the closed loop (for the compiler) when there is a gain.
fn dynamics(p: &Plant, problems: &mut Vec<CheckError>) -> Option<model::ClosedLoop> {
    use crate::linalg;
    let model = model::linear_model(&p.kind);
    let n = model.a.nrows();
    match linalg::controllability_rank(&model.a, &model.b) {
        Ok(rank) if rank < n => {
            problems.push(CheckError::NotControllable { span: p.span, rank, n });
            return None;
        }
        Ok(_) => {}
        Err(e) => {
            problems.push(CheckError::LqrFailed { span: p.span, reason: e.to_string() });
            return None;
        }
    }
    let closed = match model::closed_loop(&p.kind) {
        Ok(c) => c,
        Err(e) => {
            problems.push(CheckError::LqrFailed { span: p.span, reason: lqr_reason(&e) });
            return None;
        }
    };
    if let Err(linalg::LinalgError::NotHurwitz { eigenvalue: (re, im) }) = closed.hurwitz {
        problems.push(CheckError::NotHurwitz { span: p.span, re, im });
    }
    if let Err(linalg::LinalgError::NoExactEquilibrium { .. }) = closed.equilibrium {
        problems.push(CheckError::NoEquilibrium { span: p.span });
    }
    Some(closed)
}

/// Why an LQR request failed, naming the matrices as the file does (`Q`, `R`).
fn lqr_reason(e: &crate::linalg::LinalgError) -> String {
    use crate::linalg::LinalgError;
    match e {
        LinalgError::NotPositiveDefinite { what } if what.starts_with('r') => "`R` is not positive definite".into(),
        LinalgError::NotPositiveDefinite { what } if what.starts_with('q') => "`Q` is not positive semidefinite".into(),
        LinalgError::NotSymmetric { what } => format!("`{}` is not symmetric", what.to_uppercase()),
        other => other.to_string(),
    }
}

/// `tune { params = (…) }` must name numeric parameters of the plant.
fn tune_params(p: &Plant, t: &Tune, problems: &mut Vec<CheckError>) {
    let allowed = p.kind.tunable_parameters();
    for name in &t.params {
        if !allowed.contains(&name.as_str()) {
            problems.push(CheckError::UnknownWord {
                span: t.span,
                word: name.clone(),
                what: "tunable plant parameter".into(),
                candidates: allowed.iter().map(|s| s.to_string()).collect(),
            });
        }
    }
}
