//! libFuzzer target: arbitrary bytes through parse → check → compile and every renderer
//! (`fuzz/one_input.rs`, shared with `tests/fuzz_corpus.rs`).
#![no_main]

#[path = "../one_input.rs"]
mod one_input;

libfuzzer_sys::fuzz_target!(|data: &[u8]| {
    let _ = one_input::one_input(data);
});
