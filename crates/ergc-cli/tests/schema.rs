//! `report.json` and `--message-format json` against their JSON Schemas in `docs/schema/`, and
//! the schemas' version against the constants the code writes (a schema change bumps both).

use std::process::Command;

use serde_json::Value;

fn schema(name: &str) -> jsonschema::Validator {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/schema").join(name);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let value: Value = serde_json::from_str(&text).expect("schema is JSON");
    jsonschema::draft202012::new(&value).unwrap_or_else(|e| panic!("{name} is not a valid schema: {e}"))
}

fn assert_valid(v: &jsonschema::Validator, instance: &Value, what: &str) {
    let errors: Vec<String> = v.iter_errors(instance).map(|e| format!("{} at {}", e, e.instance_path())).collect();
    assert!(errors.is_empty(), "{what} does not match its schema:\n{}", errors.join("\n"));
}

fn schema_const(v: &Value) -> u64 {
    v["properties"]["schema"]["const"].as_u64().expect("schema.properties.schema.const")
}

fn ergc(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ergc"))
        .args(args)
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .output()
        .expect("run ergc")
}

#[test]
fn schema_versions_match_the_code() {
    for (name, version) in
        [("report.schema.json", ergc::report::REPORT_SCHEMA), ("diagnostic.schema.json", ergc::diagnostics::render::DIAGNOSTIC_SCHEMA)]
    {
        let text = std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/schema").join(name)).unwrap();
        assert_eq!(schema_const(&serde_json::from_str(&text).unwrap()), u64::from(version), "{name}");
    }
}

#[test]
fn reports_match_the_report_schema() {
    let v = schema("report.schema.json");
    // A safe run, one with obstacles and the between-samples check, and an unsafe one.
    for (mission, extra) in [
        ("specs/examples/integrator_chain.stl", &[][..]),
        ("specs/paper/double_integrator.stl", &[][..]),
        ("specs/paper/double_integrator.stl", &["--param", "gap=0.05"][..]),
    ] {
        let mut args = vec!["simulate", mission, "--no-write", "--format", "json"];
        args.extend_from_slice(extra);
        let o = ergc(&args);
        assert!(matches!(o.status.code(), Some(0 | 3)), "{mission}: {}", String::from_utf8_lossy(&o.stderr));
        let report: Value = serde_json::from_slice(&o.stdout).expect("report is JSON");
        assert_valid(&v, &report, mission);
    }
    // The schema is not vacuous: a null number, a missing field and an unknown field fail it.
    let o = ergc(&["simulate", "specs/examples/integrator_chain.stl", "--no-write", "--format", "json"]);
    let good: Value = serde_json::from_slice(&o.stdout).unwrap();
    let mut bad = good.clone();
    bad["agent"]["robustness"] = Value::Null;
    assert!(!v.is_valid(&bad), "null robustness accepted");
    let mut bad = good.clone();
    bad.as_object_mut().unwrap().remove("verdict");
    assert!(!v.is_valid(&bad), "missing verdict accepted");
    let mut bad = good;
    bad["wall_clock"] = Value::from(1.0);
    assert!(!v.is_valid(&bad), "unknown top-level field accepted");
}

#[test]
fn json_diagnostics_match_the_diagnostic_schema() {
    let v = schema("diagnostic.schema.json");
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../specs/errors");
    let mut files: Vec<_> = std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).collect();
    files.sort();
    let mut args = vec!["--message-format".to_string(), "json".into(), "check".into()];
    args.extend(files.iter().map(|p| p.display().to_string()));
    args.push("specs/no/such/file.stl".into());
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = ergc(&args);
    let stderr = String::from_utf8_lossy(&o.stderr);
    let mut lines = 0;
    for line in stderr.lines() {
        let d: Value = serde_json::from_str(line).unwrap_or_else(|e| panic!("not one JSON object per line: {e}: {line}"));
        assert_valid(&v, &d, line);
        lines += 1;
    }
    assert!(lines >= files.len(), "only {lines} diagnostics for {} error specs", files.len());
    // Not vacuous.
    let mut bad: Value = serde_json::from_str(stderr.lines().next().unwrap()).unwrap();
    bad["severity"] = Value::from("fatal");
    assert!(!v.is_valid(&bad));
}
