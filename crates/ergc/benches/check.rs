//! `ergc check`'s work (the front end: parse + check) on the paper spec and on a generated
//! 2.6 MB spec with 200,000 conjuncts. Targets: the paper spec well under 10 ms, the big spec
//! under 1 s. Run with `cargo bench --bench check`.

use divan::{black_box, Bencher};
use ergc::check::CheckOptions;
use ergc::pipeline::front_end;
use ergc::syntax;

fn main() {
    divan::main();
}

const PAPER: &str = include_str!("../../../specs/paper/double_integrator.stl");

/// A mission whose spec has `conjuncts` tasks (about 13 bytes each).
fn big_spec(conjuncts: usize) -> String {
    let mut src =
        String::from("plant double_integrator { kp = -6, kd = -4, start = (0, 0) }\nregion g = circle((3, 3), 1)\nspec F[0, 9] in(g)");
    for i in 0..conjuncts - 1 {
        src.push_str(if i % 2 == 0 { " & G[0,9] x<9" } else { " & F[1,5] y>1" });
    }
    src
}

#[divan::bench]
fn paper_front_end(b: Bencher) {
    b.bench(|| front_end(0, black_box(PAPER), &CheckOptions::default()));
}

#[divan::bench]
fn paper_parse(b: Bencher) {
    b.bench(|| syntax::parse(0, black_box(PAPER)));
}

#[divan::bench(sample_count = 10, sample_size = 1)]
fn big_front_end(b: Bencher) {
    let src = big_spec(200_000);
    b.bench(|| front_end(0, black_box(&src), &CheckOptions::default()));
}

#[divan::bench(sample_count = 10, sample_size = 1)]
fn big_parse(b: Bencher) {
    let src = big_spec(200_000);
    b.bench(|| syntax::parse(0, black_box(&src)));
}
