//! What the language server knows about one document: its declarations, the uses of each, and
//! its formulas, all from the AST (so it works on files that do not check, and on the items
//! that parse in a file with syntax errors).
//!
//! Names share one namespace (E0202), so a use resolves to the first declaration of its name,
//! whatever its sort; the checker reports a name of the wrong sort (E0212). The plant's outputs
//! `x`, `y`, `z` are declared by the `plant` item.

use ergc::span::Span;
use ergc::syntax::ast::*;

/// What a declaration declares.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DeclKind {
    /// `region NAME = …`.
    Region,
    /// `obstacle NAME = …`.
    Obstacle,
    /// `param NAME = …`.
    Param,
    /// A name of `signal …`.
    Signal,
    /// `let NAME = …`.
    Let,
    /// `x`, `y`, `z`: an output of the plant.
    PlantOutput,
}

/// One declared name.
#[derive(Clone, Debug)]
pub struct Decl {
    /// The name.
    pub name: String,
    /// What it is.
    pub kind: DeclKind,
    /// The name in the declaration (for a plant output: the plant's kind).
    pub name_span: Span,
    /// The whole declaring item.
    pub item_span: Span,
}

/// One use of a name (an identifier that is not a declaration or a block key).
#[derive(Clone, Debug)]
pub struct Use {
    /// The identifier.
    pub span: Span,
    /// The name.
    pub name: String,
    /// The declaration it resolves to, if any (index into [`Analysis::decls`]).
    pub decl: Option<usize>,
}

/// Declarations, uses and formulas of one parsed file.
#[derive(Debug, Default)]
pub struct Analysis<'a> {
    /// Declarations in source order.
    pub decls: Vec<Decl>,
    /// Uses in the order they were found.
    pub uses: Vec<Use>,
    /// Every formula node of the file (the `spec`'s and the `let`s'), outermost first.
    pub formulas: Vec<&'a Formula>,
}

/// The plant outputs, in order.
const OUTPUTS: [&str; 3] = ["x", "y", "z"];

impl<'a> Analysis<'a> {
    /// Collects the declarations, uses and formulas of `file`. Walks with explicit stacks:
    /// no recursion, whatever the nesting.
    pub fn new(file: &'a SourceFile) -> Self {
        let mut a = Analysis::default();
        for item in &file.items {
            match &item.kind {
                ItemKind::Region { obstacle, name, .. } => {
                    a.declare(name, if *obstacle { DeclKind::Obstacle } else { DeclKind::Region }, item.span)
                }
                ItemKind::Param { name, .. } => a.declare(name, DeclKind::Param, item.span),
                ItemKind::Let { name, .. } => a.declare(name, DeclKind::Let, item.span),
                ItemKind::Signal { names } => names.iter().for_each(|n| a.declare(n, DeclKind::Signal, item.span)),
                ItemKind::Plant { kind, .. } => {
                    for output in OUTPUTS {
                        a.declare(&Ident { name: output.into(), span: kind.span }, DeclKind::PlantOutput, item.span);
                    }
                }
                ItemKind::Setting { .. } | ItemKind::Spec { .. } => {}
            }
        }
        for item in &file.items {
            match &item.kind {
                ItemKind::Plant { body, .. } | ItemKind::Setting { body, .. } => a.block(body),
                ItemKind::Region { shape, .. } => a.values(shape.args.iter().map(|a| &a.value)),
                ItemKind::Param { value, .. } => a.expr(value),
                ItemKind::Let { formula, .. } | ItemKind::Spec { formula } => a.formula(formula),
                ItemKind::Signal { .. } => {}
            }
        }
        let decls = &a.decls;
        for u in &mut a.uses {
            u.decl = decls.iter().position(|d| d.name == u.name);
        }
        a
    }

    fn declare(&mut self, name: &Ident, kind: DeclKind, item_span: Span) {
        self.decls.push(Decl { name: name.name.clone(), kind, name_span: name.span, item_span });
    }

    fn use_name(&mut self, id: &Ident) {
        self.uses.push(Use { span: id.span, name: id.name.clone(), decl: None });
    }

    fn block(&mut self, block: &Block) {
        let mut stack = vec![block];
        while let Some(b) = stack.pop() {
            for entry in &b.entries {
                match &entry.value {
                    Value::Block(inner) => stack.push(inner),
                    other => self.values(std::iter::once(other)),
                }
            }
        }
    }

    fn values<'v>(&mut self, values: impl DoubleEndedIterator<Item = &'v Value>) {
        let mut stack: Vec<&Value> = values.rev().collect();
        while let Some(v) = stack.pop() {
            match v {
                Value::Expr(e) => self.expr(e),
                Value::Time(b) => self.expr(&b.value),
                Value::Tuple(items, _) | Value::List(items, _) => stack.extend(items.iter().rev()),
                Value::Call(c) => stack.extend(c.args.iter().rev().map(|a| &a.value)),
                Value::Block(b) => self.block(b),
            }
        }
    }

    fn expr(&mut self, e: &Expr) {
        let mut stack = vec![e];
        while let Some(e) = stack.pop() {
            match e {
                Expr::Number(..) => {}
                Expr::Name(id) => self.use_name(id),
                Expr::Neg(inner, _) | Expr::Paren(inner, _) | Expr::Call { arg: inner, .. } => stack.push(inner),
                Expr::Chain { first, rest, .. } => {
                    stack.extend(rest.iter().rev().map(|(_, e)| e));
                    stack.push(first);
                }
            }
        }
    }

    fn temporal(&mut self, t: &Temporal) {
        if let Some(i) = &t.interval {
            self.expr(&i.lo.value);
            self.expr(&i.hi.value);
        }
        if let Some(d) = &t.deadline {
            self.expr(&d.value);
        }
    }

    fn formula(&mut self, f: &'a Formula) {
        let mut stack = vec![f];
        while let Some(f) = stack.pop() {
            self.formulas.push(f);
            match f {
                Formula::True(_) | Formula::False(_) => {}
                Formula::Region { region, .. } => self.use_name(region),
                Formula::Compare { lhs, rhs, .. } => {
                    self.expr(lhs);
                    self.expr(rhs);
                }
                Formula::Ref(id) => self.use_name(id),
                Formula::Not { body, .. } | Formula::Paren(body, _) | Formula::Step { body, .. } => stack.push(body),
                Formula::And { operands, .. } | Formula::Or { operands, .. } => stack.extend(operands.iter().rev()),
                Formula::Implies { lhs, rhs, .. } | Formula::Iff { lhs, rhs, .. } | Formula::Xor { lhs, rhs, .. } => {
                    stack.push(rhs);
                    stack.push(lhs);
                }
                Formula::Always { temporal, body, .. }
                | Formula::Eventually { temporal, body, .. }
                | Formula::Once { temporal, body, .. }
                | Formula::Historically { temporal, body, .. } => {
                    self.temporal(temporal);
                    stack.push(body);
                }
                Formula::Until { temporal, lhs, rhs, .. } | Formula::Since { temporal, lhs, rhs, .. } => {
                    self.temporal(temporal);
                    stack.push(rhs);
                    stack.push(lhs);
                }
            }
        }
    }

    /// The declaration named at byte `offset`: the name of a declaration, or a resolved use.
    /// An offset just after the name counts (the cursor at the end of a word).
    pub fn decl_at(&self, offset: u32) -> Option<usize> {
        let inside = |s: Span| s.start <= offset && offset <= s.end;
        if let Some(u) = self.uses.iter().find(|u| inside(u.span)) {
            return u.decl;
        }
        self.decls.iter().position(|d| d.kind != DeclKind::PlantOutput && inside(d.name_span))
    }

    /// The use at byte `offset`, resolved or not.
    pub fn use_at(&self, offset: u32) -> Option<&Use> {
        self.uses.iter().find(|u| u.span.start <= offset && offset <= u.span.end)
    }

    /// Every use of declaration `decl`, in source order.
    pub fn references(&self, decl: usize) -> Vec<Span> {
        let mut spans: Vec<Span> = self.uses.iter().filter(|u| u.decl == Some(decl)).map(|u| u.span).collect();
        spans.sort();
        spans
    }

    /// The innermost formula whose text contains byte `offset`.
    pub fn formula_at(&self, offset: u32) -> Option<&'a Formula> {
        self.formulas
            .iter()
            .filter(|f| f.span().start <= offset && offset < f.span().end.max(f.span().start + 1))
            .min_by_key(|f| f.span().end - f.span().start)
            .copied()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ergc::syntax;

    const SRC: &str = "plant double_integrator { dim = 2, kp = -1, kd = -2, start = (0, 0) }\nparam r = 0.5\nregion goal = circle((1, 1), r)\nobstacle rock = circle((3, 0), 2 * r)\nlet reach = F[0, 5] in(goal)\nspec reach & G[0, 5] (out(rock) & x < 4)\n";

    #[test]
    fn uses_resolve_to_their_declarations() {
        let ast = syntax::parse(0, SRC).unwrap();
        let a = Analysis::new(&ast);
        let names: Vec<(&str, DeclKind)> = a.decls.iter().map(|d| (d.name.as_str(), d.kind)).collect();
        assert_eq!(
            names,
            [
                ("x", DeclKind::PlantOutput),
                ("y", DeclKind::PlantOutput),
                ("z", DeclKind::PlantOutput),
                ("r", DeclKind::Param),
                ("goal", DeclKind::Region),
                ("rock", DeclKind::Obstacle),
                ("reach", DeclKind::Let)
            ]
        );
        let r = a.decls.iter().position(|d| d.name == "r").unwrap();
        let refs: Vec<&str> = a.references(r).iter().map(|s| &SRC[s.range()]).collect();
        assert_eq!(refs, ["r", "r"]);
        // From a use and from the declaration itself.
        let use_of_goal = SRC.find("in(goal)").unwrap() as u32 + 4;
        assert_eq!(a.decl_at(use_of_goal), a.decls.iter().position(|d| d.name == "goal"));
        let decl_of_reach = SRC.find("let reach").unwrap() as u32 + 4;
        assert_eq!(a.decl_at(decl_of_reach), a.decls.iter().position(|d| d.name == "reach"));
        // `x` in the spec is the plant's output.
        let x = SRC.find("x < 4").unwrap() as u32;
        assert_eq!(a.decls[a.decl_at(x).unwrap()].kind, DeclKind::PlantOutput);
        // Block keys are not uses.
        assert_eq!(a.decl_at(SRC.find("kp").unwrap() as u32), None);
    }

    #[test]
    fn the_innermost_formula_is_found() {
        let ast = syntax::parse(0, SRC).unwrap();
        let a = Analysis::new(&ast);
        let at = |needle: &str| {
            let f = a.formula_at(SRC.find(needle).unwrap() as u32).unwrap();
            &SRC[f.span().range()]
        };
        assert_eq!(at("out(rock)"), "out(rock)");
        assert_eq!(at("G[0, 5]"), "G[0, 5] (out(rock) & x < 4)");
        assert_eq!(at("& G"), "reach & G[0, 5] (out(rock) & x < 4)");
    }
}
