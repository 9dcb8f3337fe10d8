//! `ergc compare`, `ergc simulate --controller hocbf` and `ergc sweep` through the real binary:
//! the paper mission's comparison table (snapshot, wall time masked), the files each command
//! writes, and the sweep's deterministic order under threads and shards.

use std::path::{Path, PathBuf};
mod common;

use common::{ergc, status, stdout};

/// A fresh, empty directory under the target's temporary directory.
fn fresh_dir(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("compare").join(name);
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.parent().unwrap()).unwrap();
    dir
}

/// The path of [`fresh_dir`]'s directory `name`, as text (without emptying it).
fn fresh_dir_path(name: &str) -> String {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join("compare").join(name).to_string_lossy().into_owned()
}

/// The table with its last column (wall time, machine-dependent) masked.
fn mask_wall_time(table: &str) -> String {
    table
        .lines()
        .map(|l| {
            let first = l.split_whitespace().next().unwrap_or("");
            if ["erg", "hocbf"].contains(&first) && !l.starts_with(' ') {
                let cut = l.trim_end().rfind(' ').unwrap_or(l.len());
                format!("{} <ms>", &l[..cut].trim_end())
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n")
}

/// The paper mission (specs/paper/double_integrator.stl, no `hocbf` block: the baseline runs at
/// α₁ = α₂ = 1 with the plant's (absent) input bound). Numbers are rounded to 3 decimals by the
/// table itself.
#[test]
fn paper_mission_compare_table() {
    let dir = fresh_dir("paper");
    let out = ergc(&["compare", "specs/paper/double_integrator.stl", "--out", dir.to_str().unwrap()]);
    let code = status(&out);
    assert!(code == 0 || code == 3, "{}", String::from_utf8_lossy(&out.stderr));
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("has no `hocbf` block"), "{stderr}");
    insta::assert_snapshot!(mask_wall_time(&stdout(&out)));
    // compare.json: both runs, in order, with their settings and full reports.
    let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("compare.json")).unwrap()).unwrap();
    let runs = json["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2);
    assert_eq!(runs[0]["controller"], "erg");
    assert_eq!(runs[1]["controller"], "hocbf");
    assert_eq!(runs[1]["settings"]["alphas"], serde_json::json!([1.0, 1.0]));
    assert!(runs[1]["min_dsm"].is_null(), "the HOCBF has no governor and no Δ");
    assert_eq!(runs[0]["report"]["controller"], "erg");
    // One trajectory plot with both agents.
    let svg = std::fs::read_to_string(dir.join("trajectory.svg")).unwrap();
    assert!(svg.contains("erg agent y") && svg.contains("hocbf agent y") && svg.contains("erg governor g"));
    // The exit status says whether every run succeeded.
    let all_ok = runs.iter().all(|r| r["safe"] == true && r["satisfied"] == true);
    assert_eq!(code == 0, all_ok);
    // Existing outputs are not overwritten without --force.
    let again = ergc(&["compare", "specs/paper/double_integrator.stl", "--out", dir.to_str().unwrap()]);
    assert_eq!(status(&again), 1, "{}", String::from_utf8_lossy(&again.stderr));
}

/// A small scene: one ball in the way, a reach task, 12 s.
const SMALL: &str = "
plant double_integrator { dim = 2, kp = -6.0, kd = -4.0, start = (0.0, 0.0), u_max = umax }
governor { alpha = 1.0, u_max = 3.0 }
hocbf { alpha1 = 1.0, alpha2 = 2.0 }
simulate { dt = 0.01, horizon = 12 }
param off = 0.3
param umax = 3.0
region goal = circle((5.0, off), 0.5)
region arena = circle((2.5, 0.0), 6.0)
obstacle rock = circle((2.5, 0.0), 0.8)
spec F[4, 12] in(goal) & G[0, 12] in(arena)
";

fn small_file(name: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join("compare");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, SMALL).unwrap();
    path
}

#[test]
fn simulate_with_controller_hocbf() {
    let file = small_file("small_sim.stl");
    let dir = fresh_dir("sim_hocbf");
    let out = ergc(&["simulate", file.to_str().unwrap(), "--controller", "hocbf", "--out", dir.to_str().unwrap()]);
    let code = status(&out);
    assert!(code == 0 || code == 3, "{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("report.json")).unwrap()).unwrap();
    assert_eq!(report["controller"], "hocbf");
    assert!(dir.join("trace.csv").exists() && dir.join("trajectory.svg").exists());
    assert!(!dir.join("dsm.svg").exists(), "no governor, no Δ plot");
    // A plant the baseline does not support: E0413, exit 1.
    let quad = ergc(&["simulate", "specs/paper/quadrotor.stl", "--controller", "hocbf", "--no-write"]);
    assert_eq!(status(&quad), 1);
    assert!(String::from_utf8_lossy(&quad.stderr).contains("E0413"));
}

#[test]
fn sweep_is_deterministic_and_shards_concatenate() {
    let file = small_file("small_sweep.stl");
    let f = file.to_str().unwrap();
    let run = |name: &str, extra: &[&str]| -> String {
        let dir = fresh_dir(name);
        let mut args = vec!["sweep", f, "--param", "off=0.0,0.6", "--alpha-grid", "1,4", "--out", dir.to_str().unwrap()];
        args.extend_from_slice(extra);
        let out = ergc(&args);
        assert_eq!(status(&out), 0, "{}", String::from_utf8_lossy(&out.stderr));
        assert!(dir.join("sweep.svg").exists());
        std::fs::read_to_string(dir.join("sweep.csv")).unwrap()
    };
    let one = run("sweep_j1", &["--jobs", "1"]);
    let two = run("sweep_j2", &["--jobs", "2"]);
    assert_eq!(one, two, "the CSV does not depend on the thread count");
    // 2 grid points × (1 ERG + 4 HOCBF gain pairs) rows, after the header, in the documented order.
    let lines: Vec<&str> = one.lines().collect();
    assert_eq!(lines.len(), 1 + 2 * 5, "{one}");
    assert!(lines[0].starts_with("off,controller,alpha1,alpha2,status,"), "{}", lines[0]);
    let width = lines[0].split(',').count();
    assert!(lines.iter().all(|l| l.split(',').count() == width), "{one}");
    let cols = |l: &str| l.split(',').take(5).map(str::to_string).collect::<Vec<_>>();
    assert_eq!(cols(lines[1]), ["0", "erg", "", "", "ok"]);
    assert_eq!(cols(lines[2]), ["0", "hocbf", "1", "1", "ok"]);
    assert_eq!(cols(lines[3]), ["0", "hocbf", "1", "4", "ok"]);
    assert_eq!(cols(lines[6]), ["0.6", "erg", "", "", "ok"]);
    // Each shard's CSV is its shard line, the header and its rows; merged, they are the sweep's.
    let shards: Vec<String> = (0..3).map(|i| run(&format!("sweep_s{i}"), &["--shard", &format!("{i}/3")])).collect();
    let rows: String = shards.iter().map(|s| s.split_inclusive('\n').skip(2).collect::<String>()).collect();
    assert_eq!(format!("{}{rows}", lines[0].to_string() + "\n"), one, "the shards' rows concatenate to the full sweep");
    let merged = fresh_dir("sweep_merged");
    let dirs: Vec<String> = (0..3).rev().map(|i| fresh_dir_path(&format!("sweep_s{i}"))).collect();
    let mut args = vec!["sweep", "merge"];
    args.extend(dirs.iter().map(String::as_str));
    args.extend(["--out", merged.to_str().unwrap()]);
    let out = ergc(&args);
    assert_eq!(status(&out), 0, "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(std::fs::read_to_string(merged.join("sweep.csv")).unwrap(), one, "`ergc sweep merge` writes the full sweep");
    // A swept name that is not a param: exit 2 with the list of params.
    let bad = ergc(&["sweep", f, "--param", "nope=1,2", "--out", fresh_dir("sweep_bad").to_str().unwrap()]);
    assert_eq!(status(&bad), 2);
    assert!(String::from_utf8_lossy(&bad.stderr).contains("off"));
}
