//! Sweeps that scale out, through the real binary: `--shard auto` from Slurm's array variables
//! (0- and 1-based arrays), and `ergc sweep merge` — byte-identical to one machine's sweep.csv,
//! refusing missing, repeated, foreign and cut shards with coded diagnostics (snapshotted).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};
mod common;

use common::{ergc, status, stderr};

const SMALL: &str = "
plant double_integrator { dim = 2, kp = -6.0, kd = -4.0, start = (0.0, 0.0) }
simulate { dt = 0.05, horizon = 6 }
param off = 0.3
region goal = circle((2.0, off), 0.5)
spec F[2, 6] in(goal)
";

fn root() -> PathBuf {
    Path::new(env!("CARGO_TARGET_TMPDIR")).join("sweep_shards")
}

/// A fresh directory `name` under [`root`].
fn dir(name: &str) -> PathBuf {
    let d = root().join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(root()).unwrap();
    d
}

fn mission(name: &str, text: &str) -> String {
    std::fs::create_dir_all(root()).unwrap();
    let p = root().join(name);
    std::fs::write(&p, text).unwrap();
    p.to_string_lossy().into_owned()
}

/// `ergc sweep FILE --param off=… EXTRA --out DIR` with extra environment variables.
fn sweep(file: &str, out: &Path, extra: &[&str], env: &[(&str, &str)]) -> Output {
    let mut c = Command::new(env!("CARGO_BIN_EXE_ergc"));
    c.args(["sweep", file, "--param", "off=0.0,0.3,0.6", "--alpha-grid", "1,2", "--out", out.to_str().unwrap()]).args(extra);
    for var in ["SLURM_ARRAY_TASK_ID", "SLURM_ARRAY_TASK_MIN", "SLURM_ARRAY_TASK_MAX", "SLURM_ARRAY_TASK_COUNT"] {
        c.env_remove(var);
    }
    c.envs(env.iter().copied()).env("NO_COLOR", "1");
    let o = c.output().expect("run ergc");
    assert_eq!(status(&o), 0, "{}", stderr(&o));
    o
}

fn read(d: &Path) -> String {
    std::fs::read_to_string(d.join("sweep.csv")).unwrap()
}

fn merge(dirs: &[&Path], out: &Path) -> Output {
    let mut args: Vec<String> = vec!["sweep".into(), "merge".into()];
    args.extend(dirs.iter().map(|d| d.to_string_lossy().into_owned()));
    args.extend(["--out".into(), out.to_string_lossy().into_owned(), "--force".into()]);
    ergc(&args.iter().map(String::as_str).collect::<Vec<_>>())
}

#[test]
fn slurm_arrays_zero_and_one_based_merge_to_the_single_run() {
    let file = mission("slurm.stl", SMALL);
    let whole = dir("whole");
    sweep(&file, &whole, &[], &[]);
    let expected = read(&whole);
    for (base, name) in [(0usize, "zero"), (1, "one")] {
        let (min, max) = (base.to_string(), (base + 3).to_string());
        let dirs: Vec<PathBuf> = (base..base + 4)
            .map(|task| {
                let d = dir(&format!("{name}_{task}"));
                let id = task.to_string();
                let env = [
                    ("SLURM_ARRAY_TASK_ID", id.as_str()),
                    ("SLURM_ARRAY_TASK_MIN", &min),
                    ("SLURM_ARRAY_TASK_MAX", &max),
                    ("SLURM_ARRAY_TASK_COUNT", "4"),
                ];
                sweep(&file, &d, &["--shard", "auto"], &env);
                d
            })
            .collect();
        assert!(read(&dirs[0]).starts_with("# ergc sweep shard 0/4, runs 0..3 of 15, grid "), "{}", read(&dirs[0]));
        let out = dir(&format!("{name}_merged"));
        let refs: Vec<&Path> = dirs.iter().rev().map(PathBuf::as_path).collect();
        let o = merge(&refs, &out);
        assert_eq!(status(&o), 0, "{}", stderr(&o));
        assert_eq!(read(&out).as_bytes(), expected.as_bytes(), "{name}-based array");
    }
    // Outside an array task, `--shard auto` is E0705 (exit 2).
    let o = ergc(&["sweep", &file, "--param", "off=0", "--shard", "auto", "--out", dir("no_slurm").to_str().unwrap()]);
    assert!(status(&o) == 2 && stderr(&o).contains("E0705"), "{}", stderr(&o));
}

#[test]
fn merge_refuses_missing_repeated_foreign_and_cut_shards() {
    let file = mission("refuse.stl", SMALL);
    let shards: Vec<PathBuf> = (0..3)
        .map(|i| {
            let d = dir(&format!("s{i}"));
            sweep(&file, &d, &["--shard", &format!("{i}/3")], &[]);
            d
        })
        .collect();
    let other_file = mission("refuse_other.stl", &SMALL.replace("0.5)", "0.6)"));
    let other = dir("other2");
    sweep(&other_file, &other, &["--shard", "2/3"], &[]);
    let cut = dir("cut2");
    std::fs::create_dir_all(&cut).unwrap();
    let text = read(&shards[2]);
    std::fs::write(cut.join("sweep.csv"), &text[..text.trim_end().rfind('\n').unwrap() + 1]).unwrap();
    // Cut mid-row, and a row whose first value was edited to one that is no grid point.
    let mid = dir("cut_mid_row");
    std::fs::create_dir_all(&mid).unwrap();
    std::fs::write(mid.join("sweep.csv"), &text[..text.trim_end().len() - 3]).unwrap();
    let edited = dir("edited_row");
    std::fs::create_dir_all(&edited).unwrap();
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let comma = lines[2].find(',').unwrap();
    lines[2] = format!("0.99{}", &lines[2][comma..]);
    std::fs::write(edited.join("sweep.csv"), lines.join("\n") + "\n").unwrap();
    let whole = dir("whole_unsharded");
    sweep(&file, &whole, &[], &[]);

    let prefix = root().to_string_lossy().into_owned();
    let mut report = String::new();
    for (case, dirs) in [
        ("missing", vec![&shards[0], &shards[2]]),
        ("repeated", vec![&shards[0], &shards[1], &shards[1], &shards[2]]),
        ("foreign", vec![&shards[0], &shards[1], &other]),
        ("cut", vec![&shards[0], &shards[1], &cut]),
        ("cut mid-row", vec![&shards[0], &shards[1], &mid]),
        ("edited", vec![&shards[0], &shards[1], &edited]),
        ("unsharded", vec![&whole]),
    ] {
        let refs: Vec<&Path> = dirs.iter().map(|d| d.as_path()).collect();
        let o = merge(&refs, &dir(&format!("out_{case}")));
        assert_eq!(status(&o), 1, "{case}: {}", stderr(&o));
        report.push_str(&format!("== {case}\n{}\n", stderr(&o).replace(&prefix, "<dir>")));
    }
    // The fingerprints depend on the file's path-free text only; mask them for a stable snapshot.
    let mask = |report: &str, word: &str, token: &str| -> String {
        report
            .split(word)
            .enumerate()
            .map(|(i, part)| match part.get(..16) {
                Some(fp) if i > 0 && fp.bytes().all(|b| b.is_ascii_hexdigit()) => format!("{word}{token}{}", &part[16..]),
                _ if i > 0 => format!("{word}{part}"),
                _ => part.to_string(),
            })
            .collect()
    };
    let masked = mask(&mask(&report, "grid ", "<fp>"), "rows ", "<digest>");
    insta::assert_snapshot!("merge_refusals", masked);
}
