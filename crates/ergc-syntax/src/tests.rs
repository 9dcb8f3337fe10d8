use super::ast::*;
use super::print::{print_expr, print_file, print_formula, print_number};
use super::*;

#[test]
fn parses_paper_like_file() {
    let src = "plant double_integrator { dim = 2, kp = -6.0\n kd = -4.0 start = (0, 0) }\nregion g = circle((1, 2), 0.5)\nspec F[5, 30] in(g) & G[0:80] x - 2 * y >= 0.5";
    let f = parse(0, src).unwrap();
    assert_eq!(f.items.len(), 3);
}

#[test]
fn spans_end_at_the_last_token() {
    let src = "signal a, b   // the inputs\n\nparam p = 1 + 2 // a sum\r\n\nspec a > p & b < 1 // done\n// trailing\n";
    let f = parse(0, src).unwrap();
    let text = |s: Span| &src[s.range()];
    assert_eq!(text(f.items[0].span), "signal a, b");
    assert_eq!(text(f.items[1].span), "param p = 1 + 2");
    assert_eq!(text(f.items[2].span), "spec a > p & b < 1");
    let ItemKind::Param { value, .. } = &f.items[1].kind else { panic!() };
    assert_eq!(text(value.span()), "1 + 2");
}

#[test]
fn the_keyword_rule_reserves_exactly_the_listed_words() {
    let grammar = include_str!("../grammar/ergc.pest");
    let line = grammar.lines().find_map(|l| l.strip_prefix("/// words: ")).expect("a reserved-word list");
    let words: Vec<&str> = line.split_whitespace().collect();
    assert_eq!(words.len(), 38);
    for w in &words {
        assert!(parse(0, &format!("signal {w}")).is_err(), "`{w}` is reserved");
        // (`x` + `or` is `xor`, itself reserved.)
        for name in [format!("{w}x"), format!("{w}_"), format!("{w}1"), format!("x{w}"), format!("_{w}")]
            .into_iter()
            .filter(|n| !words.contains(&n.as_str()))
        {
            assert!(parse(0, &format!("signal {name}")).is_ok(), "`{name}` is a name");
        }
        // Every proper prefix of a keyword is a name too (`i`, `im`, `imp`, …).
        for end in 1..w.len() {
            assert!(parse(0, &format!("signal {}", &w[..end])).is_ok(), "`{}` is a name", &w[..end]);
        }
    }
    for name in ["x", "y", "z", "hocbf", "g", "f", "u", "GF", "Fx", "in2", "output", "ordinal"] {
        assert!(parse(0, &format!("signal {name}")).is_ok(), "`{name}` is a name");
    }
}

// ---- span erasure: compare ASTs up to where they are written ----------------------------------

/// Sets every span of a file to the default, so two parses of differently laid-out text compare
/// equal exactly when they say the same thing. Comments are dropped (the printer omits them).
fn erase_file(f: &mut SourceFile) {
    f.comments.clear();
    for item in &mut f.items {
        item.span = Span::default();
        match &mut item.kind {
            ItemKind::Plant { kind, body } => {
                erase_ident(kind);
                erase_block(body);
            }
            ItemKind::Setting { keyword, body } => {
                erase_ident(keyword);
                erase_block(body);
            }
            ItemKind::Region { name, shape, .. } => {
                erase_ident(name);
                erase_call(shape);
            }
            ItemKind::Signal { names } => names.iter_mut().for_each(erase_ident),
            ItemKind::Param { name, value } => {
                erase_ident(name);
                erase_expr(value);
            }
            ItemKind::Let { name, formula } => {
                erase_ident(name);
                erase_formula(formula);
            }
            ItemKind::Spec { formula } => erase_formula(formula),
        }
    }
}

fn erase_ident(id: &mut Ident) {
    id.span = Span::default();
}

fn erase_block(b: &mut Block) {
    b.span = Span::default();
    for e in &mut b.entries {
        e.span = Span::default();
        erase_ident(&mut e.key);
        erase_value(&mut e.value);
    }
}

fn erase_call(c: &mut Call) {
    c.span = Span::default();
    erase_ident(&mut c.name);
    for a in &mut c.args {
        if let Some(l) = &mut a.label {
            erase_ident(l);
        }
        erase_value(&mut a.value);
    }
}

fn erase_value(v: &mut Value) {
    match v {
        Value::Expr(e) => erase_expr(e),
        Value::Time(b) => {
            b.span = Span::default();
            erase_expr(&mut b.value);
        }
        Value::Tuple(items, s) | Value::List(items, s) => {
            *s = Span::default();
            items.iter_mut().for_each(erase_value);
        }
        Value::Block(b) => erase_block(b),
        Value::Call(c) => erase_call(c),
    }
}

fn erase_expr(e: &mut Expr) {
    match e {
        Expr::Number(_, s) => *s = Span::default(),
        Expr::Name(id) => erase_ident(id),
        Expr::Neg(inner, s) | Expr::Paren(inner, s) => {
            *s = Span::default();
            erase_expr(inner);
        }
        Expr::Chain { first, rest, span } => {
            *span = Span::default();
            erase_expr(first);
            rest.iter_mut().for_each(|(_, o)| erase_expr(o));
        }
        Expr::Call { name, arg, span } => {
            *span = Span::default();
            erase_ident(name);
            erase_expr(arg);
        }
    }
}

fn erase_bound(b: &mut Bound) {
    b.span = Span::default();
    erase_expr(&mut b.value);
}

fn erase_temporal(t: &mut Temporal) {
    t.op_span = Span::default();
    if let Some(i) = &mut t.interval {
        i.span = Span::default();
        erase_bound(&mut i.lo);
        erase_bound(&mut i.hi);
    }
    if let Some(d) = &mut t.deadline {
        erase_bound(d);
    }
}

fn erase_formula(f: &mut Formula) {
    match f {
        Formula::True(s) | Formula::False(s) => *s = Span::default(),
        Formula::Region { region, span, .. } => {
            *span = Span::default();
            erase_ident(region);
        }
        Formula::Compare { lhs, rhs, op_span, span, .. } => {
            *op_span = Span::default();
            *span = Span::default();
            erase_expr(lhs);
            erase_expr(rhs);
        }
        Formula::Ref(id) => erase_ident(id),
        Formula::Not { body, op_span, span } => {
            *op_span = Span::default();
            *span = Span::default();
            erase_formula(body);
        }
        Formula::And { operands, op_spans, span } | Formula::Or { operands, op_spans, span } => {
            op_spans.iter_mut().for_each(|s| *s = Span::default());
            *span = Span::default();
            operands.iter_mut().for_each(erase_formula);
        }
        Formula::Implies { lhs, rhs, op_span, span } => {
            *op_span = Span::default();
            *span = Span::default();
            erase_formula(lhs);
            erase_formula(rhs);
        }
        Formula::Always { temporal, body, span }
        | Formula::Eventually { temporal, body, span }
        | Formula::Once { temporal, body, span }
        | Formula::Historically { temporal, body, span } => {
            *span = Span::default();
            erase_temporal(temporal);
            erase_formula(body);
        }
        Formula::Step { body, op_span, span, .. } => {
            *op_span = Span::default();
            *span = Span::default();
            erase_formula(body);
        }
        Formula::Iff { lhs, rhs, op_span, span } | Formula::Xor { lhs, rhs, op_span, span } => {
            *op_span = Span::default();
            *span = Span::default();
            erase_formula(lhs);
            erase_formula(rhs);
        }
        Formula::Until { temporal, lhs, rhs, span } | Formula::Since { temporal, lhs, rhs, span } => {
            *span = Span::default();
            erase_temporal(temporal);
            erase_formula(lhs);
            erase_formula(rhs);
        }
        Formula::Paren(inner, s) => {
            *s = Span::default();
            erase_formula(inner);
        }
    }
}

/// Removes every parenthesis node (for comparing trees whose grouping the printer had to add).
fn strip_parens_formula(f: Formula) -> Formula {
    let b = |f: Box<Formula>| Box::new(strip_parens_formula(*f));
    match f {
        Formula::Paren(inner, _) => strip_parens_formula(*inner),
        Formula::Compare { lhs, op, rhs, op_span, span } => {
            Formula::Compare { lhs: strip_parens_expr(lhs), op, rhs: strip_parens_expr(rhs), op_span, span }
        }
        Formula::Not { body, op_span, span } => Formula::Not { body: b(body), op_span, span },
        Formula::And { operands, op_spans, span } => {
            Formula::And { operands: operands.into_iter().map(strip_parens_formula).collect(), op_spans, span }
        }
        Formula::Or { operands, op_spans, span } => {
            Formula::Or { operands: operands.into_iter().map(strip_parens_formula).collect(), op_spans, span }
        }
        Formula::Implies { lhs, rhs, op_span, span } => Formula::Implies { lhs: b(lhs), rhs: b(rhs), op_span, span },
        Formula::Always { temporal, body, span } => Formula::Always { temporal, body: b(body), span },
        Formula::Eventually { temporal, body, span } => Formula::Eventually { temporal, body: b(body), span },
        Formula::Until { temporal, lhs, rhs, span } => Formula::Until { temporal, lhs: b(lhs), rhs: b(rhs), span },
        Formula::Since { temporal, lhs, rhs, span } => Formula::Since { temporal, lhs: b(lhs), rhs: b(rhs), span },
        Formula::Once { temporal, body, span } => Formula::Once { temporal, body: b(body), span },
        Formula::Historically { temporal, body, span } => Formula::Historically { temporal, body: b(body), span },
        Formula::Step { op, body, op_span, span } => Formula::Step { op, body: b(body), op_span, span },
        Formula::Iff { lhs, rhs, op_span, span } => Formula::Iff { lhs: b(lhs), rhs: b(rhs), op_span, span },
        Formula::Xor { lhs, rhs, op_span, span } => Formula::Xor { lhs: b(lhs), rhs: b(rhs), op_span, span },
        other => other,
    }
}

fn strip_parens_expr(e: Expr) -> Expr {
    match e {
        Expr::Paren(inner, _) => strip_parens_expr(*inner),
        Expr::Neg(inner, s) => Expr::Neg(Box::new(strip_parens_expr(*inner)), s),
        Expr::Chain { first, rest, span } => Expr::Chain {
            first: Box::new(strip_parens_expr(*first)),
            rest: rest.into_iter().map(|(op, o)| (op, strip_parens_expr(o))).collect(),
            span,
        },
        Expr::Call { name, arg, span } => Expr::Call { name, arg: Box::new(strip_parens_expr(*arg)), span },
        other => other,
    }
}

fn reparse_formula(text: &str) -> Formula {
    let src = format!("spec {text}");
    let mut file = parse(0, &src).unwrap_or_else(|e| panic!("printed formula does not parse: {e:?}\n{src}"));
    erase_file(&mut file);
    match file.items.pop().map(|i| i.kind) {
        Some(ItemKind::Spec { formula }) => formula,
        other => panic!("expected a spec, found {other:?}"),
    }
}

fn formula_of(text: &str) -> Formula {
    reparse_formula(text)
}

/// Parse → print → parse: the two ASTs agree up to spans, and the second print is identical.
fn assert_round_trip(src: &str) -> String {
    let mut first = parse(0, src).unwrap_or_else(|e| panic!("does not parse: {e:?}\n{src}"));
    let printed = print_file(&first);
    let mut second = parse(0, &printed).unwrap_or_else(|e| panic!("printed text does not parse: {e:?}\n{printed}"));
    assert_eq!(print_file(&second), printed, "printing is not a fixed point");
    erase_file(&mut first);
    erase_file(&mut second);
    assert_eq!(first, second, "printed text means something else:\n{printed}");
    printed
}

// ---- printer unit tests ---------------------------------------------------------------------

#[test]
fn numbers_round_trip_and_integers_print_plainly() {
    assert_eq!(print_number(80.0), "80");
    assert_eq!(print_number(0.5), "0.5");
    assert_eq!(print_number(1e-7), "1e-7");
    assert_eq!(print_number(1e300), "1e300");
    assert_eq!(print_number(1e3), "1000");
    assert_eq!(print_number(-6.0), "-6");
    for v in [0.1, 1.0 / 3.0, 6.02214076e23, 5e-324, f64::MAX, f64::MIN_POSITIVE, 123456.789] {
        assert_eq!(print_number(v).parse::<f64>().unwrap(), v);
    }
}

#[test]
fn canonical_spellings() {
    let cases = [
        ("not a and b or always[0:1] c implies eventually[2, 3] d", "!a & b | G[0, 1] c -> F[2, 3] d"),
        ("a && b || c", "a & b | c"),
        ("a until[0, 5] b", "a U[0, 5] b"),
        ("G x>=-1", "G x >= -1"),
        ("F[0.5s, 500ms] @ 300 ms in(g)", "F[0.5s, 500ms] @ 300ms in(g)"),
        ("G[t s, t ms] true", "G[t s, t ms] true"),
        ("!!false", "!!false"),
    ];
    for (src, want) in cases {
        assert_eq!(print_formula(&formula_of(src)), want, "printing `{src}`");
    }
}

#[test]
fn user_parentheses_are_kept_and_no_others_added() {
    for src in [
        "(a & b) & c",
        "a & (b & c)",
        "(a | b) & c",
        "a -> b -> c",
        "(a -> b) -> c",
        "a U b U c",
        "(a U b) U c",
        "!(a & b)",
        "G[0, 1] (a & b)",
        "((a))",
        "x + (y + z) > (1)",
        "(x + y) * 2 - -(3) <= x / 2 / 4",
        "F[0, 1] @ 1 (-x > 0)",
        "F[0, 1] @ 1 (s > 0)",
        "a U[0, 2] @ 1 (ms < 2)",
        "F[0, 1] @ 1 x > 0",
    ] {
        assert_eq!(print_formula(&formula_of(src)), src);
    }
}

#[test]
fn parentheses_are_added_where_precedence_needs_them() {
    let and = |operands: Vec<Formula>| Formula::And { operands, op_spans: vec![], span: Span::default() };
    let or = |operands: Vec<Formula>| Formula::Or { operands, op_spans: vec![], span: Span::default() };
    let r = |n: &str| Formula::Ref(Ident { name: n.into(), span: Span::default() });
    let not = |f: Formula| Formula::Not { body: Box::new(f), op_span: Span::default(), span: Span::default() };
    let implies =
        |l: Formula, r: Formula| Formula::Implies { lhs: Box::new(l), rhs: Box::new(r), op_span: Span::default(), span: Span::default() };
    let temporal = Temporal { interval: None, deadline: None, op_span: Span::default() };
    let until =
        |l: Formula, r: Formula| Formula::Until { temporal: temporal.clone(), lhs: Box::new(l), rhs: Box::new(r), span: Span::default() };
    assert_eq!(print_formula(&and(vec![or(vec![r("a"), r("b")]), r("c")])), "(a | b) & c");
    assert_eq!(print_formula(&and(vec![and(vec![r("a"), r("b")]), r("c")])), "(a & b) & c");
    assert_eq!(print_formula(&not(and(vec![r("a"), r("b")]))), "!(a & b)");
    assert_eq!(print_formula(&implies(implies(r("a"), r("b")), r("c"))), "(a -> b) -> c");
    assert_eq!(print_formula(&implies(r("a"), implies(r("b"), r("c")))), "a -> b -> c");
    assert_eq!(print_formula(&until(until(r("a"), r("b")), r("c"))), "(a U b) U c");
    assert_eq!(print_formula(&until(r("a"), until(r("b"), r("c")))), "a U b U c");
    assert_eq!(print_formula(&until(not(r("a")), and(vec![r("b"), r("c")]))), "!a U (b & c)");

    let n = |v: f64| Expr::Number(v, Span::default());
    let chain = |first: Expr, rest: Vec<(ArithOp, Expr)>| Expr::Chain { first: Box::new(first), rest, span: Span::default() };
    let neg = |e: Expr| Expr::Neg(Box::new(e), Span::default());
    assert_eq!(print_expr(&chain(n(1.0), vec![(ArithOp::Mul, chain(n(2.0), vec![(ArithOp::Add, n(3.0))]))])), "1 * (2 + 3)");
    assert_eq!(print_expr(&chain(n(1.0), vec![(ArithOp::Sub, chain(n(2.0), vec![(ArithOp::Sub, n(3.0))]))])), "1 - (2 - 3)");
    assert_eq!(print_expr(&chain(n(1.0), vec![(ArithOp::Add, n(2.0)), (ArithOp::Mul, n(3.0))])), "(1 + 2) * 3");
    assert_eq!(print_expr(&neg(chain(n(1.0), vec![(ArithOp::Add, n(2.0))]))), "-(1 + 2)");
    assert_eq!(print_expr(&neg(neg(n(1.0)))), "-(-1)");
    assert_eq!(print_expr(&neg(n(-1.0))), "-(-1)");
    assert_eq!(print_expr(&chain(n(2.0), vec![(ArithOp::Mul, n(-3.0))])), "2 * -3");
}

#[test]
fn files_print_canonically() {
    let src = "plant double_integrator { dim = 2, kp = -6.0\n kd = -4.0 start = (0, 0) }\nsimulate{dt=0.01,horizon=80}\nparam gap = 0.6\nparam r=gap/2\nregion g = circle((1, 2), 0.5) region h = box((0,0),(1,1))\nobstacle o = polygon((0,0),(1,0),(0,1))\nplant linear { lqr { Q = [[1, 0], [0, 1]], R = [[1]] } empty {} }\nsignal a, b\nlet l = in(g)\nspec F[5, 30] l & G[0:80] x - 2 * y >= 0.5";
    let printed = assert_round_trip(src);
    let want = "\
plant double_integrator {
    dim = 2
    kp = -6
    kd = -4
    start = (0, 0)
}

simulate {
    dt = 0.01
    horizon = 80
}

param gap = 0.6
param r = gap / 2

region g = circle((1, 2), 0.5)
region h = box((0, 0), (1, 1))

obstacle o = polygon((0, 0), (1, 0), (0, 1))

plant linear {
    lqr {
        Q = [[1, 0], [0, 1]]
        R = [[1]]
    }
    empty {}
}

signal a, b

let l = in(g)

spec F[5, 30] l & G[0, 80] x - 2 * y >= 0.5
";
    assert_eq!(printed, want);
}

#[test]
fn spec_files_are_printing_fixed_points() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../specs");
    let mut stack = vec![std::path::PathBuf::from(root)];
    let mut seen = 0;
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
            } else if path.extension().is_some_and(|e| e == "stl") {
                let text = std::fs::read(&path).unwrap();
                let Ok(text) = std::str::from_utf8(&text) else {
                    continue;
                };
                if parse(0, text).is_ok() {
                    assert_round_trip(text);
                    seen += 1;
                }
            }
        }
    }
    assert!(seen > 0, "no spec under specs/ parses");
}

// ---- property tests: random ASTs print and parse back -----------------------------------------

mod properties {
    use super::*;
    use proptest::prelude::*;

    const S: Span = Span { file: 0, start: 0, end: 0 };

    /// Identifiers, including ones that look like units, keywords' prefixes and exponents.
    fn name() -> impl Strategy<Value = String> {
        prop::sample::select(vec![
            "a", "b", "goal1", "x", "y", "z", "s", "ms", "e", "_t", "G0", "Fx", "Until", "inside", "notify", "s1", "E",
        ])
        .prop_map(String::from)
    }

    fn ident() -> impl Strategy<Value = Ident> {
        name().prop_map(|name| Ident { name, span: S })
    }

    fn number() -> impl Strategy<Value = f64> {
        prop_oneof![
            (0u32..1000).prop_map(f64::from),
            (0u32..100_000).prop_map(|v| f64::from(v) / 1000.0),
            any::<f64>().prop_filter_map("finite", |v| v.is_finite().then_some(v.abs())),
        ]
    }

    // Arithmetic, in the shapes the parser produces (`canonical`) or in any shape (`raw`).

    fn paren(e: Expr) -> Expr {
        Expr::Paren(Box::new(e), S)
    }

    fn is_sum(e: &Expr) -> bool {
        matches!(e, Expr::Chain { rest, .. } if rest.iter().any(|(op, _)| matches!(op, ArithOp::Add | ArithOp::Sub)))
    }

    fn as_atom(e: Expr) -> Expr {
        match e {
            Expr::Number(..) | Expr::Name(_) | Expr::Paren(..) | Expr::Call { .. } => e,
            other => paren(other),
        }
    }

    fn as_factor(e: Expr) -> Expr {
        match e {
            Expr::Neg(..) => e,
            other => as_atom(other),
        }
    }

    fn as_term(e: Expr) -> Expr {
        if is_sum(&e) {
            paren(e)
        } else {
            e
        }
    }

    fn expr(canonical: bool) -> impl Strategy<Value = Expr> {
        let leaf = prop_oneof![number().prop_map(|v| Expr::Number(v, S)), ident().prop_map(Expr::Name)];
        leaf.prop_recursive(3, 16, 4, move |inner| {
            let product_op = prop::sample::select(vec![ArithOp::Mul, ArithOp::Div]);
            let sum_op = prop::sample::select(vec![ArithOp::Add, ArithOp::Sub]);
            prop_oneof![
                inner.clone().prop_map(move |e| {
                    // `--x` is `x` to the parser, so a canonical minus never applies to a minus.
                    let e = if canonical { as_atom(e) } else { e };
                    Expr::Neg(Box::new(e), S)
                }),
                inner.clone().prop_map(paren),
                inner.clone().prop_map(|e| Expr::Call { name: Ident { name: "abs".into(), span: S }, arg: Box::new(e), span: S }),
                (inner.clone(), prop::collection::vec((product_op, inner.clone()), 1..3)).prop_map(move |(first, rest)| {
                    let fix = |e: Expr| if canonical { as_factor(e) } else { e };
                    Expr::Chain { first: Box::new(fix(first)), rest: rest.into_iter().map(|(op, e)| (op, fix(e))).collect(), span: S }
                }),
                (inner.clone(), prop::collection::vec((sum_op, inner), 1..3)).prop_map(move |(first, rest)| {
                    let fix = |e: Expr| if canonical { as_term(e) } else { e };
                    Expr::Chain { first: Box::new(fix(first)), rest: rest.into_iter().map(|(op, e)| (op, fix(e))).collect(), span: S }
                }),
            ]
        })
    }

    // Formulas.

    fn level(f: &Formula) -> u8 {
        match f {
            Formula::Xor { .. } => 1,
            Formula::Iff { .. } => 2,
            Formula::Implies { .. } => 3,
            Formula::Or { .. } => 4,
            Formula::And { .. } => 5,
            Formula::Until { .. } | Formula::Since { .. } => 6,
            Formula::Not { .. }
            | Formula::Always { .. }
            | Formula::Eventually { .. }
            | Formula::Once { .. }
            | Formula::Historically { .. }
            | Formula::Step { .. } => 7,
            _ => 8,
        }
    }

    /// `f` where a formula of level `min` is needed, in parentheses if it is looser.
    fn at(f: Formula, min: u8, canonical: bool) -> Formula {
        if canonical && level(&f) < min {
            Formula::Paren(Box::new(f), S)
        } else {
            f
        }
    }

    /// After `@ t` a formula may not start with `-` or a unit word; the user writes parentheses.
    fn after_deadline(f: Formula, min: u8, canonical: bool) -> Formula {
        let f = at(f, min, canonical);
        if !canonical {
            return f;
        }
        let text = print_formula(&f);
        let word: String = text.chars().take_while(|c| c.is_ascii_alphanumeric() || *c == '_').collect();
        if text.starts_with('-') || matches!(word.as_str(), "s" | "ms" | "us" | "ns") {
            Formula::Paren(Box::new(f), S)
        } else {
            f
        }
    }

    fn bound() -> impl Strategy<Value = Bound> {
        let unit = prop::option::of(prop::sample::select(vec![Unit::S, Unit::Ms, Unit::Us, Unit::Ns]));
        (expr(true), unit).prop_map(|(value, unit)| Bound { value, unit, span: S })
    }

    fn temporal(deadline: bool) -> impl Strategy<Value = Temporal> {
        let interval = prop::option::of((bound(), bound()).prop_map(|(lo, hi)| Interval { lo, hi, span: S }));
        let deadline = if deadline { prop::option::of(bound()).boxed() } else { Just(None).boxed() };
        (interval, deadline).prop_map(|(interval, deadline)| Temporal { interval, deadline, op_span: S })
    }

    fn comparison() -> impl Strategy<Value = Comparison> {
        prop::sample::select(vec![Comparison::Lt, Comparison::Le, Comparison::Gt, Comparison::Ge, Comparison::Eq, Comparison::Ne])
    }

    fn formula(canonical: bool) -> impl Strategy<Value = Formula> {
        let leaf = prop_oneof![
            Just(Formula::True(S)),
            Just(Formula::False(S)),
            (any::<bool>(), ident()).prop_map(|(negated, region)| Formula::Region { negated, region, span: S }),
            (expr(canonical), comparison(), expr(canonical))
                .prop_map(|(lhs, op, rhs)| { Formula::Compare { lhs, op, rhs, op_span: S, span: S } }),
            ident().prop_map(Formula::Ref),
        ];
        leaf.prop_recursive(4, 24, 4, move |inner| {
            let c = canonical;
            prop_oneof![
                inner.clone().prop_map(move |f| Formula::Not { body: Box::new(at(f, 7, c)), op_span: S, span: S }),
                (temporal(false), inner.clone()).prop_map(move |(temporal, f)| Formula::Always {
                    temporal,
                    body: Box::new(at(f, 7, c)),
                    span: S
                }),
                (temporal(true), inner.clone()).prop_map(move |(temporal, f)| {
                    let body = if temporal.deadline.is_some() { after_deadline(f, 7, c) } else { at(f, 7, c) };
                    Formula::Eventually { temporal, body: Box::new(body), span: S }
                }),
                (temporal(false), any::<bool>(), inner.clone()).prop_map(move |(temporal, once, f)| {
                    let body = Box::new(at(f, 7, c));
                    if once {
                        Formula::Once { temporal, body, span: S }
                    } else {
                        Formula::Historically { temporal, body, span: S }
                    }
                }),
                (
                    prop::sample::select(vec![
                        StepOp::Prev,
                        StepOp::Next,
                        StepOp::StrongPrev,
                        StepOp::StrongNext,
                        StepOp::Rise,
                        StepOp::Fall
                    ]),
                    inner.clone()
                )
                    .prop_map(move |(op, f)| Formula::Step { op, body: Box::new(at(f, 7, c)), op_span: S, span: S }),
                prop::collection::vec(inner.clone(), 2..4).prop_map(move |v| {
                    let operands: Vec<Formula> = v.into_iter().map(|f| at(f, 6, c)).collect();
                    Formula::And { op_spans: vec![S; operands.len() - 1], operands, span: S }
                }),
                prop::collection::vec(inner.clone(), 2..4).prop_map(move |v| {
                    let operands: Vec<Formula> = v.into_iter().map(|f| at(f, 5, c)).collect();
                    Formula::Or { op_spans: vec![S; operands.len() - 1], operands, span: S }
                }),
                (inner.clone(), inner.clone()).prop_map(move |(l, r)| Formula::Implies {
                    lhs: Box::new(at(l, 4, c)),
                    rhs: Box::new(at(r, 3, c)),
                    op_span: S,
                    span: S
                }),
                (inner.clone(), inner.clone()).prop_map(move |(l, r)| Formula::Iff {
                    lhs: Box::new(at(l, 2, c)),
                    rhs: Box::new(at(r, 3, c)),
                    op_span: S,
                    span: S
                }),
                (inner.clone(), inner.clone()).prop_map(move |(l, r)| Formula::Xor {
                    lhs: Box::new(at(l, 1, c)),
                    rhs: Box::new(at(r, 2, c)),
                    op_span: S,
                    span: S
                }),
                (temporal(true), inner.clone(), inner.clone()).prop_map(move |(temporal, l, r)| {
                    let rhs = if temporal.deadline.is_some() { after_deadline(r, 6, c) } else { at(r, 6, c) };
                    Formula::Until { temporal, lhs: Box::new(at(l, 7, c)), rhs: Box::new(rhs), span: S }
                }),
                (temporal(false), inner.clone(), inner.clone()).prop_map(move |(temporal, l, r)| {
                    Formula::Since { temporal, lhs: Box::new(at(l, 7, c)), rhs: Box::new(at(r, 6, c)), span: S }
                }),
                inner.prop_map(|f| Formula::Paren(Box::new(f), S)),
            ]
        })
    }

    // Files.

    fn value() -> impl Strategy<Value = Value> {
        // A value that is a bare call reads as a shape constructor (`abs(1)` like `circle(…)`).
        let leaf = expr(true).prop_map(value_expr);
        leaf.prop_recursive(3, 16, 4, |inner| {
            prop_oneof![
                prop::collection::vec(inner.clone(), 2..4).prop_map(|v| Value::Tuple(v, S)),
                prop::collection::vec(inner.clone(), 0..3).prop_map(|v| Value::List(v, S)),
                prop::collection::vec((ident(), inner.clone()), 0..3).prop_map(|entries| Value::Block(block(entries))),
                (ident(), prop::collection::vec((prop::option::of(ident()), inner), 0..3)).prop_map(|(name, args)| {
                    let args = args.into_iter().map(|(label, value)| Arg { label, value }).collect();
                    Value::Call(Call { name, args, span: S })
                }),
            ]
        })
    }

    /// An expression as a value: a bare call reads as a shape constructor (`abs(1)` like
    /// `circle(…)`), so it is written in parentheses.
    fn value_expr(e: Expr) -> Value {
        Value::Expr(if matches!(e, Expr::Call { .. }) { paren(e) } else { e })
    }

    fn block(entries: Vec<(Ident, Value)>) -> Block {
        Block { entries: entries.into_iter().map(|(key, value)| Entry { key, value, span: S }).collect(), span: S }
    }

    fn shape() -> impl Strategy<Value = Call> {
        let point2 = || (number(), number()).prop_map(|(a, b)| Value::Tuple(vec![num(a), num(b)], S));
        let point3 = || (number(), number(), number()).prop_map(|(a, b, c)| Value::Tuple(vec![num(a), num(b), num(c)], S));
        let call = |name: &str, args: Vec<Value>| Call {
            name: Ident { name: name.into(), span: S },
            args: args.into_iter().map(|value| Arg { label: None, value }).collect(),
            span: S,
        };
        prop_oneof![
            (point2(), expr(true)).prop_map(move |(c, r)| call("circle", vec![c, value_expr(r)])),
            (point3(), expr(true)).prop_map(move |(c, r)| call("ball", vec![c, value_expr(r)])),
            (point2(), point2()).prop_map(move |(lo, hi)| call("box", vec![lo, hi])),
            (point3(), point3()).prop_map(move |(lo, hi)| call("box", vec![lo, hi])),
            prop::collection::vec(point2(), 3..6).prop_map(move |v| call("polygon", v)),
        ]
    }

    fn num(v: f64) -> Value {
        Value::Expr(Expr::Number(v, S))
    }

    fn item() -> impl Strategy<Value = ItemKind> {
        let entries = || prop::collection::vec((ident(), value()), 0..4).prop_map(block);
        let setting = prop::sample::select(vec!["governor", "hocbf", "simulate", "tune"]);
        prop_oneof![
            (ident(), entries()).prop_map(|(kind, body)| ItemKind::Plant { kind, body }),
            (setting, entries()).prop_map(|(k, body)| ItemKind::Setting { keyword: Ident { name: k.into(), span: S }, body }),
            (any::<bool>(), ident(), shape()).prop_map(|(obstacle, name, shape)| { ItemKind::Region { obstacle, name, shape } }),
            prop::collection::vec(ident(), 1..4).prop_map(|names| ItemKind::Signal { names }),
            (ident(), expr(true)).prop_map(|(name, value)| ItemKind::Param { name, value }),
            (ident(), formula(true)).prop_map(|(name, formula)| ItemKind::Let { name, formula }),
            formula(true).prop_map(|formula| ItemKind::Spec { formula }),
        ]
    }

    fn file() -> impl Strategy<Value = SourceFile> {
        prop::collection::vec(item(), 0..8)
            .prop_map(|kinds| SourceFile { items: kinds.into_iter().map(|kind| Item { kind, span: S }).collect(), comments: vec![] })
    }

    proptest! {
        #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

        /// Every AST the parser can produce prints to text that parses back to it.
        #[test]
        fn formulas_round_trip(f in formula(true)) {
            let text = print_formula(&f);
            prop_assert_eq!(reparse_formula(&text), f, "printed as `{}`", text);
        }

        /// Hand-built trees in any shape print with the parentheses that keep their meaning.
        #[test]
        fn any_formula_keeps_its_meaning(f in formula(false)) {
            let text = print_formula(&f);
            prop_assert_eq!(strip_parens_formula(reparse_formula(&text)), strip_parens_formula(f), "printed as `{}`", text);
        }

        #[test]
        fn expressions_round_trip(e in expr(true)) {
            let text = print_expr(&e);
            let f = reparse_formula(&format!("{text} > 0"));
            let Formula::Compare { lhs, .. } = f else { panic!("not a comparison: {text}") };
            prop_assert_eq!(lhs, e, "printed as `{}`", text);
        }

        #[test]
        fn files_round_trip(f in file()) {
            let text = print_file(&f);
            let mut parsed = parse(0, &text).map_err(|e| TestCaseError::fail(format!("{e:?}\n{text}")))?;
            erase_file(&mut parsed);
            prop_assert_eq!(&parsed, &f, "printed as\n{}", text);
            prop_assert_eq!(print_file(&parsed), text);
        }

        #[test]
        fn numbers_round_trip(v in any::<f64>().prop_filter("finite", |v| v.is_finite())) {
            let text = print_number(v.abs());
            prop_assert_eq!(text.parse::<f64>().unwrap(), v.abs());
        }
    }
}

#[test]
fn time_settings_keep_their_units() {
    let text = "simulate { dt = 10 ms, horizon = 20s }\nspec G[0, 1] true\n";
    let formatted = crate::fmt::format(0, text).unwrap();
    assert!(formatted.contains("dt      = 10ms") && formatted.contains("horizon = 20s"), "{formatted}");
    assert_eq!(crate::fmt::format(0, &formatted).unwrap(), formatted, "not idempotent");
    let file = parse(0, text).unwrap();
    let ItemKind::Setting { body: block, .. } = &file.items[0].kind else { panic!("{:?}", file.items[0]) };
    let Value::Time(dt) = &block.entries[0].value else { panic!("{:?}", block.entries[0].value) };
    assert_eq!((dt.unit, &text[dt.span.range()]), (Some(Unit::Ms), "10 ms"));
    // Without a unit a setting is still a plain expression.
    let file = parse(0, "simulate { dt = 0.01 }").unwrap();
    let ItemKind::Setting { body: block, .. } = &file.items[0].kind else { panic!() };
    assert!(matches!(block.entries[0].value, Value::Expr(_)));
}

// ---- recovery ---------------------------------------------------------------------------------

/// Items with their spans, for comparing two parses.
fn item_spans(f: &SourceFile) -> Vec<(String, Span)> {
    f.items.iter().map(|i| (print_file(&SourceFile { items: vec![i.clone()], comments: vec![] }), i.span)).collect()
}

#[test]
fn a_file_that_parses_is_recovered_as_itself() {
    let src = "plant double_integrator { dim = 2, kp = -6, kd = -4, start = (0, 0) }\nregion g = circle((1, 2), 0.5) // goal\nspec F[5, 30] in(g)\n";
    let r = parse_recovering(0, src).unwrap();
    assert!(r.broken.is_empty());
    assert_eq!(r.file, parse(0, src).unwrap());
}

/// The cut points are exactly the item starts of every spec file that parses: parsing the
/// pieces one by one gives the same items, with the same spans, as parsing the file.
#[test]
fn pieces_of_a_file_that_parses_are_its_items() {
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../specs");
    let mut stack = vec![std::path::PathBuf::from(root)];
    let mut seen = 0;
    while let Some(dir) = stack.pop() {
        for entry in std::fs::read_dir(&dir).unwrap() {
            let path = entry.unwrap().path();
            if path.is_dir() {
                stack.push(path);
                continue;
            }
            let Ok(text) = std::fs::read_to_string(&path) else { continue };
            let Ok(whole) = parse(0, &text) else { continue };
            let comments = comments(0, &text);
            let junk = lower::junk_map(&text, &comments);
            let cuts = item_starts(&text, &comments);
            assert_eq!(cuts.len(), whole.items.len(), "{}", path.display());
            let mut items = Vec::new();
            let bounds: Vec<usize> = std::iter::once(0).chain(cuts).chain(std::iter::once(text.len())).collect();
            for w in bounds.windows(2) {
                items.extend(lower::parse_items(0, &text, w[0]..w[1], Some(&junk)).unwrap());
            }
            assert_eq!(item_spans(&SourceFile { items, comments: vec![] }), item_spans(&whole), "{}", path.display());
            seen += 1;
        }
    }
    assert!(seen > 20, "only {seen} specs parse");
}

#[test]
fn three_broken_items_give_three_errors_and_keep_the_others() {
    let src = "\
signal x, y
region a = circle((0, 0) 1)
region b = circle((2, 0), 1)
param p = 1 +
let l = in(b)
spec F[0, 1] in(b) &
";
    let r = parse_recovering(0, src).unwrap();
    assert_eq!(r.broken.len(), 3, "{:#?}", r.broken);
    let kept: Vec<String> = r.file.items.iter().map(|i| src[i.span.range()].to_string()).collect();
    assert_eq!(kept, ["signal x, y", "region b = circle((2, 0), 1)", "let l = in(b)"]);
    let keywords: Vec<_> = r.broken.iter().map(|b| b.keyword).collect();
    assert_eq!(keywords, [Some("region"), Some("param"), Some("spec")]);
    assert_eq!(r.broken[0].names, ["a"]);
    assert_eq!(r.broken[1].names, ["p"]);
    assert_eq!(&src[r.broken[1].span.range()], "param p = 1 +");
    // Each error is the one the piece has, in the file's offsets: the missing `,`; then what
    // follows the cut (`let`, which ends the expression); then the end of the file.
    let at = |b: &BrokenItem| b.error.span().start as usize;
    assert_eq!(&src[at(&r.broken[0])..at(&r.broken[0]) + 1], "1");
    assert!(src[at(&r.broken[1])..].starts_with("let"));
    assert_eq!(at(&r.broken[2]), src.len());
    // The first error is the one `parse` reports.
    assert_eq!(parse(0, src).unwrap_err(), r.broken[0].error);
}

#[test]
fn keywords_in_comments_and_names_do_not_cut() {
    let src = "// the plant and the spec\nsignal planted, specs, hocbf\nspec planted > 0 &\nhocbf > 0 & specs > 0 // spec\n";
    assert_eq!(item_starts(src, &comments(0, src)), [src.find("signal").unwrap(), src.find("spec planted").unwrap()]);
    let r = parse_recovering(0, src).unwrap();
    assert!(r.broken.is_empty());
    // `hocbf {` at the start of a line is a settings block.
    let src = "signal a\nspec a > 0 &\nhocbf { alpha1 = 1 }\n";
    assert_eq!(item_starts(src, &comments(0, src)).len(), 3);
    let r = parse_recovering(0, src).unwrap();
    assert_eq!(r.broken.len(), 1);
    assert_eq!(r.file.items.len(), 2);
}

#[test]
fn an_unclosed_block_is_one_broken_item() {
    let src = "plant double_integrator {\n  dim = 2\nregion goal = circle((1, 1), 1)\nspec F[0, 5] in(goal)\n";
    let r = parse_recovering(0, src).unwrap();
    assert_eq!(r.broken.len(), 1);
    let SyntaxError::Unexpected { found, unclosed, .. } = &r.broken[0].error else { panic!("{:?}", r.broken) };
    assert_eq!(found.as_deref(), Some("region"));
    assert_eq!(unclosed.map(|s| s.start), Some(24));
    assert_eq!(r.file.items.len(), 2);
}

#[test]
fn too_deep_nesting_is_a_whole_file_error() {
    let src = format!("signal x\nspec {}x > 0", "(".repeat(MAX_NESTING + 1));
    assert!(matches!(parse_recovering(0, &src), Err(SyntaxError::TooDeep { .. })));
}

#[test]
fn named_arguments_are_printed_as_written() {
    let src = "region g = circle(center = (5, 3), radius = 0.6)\nregion h = circle((5, 3), radius = 0.6)\n\nobstacle b = box(max = (2, 2), min = (1, 1))\n\nregion p = polygon((0, 0), (1, 0), (0, 1))\n";
    assert_eq!(assert_round_trip(src), src);
    assert_eq!(
        crate::fmt::format(0, "region g = circle( center=(5,3),radius =0.6 )\n").unwrap(),
        "region g = circle(center = (5, 3), radius = 0.6)\n"
    );
    let f = parse(0, src).unwrap();
    let ItemKind::Region { shape, .. } = &f.items[0].kind else { panic!() };
    assert_eq!(shape.args[1].label.as_ref().map(|l| &src[l.span.range()]), Some("radius"));
    assert_eq!(&src[shape.args[1].span().range()], "radius = 0.6");
}
