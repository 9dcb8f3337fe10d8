//! One test per `specs/**/*.stl` (datatest-stable): the front end's diagnostics must match the
//! spec's header expectations exactly, and are snapshotted (rendered without colour) together
//! with the typed mission of every clean file. Printing must be a fixed point on every file. Every
//! clean file with a plant is also compiled and simulated: its run must be safe, and its rounded
//! run summary (`report.text()`) is snapshotted.
//!
//! Header lines, among the leading `//` comments of a spec:
//! - `// expect: E0301` — one diagnostic with this code (repeat the line for several);
//! - `// expect: E0301 @ 5:14` — …whose primary label starts at line 5, column 14;
//! - `// param: NAME=VALUE` — a `--param` override to check the file with;
//! - `// run: unsafe` — the spec's default run is known not to be safe (a documented finding,
//!   e.g. the ERG's discrete-time Δ < 0 at the narrow-passage defaults): its summary is still
//!   snapshotted, but safety is not required;
//! - `// run-expect: W0503` — a code the ERG run's report must hold among its events (repeat the
//!   line for several); every error-severity event of the run must be expected this way;
//! - `// hocbf-expect: E0508` — the same for a run of the HOCBF baseline (`--controller hocbf`),
//!   whose compile warnings count too; its summary is snapshotted;
//! - `// trace: traces/x.csv` — for a monitor-only spec, a trace (relative to `specs/`) to
//!   monitor it on; the monitor's summary is snapshotted.
//!
//! Files under `specs/errors/` must expect at least one diagnostic; every other spec must check
//! without errors, and any warning it has must be expected too.
//!
//! Review new snapshots with `cargo insta review`, or run with `INSTA_UPDATE=always` and read
//! the diff: a snapshot is a claim that its diagnostics are right.

use std::path::Path;

use ergc::check::CheckOptions;
use ergc::diagnostics::{Files, MessageFormat, Severity};
use ergc::pipeline::front_end_and_compile;
use ergc::syntax::{self, print::print_file};

/// One `// expect:` line.
#[derive(Debug, Clone, PartialEq)]
struct Expectation {
    code: String,
    at: Option<(usize, usize)>,
}

/// What a spec's header says.
#[derive(Debug, Default)]
struct Header {
    expect: Vec<Expectation>,
    overrides: Vec<(String, f64)>,
    trace: Option<String>,
    run_unsafe: bool,
    run_expect: Vec<String>,
    hocbf_expect: Vec<String>,
}

fn header(text: &str) -> Result<Header, String> {
    let mut h = Header::default();
    for line in text.lines().map(str::trim).take_while(|l| l.starts_with("//") || l.is_empty()) {
        let body = line.trim_start_matches('/').trim();
        if let Some(rest) = body.strip_prefix("expect:") {
            let (code, at) = match rest.split_once('@') {
                Some((code, pos)) => {
                    let (l, c) = pos.trim().split_once(':').ok_or_else(|| format!("bad position in `{line}`"))?;
                    let l = l.trim().parse().map_err(|_| format!("bad line in `{line}`"))?;
                    let c = c.trim().parse().map_err(|_| format!("bad column in `{line}`"))?;
                    (code, Some((l, c)))
                }
                None => (rest, None),
            };
            let code = code.trim().to_string();
            if code.parse::<ergc::diagnostics::Code>().is_err() {
                return Err(format!("`{code}` is not a diagnostic code (in `{line}`)"));
            }
            h.expect.push(Expectation { code, at });
        } else if let Some(rest) = body.strip_prefix("run-expect:") {
            h.run_expect.push(rest.trim().to_string());
        } else if let Some(rest) = body.strip_prefix("hocbf-expect:") {
            h.hocbf_expect.push(rest.trim().to_string());
        } else if let Some(rest) = body.strip_prefix("run:") {
            match rest.trim() {
                "unsafe" => h.run_unsafe = true,
                other => return Err(format!("`// run: {other}`: the only run expectation is `unsafe`")),
            }
        } else if let Some(rest) = body.strip_prefix("trace:") {
            h.trace = Some(rest.trim().to_string());
        } else if let Some(rest) = body.strip_prefix("param:") {
            let (name, value) = rest.split_once('=').ok_or_else(|| format!("expected NAME=VALUE in `{line}`"))?;
            let value = value.trim().parse().map_err(|_| format!("bad number in `{line}`"))?;
            h.overrides.push((name.trim().to_string(), value));
        }
    }
    Ok(h)
}

/// `specs/errors/x.stl` → `errors__x`.
fn snapshot_name(relative: &Path) -> String {
    let without_ext = relative.with_extension("");
    without_ext.components().map(|c| c.as_os_str().to_string_lossy().into_owned()).collect::<Vec<_>>().join("__")
}

/// A failed expectation, printed as it is (the harness shows errors with `Debug`).
struct Failure(String);

impl std::fmt::Debug for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::fmt::Display for Failure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Failure {}

fn check_spec(path: &Path, bytes: Vec<u8>) -> datatest_stable::Result<()> {
    run(path, &bytes).map_err(|message| Failure(message).into())
}

fn run(path: &Path, bytes: &[u8]) -> Result<(), String> {
    let specs = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../specs");
    let relative = path
        .strip_prefix(&specs)
        .or_else(|_| path.strip_prefix("../../specs"))
        .or_else(|_| path.strip_prefix("specs"))
        .unwrap_or(path)
        .to_path_buf();
    let display = Path::new("specs").join(&relative);
    let text = String::from_utf8_lossy(bytes).into_owned();
    let header = header(&text)?;
    let in_errors = relative.starts_with("errors");

    let mut files = Files::default();
    let id = files.add(display.to_string_lossy().replace('\\', "/"), text.clone());
    let name = relative.file_stem().map_or_else(String::new, |s| s.to_string_lossy().into_owned());
    // The same front door as `ergc check`: the front end, then the compiler's checks for a
    // mission with a plant and no front-end error.
    let compiled = front_end_and_compile(id, bytes, &CheckOptions { name, overrides: header.overrides.clone() });
    let fe = {
        let mut fe = compiled.front_end;
        if !fe.has_errors() && fe.mission.as_ref().is_some_and(|m| m.plant.is_some()) {
            fe.diagnostics.extend(compiled.compile_diagnostics);
        }
        fe
    };

    // Expectations, exactly: positioned ones first, then by code.
    let actual: Vec<(String, Option<(usize, usize)>)> = fe
        .diagnostics
        .iter()
        .map(|d| {
            let at = d.span().map(|s| {
                let p = files.position(s.file, s.start);
                (p.line, p.column)
            });
            (d.code.as_str().to_string(), at)
        })
        .collect();
    let mut unmatched: Vec<(String, Option<(usize, usize)>)> = actual.clone();
    let mut missing = Vec::new();
    let mut ordered = header.expect.clone();
    ordered.sort_by_key(|e| e.at.is_none());
    for e in &ordered {
        let found = unmatched.iter().position(|(code, at)| *code == e.code && (e.at.is_none() || e.at == *at));
        match found {
            Some(i) => {
                unmatched.remove(i);
            }
            None => missing.push(e.clone()),
        }
    }
    let rendered = files.render(&fe.diagnostics, MessageFormat::Human, false);
    if !missing.is_empty() || !unmatched.is_empty() {
        return Err(format!(
            "{}: diagnostics do not match the header\n  expected but not reported: {missing:?}\n  reported but not expected: {unmatched:?}\n\n{rendered}",
            display.display()
        ));
    }
    if in_errors && header.expect.is_empty() {
        return Err(format!("{}: a spec under specs/errors/ needs an `// expect:` line", display.display()));
    }
    if !in_errors && fe.diagnostics.iter().any(|d| d.severity == Severity::Error) {
        return Err(format!("{}: only specs under specs/errors/ may have errors\n{rendered}", display.display()));
    }

    // Printing is a fixed point: parse → print → parse → print.
    if let Some(ast) = &fe.ast {
        let printed = print_file(ast);
        let reparsed =
            syntax::parse(0, &printed).map_err(|e| format!("{}: the printed file does not parse: {e:?}\n{printed}", display.display()))?;
        let again = print_file(&reparsed);
        if again != printed {
            return Err(format!("{}: printing is not a fixed point\n--- first\n{printed}\n--- second\n{again}", display.display()));
        }
    }

    let mut settings = insta::Settings::clone_current();
    settings.set_snapshot_path("snapshots");
    settings.set_prepend_module_to_snapshot(false);
    settings.set_input_file(&display);
    settings.set_omit_expression(true);
    let stem = snapshot_name(&relative);
    settings.bind(|| {
        if !rendered.is_empty() {
            insta::assert_snapshot!(format!("{stem}.diagnostics"), rendered);
        }
        if let Some(mission) = &fe.mission {
            insta::assert_yaml_snapshot!(format!("{stem}.mission"), mission);
        }
    });
    if let Some(mission) =
        fe.mission.as_ref().filter(|m| m.plant.is_some() && !fe.diagnostics.iter().any(|d| d.severity == Severity::Error))
    {
        let (summary, codes) = run_summary(mission, &text, header.run_unsafe).map_err(|e| format!("{}: {e}", display.display()))?;
        expect_codes(&codes, &header.run_expect, &summary).map_err(|e| format!("{} (ERG run): {e}", display.display()))?;
        settings.bind(|| insta::assert_snapshot!(format!("{stem}.run"), summary));
    }
    if !header.hocbf_expect.is_empty() {
        let options = ergc::pipeline::LoadOptions {
            name: relative.file_stem().map_or_else(String::new, |s| s.to_string_lossy().into_owned()),
            overrides: header.overrides.clone(),
            controller: Some(ergc::check::typed::Controller::Hocbf),
            ..Default::default()
        };
        let loaded = ergc::pipeline::load(id, &text, &options).map_err(|d| format!("{}: HOCBF does not load: {d:?}", display.display()))?;
        let run = ergc::pipeline::simulate(&loaded, ergc::check::typed::Controller::Hocbf)
            .map_err(|e| format!("{}: HOCBF run: {e}", display.display()))?;
        let mut codes: Vec<ergc::diagnostics::Code> = loaded.warnings.iter().map(|d| d.code).collect();
        codes.extend(run.report.events.iter().map(|e| e.code));
        let summary = run.report.text();
        expect_codes(&codes, &header.hocbf_expect, &summary).map_err(|e| format!("{} (HOCBF run): {e}", display.display()))?;
        settings.bind(|| insta::assert_snapshot!(format!("{stem}.hocbf"), summary));
    }
    match (&fe.mission, &header.trace) {
        (Some(mission), Some(trace)) if mission.plant.is_none() => {
            let csv = std::fs::read_to_string(specs.join(trace)).map_err(|e| format!("{}: trace {trace}: {e}", display.display()))?;
            let wanted: Vec<(&str, &[&str])> = mission.signals.iter().map(|s| (s.name.as_str(), &[][..])).collect();
            let columns = ergc::monitor::parse_trace(&csv, &wanted).map_err(|e| format!("{}: trace {trace}: {e:?}", display.display()))?;
            let ev = ergc::monitor::evaluate(mission, &columns, &Default::default()).map_err(|e| format!("{e:?}"))?;
            let summary = ev.summary(&display.display().to_string(), &text);
            settings.bind(|| insta::assert_snapshot!(format!("{stem}.monitor"), summary));
        }
        (_, Some(_)) => return Err(format!("{}: `// trace:` is for monitor-only specs", display.display())),
        _ => {}
    }
    Ok(())
}

/// Compiles and simulates a clean mission and returns its rounded run summary. Every bundled
/// mission must compile and its run must be safe (Δ ≥ 0, clearance ≥ 0 between samples too, no
/// solver failure): a spec that stops being safe is a regression, whatever its snapshot says.
/// Every expected code is among `codes`, and every error-severity code is expected.
fn expect_codes(codes: &[ergc::diagnostics::Code], expected: &[String], summary: &str) -> Result<(), String> {
    for e in expected {
        let code: ergc::diagnostics::Code = e.parse().map_err(|_| format!("`{e}` is not a diagnostic code"))?;
        if !codes.contains(&code) {
            return Err(format!("expected {code}, got {codes:?}\n{summary}"));
        }
    }
    for c in codes {
        if c.severity() == Severity::Error && !expected.iter().any(|e| e.eq_ignore_ascii_case(c.as_str())) {
            return Err(format!("unexpected {c} (add `// run-expect: {c}` / `// hocbf-expect: {c}`)\n{summary}"));
        }
    }
    Ok(())
}

/// The ERG run's report text and codes. A quadrotor flies its rigid body, as `ergc simulate`
/// does: the report is the vehicle's, with the vehicle section appended.
fn run_summary(mission: &ergc::check::Mission, text: &str, known_unsafe: bool) -> Result<(String, Vec<ergc::diagnostics::Code>), String> {
    let quadrotor = mission.plant.as_ref().is_some_and(|p| ergc::sim::quadrotor::QuadrotorParams::from_plant(&p.kind).is_some());
    if quadrotor {
        let options = ergc::pipeline::LoadOptions { name: mission.name.clone(), ..Default::default() };
        let loaded = ergc::pipeline::load(0, text, &options).map_err(|d| format!("does not load: {d:?}"))?;
        let run = ergc::pipeline::simulate(&loaded, ergc::check::typed::Controller::Erg).map_err(|e| format!("{e}"))?;
        let mut summary = run.report.text();
        if let Some(v) = &run.vehicle {
            summary.push_str(&v.report.text());
        }
        if run.report.verdict.safe == known_unsafe {
            return Err(format!("the run's safety differs from the header's\n{summary}"));
        }
        return Ok((summary, run.report.events.iter().map(|e| e.code).collect()));
    }
    let (program, _warnings) = ergc::compile::compile(mission).map_err(|e| format!("does not compile: {e:?}"))?;
    let trace = ergc::sim::erg::simulate(&program);
    let report = ergc::report::report(mission, text, &program, &trace, "erg", Default::default()).map_err(|e| format!("{e:?}"))?;
    let summary = report.text();
    if report.verdict.safe == known_unsafe {
        let why = if known_unsafe { "is safe but the header says `// run: unsafe`" } else { "is not safe" };
        return Err(format!("the run {why}\n{summary}"));
    }
    Ok((summary, report.events.iter().map(|e| e.code).collect()))
}

datatest_stable::harness! {
    { test = check_spec, root = "../../specs", pattern = r"\.stl$" },
}
