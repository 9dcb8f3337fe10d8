//! A sweep's results as data — its runs ([`Job`]), rows ([`Row`], [`Status`]) and the
//! finished [`Sweep`] with its shard line — and the terminal table of `ergc sweep` (its CSV is
//! `crate::report::csv::sweep_csv`). `pipeline::sweep` runs the grid and fills them; the
//! types live here so that the report reads them without depending on the pipeline
//! (docs/ARCHITECTURE.md#module-layering).

use std::ops::Range;

use crate::check::typed::Controller;
use crate::diagnostics::Code;
use crate::number::{fixed, round, Plain};
use crate::report::summary::Summary;

/// The start of a shard's first line.
pub const SHARD_PREFIX: &str = "# ergc sweep shard ";

/// One run of the sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct Job {
    /// The grid point's index.
    pub point: usize,
    /// The params' values at it, in the grid's params order (`pipeline::Grid::params`).
    pub values: Vec<f64>,
    /// The controller.
    pub controller: Controller,
    /// The HOCBF gains asked for.
    pub alphas: Option<(f64, f64)>,
}

/// The runs `lo..hi` of shard `i` of `n` among `total`: `lo = ⌊i·total/n⌋`, `hi = ⌊(i+1)·total/n⌋`
/// (every run once over the shards, in order); the whole list without a shard.
pub fn shard_range(total: usize, shard: Option<(usize, usize)>) -> Range<usize> {
    match shard {
        Some((i, n)) if n > 0 && i < n => (i * total / n)..((i + 1) * total / n),
        Some(_) => 0..0,
        None => 0..total,
    }
}

/// 64-bit FNV-1a, for the sweep's fingerprint and its rows' digest.
pub(crate) struct Fnv(pub(crate) u64);

impl Fnv {
    pub(crate) fn new() -> Fnv {
        Fnv(0xcbf2_9ce4_8422_2325)
    }
    pub(crate) fn write(&mut self, bytes: &[u8]) {
        for b in bytes {
            self.0 ^= u64::from(*b);
            self.0 = self.0.wrapping_mul(0x0100_0000_01b3);
        }
    }
}

/// The digest of a shard's rows (the text after its column header): 64-bit FNV-1a, 16 hex
/// digits. A row edited after the sweep wrote it (a `gap` of 0.99 that is no grid value), or a
/// shard cut mid-row, no longer matches; like the fingerprint it guards against mistakes, not
/// forgery.
pub fn rows_digest(rows: &str) -> String {
    let mut h = Fnv::new();
    h.write(b"ergc-sweep-rows-1\0");
    h.write(rows.as_bytes());
    format!("{:016x}", h.0)
}

/// The first line of shard `i/n`'s `sweep.csv` (without the line end); `rows` is the text of
/// its rows.
pub fn shard_line(shard: (usize, usize), total: usize, fingerprint: &str, rows: &str) -> String {
    let r = shard_range(total, Some(shard));
    format!("{SHARD_PREFIX}{}/{}, runs {}..{} of {total}, grid {fingerprint}, rows {}", shard.0, shard.1, r.start, r.end, rows_digest(rows))
}

/// Why a run of the sweep has no summary.
#[derive(Clone, Debug, PartialEq)]
pub enum Status {
    /// It ran to its horizon.
    Ok,
    /// It ran but stopped early: a non-finite number or a diverged state (the event codes).
    Failed(Vec<Code>),
    /// The file did not check at this point (the error codes).
    CheckError(Vec<Code>),
    /// It did not compile at this point (the error codes).
    CompileError(Vec<Code>),
    /// The run failed (why).
    RunError(String),
}

impl std::fmt::Display for Status {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let codes = |codes: &[Code]| codes.iter().map(|c| c.as_str()).collect::<Vec<_>>().join(" ");
        match self {
            Status::Ok => write!(f, "ok"),
            Status::CheckError(c) => write!(f, "check_error {}", codes(c)),
            Status::CompileError(c) => write!(f, "compile_error {}", codes(c)),
            Status::RunError(why) => write!(f, "run_error {why}"),
            Status::Failed(c) => write!(f, "failed {}", codes(c)),
        }
    }
}

/// One run's result: a row of `sweep.csv`.
#[derive(Clone, Debug, PartialEq)]
pub struct Row {
    /// The run.
    pub job: Job,
    /// Whether it ran.
    pub status: Status,
    /// The HOCBF gains it ran with (α₁, α₂ — α₁ twice for a first-order chain).
    pub alphas: Option<(f64, f64)>,
    /// Its summary, when it ran (`wall_ms` is set to 0 so that rows do not depend on timing).
    pub summary: Option<Summary>,
}

impl Row {
    /// Safe and satisfied.
    pub fn success(&self) -> bool {
        self.summary.as_ref().is_some_and(Summary::success)
    }
}

/// A finished sweep (or shard of one).
#[derive(Clone, Debug)]
pub struct Sweep {
    /// The swept params' names (the first columns of `sweep.csv`).
    pub params: Vec<String>,
    /// The rows of [`Sweep::range`], in sweep order.
    pub rows: Vec<Row>,
    /// Which runs of the whole sweep these are.
    pub range: Range<usize>,
    /// Runs in the whole sweep.
    pub total: usize,
    /// The shard `i/N` these rows are, when sharded (`sweep.csv` then starts with
    /// [`shard_line`]).
    pub shard: Option<(usize, usize)>,
    /// The sweep's fingerprint (`pipeline::shard::fingerprint`).
    pub fingerprint: String,
}

impl Sweep {
    /// The first line of a shard's `sweep.csv` ([`shard_line`]), `None` for a
    /// whole sweep.
    pub fn shard_line(&self, rows: &str) -> Option<String> {
        self.shard.map(|s| shard_line(s, self.total, &self.fingerprint, rows))
    }
}

/// The best run per grid point and controller (`crate::pipeline::sweep::best`): the params'
/// values (rounded to 4 decimals), the HOCBF gains, success, robustness and clearance (3
/// decimals), t_a (2), Δ < 0 samples and QP failures; a run that did not happen shows its status.
pub fn best_table(params: &[String], best: &[&Row]) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    for p in params {
        let _ = write!(s, "{p:>8} ");
    }
    let _ = writeln!(
        s,
        "{:<6} {:>11} {:>7} {:>10} {:>7} {:>9} {:>6} {:>7}",
        "ctrl", "best α1,α2", "success", "robustness", "t_a", "min clear", "Δ<0", "QP fail"
    );
    for r in best {
        for v in &r.job.values {
            let _ = write!(s, "{:>8} ", Plain(round(*v, 4)));
        }
        let alphas = r
            .alphas
            .filter(|_| r.job.controller == Controller::Hocbf)
            .map_or("-".to_string(), |(a, b)| format!("{},{}", Plain(a), Plain(b)));
        match &r.summary {
            Some(o) => {
                let _ = writeln!(
                    s,
                    "{:<6} {:>11} {:>7} {:>10} {:>7} {:>9} {:>6} {:>7}",
                    r.job.controller.name(),
                    alphas,
                    if o.success() { "yes" } else { "NO" },
                    fixed(o.robustness, 3),
                    o.t_a.map_or("never".into(), |t| fixed(t, 2).to_string()),
                    fixed(o.min_clearance, 3),
                    o.dsm_negative_samples,
                    format!("{}/{}", o.qp_infeasible, o.qp_solver_trouble)
                );
            }
            None => {
                let _ = writeln!(s, "{:<6} {:>11} {}", r.job.controller.name(), alphas, r.status);
            }
        }
    }
    s
}
