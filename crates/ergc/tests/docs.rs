//! The complete examples in docs/language.md (```stl blocks with a `spec`) check cleanly, and
//! every code the reference mentions exists.

use ergc::check::CheckOptions;
use ergc::diagnostics::Code;
use ergc::pipeline::front_end;

const LANGUAGE: &str = include_str!("../../../docs/language.md");

#[test]
fn language_reference_examples_check() {
    let mut blocks = 0;
    let mut rest = LANGUAGE;
    while let Some(start) = rest.find("```stl\n") {
        let body = &rest[start + 7..];
        let end = body.find("```").expect("closed code block");
        let block = &body[..end];
        rest = &body[end + 3..];
        if !block.contains("spec ") {
            continue;
        }
        blocks += 1;
        let fe = front_end(0, block, &CheckOptions::default());
        assert!(fe.diagnostics.is_empty(), "docs/language.md example does not check:\n{block}\n{:?}", fe.diagnostics);
    }
    assert!(blocks >= 2);
}

#[test]
fn codes_mentioned_exist() {
    let bytes = LANGUAGE.as_bytes();
    let mut seen = 0;
    for i in 0..bytes.len().saturating_sub(4) {
        let word = &bytes[i..i + 5];
        let boundary = i == 0 || !bytes[i - 1].is_ascii_alphanumeric();
        if boundary && matches!(word[0], b'E' | b'W') && word[1..].iter().all(u8::is_ascii_digit) {
            let code = std::str::from_utf8(word).unwrap();
            assert!(code.parse::<Code>().is_ok(), "docs/language.md mentions {code}, which is not a code");
            seen += 1;
        }
    }
    assert!(seen > 20);
}

/// Every code the front end can report has a file under specs/errors/ that expects it.
#[test]
fn every_front_end_code_has_an_error_spec() {
    // Not the front end's: E0105 and E0106 (the CLI cannot read the input or write the outputs,
    // tested in tests/cli.rs and tests/reliability.rs; E0107, a closed standard output, in
    // tests/cli.rs), the compiler's E0311, E0312, E0412, E0413, E0414 (tested in tests/reliability.rs)
    // and W0311, W0412, W0413 (the HOCBF's, tested in src/sim/hocbf.rs, tests/compare.rs and by
    // the `// hocbf-expect:` headers of tests/specs.rs), the sweep's E0415, the
    // tuner's E0420, E0422–E0428, W0420–W0422 (tested in src/tune/, tests/tune.rs and, E0428,
    // tests/lyapunov.rs), and the
    // run-time, trace and sweep-shard ranges (E07xx: crates/ergc-cli/tests/sweep_shards.rs,
    // pipeline/shard.rs).
    let elsewhere = [
        "E0105", "E0106", "E0107", "E0311", "E0312", "E0412", "E0413", "E0414", "E0415", "W0311", "W0412", "W0413", "E0420", "E0422",
        "E0423", "E0424", "E0425", "E0426", "E0427", "E0428", "W0420", "W0421", "W0422",
    ];
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../../specs/errors");
    let mut expected = std::collections::BTreeSet::new();
    for entry in std::fs::read_dir(dir).unwrap() {
        let bytes = std::fs::read(entry.unwrap().path()).unwrap();
        for line in String::from_utf8_lossy(&bytes).lines() {
            if let Some(rest) = line.strip_prefix("// expect:") {
                expected.insert(rest.split('@').next().unwrap().trim().to_string());
            }
        }
    }
    for code in Code::ALL {
        let c = code.as_str();
        if elsewhere.contains(&c) || c.starts_with("E05") || c.starts_with("W05") || c.starts_with("E06") || c.starts_with("E07") {
            continue;
        }
        assert!(expected.contains(c), "no spec under specs/errors/ expects {c}");
    }
}
