//! Hand-computed cases for every operator, and the property test against the reference.

use proptest::prelude::*;

use super::*;
use crate::check::typed::{Affine, CmpOp, FormulaNode, Governor, Interval, Kind, Mission, Signal, Simulate};
use crate::geometry::Shape;
use crate::span::Span;

const INF: f64 = f64::INFINITY;

/// Builds formula arenas by hand (the parser is not ours).
#[derive(Default)]
struct Builder {
    formulas: Formulas,
}

impl Builder {
    fn push(&mut self, op: Op) -> FormulaId {
        let span = Span::new(0, self.formulas.nodes.len(), self.formulas.nodes.len() + 1);
        self.formulas.push(FormulaNode { op, kind: Kind::MonitorOnly, span })
    }
    /// `signal op c`.
    fn cmp(&mut self, signal: usize, op: CmpOp, c: f64) -> FormulaId {
        self.push(Op::Compare { diff: Affine::linear(vec![(signal, 1.0)], -c), op })
    }
    fn gt(&mut self, signal: usize, c: f64) -> FormulaId {
        self.cmp(signal, CmpOp::Gt, c)
    }
    fn always(&mut self, lo: f64, hi: f64, body: FormulaId) -> FormulaId {
        self.push(Op::Always { interval: Interval { lo, hi }, body })
    }
    fn eventually(&mut self, lo: f64, hi: f64, body: FormulaId) -> FormulaId {
        self.push(Op::Eventually { interval: Interval { lo, hi }, body, deadline: None })
    }
    fn until(&mut self, lo: f64, hi: f64, lhs: FormulaId, rhs: FormulaId) -> FormulaId {
        self.push(Op::Until { interval: Interval { lo, hi }, lhs, rhs, deadline: None })
    }
}

fn region(name: &str, shape: Shape) -> Region {
    Region { name: name.into(), obstacle: false, shape, span: Span::default(), name_span: Span::default() }
}

/// A monitor-only mission over the given signals (position: the first two, if there are two).
fn mission(formulas: Formulas, spec: FormulaId, signals: &[&str], regions: Vec<Region>) -> Mission {
    Mission {
        name: "test".into(),
        plant: None,
        governor: Governor::default(),
        hocbf: None,
        simulate: Simulate::default(),
        tune: None,
        regions,
        signals: signals.iter().map(|s| Signal { name: s.to_string(), span: Span::default() }).collect(),
        position: (signals.len() >= 2).then(|| vec![0, 1]),
        params: vec![],
        formulas,
        spec,
    }
}

/// Evaluates every node at every sample; returns `(robustness, satisfied)` per node.
fn full(formulas: &Formulas, regions: &[Region], times: &[f64], columns: &[&[f64]]) -> Vec<(Vec<f64>, Vec<bool>)> {
    let all: Vec<FormulaId> = (0..formulas.nodes.len()).collect();
    let view = TraceView { times, columns, position: Some(&[0, 1][..columns.len().min(2)]) };
    let mut ws = Workspace::new();
    evaluate_nodes(formulas, regions, view, all.len() - 1, &all, &mut ws).unwrap();
    all.iter().map(|&id| (0..times.len()).map(|k| ws.value(id, k).unwrap()).map(|v| (v.robustness, v.satisfied)).unzip()).collect()
}

fn grid(n: usize, dt: f64) -> Vec<f64> {
    (0..n).map(|k| k as f64 * dt).collect()
}

#[test]
fn predicates_and_boolean_operators() {
    let mut b = Builder::default();
    let gt = b.gt(0, 0.0); // x > 0
    let ge = b.cmp(0, CmpOp::Ge, 0.0); // x >= 0
    let lt = b.cmp(0, CmpOp::Lt, 1.0); // x < 1
    let le = b.cmp(0, CmpOp::Le, 1.0); // x <= 1
    let not = b.push(Op::Not(gt));
    let and = b.push(Op::And(vec![ge, le]));
    let or = b.push(Op::Or(vec![gt, lt]));
    let implies = b.push(Op::Implies(ge, lt));
    let t = b.push(Op::True);
    let f = b.push(Op::False);
    let x = [1.0, -2.0, 0.0, 3.0];
    let r = full(&b.formulas, &[], &grid(4, 1.0), &[&x]);
    assert_eq!(r[gt], (vec![1.0, -2.0, 0.0, 3.0], vec![true, false, false, true]));
    assert_eq!(r[ge], (vec![1.0, -2.0, 0.0, 3.0], vec![true, false, true, true]));
    assert_eq!(r[lt], (vec![0.0, 3.0, 1.0, -2.0], vec![false, true, true, false]));
    assert_eq!(r[le], (vec![0.0, 3.0, 1.0, -2.0], vec![true, true, true, false]));
    assert_eq!(r[not], (vec![-1.0, 2.0, 0.0, -3.0], vec![false, true, true, false]));
    assert_eq!(r[and], (vec![0.0, -2.0, 0.0, -2.0], vec![true, false, true, false]));
    assert_eq!(r[or], (vec![1.0, 3.0, 1.0, 3.0], vec![true, true, true, true]));
    // max(−ρ(x ≥ 0), ρ(x < 1)): at x = 1 both are 0 and the verdict is ¬⊤ ∨ ⊥ = ⊥.
    assert_eq!(r[implies], (vec![0.0, 3.0, 1.0, -2.0], vec![false, true, true, false]));
    assert_eq!(r[t], (vec![INF; 4], vec![true; 4]));
    assert_eq!(r[f], (vec![-INF; 4], vec![false; 4]));
}

#[test]
fn always_and_eventually_include_both_window_ends() {
    // [0.3, 0.5] over a 0.1 s grid: the window of sample k is {k+3, k+4, k+5}, cut at the end.
    let a = [4.0, 6.0, 2.0, 1.0, 3.0, 7.0, 5.0, 0.0, 8.0, 9.0];
    for times in [grid(10, 0.1), (0..10).map(|k| format!("0.{k}").parse().unwrap()).collect()] {
        let mut b = Builder::default();
        let p = b.gt(0, 0.0);
        let f = b.eventually(0.3, 0.5, p);
        let g = b.always(0.3, 0.5, p);
        let r = full(&b.formulas, &[], &times, &[&a]);
        assert_eq!(r[f].0, [7.0, 7.0, 7.0, 8.0, 9.0, 9.0, 9.0, -INF, -INF, -INF]);
        assert_eq!(r[f].1, [true, true, true, true, true, true, true, false, false, false]);
        assert_eq!(r[g].0, [1.0, 3.0, 0.0, 0.0, 0.0, 8.0, 9.0, INF, INF, INF]);
        // ρ = 0 at k = 2..4 comes from `a > 0` at a = 0, which does not hold.
        assert_eq!(r[g].1, [true, true, false, false, false, true, true, true, true, true]);
    }
}

#[test]
fn point_windows_and_unbounded_operators() {
    let a = [3.0, -1.0, 2.0, 0.5];
    let mut b = Builder::default();
    let p = b.gt(0, 0.0);
    let at = b.eventually(1.0, 1.0, p); // F[1,1]: the next sample on a 1 s grid
    let g = b.always(0.0, INF, p); // G: until the end of the trace
    let f = b.eventually(2.0, INF, p);
    let r = full(&b.formulas, &[], &grid(4, 1.0), &[&a]);
    assert_eq!(r[at].0, [-1.0, 2.0, 0.5, -INF]);
    assert_eq!(r[g].0, [-1.0, -1.0, 0.5, 0.5]);
    assert_eq!(r[f].0, [2.0, 0.5, -INF, -INF]);
}

#[test]
fn non_uniform_sampling_uses_times_not_indices() {
    let times = [0.0, 0.5, 0.7, 2.0, 2.1, 5.0];
    let a = [9.0, 8.0, 7.0, 1.0, 2.0, 6.0];
    let mut b = Builder::default();
    let p = b.gt(0, 0.0);
    let f = b.eventually(1.0, 2.0, p);
    let g = b.always(0.0, 1.5, p);
    let r = full(&b.formulas, &[], &times, &[&a]);
    // k=0: [1, 2] → {2.0}; k=1: [1.5, 2.5] → {2.0, 2.1}; k=2: [1.7, 2.7] → same; later: empty.
    assert_eq!(r[f].0, [1.0, 2.0, 2.0, -INF, -INF, -INF]);
    // k=0: [0, 1.5] → {0, 0.5, 0.7}; k=1: [0.5, 2] → {0.5, 0.7, 2.0}; k=3: [2, 3.5] → {2.0, 2.1}.
    assert_eq!(r[g].0, [7.0, 1.0, 1.0, 1.0, 2.0, 6.0]);
}

#[test]
fn until_requires_the_left_operand_on_the_closed_interval() {
    let mut b = Builder::default();
    let phi = b.gt(0, 0.0);
    let psi = b.gt(1, 0.0);
    let u = b.until(1.0, 2.0, phi, psi);
    let times = grid(5, 1.0);
    // φ fails exactly where ψ first holds: rtamt's [t_k, t_j) would give min(ψ₁, φ₀) = 1 > 0.
    let p = [1.0, -1.0, 3.0, 3.0, 3.0];
    let q = [-1.0, 2.0, 5.0, -4.0, -4.0];
    let r = full(&b.formulas, &[], &times, &[&p, &q]);
    // k=0: j=1: min(2, 1, −1) = −1; j=2: min(5, 1, −1, 3) = −1.
    assert_eq!(r[u].0[0], -1.0);
    assert!(!r[u].1[0]);
    // k=1: window {2, 3}: j=2: min(5, −1, 3) = −1; j=3: min(−4, …) = −4 → −1.
    // k=2: window {3, 4}: min(−4, 3, 3) = −4 twice → −4. k=3: {4}: −4. k=4: empty → −∞.
    assert_eq!(r[u].0, [-1.0, -1.0, -4.0, -4.0, -INF]);

    // A satisfied until with its witness.
    let p = [1.0, 2.0, 3.0, -1.0, 1.0];
    let q = [-1.0, -2.0, 0.5, 4.0, 1.0];
    let mut b = Builder::default();
    let phi = b.gt(0, 0.0);
    let psi = b.gt(1, 0.0);
    let u = b.until(1.0, 3.0, phi, psi);
    let untimed = b.until(0.0, INF, phi, psi);
    let r = full(&b.formulas, &[], &times, &[&p, &q]);
    // k=0: j=1: min(−2, 1, 2) = −2; j=2: min(0.5, 1, 2, 3) = 0.5; j=3: min(4, …, −1) = −1.
    assert_eq!(r[u].0[0], 0.5);
    // untimed at k=3: j=3: min(4, −1) = −1; j=4: min(1, −1, 1) = −1 → −1; k=4: min(1, 1) = 1.
    assert_eq!(r[untimed].0, [0.5, 0.5, 0.5, -1.0, 1.0]);
    let m = mission(b.formulas.clone(), u, &["p", "q"], vec![]);
    let trace = TraceColumns { times: times.clone(), columns: vec![p.to_vec(), q.to_vec()], headers: vec![] };
    let e = evaluate(&m, &trace, &EvalOptions::default()).unwrap();
    assert_eq!((e.robustness, e.satisfied), (0.5, true));
    assert_eq!(e.conjuncts[0].kind, ConjunctKind::Until);
    assert_eq!(e.conjuncts[0].witness_time, Some(2.0));
}

#[test]
fn strict_and_non_strict_differ_only_at_zero() {
    // G[0,1](x >= 0) holds with robustness 0; G[0,1](x > 0) is violated with robustness 0.
    let x = [0.0, 1.0];
    let mut b = Builder::default();
    let ge = b.cmp(0, CmpOp::Ge, 0.0);
    let gt = b.gt(0, 0.0);
    let g_ge = b.always(0.0, 1.0, ge);
    let g_gt = b.always(0.0, 1.0, gt);
    let f_gt = b.eventually(0.0, 0.0, gt);
    let not_g_gt = b.push(Op::Not(g_gt));
    let r = full(&b.formulas, &[], &grid(2, 1.0), &[&x]);
    assert_eq!((r[g_ge].0[0], r[g_ge].1[0]), (0.0, true));
    assert_eq!((r[g_gt].0[0], r[g_gt].1[0]), (0.0, false));
    assert_eq!((r[f_gt].0[0], r[f_gt].1[0]), (0.0, false));
    assert_eq!((r[not_g_gt].0[0], r[not_g_gt].1[0]), (0.0, true));
    // Robustness is reported as 0, never −0.
    assert!(r[not_g_gt].0[0].is_sign_positive());
}

#[test]
fn region_predicates() {
    let regions = vec![
        region("disc", Shape::Ball { center: vec![0.0, 0.0], radius: 1.0 }),
        region("box", Shape::Box { lo: vec![0.0, 0.0], hi: vec![2.0, 1.0] }),
        region("tri", Shape::Polygon { vertices: vec![[0.0, 0.0], [2.0, 0.0], [0.0, 2.0]] }),
    ];
    let mut b = Builder::default();
    let in_disc = b.push(Op::Region { region: 0, negated: false });
    let out_disc = b.push(Op::Region { region: 0, negated: true });
    let in_box = b.push(Op::Region { region: 1, negated: false });
    let in_tri = b.push(Op::Region { region: 2, negated: false });
    let x = [0.0, 1.0, 3.0, 0.5];
    let y = [0.0, 0.0, 4.0, 0.25];
    let r = full(&b.formulas, &regions, &grid(4, 1.0), &[&x, &y]);
    // r − ‖p − c‖: 1, 0 (boundary: in holds, out does not), 1 − 5, 1 − √0.3125.
    assert_eq!(r[in_disc].0[..3], [1.0, 0.0, -4.0]);
    assert!((r[in_disc].0[3] - (1.0 - 0.3125f64.sqrt())).abs() < 1e-15);
    assert_eq!(r[in_disc].1, [true, true, false, true]);
    assert_eq!(r[out_disc].0[..3], [-1.0, 0.0, 4.0]);
    assert_eq!(r[out_disc].1, [false, false, true, false]);
    // Box [0,2]×[0,1]: corner (0,0) and edge (1,0) are on the boundary; (3,4) is √(1+9) away.
    assert_eq!(r[in_box].0[..2], [0.0, 0.0]);
    assert!((r[in_box].0[2] + 10f64.sqrt()).abs() < 1e-15);
    assert_eq!(r[in_box].0[3], 0.25);
    assert_eq!(r[in_tri].0[3], 0.25);
    assert_eq!(r[in_tri].1, [true, true, false, true]);
}

#[test]
fn mission_evaluation_reports_conjuncts_witnesses_and_signals() {
    let mut b = Builder::default();
    let r1 = b.gt(0, 0.0);
    let reach = b.eventually(1.0, 3.0, r1);
    let r2 = b.gt(1, 0.0);
    let safe = b.always(0.0, INF, r2);
    let never = b.eventually(0.0, 1.0, r2);
    let never = b.push(Op::Not(never));
    let spec = b.push(Op::And(vec![reach, safe, never]));
    let m = mission(b.formulas, spec, &["a", "b"], vec![]);
    let trace = parse_trace("time,a,b\n0,-1,1\n1,-1,2\n2,0.5,3\n3,2,4\n4,9,5\n", &[("a", &[]), ("b", &[])]).unwrap();
    let e = evaluate(&m, &trace, &EvalOptions { signals: vec![reach], ..Default::default() }).unwrap();
    assert_eq!(e.start_time, 0.0);
    assert_eq!(e.samples, 5);
    assert_eq!((e.robustness, e.satisfied), (-2.0, false));
    let c = &e.conjuncts;
    assert_eq!(c.len(), 3);
    assert_eq!((c[0].kind, c[0].robustness, c[0].witness_time), (ConjunctKind::Eventually, 2.0, Some(2.0)));
    assert_eq!((c[1].kind, c[1].robustness, c[1].witness_time), (ConjunctKind::Always, 1.0, None));
    assert_eq!((c[2].kind, c[2].robustness, c[2].satisfied), (ConjunctKind::Other, -2.0, false));
    assert_eq!(e.signals[0].robustness, [2.0, 9.0, 9.0, 9.0, -INF]);
    let json = serde_json::to_value(&e).unwrap();
    assert_eq!(json["signals"][0]["robustness"][4], "-inf");
    assert_eq!(json["conjuncts"][0]["witness_time"], 2.0);
}

#[test]
fn only_reachable_nodes_are_evaluated_and_shared_nodes_once() {
    let mut b = Builder::default();
    let missing = b.gt(7, 0.0); // column 7 does not exist, but nothing reaches this node
    let p = b.gt(0, 0.0);
    let f = b.eventually(0.0, 1.0, p);
    let g = b.always(0.0, 1.0, p);
    let root = b.push(Op::Or(vec![f, g]));
    let x = [1.0, 2.0, 3.0, 4.0, 5.0];
    let times = grid(5, 1.0);
    let view = TraceView { times: &times, columns: &[&x], position: None };
    let mut ws = Workspace::new();
    evaluate_nodes(&b.formulas, &[], view, root, &[], &mut ws).unwrap();
    assert_eq!(ws.evaluated(missing), None);
    assert_eq!(ws.evaluated(root), Some(0..1));
    assert_eq!(ws.evaluated(p), Some(0..2));
    assert_eq!(ws.value(root, 0).unwrap().robustness, 2.0);
    assert_eq!(ws.value(root, 1), None);
    assert_eq!(evaluate_nodes(&b.formulas, &[], view, missing, &[], &mut ws), Err(EvalError::MissingColumn { node: missing, signal: 7 }));
}

#[test]
fn evaluation_errors() {
    let mut b = Builder::default();
    let p = b.gt(0, 0.0);
    let inside = b.push(Op::Region { region: 0, negated: false });
    let x = [1.0, 2.0];
    let times = [0.0, 1.0];
    let view = TraceView { times: &times, columns: &[&x], position: None };
    let mut ws = Workspace::new();
    let eval = |view: TraceView<'_>, root, ws: &mut Workspace| evaluate_nodes(&b.formulas, &[], view, root, &[], ws);
    assert_eq!(eval(TraceView { times: &[], columns: &[], position: None }, p, &mut ws), Err(EvalError::EmptyTrace));
    assert_eq!(eval(TraceView { times: &[0.0, 0.0], ..view }, p, &mut ws), Err(EvalError::TimeNotIncreasing { sample: 1 }));
    assert_eq!(eval(TraceView { times: &[0.0, f64::NAN], ..view }, p, &mut ws), Err(EvalError::NonFiniteTime { sample: 1 }));
    assert_eq!(
        eval(TraceView { columns: &[&x[..1]], ..view }, p, &mut ws),
        Err(EvalError::ColumnLength { column: 0, expected: 2, found: 1 })
    );
    assert_eq!(eval(view, inside, &mut ws), Err(EvalError::NoPosition { node: inside }));
    assert_eq!(eval(view, 9, &mut ws), Err(EvalError::UnknownNode { node: 9 }));
    let nan = [1.0, f64::NAN];
    assert_eq!(eval(TraceView { columns: &[&nan], ..view }, b.formulas.nodes.len() - 2, &mut ws).ok(), Some(()));
    let mut bad = Builder::default();
    bad.push(Op::True);
    bad.push(Op::Not(1));
    assert_eq!(evaluate_nodes(&bad.formulas, &[], view, 1, &[], &mut ws), Err(EvalError::MalformedArena { node: 1, child: 1 }));
    let mut b = Builder::default();
    let p = b.gt(0, 0.0);
    let g = b.always(0.0, 1.0, p);
    assert_eq!(
        evaluate_nodes(&b.formulas, &[], TraceView { columns: &[&nan], ..view }, g, &[], &mut ws),
        Err(EvalError::NotANumber { node: p, sample: 1 })
    );
}

// ---------------------------------------------------------------------------------------------
// Property test: the fast evaluator equals the reference evaluator.

/// One random node: an operator choice and raw numbers, turned into an `Op` given the number
/// of nodes before it (children are chosen among them, so nodes can be shared).
#[derive(Clone, Debug)]
struct RandomNode {
    op: u8,
    children: [usize; 3],
    signal: usize,
    coefficient: f64,
    constant: f64,
    two_terms: bool,
    interval: Interval,
}

fn random_node() -> impl Strategy<Value = RandomNode> {
    let lo = prop::sample::select(vec![0.0, 0.0, 0.1, 0.2, 0.3, 0.5, 1.0, 1.7]);
    let width = prop::sample::select(vec![0.0, 0.0, 0.1, 0.2, 0.5, 1.0, 2.5, INF, INF]);
    (
        0u8..24,
        prop::array::uniform3(0usize..1000),
        0usize..3,
        prop::sample::select(vec![1.0, -1.0, 0.5, 2.0]),
        prop::sample::select(vec![-1.0, -0.5, 0.0, 0.0, 0.5, 1.0]),
        prop::bool::weighted(0.2),
        lo,
        width,
    )
        .prop_map(|(op, children, signal, coefficient, constant, two_terms, lo, width)| RandomNode {
            op,
            children,
            signal,
            coefficient,
            constant,
            two_terms,
            interval: Interval { lo, hi: lo + width },
        })
}

fn build(nodes: &[RandomNode]) -> Formulas {
    let mut formulas = Formulas::default();
    for (i, node) in nodes.iter().enumerate() {
        let [a, b, c] = node.children.map(|c| if i == 0 { 0 } else { c % i });
        let op = match if i == 0 { node.op % 5 } else { node.op } {
            0 => Op::True,
            1 => Op::False,
            2 | 3 => {
                let mut terms = vec![(node.signal, node.coefficient)];
                if node.two_terms {
                    terms.push(((node.signal + 1) % 3, -1.0));
                    terms.sort_by_key(|t| t.0);
                }
                let op = [CmpOp::Lt, CmpOp::Le, CmpOp::Gt, CmpOp::Ge][a % 4];
                Op::Compare { diff: Affine::linear(terms, node.constant), op }
            }
            4 => Op::Region { region: a % 3, negated: b % 2 == 0 },
            5 => Op::Not(a),
            6 => Op::And(if c % 3 == 0 { vec![a, b, c] } else { vec![a, b] }),
            7 => Op::Or(if c % 3 == 0 { vec![a, b, c] } else { vec![a, b] }),
            8 => Op::Implies(a, b),
            9 => Op::Always { interval: node.interval, body: a },
            10 | 11 => Op::Eventually { interval: node.interval, body: a, deadline: None },
            12 | 13 => Op::Until { interval: node.interval, lhs: a, rhs: b, deadline: None },
            14 => Op::Once { interval: node.interval, body: a },
            15 => Op::Historically { interval: node.interval, body: a },
            16 => Op::Since { interval: node.interval, lhs: a, rhs: b },
            17 => Op::Prev(a),
            18 => Op::Next(a),
            19 => Op::Rise(a),
            20 => Op::Fall(a),
            21 => Op::Iff(a, b),
            22 => Op::Xor(a, b),
            _ => {
                // `==`, `!=`, and `abs` terms: `c·|x_s + x_{s+1} − 1| + x_s − constant`.
                let inner = Affine::linear(vec![(node.signal, 1.0), ((node.signal + 1) % 3, 1.0)], -1.0);
                let mut terms = vec![(node.signal, 1.0)];
                terms.sort_by_key(|t| t.0);
                let diff = Affine { terms, abs: vec![(inner, node.coefficient)], constant: node.constant };
                let op = [CmpOp::Eq, CmpOp::Ne, CmpOp::Gt, CmpOp::Le][a % 4];
                let diff = if b % 3 == 0 { Affine::linear(diff.terms, diff.constant) } else { diff };
                Op::Compare { diff, op }
            }
        };
        formulas.push(FormulaNode { op, kind: Kind::MonitorOnly, span: Span::default() });
    }
    formulas
}

/// Random traces: strictly increasing, non-uniform times (sometimes an exact decimal grid), and
/// values on a half-integer grid so that predicates hit exactly zero often.
fn random_trace() -> impl Strategy<Value = (Vec<f64>, [Vec<f64>; 3])> {
    (1usize..40).prop_flat_map(|n| {
        let steps = prop::collection::vec(prop::sample::select(vec![0.1, 0.1, 0.1, 0.05, 0.3, 0.01, 0.7, 2e-10]), n);
        let start = prop::sample::select(vec![0.0, 0.0, -1.0, 3.7, 100.0]);
        // 0: a decimal grid (k/10 written out), 1: one step accumulated, 2: random steps.
        let mode = 0u8..3;
        let values = prop::collection::vec(-4i32..=4, n).prop_map(|v| v.into_iter().map(|x| x as f64 / 2.0).collect());
        (steps, start, mode, [values.clone(), values.clone(), values]).prop_map(|(steps, start, mode, columns)| {
            let times = match mode {
                0 => (0..steps.len()).map(|k| format!("{:.1}", start + k as f64 / 10.0).parse().unwrap()).collect(),
                _ => {
                    let mut t = start;
                    let uniform = steps[0];
                    steps
                        .iter()
                        .map(|&dt| {
                            let now = t;
                            t += if mode == 1 { uniform } else { dt };
                            now
                        })
                        .collect()
                }
            };
            (times, columns)
        })
    })
}

fn regions() -> Vec<Region> {
    vec![
        region("disc", Shape::Ball { center: vec![0.0, 0.0], radius: 1.0 }),
        region("box", Shape::Box { lo: vec![-1.0, -1.0], hi: vec![1.0, 0.5] }),
        region("tri", Shape::Polygon { vertices: vec![[0.0, 0.0], [2.0, 0.0], [0.0, 2.0]] }),
    ]
}

fn same(fast: Verdict, rho: f64, sat: bool) -> bool {
    (fast.robustness == rho || (fast.robustness - rho).abs() <= 1e-12) && fast.satisfied == sat
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, ..ProptestConfig::default() })]

    #[test]
    fn fast_evaluator_equals_the_definition(
        nodes in prop::collection::vec(random_node(), 1..14),
        (times, columns) in random_trace(),
        partial in 0usize..1000,
    ) {
        let formulas = build(&nodes);
        let regions = regions();
        let slices: Vec<&[f64]> = columns.iter().map(Vec::as_slice).collect();
        let view = TraceView { times: &times, columns: &slices, position: Some(&[0, 1]) };
        let count = formulas.nodes.len();
        let root = count - 1;
        let all: Vec<FormulaId> = (0..count).collect();
        let mut ws = Workspace::new();
        for semantics in [Semantics::Ergc, Semantics::Rtamt] {
        let reference = naive::evaluate_in(&formulas, &regions, view, semantics);
        // Root only, a random node in full, then everything — reusing one workspace.
        for full in [vec![], vec![partial % count], all.clone()] {
            evaluate_nodes_with(&formulas, &regions, view, root, &full, semantics, &mut ws).unwrap();
            for id in 0..count {
                let Some(range) = ws.evaluated(id) else { continue };
                prop_assert!(range.end <= times.len());
                for k in range {
                    let fast = ws.value(id, k).unwrap();
                    prop_assert!(
                        same(fast, reference.robustness[id][k], reference.satisfied[id][k]),
                        "{semantics:?}: node {id} ({:?}) at sample {k}: fast {fast:?}, reference ({}, {})",
                        formulas.nodes[id].op, reference.robustness[id][k], reference.satisfied[id][k]
                    );
                    prop_assert_eq!(
                        ws.first_witness(&formulas, &times, id, k),
                        naive::first_witness(&formulas, &reference, &times, id, k, semantics.half_open()),
                        "witness of node {} at {}", id, k
                    );
                }
            }
            prop_assert!(ws.evaluated(root).is_some_and(|r| r.start == 0));
            for &id in &full {
                prop_assert_eq!(ws.evaluated(id), Some(0..times.len()));
            }
        }
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Property test: the streaming monitor equals the offline definition on every prefix.

fn key_of(rho: f64, sat: bool) -> i64 {
    // The verdict-carrying order of docs/semantics.md: robustness, with the sign of zero the verdict.
    let rho = if rho == 0.0 {
        if sat {
            0.0
        } else {
            -0.0
        }
    } else {
        rho
    };
    let bits = rho.to_bits() as i64;
    bits ^ ((((bits >> 63) as u64) >> 1) as i64)
}

fn verdict_key(v: Verdict) -> i64 {
    key_of(v.robustness, v.satisfied)
}

/// The number of cases of the online property test: `PROPTEST_CASES` if set (a longer search),
/// else 1500.
fn online_cases() -> u32 {
    std::env::var("PROPTEST_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(1500)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: online_cases(), ..ProptestConfig::default() })]

    #[test]
    fn online_equals_offline_on_every_prefix(
        nodes in prop::collection::vec(random_node(), 1..12),
        (times, columns) in random_trace(),
        batches in prop::collection::vec(1usize..5, 40),
        rtamt in any::<bool>(),
        sub in 0usize..1000,
    ) {
        let formulas = build(&nodes);
        let regions = regions();
        let semantics = if rtamt { Semantics::Rtamt } else { Semantics::Ergc };
        let slices: Vec<&[f64]> = columns.iter().map(Vec::as_slice).collect();
        let view = TraceView { times: &times, columns: &slices, position: Some(&[0, 1]) };
        let reference = naive::evaluate_in(&formulas, &regions, view, semantics);
        let two_pass = rtamt && formulas.nodes.iter().any(|n| matches!(n.op, Op::Iff(..) | Op::Xor(..)));
        let root = formulas.nodes.len() - 1;
        let subformula = sub % formulas.nodes.len();
        let options = MonitorOptions { semantics, subformulas: vec![subformula] };
        let names = vec!["a".to_string(), "b".to_string(), "c".to_string()];
        let mut monitor = Monitor::new(&formulas, &regions, Some(vec![0, 1]), names, root, &options).unwrap();
        let outputs = monitor.outputs().to_vec();
        let n = times.len();
        let mut seen = vec![0usize; outputs.len()];
        let check_finals = |monitor: &mut Monitor, seen: &mut Vec<usize>| -> Result<(), TestCaseError> {
            for f in monitor.drain_finalized() {
                let id = outputs[f.output];
                prop_assert_eq!(f.sample, seen[f.output], "finals in sample order");
                seen[f.output] += 1;
                prop_assert_eq!(f.time, times[f.sample]);
                prop_assert!(
                    same(f.verdict, reference.robustness[id][f.sample], reference.satisfied[id][f.sample]),
                    "{semantics:?} node {id} ({:?}) at {}: online {:?}, offline ({}, {})",
                    formulas.nodes[id].op, f.sample, f.verdict, reference.robustness[id][f.sample], reference.satisfied[id][f.sample]
                );
            }
            Ok(())
        };
        let mut m = 0;
        let mut batch = batches.iter().cycle();
        while m < n {
            let size = (*batch.next().unwrap()).min(n - m);
            if size == 1 {
                let row: Vec<f64> = columns.iter().map(|c| c[m]).collect();
                monitor.update(times[m], &row).unwrap();
            } else {
                let cols: Vec<&[f64]> = columns.iter().map(|c| &c[m..m + size]).collect();
                monitor.update_batch(&times[m..m + size], &cols).unwrap();
            }
            m += size;
            check_finals(&mut monitor, &mut seen)?;
            // The bounds of every pending sample hold the value on the whole trace and on the
            // trace that ends here.
            let prefix_view = TraceView { times: &times[..m], columns: &slices.iter().map(|c| &c[..m]).collect::<Vec<_>>(), position: Some(&[0, 1]) };
            let prefix = naive::evaluate_in(&formulas, &regions, prefix_view, semantics);
            for (o, &id) in outputs.iter().enumerate() {
                let bounds = monitor.bounds(o);
                prop_assert_eq!(bounds.len(), m - seen[o]);
                for b in bounds {
                    if two_pass {
                        // rtamt's ↔/⊕: the number lies in the robustness interval, and a verdict
                        // decided by the bounds is the value's.
                        for r in [&reference, &prefix] {
                            let (rho, sat) = (r.robustness[id][b.sample], r.satisfied[id][b.sample]);
                            prop_assert!(b.lower.robustness <= rho && rho <= b.upper.robustness, "{b:?} excludes {rho}");
                            prop_assert!(b.decided().is_none_or(|d| d == sat), "{b:?} decides against {sat}");
                        }
                        continue;
                    }
                    let (lo, hi) = (verdict_key(b.lower), verdict_key(b.upper));
                    let whole = key_of(reference.robustness[id][b.sample], reference.satisfied[id][b.sample]);
                    let ends = key_of(prefix.robustness[id][b.sample], prefix.satisfied[id][b.sample]);
                    prop_assert!(lo <= whole && whole <= hi, "{semantics:?} node {id} ({:?}) at {} of {m}: {b:?} excludes the whole trace's ({}, {})",
                        formulas.nodes[id].op, b.sample, reference.robustness[id][b.sample], reference.satisfied[id][b.sample]);
                    prop_assert!(lo <= ends && ends <= hi, "{semantics:?} node {id} ({:?}) at {} of {m}: {b:?} excludes the prefix's ({}, {})",
                        formulas.nodes[id].op, b.sample, prefix.robustness[id][b.sample], prefix.satisfied[id][b.sample]);
                }
            }
        }
        monitor.finish();
        check_finals(&mut monitor, &mut seen)?;
        prop_assert!(seen.iter().all(|&s| s == n), "every sample final after finish: {seen:?} of {n}");
        // reset: the same again.
        monitor.reset();
        for k in 0..n {
            let row: Vec<f64> = columns.iter().map(|c| c[k]).collect();
            monitor.update(times[k], &row).unwrap();
        }
        monitor.finish();
        let mut seen = vec![0usize; outputs.len()];
        check_finals(&mut monitor, &mut seen)?;
        prop_assert!(seen.iter().all(|&s| s == n));
    }
}

#[test]
fn online_refuses_bad_samples_and_keeps_its_state() {
    let mut b = Builder::default();
    let p = b.gt(0, 0.0);
    let f = b.eventually(0.0, 1.0, p);
    let mut m = Monitor::new(&b.formulas, &[], None, vec!["x".into()], f, &MonitorOptions::default()).unwrap();
    m.update(0.0, &[1.0]).unwrap();
    assert_eq!(m.update(0.0, &[1.0]), Err(SampleError::TimeNotIncreasing { time: 0.0, previous: 0.0 }));
    assert!(matches!(m.update(1.0, &[f64::NAN]), Err(SampleError::NonFiniteValue { signal: 0, .. })));
    assert_eq!(m.update(1.0, &[1.0, 2.0]), Err(SampleError::WrongCount { expected: 1, found: 2 }));
    assert_eq!(m.update(f64::INFINITY, &[1.0]), Err(SampleError::NonFiniteTime { time: f64::INFINITY }));
    assert_eq!(m.samples(), 1);
    assert_eq!(m.update(2.5, &[-1.0]), Ok(1));
    let finals: Vec<Final> = m.drain_finalized().collect();
    assert_eq!((finals[0].sample, finals[0].verdict.robustness), (0, 1.0));
    m.finish();
    assert_eq!(m.update(3.0, &[1.0]), Err(SampleError::Finished));
    assert_eq!(m.drain_finalized().map(|f| f.verdict.robustness).collect::<Vec<_>>(), [-1.0]);
}

#[test]
fn pending_bounds_of_an_unbounded_past_window_include_samples_whose_time_is_dropped() {
    // The case proptest found (proptest-regressions/monitor/tests.txt): O[0.1, ∞] ¬F[1.7, 1.9] p.
    // After 8 samples the times before sample 1 are dropped (no window reads them), yet the
    // unbounded window of sample 2 still starts at sample 0, whose value ¬F = −1 is final: the
    // bounds at sample 2 are max(−1, ¬F(1) ∈ [−∞, −1.5]) = [−1, −1], not [−∞, −1.5].
    let mut b = Builder::default();
    let p = b.cmp(2, CmpOp::Lt, 1.0); // c < 1: robustness 1 − c
    let f = b.eventually(1.7, 1.9, p);
    let not = b.push(Op::Not(f));
    let once = b.push(Op::Once { interval: Interval { lo: 0.1, hi: INF }, body: not });
    let since = b.push(Op::Since { interval: Interval { lo: 0.1, hi: INF }, lhs: p, rhs: not });
    let times = [0.0, 0.05, 0.75, 0.85, 1.5499999999999998, 1.8499999999999999, 1.8599999999999999, 1.91, 2.01];
    let c = [0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, -0.5, 0.0];
    let zeros = [0.0; 9];
    let slices: Vec<&[f64]> = vec![&zeros, &zeros, &c];
    let view = TraceView { times: &times, columns: &slices, position: None };
    let reference = naive::evaluate_in(&b.formulas, &[], view, Semantics::Ergc);
    assert_eq!(reference.robustness[not][..3], [-1.0, -1.5, INF]);
    assert_eq!(reference.robustness[once][2], -1.0);
    for root in [once, since] {
        let options = MonitorOptions { semantics: Semantics::Ergc, subformulas: vec![not] };
        let names = vec!["a".to_string(), "b".to_string(), "c".to_string()];
        let mut m = Monitor::new(&b.formulas, &[], None, names, root, &options).unwrap();
        for (from, to) in [(0, 3), (3, 7)] {
            let cols: Vec<&[f64]> = slices.iter().map(|s| &s[from..to]).collect();
            m.update_batch(&times[from..to], &cols).unwrap();
        }
        m.update(times[7], &[0.0, 0.0, c[7]]).unwrap();
        // ¬F is final at sample 0 only; at 1 its window [1.75, 1.95] may still grow.
        assert_eq!(m.finalized_samples(1), 1);
        let inner = m.bounds(1);
        assert_eq!((inner[0].sample, inner[0].lower.robustness, inner[0].upper.robustness), (1, -INF, -1.5));
        assert_eq!(m.finalized_samples(0), 2);
        let bounds = m.bounds(0);
        // O: max(−1, [−∞, −1.5]) = −1. S (φ = p = 1 throughout): max(min(−1, 1, 1), …) = −1
        // likewise, the later samples' ¬F being unknown.
        assert_eq!((bounds[0].sample, bounds[0].lower.robustness, bounds[0].upper.robustness), (2, -1.0, -1.0), "root {root}");
        assert_eq!(bounds[0].decided(), Some(false));
        for later in &bounds[1..] {
            assert_eq!((later.lower.robustness, later.upper.robustness), (-1.0, if root == once { INF } else { 1.0 }), "root {root}");
        }
        m.finish();
        let finals: Vec<Final> = m.drain_finalized().filter(|f| f.output == 0).collect();
        for f in &finals {
            assert_eq!(f.verdict.robustness, reference.robustness[root][f.sample], "root {root} at {}", f.sample);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Property test: the verdicts do not depend on where the trace's clock starts
// (docs/semantics.md#time, docs/reliability.md#time-windows-at-any-scale).

/// Multiplies every interval of `formulas` by `factor` (seconds → nanoseconds).
fn scale_intervals(formulas: &mut Formulas, factor: f64) {
    for node in &mut formulas.nodes {
        match &mut node.op {
            Op::Always { interval, .. }
            | Op::Eventually { interval, .. }
            | Op::Until { interval, .. }
            | Op::Once { interval, .. }
            | Op::Historically { interval, .. }
            | Op::Since { interval, .. } => {
                interval.lo *= factor;
                interval.hi *= factor;
            }
            _ => {}
        }
    }
}

/// Per node and sample: robustness bits, verdict, first witness; and the online finals of the
/// root: sample, robustness bits, verdict.
type Everything = (Vec<Vec<(u64, bool, Option<usize>)>>, Vec<(usize, u64, bool)>);

/// Every node's value at every sample and, for `F`/`U`, its first witness, in `semantics`;
/// with the online monitor's finals of the root.
fn everything(formulas: &Formulas, times: &[f64], columns: &[&[f64]], semantics: Semantics) -> Everything {
    let regions = regions();
    let view = TraceView { times, columns, position: Some(&[0, 1]) };
    let count = formulas.nodes.len();
    let all: Vec<FormulaId> = (0..count).collect();
    let mut ws = Workspace::new();
    evaluate_nodes_with(formulas, &regions, view, count - 1, &all, semantics, &mut ws).unwrap();
    let offline = all
        .iter()
        .map(|&id| {
            (0..times.len())
                .map(|k| {
                    let v = ws.value(id, k).unwrap();
                    (v.robustness.to_bits(), v.satisfied, ws.first_witness(formulas, times, id, k))
                })
                .collect()
        })
        .collect();
    let names = vec!["a".to_string(), "b".to_string(), "c".to_string()];
    let options = MonitorOptions { semantics, subformulas: vec![] };
    let mut monitor = Monitor::new(formulas, &regions, Some(vec![0, 1]), names, count - 1, &options).unwrap();
    for k in 0..times.len() {
        let row: Vec<f64> = columns.iter().map(|c| c[k]).collect();
        monitor.update(times[k], &row).unwrap();
    }
    monitor.finish();
    let online = monitor.drain_finalized().map(|f| (f.sample, f.verdict.robustness.to_bits(), f.verdict.satisfied)).collect();
    (offline, online)
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1000, ..ProptestConfig::default() })]

    /// The same trace starting at 0 and shifted by an epoch offset (1e9 s, 1.7e9 s, −1e9 s on
    /// times in 1/64 s or written as decimals; 1.7e18 ns on times in units of 0.8 ms): bit-identical
    /// robustness, the same verdicts and the same witnesses, offline and online, in both semantics.
    /// The time grids keep every sample either exactly on a window end or further from it than
    /// the epoch clock's resolution (1.5e-6 s, 1510 ns), the only place the rule can tell the
    /// two apart.
    #[test]
    fn verdicts_do_not_depend_on_the_clock_origin(
        nodes in prop::collection::vec(random_node(), 1..12),
        steps in prop::collection::vec(1u32..8, 1..40),
        values in prop::collection::vec(-4i32..=4, 120),
        unit in 0u8..3,
        shift in 0usize..3,
    ) {
        let mut formulas = build(&nodes);
        let n = steps.len();
        let columns: Vec<Vec<f64>> = (0..3).map(|c| (0..n).map(|k| values[c * 40 + k] as f64 / 2.0).collect()).collect();
        let slices: Vec<&[f64]> = columns.iter().map(Vec::as_slice).collect();
        let ticks: Vec<u64> = steps.iter().scan(0u64, |t, &s| { let now = *t; *t += s as u64; Some(now) }).collect();
        let (base, shifted): (Vec<f64>, Vec<f64>) = match unit {
            // Seconds on a 1/64 s grid: the shift is exact.
            0 => {
                let origin = [1e9, 1.7e9, -1e9][shift];
                ticks.iter().map(|&k| (k as f64 / 64.0, origin + k as f64 / 64.0)).unzip()
            }
            // Tenths of a second written as decimals, parsed: the shifted times are rounded to
            // 2.4e-7 s.
            1 => {
                let origin = [1_000_000_000u64, 1_700_000_000, 1_234_567_890][shift];
                ticks
                    .iter()
                    .map(|&k| {
                        let written = |whole: u64| format!("{}.{}", whole + k / 10, k % 10).parse::<f64>().unwrap();
                        (written(0), written(origin))
                    })
                    .unzip()
            }
            // Nanoseconds since the epoch, 0.8 ms apart at the least: multiples of 256 ns, the
            // spacing of doubles at 1.7e18, so the shift is exact.
            _ => {
                scale_intervals(&mut formulas, 1e9);
                ticks.iter().map(|&k| (k as f64 * 8e5, 1.7e18 + k as f64 * 8e5)).unzip()
            }
        };
        prop_assert!(shifted.windows(2).all(|w| w[0] < w[1]));
        for semantics in [Semantics::Ergc, Semantics::Rtamt] {
            let at_zero = everything(&formulas, &base, &slices, semantics);
            let at_epoch = everything(&formulas, &shifted, &slices, semantics);
            prop_assert!(at_zero.0 == at_epoch.0, "{semantics:?}, times {base:?} / {shifted:?}:\n{:?}\n{:?}", at_zero.0, at_epoch.0);
            prop_assert!(at_zero.1 == at_epoch.1, "{semantics:?} online");
        }
    }
}

#[test]
fn an_epoch_time_window_is_as_wide_as_at_zero() {
    // F[0, 0.1] (x > 0) on Unix times, the only x > 0 sample 1.5 s after the first: violated, as
    // on the same trace starting at 0 (the relative tolerance 1e-9·|t| was 1.7 s there).
    let mut b = Builder::default();
    let p = b.gt(0, 0.0);
    let f = b.eventually(0.0, 0.1, p);
    let x = [-1.0, -1.0, 1.0];
    for origin in [0.0, 1.7e9] {
        let times = [origin, origin + 1.0, origin + 1.5];
        for semantics in [Semantics::Ergc, Semantics::Rtamt] {
            let view = TraceView { times: &times, columns: &[&x], position: None };
            let mut ws = Workspace::new();
            evaluate_nodes_with(&b.formulas, &[], view, f, &[], semantics, &mut ws).unwrap();
            assert_eq!(ws.value(f, 0), Some(Verdict { robustness: -1.0, satisfied: false }), "{origin} {semantics:?}");
            let mut m =
                Monitor::new(&b.formulas, &[], None, vec!["x".into()], f, &MonitorOptions { semantics, subformulas: vec![] }).unwrap();
            for (k, &t) in times.iter().enumerate() {
                m.update(t, &[x[k]]).unwrap();
            }
            m.finish();
            let first = m.drain_finalized().next().unwrap();
            assert_eq!((first.sample, first.verdict.robustness, first.verdict.satisfied), (0, -1.0, false));
        }
    }
    // In nanoseconds: F[0, 1e8] with the x > 0 sample 1.5e9 ns later.
    let mut b = Builder::default();
    let p = b.gt(0, 0.0);
    let f = b.eventually(0.0, 1e8, p);
    let times = [1.7e18, 1.7e18 + 1e9, 1.7e18 + 1.5e9];
    let view = TraceView { times: &times, columns: &[&x], position: None };
    let mut ws = Workspace::new();
    evaluate_nodes(&b.formulas, &[], view, f, &[], &mut ws).unwrap();
    assert_eq!(ws.value(f, 0), Some(Verdict { robustness: -1.0, satisfied: false }));
}

#[test]
fn rtamt_connectives_report_rtamt_s_number_with_the_boolean_verdict() {
    // docs/semantics.md#the-rtamt-semantics, examples 3 and 4: p = (a > 0), q = (b > 0).
    let a = [1.0, -1.0, 2.0, 0.0, 3.0];
    let bv = [-1.0, 2.0, 0.5, 1.0, -2.0];
    let mut b = Builder::default();
    let p = b.gt(0, 0.0);
    let q = b.gt(1, 0.0);
    let iff = b.push(Op::Iff(p, q));
    let xor = b.push(Op::Xor(p, q));
    let not_iff = b.push(Op::Not(iff));
    let f = b.eventually(0.0, 1.0, iff);
    let top = b.push(Op::And(vec![f, not_iff, xor]));
    let times = grid(5, 1.0);
    let view = TraceView { times: &times, columns: &[&a, &bv], position: None };
    let mut ws = Workspace::new();
    let all: Vec<FormulaId> = (0..=top).collect();
    evaluate_nodes_with(&b.formulas, &[], view, top, &all, Semantics::Rtamt, &mut ws).unwrap();
    let at = |id: FormulaId| (0..5).map(|k| ws.value(id, k).unwrap()).map(|v| (v.robustness, v.satisfied)).collect::<Vec<_>>();
    // p, q hold at t = 2 (2, 0.5): rtamt's −1.5, and the equivalence holds.
    assert_eq!(at(iff), [(-2.0, false), (-3.0, false), (-1.5, true), (-1.0, false), (-5.0, false)]);
    assert_eq!(at(xor), [(2.0, true), (3.0, true), (1.5, false), (1.0, true), (5.0, true)]);
    // Parents read the verdicts: ¬(p ↔ q) negates both; F[0,1] is the max number and ∃ verdict.
    assert_eq!(at(not_iff)[2], (1.5, false));
    assert_eq!(at(f)[1], (-1.5, true));
    assert_eq!(at(f)[3], (-1.0, false));
    // The online monitor, sample by sample and in a batch, agrees.
    let reference = naive::evaluate_in(&b.formulas, &[], view, Semantics::Rtamt);
    for batch in [false, true] {
        let options = MonitorOptions { semantics: Semantics::Rtamt, subformulas: vec![iff, f] };
        let mut m = Monitor::new(&b.formulas, &[], None, vec!["a".into(), "b".into()], top, &options).unwrap();
        if batch {
            m.update_batch(&times, &[&a, &bv]).unwrap();
        } else {
            for k in 0..5 {
                m.update(times[k], &[a[k], bv[k]]).unwrap();
            }
        }
        m.finish();
        let outputs = m.outputs().to_vec();
        for fin in m.drain_finalized() {
            let id = outputs[fin.output];
            assert_eq!(
                (fin.verdict.robustness, fin.verdict.satisfied),
                (reference.robustness[id][fin.sample], reference.satisfied[id][fin.sample]),
                "node {id} at {}",
                fin.sample
            );
        }
    }
}
