//! Monitor benchmarks (divan): `cargo bench --bench monitor`.
//!
//! Two formulas at 8,001, 80,001 and 800,001 samples with dt = 0.01 s:
//! * reach-avoid: `F[5,30](r1 > 0) & F[30,80](r2 > 0) & G[0,80](r3 > 0)`;
//! * nested: `G[0,10] F[0,2] (a > 0)`.
//!
//! `*_at_start` evaluates the formula at t_0 (what `ergc monitor` reports; only the samples
//! inside the windows are touched), `*_all_signals` the robustness signal of every node at
//! every sample, `*_csv_end_to_end` parses the CSV text and evaluates at t_0.

use divan::{black_box, Bencher};
use ergc::check::typed::{Affine, CmpOp, FormulaId, FormulaNode, Formulas, Interval, Kind, Op};
use ergc::monitor::{evaluate_nodes, evaluate_view, parse_trace, EvalOptions, TraceView, Workspace};
use ergc::span::Span;

fn main() {
    divan::main();
}

const SIZES: [usize; 3] = [8_001, 80_001, 800_001];
const DT: f64 = 0.01;

struct Case {
    formulas: Formulas,
    root: FormulaId,
    names: Vec<&'static str>,
    times: Vec<f64>,
    columns: Vec<Vec<f64>>,
}

impl Case {
    fn view<'a>(&'a self, slices: &'a [&'a [f64]]) -> TraceView<'a> {
        TraceView { times: &self.times, columns: slices, position: None }
    }

    fn csv(&self) -> String {
        let mut text = String::from("time");
        for name in &self.names {
            text.push(',');
            text.push_str(name);
        }
        text.push('\n');
        for (k, t) in self.times.iter().enumerate() {
            text.push_str(&format!("{t:.2}"));
            for column in &self.columns {
                text.push_str(&format!(",{:.6}", column[k]));
            }
            text.push('\n');
        }
        text
    }
}

fn push(formulas: &mut Formulas, op: Op) -> FormulaId {
    formulas.push(FormulaNode { op, kind: Kind::Task, span: Span::default() })
}

fn positive(formulas: &mut Formulas, signal: usize) -> FormulaId {
    let diff = Affine::linear(vec![(signal, 1.0)], 0.0);
    push(formulas, Op::Compare { diff, op: CmpOp::Gt })
}

fn signal(n: usize, phase: f64) -> Vec<f64> {
    (0..n).map(|k| (0.37 * k as f64 * DT + phase).sin() - 0.2).collect()
}

fn reach_avoid(n: usize) -> Case {
    let mut f = Formulas::default();
    let (r1, r2, r3) = (positive(&mut f, 0), positive(&mut f, 1), positive(&mut f, 2));
    let reach1 = push(&mut f, Op::Eventually { interval: Interval { lo: 5.0, hi: 30.0 }, body: r1, deadline: None });
    let reach2 = push(&mut f, Op::Eventually { interval: Interval { lo: 30.0, hi: 80.0 }, body: r2, deadline: None });
    let stay = push(&mut f, Op::Always { interval: Interval { lo: 0.0, hi: 80.0 }, body: r3 });
    let root = push(&mut f, Op::And(vec![reach1, reach2, stay]));
    Case {
        formulas: f,
        root,
        names: vec!["r1", "r2", "r3"],
        times: (0..n).map(|k| k as f64 * DT).collect(),
        columns: vec![signal(n, 0.0), signal(n, 1.0), signal(n, 2.0)],
    }
}

fn nested(n: usize) -> Case {
    let mut f = Formulas::default();
    let a = positive(&mut f, 0);
    let eventually = push(&mut f, Op::Eventually { interval: Interval { lo: 0.0, hi: 2.0 }, body: a, deadline: None });
    let root = push(&mut f, Op::Always { interval: Interval { lo: 0.0, hi: 10.0 }, body: eventually });
    Case { formulas: f, root, names: vec!["a"], times: (0..n).map(|k| k as f64 * DT).collect(), columns: vec![signal(n, 0.5)] }
}

fn bench_at_start(bencher: Bencher, case: Case) {
    let slices: Vec<&[f64]> = case.columns.iter().map(Vec::as_slice).collect();
    let view = case.view(&slices);
    let mut workspace = Workspace::new();
    bencher.bench_local(|| {
        evaluate_nodes(&case.formulas, &[], view, case.root, &[], &mut workspace).unwrap();
        black_box(workspace.value(case.root, 0))
    });
}

fn bench_all_signals(bencher: Bencher, case: Case) {
    let slices: Vec<&[f64]> = case.columns.iter().map(Vec::as_slice).collect();
    let view = case.view(&slices);
    let all: Vec<FormulaId> = (0..case.formulas.nodes.len()).collect();
    let mut workspace = Workspace::new();
    bencher.bench_local(|| {
        evaluate_nodes(&case.formulas, &[], view, case.root, &all, &mut workspace).unwrap();
        black_box(workspace.value(case.root, case.times.len() - 1))
    });
}

fn bench_csv(bencher: Bencher, case: Case) {
    let text = case.csv();
    let wanted: Vec<(&str, &[&str])> = case.names.iter().map(|n| (*n, &[][..])).collect();
    bencher.bench_local(|| {
        let trace = parse_trace(black_box(&text), &wanted).unwrap();
        let slices = trace.column_slices();
        let view = TraceView { times: &trace.times, columns: &slices, position: None };
        let options = EvalOptions::default();
        let evaluation = evaluate_view(&case.formulas, &[], view, case.root, &options, &mut Workspace::new());
        black_box(evaluation.unwrap().robustness)
    });
}

#[divan::bench(args = SIZES)]
fn reach_avoid_at_start(bencher: Bencher, n: usize) {
    bench_at_start(bencher, reach_avoid(n));
}

#[divan::bench(args = SIZES)]
fn reach_avoid_all_signals(bencher: Bencher, n: usize) {
    bench_all_signals(bencher, reach_avoid(n));
}

#[divan::bench(args = SIZES, sample_count = 20)]
fn reach_avoid_csv_end_to_end(bencher: Bencher, n: usize) {
    bench_csv(bencher, reach_avoid(n));
}

#[divan::bench(args = SIZES)]
fn nested_at_start(bencher: Bencher, n: usize) {
    bench_at_start(bencher, nested(n));
}

#[divan::bench(args = SIZES)]
fn nested_all_signals(bencher: Bencher, n: usize) {
    bench_all_signals(bencher, nested(n));
}

#[divan::bench(args = SIZES, sample_count = 20)]
fn nested_csv_end_to_end(bencher: Bencher, n: usize) {
    bench_csv(bencher, nested(n));
}

/// One formula per monitor operator, over two signals `x`, `y` (also the position of `in`) (windows of 2 s = 200 samples).
const OPERATORS: [&str; 11] = [
    "x > 0",
    "x + 2 * y > 1",
    "!(x > 0)",
    "x > 0 & y > 0",
    "x > 0 | y > 0",
    "x > 0 -> y > 0",
    "G[0, 2] (x > 0)",
    "F[0, 2] (x > 0)",
    "(x > 0) U[0, 2] (y > 0)",
    "G[0, 200] (x > 0)",
    "in(disc)",
];

/// Each operator's robustness signal at every one of 80,001 samples (its predicate leaves
/// included; compare with the `x > 0` row to see the operator's own share). `G[0, 200]` has a
/// window of 20,000 samples: its cost per sample is the same as `G[0, 2]`'s.
#[divan::bench(args = OPERATORS)]
fn operator_all_signals(bencher: Bencher, formula: &str) {
    let text = format!("signal x, y\nregion disc = circle((0, 0), 0.5)\nspec {formula}");
    let fe = ergc::pipeline::front_end(0, &text, &ergc::check::CheckOptions::default());
    let mission = fe.mission.expect("operator bench spec checks");
    let n = 80_001;
    let times: Vec<f64> = (0..n).map(|k| k as f64 * DT).collect();
    let columns = [signal(n, 0.0), signal(n, 1.0)];
    let slices: Vec<&[f64]> = columns.iter().map(Vec::as_slice).collect();
    let position = mission.position.clone();
    let view = TraceView { times: &times, columns: &slices, position: position.as_deref() };
    let mut workspace = Workspace::new();
    let root = mission.spec;
    bencher.counter(divan::counter::ItemsCount::new(n)).bench_local(|| {
        evaluate_nodes(&mission.formulas, &mission.regions, view, root, &[root], &mut workspace).unwrap();
        black_box(workspace.value(root, n - 1))
    });
}
