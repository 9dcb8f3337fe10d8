//! One fuzz input through parse → check → compile and every diagnostic renderer, with the
//! invariants that must hold on any input. Shared, via `#[path]`, by the libFuzzer target
//! (`fuzz/fuzz_targets/front_end.rs`) and the stable replay test (`tests/fuzz_corpus.rs`), so CI
//! replays the corpus through exactly the code that was fuzzed.

use ergc::check::CheckOptions;
use ergc::diagnostics::{Diagnostic, Files, MessageFormat, Severity};
use ergc::pipeline::front_end_and_compile;

/// What one input did (for the replay test's tally).
#[allow(dead_code)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// Rejected by the parser or checker.
    Rejected,
    /// Checked, but the compiler refused it.
    CompileError,
    /// Compiled to a program.
    Compiled,
}

/// Runs `data`; panics (the fuzzer's "crash") when an invariant fails.
pub fn one_input(data: &[u8]) -> Outcome {
    let mut files = Files::default();
    let id = files.add("fuzz.stl", String::from_utf8_lossy(data).into_owned());
    let options = CheckOptions { name: "fuzz".into(), overrides: vec![] };
    let out = front_end_and_compile(id, data, &options);
    let fe = &out.front_end;
    assert_eq!(fe.mission.is_some(), !fe.has_errors(), "a mission exactly when the front end found no error");
    let compile_failed = out.compile_diagnostics.iter().any(|d| d.severity == Severity::Error);
    if fe.mission.is_some() {
        assert_eq!(out.program.is_none(), compile_failed, "a program exactly when the compiler reported no error");
    }
    let all: Vec<Diagnostic> = fe.diagnostics.iter().chain(&out.compile_diagnostics).cloned().collect();
    for d in &all {
        for l in &d.labels {
            assert!(l.span.start <= l.span.end && l.span.end as usize <= data.len(), "{d:?} points outside the input");
        }
    }
    for format in [MessageFormat::Human, MessageFormat::Short, MessageFormat::Json] {
        let _ = files.render(&all, format, false);
    }
    match (&fe.mission, &out.program) {
        (None, _) => Outcome::Rejected,
        (Some(_), None) => Outcome::CompileError,
        (Some(_), Some(_)) => Outcome::Compiled,
    }
}
