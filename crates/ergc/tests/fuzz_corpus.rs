//! Replays the fuzzer's minimised corpus (`fuzz/corpus/front_end/`) on stable Rust through the
//! same code the libFuzzer target runs (`fuzz/one_input.rs`): parse → check → compile and every
//! diagnostic renderer, with the same invariants. A crash the fuzzer found and that was added to
//! the corpus stays fixed.

#[path = "../../../fuzz/one_input.rs"]
mod one_input;

use one_input::{one_input, Outcome};

#[test]
fn fuzz_corpus_replays_without_a_failure() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/corpus/front_end");
    let mut entries: Vec<_> = std::fs::read_dir(&dir).expect("fuzz/corpus/front_end exists").map(|e| e.expect("entry").path()).collect();
    entries.sort();
    let mut tally = [0usize; 3];
    for path in &entries {
        let data = std::fs::read(path).expect("readable corpus file");
        let outcome = std::panic::catch_unwind(|| one_input(&data)).unwrap_or_else(|_| panic!("{} fails", path.display()));
        tally[match outcome {
            Outcome::Rejected => 0,
            Outcome::CompileError => 1,
            Outcome::Compiled => 2,
        }] += 1;
    }
    // The corpus must reach every stage, or it tests little.
    assert!(entries.len() >= 100, "corpus has only {} inputs", entries.len());
    let [rejected, compile_error, compiled] = tally;
    eprintln!("fuzz corpus: {} inputs: {rejected} rejected, {compile_error} compile errors, {compiled} compiled", entries.len());
    assert!(rejected > 0 && compile_error > 0 && compiled > 0, "rejected {rejected}, compile errors {compile_error}, compiled {compiled}");
}
