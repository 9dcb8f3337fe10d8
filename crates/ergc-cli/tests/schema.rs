//! `report.json`, `compare.json`, `ergc monitor --format json` and `--message-format json`
//! against their JSON Schemas in `docs/schema/`, and the schemas' version against the constants
//! the code writes (a schema change bumps both).

use std::process::Command;

use serde_json::Value;

fn schema_value(name: &str) -> Value {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/schema").join(name);
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).expect("schema is JSON")
}

/// The validator of `docs/schema/NAME`, with the report schema available to its `$ref`s.
fn schema(name: &str) -> jsonschema::Validator {
    let report = schema_value("report.schema.json");
    let id = report["$id"].as_str().expect("the report schema has an $id").to_string();
    jsonschema::options()
        .with_draft(jsonschema::Draft::Draft202012)
        .with_resource(id, jsonschema::Resource::from_contents(report))
        .build(&schema_value(name))
        .unwrap_or_else(|e| panic!("{name} is not a valid schema: {e}"))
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
    for (name, version) in [
        ("report.schema.json", ergc::report::REPORT_SCHEMA),
        ("compare.schema.json", ergc::report::compare::COMPARE_SCHEMA),
        ("monitor.schema.json", ergc::report::monitored::MONITOR_SCHEMA),
        ("monitor-follow.schema.json", ergc::pipeline::monitor::FOLLOW_SCHEMA),
        ("diagnostic.schema.json", ergc::diagnostics::render::DIAGNOSTIC_SCHEMA),
    ] {
        let text = std::fs::read_to_string(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/schema").join(name)).unwrap();
        assert_eq!(schema_const(&serde_json::from_str(&text).unwrap()), u64::from(version), "{name}");
    }
}

#[test]
fn reports_match_the_report_schema() {
    let v = schema("report.schema.json");
    // A safe run, one with obstacles and the between-samples check, an unsafe one and a choice.
    for (mission, extra) in [
        ("specs/examples/integrator_chain.stl", &[][..]),
        ("specs/paper/double_integrator.stl", &[][..]),
        ("specs/paper/double_integrator.stl", &["--param", "gap=0.05"][..]),
        // A choice the compiler resolved: the report's `compiled_as`.
        ("specs/examples/either_dock.stl", &[][..]),
    ] {
        let mut args = vec!["simulate", mission, "--no-write", "--format", "json"];
        args.extend_from_slice(extra);
        let o = ergc(&args);
        assert!(matches!(o.status.code(), Some(0 | 3)), "{mission}: {}", String::from_utf8_lossy(&o.stderr));
        let report: Value = serde_json::from_slice(&o.stdout).expect("report is JSON");
        assert_valid(&v, &report, mission);
        assert_eq!(report.get("compiled_as").is_some(), mission.contains("either_dock"), "{mission}: compiled_as");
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
fn the_gains_and_their_source_are_in_the_report() {
    let v = schema("report.schema.json");
    // Given: the paper mission's kp = -6, kd = -4, as K = [kp I, kd I]; no design.
    let o = ergc(&["simulate", "specs/paper/double_integrator.stl", "--no-write", "--format", "json"]);
    let report: Value = serde_json::from_slice(&o.stdout).expect("report is JSON");
    let g = &report["gains"];
    assert_eq!(g["source"], "given", "{g}");
    assert_eq!(g["per_axis"], serde_json::json!([-6.0, -4.0]));
    assert_eq!(g["names"], serde_json::json!(["kp", "kd"]));
    assert_eq!(g["k"], serde_json::json!([[-6.0, 0.0, -4.0, 0.0], [0.0, -6.0, 0.0, -4.0]]));
    assert!(g.get("design").is_none(), "{g}");
    let text = ergc(&["simulate", "specs/paper/double_integrator.stl", "--no-write"]);
    assert!(!String::from_utf8_lossy(&text.stdout).contains("gains:"), "given gains are the file's: no line");
    // The HOCBF baseline does not use K: no gains.
    let o = ergc(&["simulate", "specs/paper/double_integrator.stl", "--no-write", "--format", "json", "--controller", "hocbf"]);
    let hocbf: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(hocbf.get("gains").is_none(), "{}", hocbf["gains"]);
    assert_valid(&v, &hocbf, "hocbf");

    // Auto: the checker's choice for the bound, with the poles it placed (kp = -ω², kd = -2ζω)
    // and the move it predicted; the text report says so.
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("schema-gains");
    std::fs::create_dir_all(&dir).unwrap();
    let spec = dir.join("auto_gains.stl");
    std::fs::write(
        &spec,
        "plant double_integrator { kp = auto, kd = auto, start = (0, 0), u_max = 0.5 }\n\
         simulate { dt = 0.02, horizon = 60 }\n\
         region goal = circle((6, 0), 0.3)\n\
         spec F[0, 50] in(goal)\n",
    )
    .unwrap();
    let path = spec.to_str().unwrap();
    let o = ergc(&["simulate", path, "--no-write", "--format", "json"]);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", String::from_utf8_lossy(&o.stderr));
    let report: Value = serde_json::from_slice(&o.stdout).expect("report is JSON");
    assert_valid(&v, &report, "auto gains");
    let g = &report["gains"];
    assert_eq!(g["source"], "auto", "{g}");
    let d = &g["design"];
    let (omega, zeta, t) = (d["omega"].as_f64().unwrap(), d["zeta"].as_f64().unwrap(), d["predicted_time"].as_f64().unwrap());
    let (kp, kd) = (g["per_axis"][0].as_f64().unwrap(), g["per_axis"][1].as_f64().unwrap());
    assert!((kp + omega * omega).abs() <= 1e-9 * omega * omega, "kp {kp}, ω {omega}");
    assert!((kd + 2.0 * zeta * omega).abs() <= 1e-9 * omega, "kd {kd}, ζ {zeta}, ω {omega}");
    assert_eq!(g["k"][0][0].as_f64(), Some(kp));
    let bang = d["bang_bang"].as_f64().unwrap();
    let distance = d["distance"].as_f64().unwrap();
    assert!((bang - 2.0 * (distance / 0.5).sqrt()).abs() < 1e-9, "{d}");
    assert!(t >= bang && t.is_finite(), "predicted {t} s, bang-bang {bang} s");
    let text = ergc(&["simulate", path, "--no-write"]);
    let text = String::from_utf8_lossy(&text.stdout);
    let line = text.lines().find(|l| l.trim_start().starts_with("gains:")).unwrap_or_else(|| panic!("no gains line:\n{text}"));
    let r = |v: f64| ergc::number::rounded(v, 3).to_string();
    for part in [format!("kp = {}", r(kp)), format!("kd = {}", r(kd)), format!("ω = {} rad/s", r(omega)), format!("predicted {} s", r(t))]
    {
        assert!(line.contains(&part), "`{part}` not in `{line}`");
    }
    assert!(line.contains("(auto: "), "{line}");
    // Not vacuous: a source the schema does not know fails it.
    let mut bad = report;
    bad["gains"]["source"] = Value::from("guessed");
    assert!(!v.is_valid(&bad), "unknown gain source accepted");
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

#[test]
fn compare_json_matches_the_compare_schema() {
    let v = schema("compare.schema.json");
    let dir = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("schema-compare");
    let _ = std::fs::remove_dir_all(&dir);
    // Both controllers (the baseline with default settings), and an unsafe ERG.
    let o = ergc(&["compare", "specs/examples/integrator_chain.stl", "--out", dir.to_str().unwrap()]);
    assert!(matches!(o.status.code(), Some(0 | 3)), "{}", String::from_utf8_lossy(&o.stderr));
    let good: Value = serde_json::from_slice(&std::fs::read(dir.join("compare.json")).unwrap()).expect("compare.json is JSON");
    assert_valid(&v, &good, "compare.json");
    assert_eq!(good["runs"].as_array().unwrap().len(), 2);
    // Not vacuous: a null robustness, an unknown controller and a report without its verdict fail.
    let mut bad = good.clone();
    bad["runs"][0]["robustness"] = Value::Null;
    assert!(!v.is_valid(&bad), "null robustness accepted");
    let mut bad = good.clone();
    bad["runs"][1]["controller"] = Value::from("mpc");
    assert!(!v.is_valid(&bad), "unknown controller accepted");
    let mut bad = good;
    bad["runs"][0]["report"].as_object_mut().unwrap().remove("verdict");
    assert!(!v.is_valid(&bad), "a report without a verdict accepted");
}

#[test]
fn monitor_json_matches_the_monitor_schema() {
    let v = schema("monitor.schema.json");
    let mut seen = 0;
    for (spec, trace) in [
        ("specs/examples/monitor_only.stl", "specs/traces/monitor_only.csv"),
        ("specs/examples/monitor_speed_limit.stl", "specs/traces/patrol_log.csv"),
    ] {
        for extra in [&[][..], &["--signal"][..]] {
            let mut args = vec!["monitor", spec, "--trace", trace, "--format", "json"];
            args.extend_from_slice(extra);
            let o = ergc(&args);
            assert!(matches!(o.status.code(), Some(0 | 3)), "{spec}: {}", String::from_utf8_lossy(&o.stderr));
            let out: Value = serde_json::from_slice(&o.stdout).expect("one JSON object");
            assert_valid(&v, &out, spec);
            assert_eq!(out.get("signal").is_some(), !extra.is_empty());
            seen += 1;
        }
    }
    assert_eq!(seen, 4);
    let o = ergc(&["monitor", "specs/examples/monitor_only.stl", "--trace", "specs/traces/monitor_only.csv", "--format", "json"]);
    let mut bad: Value = serde_json::from_slice(&o.stdout).unwrap();
    bad["robustness"] = Value::Null;
    assert!(!v.is_valid(&bad), "null robustness accepted");
}

#[test]
fn follow_lines_match_the_follow_schema_and_the_offline_signal() {
    use std::io::Write;
    let v = schema("monitor-follow.schema.json");
    let trace = std::fs::read(concat!(env!("CARGO_MANIFEST_DIR"), "/../../specs/traces/monitor_only.csv")).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_ergc"))
        .args(["monitor", "specs/examples/monitor_only.stl", "--follow"])
        .current_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../.."))
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("run ergc");
    child.stdin.take().unwrap().write_all(&trace).unwrap();
    let o = child.wait_with_output().unwrap();
    let offline =
        ergc(&["monitor", "specs/examples/monitor_only.stl", "--trace", "specs/traces/monitor_only.csv", "--format", "json", "--signal"]);
    assert_eq!(o.status.code(), offline.status.code());
    let offline: Value = serde_json::from_slice(&offline.stdout).unwrap();
    let lines: Vec<Value> = String::from_utf8(o.stdout).unwrap().lines().map(|l| serde_json::from_str(l).expect("a JSON line")).collect();
    assert_eq!(lines.len(), offline["signal"]["t"].as_array().unwrap().len());
    for (k, line) in lines.iter().enumerate() {
        assert_valid(&v, line, "follow line");
        assert_eq!(line["sample"], k);
        assert_eq!(line["t"], offline["signal"]["t"][k]);
        assert_eq!(line["robustness"], offline["signal"]["robustness"][k]);
        assert_eq!(line["satisfied"], offline["signal"]["satisfied"][k]);
    }
    let mut bad = lines[0].clone();
    bad["extra"] = Value::Bool(true);
    assert!(!v.is_valid(&bad), "unknown field accepted");
}

/// `ergc compile --emit json` holds no `null` where a number belongs: an unbounded `h_max` is
/// `"inf"`, and the only nulls are absent optional values.
#[test]
fn compiled_programs_hold_no_null_numbers() {
    fn nulls(v: &Value, path: &str, out: &mut Vec<String>) {
        match v {
            Value::Null => out.push(path.to_string()),
            Value::Array(a) => a.iter().enumerate().for_each(|(i, x)| nulls(x, &format!("{path}[{i}]"), out)),
            Value::Object(o) => o.iter().for_each(|(k, x)| nulls(x, &format!("{path}.{k}"), out)),
            _ => {}
        }
    }
    let mut saw_inf = false;
    for spec in [
        "specs/paper/double_integrator.stl",
        "specs/paper/quadrotor.stl",
        "specs/examples/integrator_chain.stl",
        "specs/examples/linear_gain.stl",
        // `G out(rock)`: h = sd_rock is unbounded above.
        "specs/errors/W0301-out-in-task.stl",
    ] {
        let o = ergc(&["compile", spec, "--emit", "json"]);
        assert_eq!(o.status.code(), Some(0), "{spec}: {}", String::from_utf8_lossy(&o.stderr));
        let text = String::from_utf8_lossy(&o.stdout);
        saw_inf |= text.contains(r#""h_max": "inf""#);
        let mut found = vec![];
        nulls(&serde_json::from_str(&text).unwrap(), "", &mut found);
        // Absent optional values only: an input bound that is not set, a baseline not compiled.
        found.retain(|p| !(p.ends_with(".u_max") || p.ends_with(".hocbf")));
        assert!(found.is_empty(), "{spec}: null at {found:?}");
    }
    assert!(saw_inf, "no spec has an unbounded h_max: the test checks nothing about it");
}
