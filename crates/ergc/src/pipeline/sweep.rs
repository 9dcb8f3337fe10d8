//! The sweep engine: a mission over a grid of its `param` values (and, for the HOCBF, of its
//! class-K gains), in parallel, one [`Row`] per run in a fixed order.
//!
//! Order: grid points with the first parameter outermost; at each point the ERG run, then the
//! HOCBF runs with α₁ outer and α₂ inner over [`Grid::alphas`]. A shard `i/N` runs the i-th of
//! N contiguous slices of that list ([`shard_range`]), so the shards' rows concatenate to the
//! whole sweep. Rows depend only on the inputs (no timing), so they are the same whatever the
//! thread count. Each run is [`super::load`] at the point's values then [`super::simulate`]:
//! the very run `ergc simulate --param …` makes (the rigid body for a quadrotor).

use rayon::prelude::*;

use super::{load, simulate, LoadOptions};
use crate::check::typed::Controller;
use crate::check::Mission;
use crate::diagnostics::{Code, Severity};
use crate::report::summary::Summary;
pub use crate::report::sweep::{shard_range, Job, Row, Status, Sweep};
use crate::sim::trace::EventKind;
use crate::span::FileId;

/// One swept parameter and its values.
#[derive(Clone, Debug, PartialEq)]
pub struct ParamGrid {
    /// The `param`'s name.
    pub name: String,
    /// Its values, in sweep order.
    pub values: Vec<f64>,
}

/// The most values one [`ParamGrid::linspace`] makes.
pub const MAX_STEPS: usize = 100_000;

impl ParamGrid {
    /// `steps` evenly spaced values from `lo` to `hi`, ends included:
    /// `v_i = lo + (hi − lo)·i/(steps − 1)` (`lo` alone when `steps = 1`). Errs unless `lo`,
    /// `hi` are finite and 1 ≤ `steps` ≤ [`MAX_STEPS`].
    pub fn linspace(name: &str, lo: f64, hi: f64, steps: usize) -> Result<ParamGrid, String> {
        if !(lo.is_finite() && hi.is_finite()) {
            return Err("LO and HI must be finite".into());
        }
        if steps == 0 || steps > MAX_STEPS {
            return Err(format!("STEPS must be between 1 and {MAX_STEPS}"));
        }
        // `hi − lo` overflows for ends of opposite sign beyond f64::MAX / 2; the weighted form
        // lo·(1 − s) + hi·s cannot (each term is at most max(|lo|, |hi|)).
        let at = |i: usize| {
            let s = i as f64 / (steps - 1) as f64;
            let v = lo + (hi - lo) * s;
            if v.is_finite() {
                v
            } else {
                lo * (1.0 - s) + hi * s
            }
        };
        let values = if steps == 1 { vec![lo] } else { (0..steps).map(at).collect() };
        Ok(ParamGrid { name: name.to_string(), values })
    }

    /// The given values, in order. Errs when there is none or one is not finite.
    pub fn list(name: &str, values: Vec<f64>) -> Result<ParamGrid, String> {
        if values.is_empty() {
            return Err(format!("no values for `{name}`"));
        }
        if let Some(v) = values.iter().find(|v| !v.is_finite()) {
            return Err(format!("`{v}` is not finite"));
        }
        Ok(ParamGrid { name: name.to_string(), values })
    }
}

/// Which controllers a sweep runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ControllerSet {
    /// The ERG only.
    Erg,
    /// The HOCBF only.
    Hocbf,
    /// Both.
    Both,
}

impl ControllerSet {
    /// Every set, by name: each controller's [`Controller::name`], then `both`.
    pub const NAMES: [&'static str; 3] = ["erg", "hocbf", "both"];
}

/// `erg`, `hocbf` (through [`Controller`]'s parser) or `both`; any other word is an error.
impl std::str::FromStr for ControllerSet {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        match s.parse::<Controller>() {
            Ok(Controller::Erg) => Ok(ControllerSet::Erg),
            Ok(Controller::Hocbf) => Ok(ControllerSet::Hocbf),
            Err(_) if s == "both" => Ok(ControllerSet::Both),
            Err(_) => Err(format!("`{s}` is not a controller set (expected `erg`, `hocbf` or `both`)")),
        }
    }
}

/// What to sweep.
#[derive(Clone, Debug, PartialEq)]
pub struct Grid {
    /// The swept params (a grid, first outermost).
    pub params: Vec<ParamGrid>,
    /// The controllers run at each point.
    pub controllers: ControllerSet,
    /// HOCBF gains to try: every (α₁, α₂) pair of the list (`None`: the file's or the defaults).
    pub alphas: Option<Vec<f64>>,
}

impl Grid {
    /// The grid points, first parameter outermost.
    pub fn points(&self) -> Vec<Vec<f64>> {
        let mut points = vec![vec![]];
        for p in &self.params {
            let mut next = Vec::with_capacity(points.len() * p.values.len());
            for pt in &points {
                for v in &p.values {
                    let mut q: Vec<f64> = pt.clone();
                    q.push(*v);
                    next.push(q);
                }
            }
            points = next;
        }
        points
    }

    /// Every run, in sweep order (see the module documentation).
    pub fn jobs(&self) -> Vec<Job> {
        let mut jobs = Vec::new();
        for (point, values) in self.points().into_iter().enumerate() {
            if self.controllers != ControllerSet::Hocbf {
                jobs.push(Job { point, values: values.clone(), controller: Controller::Erg, alphas: None });
            }
            if self.controllers != ControllerSet::Erg {
                match &self.alphas {
                    Some(grid) => {
                        for a1 in grid {
                            for a2 in grid {
                                jobs.push(Job { point, values: values.clone(), controller: Controller::Hocbf, alphas: Some((*a1, *a2)) });
                            }
                        }
                    }
                    None => jobs.push(Job { point, values: values.clone(), controller: Controller::Hocbf, alphas: None }),
                }
            }
        }
        jobs
    }
}

/// How to run a sweep.
#[derive(Clone, Debug, Default)]
pub struct SweepOptions {
    /// The mission's name (the diagnostics' and the reports').
    pub name: String,
    /// Run only slice i of N (see [`shard_range`]).
    pub shard: Option<(usize, usize)>,
    /// Worker threads (`None`: rayon's global pool, all cores).
    pub threads: Option<usize>,
}

/// Why a sweep did not run.
#[derive(Clone, Debug, PartialEq)]
pub enum SweepError {
    /// A swept name is not a `param` of the mission.
    UnknownParam {
        /// The name.
        name: String,
        /// The mission's params.
        params: Vec<String>,
    },
    /// The same name swept twice: the later values would replace the earlier ones in every
    /// run, and the CSV would label rows with values that were not used.
    RepeatedParam {
        /// The name.
        name: String,
    },
    /// More runs than [`crate::limits::MAX_SWEEP_RUNS`] (the count; `None`: beyond `u64`).
    TooManyRuns(Option<u64>),
    /// More worker threads asked for than [`crate::limits::MAX_JOBS`].
    TooManyJobs(usize),
    /// A shard `i/N` without `i < N`.
    Shard((usize, usize)),
    /// The worker threads could not be started (why).
    Threads(String),
    /// The caller's cancellation check answered `true`.
    Cancelled,
}

impl std::fmt::Display for SweepError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            SweepError::UnknownParam { name, params } => write!(f, "`{name}` is not a `param` (params: {})", params.join(", ")),
            SweepError::RepeatedParam { name } => write!(f, "`{name}` is swept twice (give all its values in one --param)"),
            SweepError::TooManyRuns(runs) => write!(
                f,
                "the grid makes {} runs; a sweep makes at most {}",
                runs.map_or("more than 2⁶⁴".to_string(), |r| r.to_string()),
                crate::limits::MAX_SWEEP_RUNS
            ),
            SweepError::TooManyJobs(n) => write!(f, "--jobs {n}: a sweep starts at most {} threads", crate::limits::MAX_JOBS),
            SweepError::Shard((i, n)) => write!(f, "shard {i}/{n}: need 0 ≤ i < N"),
            SweepError::Threads(why) => write!(f, "{why}"),
            SweepError::Cancelled => write!(f, "the sweep was cancelled"),
        }
    }
}

impl SweepError {
    /// The error as a coded diagnostic: E0216 for a name that is no `param` (as for
    /// `simulate --param`), E0415 for the rest.
    pub fn diagnostic(&self) -> crate::diagnostics::Diagnostic {
        use crate::diagnostics::{Code, Diagnostic};
        match self {
            SweepError::UnknownParam { name, params } => {
                let d = Diagnostic::error(Code::E0216, format!("`--param {name}=…` names no param of the file"));
                if params.is_empty() {
                    d.note("the file declares no `param`")
                } else {
                    d.note(format!("its params: {}", params.join(", ")))
                }
            }
            SweepError::RepeatedParam { .. } => Diagnostic::error(Code::E0415, self.to_string())
                .note("each run would use the last --param's values while the CSV labelled it with the earlier ones"),
            SweepError::TooManyRuns(_) => {
                Diagnostic::error(Code::E0415, self.to_string()).help("use fewer values, or split the grid into several sweeps")
            }
            _ => Diagnostic::error(Code::E0415, self.to_string()),
        }
    }
}

/// Checks that every swept name is a `param` of `mission` (the file checked at its own values).
///
/// Also, before anything is allocated: no name is swept twice, and the number of runs,
/// `∏ |values| × (ERG + HOCBF gain pairs)`, is at most [`crate::limits::MAX_SWEEP_RUNS`].
pub fn validate(mission: &Mission, grid: &Grid) -> Result<(), SweepError> {
    for p in &grid.params {
        if !mission.params.iter().any(|q| q.name == p.name) {
            let params = mission.params.iter().map(|q| q.name.clone()).collect();
            return Err(SweepError::UnknownParam { name: p.name.clone(), params });
        }
    }
    for (i, p) in grid.params.iter().enumerate() {
        if grid.params[..i].iter().any(|q| q.name == p.name) {
            return Err(SweepError::RepeatedParam { name: p.name.clone() });
        }
    }
    let per_point = match grid.controllers {
        ControllerSet::Erg => Some(1),
        ControllerSet::Hocbf | ControllerSet::Both => {
            let hocbf = grid.alphas.as_ref().map_or(Some(1), |a| (a.len() as u64).checked_mul(a.len() as u64));
            hocbf.and_then(|h| h.checked_add(u64::from(grid.controllers == ControllerSet::Both)))
        }
    };
    let runs = per_point.and_then(|k| crate::limits::product(grid.params.iter().map(|p| p.values.len() as u64).chain([k])));
    if runs.is_none_or(|r| r > crate::limits::MAX_SWEEP_RUNS) {
        return Err(SweepError::TooManyRuns(runs));
    }
    Ok(())
}

/// Runs the sweep of `source` (whose checked form at its own values is `mission`) over `grid`,
/// in parallel. `progress` is called once per finished run (from the worker threads);
/// `cancelled` is asked before each run starts, and once it answers `true` no further run
/// starts and the sweep returns [`SweepError::Cancelled`].
///
/// Guarantees: the rows are in sweep order whatever the thread count; each is what
/// [`super::load`] + [`super::simulate`] give at its point (no timing in it).
pub fn sweep(
    source: &str,
    mission: &Mission,
    grid: &Grid,
    options: &SweepOptions,
    progress: &(dyn Fn(&Row) + Sync),
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Result<Sweep, SweepError> {
    validate(mission, grid)?;
    if let Some(n) = options.threads.filter(|n| *n > crate::limits::MAX_JOBS) {
        return Err(SweepError::TooManyJobs(n));
    }
    if let Some((i, n)) = options.shard {
        if n == 0 || i >= n {
            return Err(SweepError::Shard((i, n)));
        }
    }
    let all = grid.jobs();
    let range = shard_range(all.len(), options.shard);
    let slice = &all[range.clone()];
    let name = if options.name.is_empty() { mission.name.clone() } else { options.name.clone() };
    let work = || -> Vec<Option<Row>> {
        slice
            .par_iter()
            .map(|job| {
                if cancelled() {
                    return None;
                }
                let row = run_job(source, &name, &grid.params, job);
                progress(&row);
                Some(row)
            })
            .collect()
    };
    let rows = match options.threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .map_err(|e| SweepError::Threads(format!("cannot start {n} threads: {e}")))?
            .install(work),
        None => work(),
    };
    let rows = rows.into_iter().collect::<Option<Vec<Row>>>().ok_or(SweepError::Cancelled)?;
    Ok(Sweep {
        params: grid.params.iter().map(|p| p.name.clone()).collect(),
        rows,
        range,
        total: all.len(),
        shard: options.shard,
        fingerprint: super::shard::fingerprint(source, grid),
    })
}

/// The file id of every run's diagnostics (only their codes are kept).
const FILE: FileId = 0;

/// One run at one grid point (no IO; safe to call from any thread).
pub fn run_job(source: &str, name: &str, params: &[ParamGrid], job: &Job) -> Row {
    let overrides: Vec<(String, f64)> = params.iter().zip(&job.values).map(|(p, v)| (p.name.clone(), *v)).collect();
    let hocbf = job.controller == Controller::Hocbf;
    let options = LoadOptions {
        name: name.to_string(),
        overrides,
        controller: hocbf.then_some(Controller::Hocbf),
        with_baseline: false,
        alphas: if hocbf { job.alphas } else { None },
    };
    let fail = |status: Status| Row { job: job.clone(), status, alphas: job.alphas, summary: None };
    let loaded = match load(FILE, source, &options) {
        Ok(l) => l,
        Err(diagnostics) => {
            // A file that checked at its own values but not here: the front end's codes, or the
            // compiler's when the front end accepted this point.
            let front_end_ok = super::front_end(FILE, source, &super::check_options(&options)).mission.is_some();
            let codes = diagnostics.iter().filter(|d| d.severity == Severity::Error).map(|d| d.code).collect();
            return fail(if front_end_ok { Status::CompileError(codes) } else { Status::CheckError(codes) });
        }
    };
    let alphas = loaded.program.hocbf.as_ref().filter(|_| hocbf).map(|h| (h.alphas[0], h.alphas.get(1).copied().unwrap_or(h.alphas[0])));
    match simulate(&loaded, job.controller) {
        Ok(run) => {
            // A run that stopped early (non-finite, diverged) ran but failed: never `ok`.
            let status = if run.trace.stopped_early {
                let mut codes: Vec<Code> = run
                    .trace
                    .events
                    .iter()
                    .filter(|e| matches!(e.kind, EventKind::NonFinite | EventKind::Diverged))
                    .map(|e| crate::report::event_code(e.kind))
                    .collect();
                codes.sort();
                Status::Failed(codes)
            } else {
                Status::Ok
            };
            Row { job: job.clone(), status, alphas, summary: Some(Summary { wall_ms: 0.0, ..run.summary }) }
        }
        Err(e) => fail(Status::RunError(e.to_string())),
    }
}

/// The best row per (grid point, controller): a success first, then the largest robustness;
/// ties keep the earlier row (the smaller α₁, then α₂).
pub fn best(rows: &[Row]) -> Vec<&Row> {
    let mut out: Vec<&Row> = Vec::new();
    for r in rows {
        let key = (r.job.point, r.job.controller);
        let score = |r: &Row| r.summary.as_ref().map(|s| (s.success(), s.robustness));
        match out.iter_mut().find(|b| (b.job.point, b.job.controller) == key) {
            Some(b) => {
                let better = match (score(r), score(b)) {
                    (Some((s1, r1)), Some((s2, r2))) => (s1 && !s2) || (s1 == s2 && r1 > r2),
                    (Some(_), None) => true,
                    _ => false,
                };
                if better {
                    *b = r;
                }
            }
            None => out.push(r),
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::ops::Range;

    #[test]
    fn controller_sets_are_read_by_name_and_nothing_else() {
        for (name, set) in ControllerSet::NAMES.iter().zip([ControllerSet::Erg, ControllerSet::Hocbf, ControllerSet::Both]) {
            assert_eq!(name.parse::<ControllerSet>(), Ok(set));
        }
        for word in ["", "all", "Both", "erg,hocbf"] {
            assert!(word.parse::<ControllerSet>().is_err(), "{word}");
        }
    }

    #[test]
    fn grids_jobs_and_shards() {
        let g = ParamGrid::linspace("gap", 0.2, 2.0, 10).unwrap();
        assert_eq!(g.values.len(), 10);
        // Ends of opposite sign beyond f64::MAX / 2: hi − lo overflows, the points do not.
        let wide = ParamGrid::linspace("a", -1.7e308, 1.7e308, 3).unwrap();
        assert_eq!(wide.values, vec![-1.7e308, 0.0, 1.7e308]);
        assert!((g.values[9] - 2.0).abs() < 1e-12 && (g.values[0] - 0.2).abs() < 1e-12);
        assert!(ParamGrid::linspace("gap", 0.0, 1.0, 0).is_err() && ParamGrid::list("gap", vec![]).is_err());
        let params = vec![ParamGrid::list("a", vec![1.0, 2.0]).unwrap(), ParamGrid::list("b", vec![5.0, 6.0, 7.0]).unwrap()];
        let grid = Grid { params, controllers: ControllerSet::Both, alphas: Some(vec![0.5, 1.0]) };
        assert_eq!(grid.points(), vec![vec![1.0, 5.0], vec![1.0, 6.0], vec![1.0, 7.0], vec![2.0, 5.0], vec![2.0, 6.0], vec![2.0, 7.0]]);
        let j = grid.jobs();
        assert_eq!(j.len(), 6 * 5);
        assert_eq!(j[1].alphas, Some((0.5, 0.5)));
        assert_eq!(j[2].alphas, Some((0.5, 1.0)));
        let ranges: Vec<Range<usize>> = (0..3).map(|i| shard_range(10, Some((i, 3)))).collect();
        assert_eq!(ranges, vec![0..3, 3..6, 6..10]);
        assert_eq!(shard_range(10, None), 0..10);
    }

    const SMALL: &str = "
plant double_integrator { dim = 2, kp = -6.0, kd = -4.0, start = (0.0, 0.0) }
simulate { dt = 0.05, horizon = 6 }
param off = 0.3
region goal = circle((2.0, off), 0.5)
spec F[2, 6] in(goal)
";

    fn small() -> Mission {
        super::super::front_end(0, SMALL, &Default::default()).mission.unwrap()
    }

    #[test]
    fn a_sweep_is_its_points_simulated_and_can_be_cancelled() {
        let mission = small();
        let grid = Grid { params: vec![ParamGrid::list("off", vec![0.0, 0.6]).unwrap()], controllers: ControllerSet::Both, alphas: None };
        let count = std::sync::atomic::AtomicUsize::new(0);
        let progress = |_: &Row| {
            count.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        };
        let all = sweep(SMALL, &mission, &grid, &SweepOptions::default(), &progress, &|| false).unwrap();
        assert_eq!((all.rows.len(), all.total, count.into_inner()), (4, 4, 4));
        assert!(all.rows.iter().all(|r| r.status == Status::Ok), "{:?}", all.rows);
        assert_eq!(all.rows[1].summary.as_ref().unwrap().controller, Controller::Hocbf);
        // The ERG row at off = 0.6 is the run of `load` at that value.
        let loaded = load(0, SMALL, &LoadOptions { overrides: vec![("off".into(), 0.6)], ..Default::default() }).unwrap();
        let run = simulate(&loaded, Controller::Erg).unwrap();
        assert_eq!(all.rows[2].summary, Some(run.summary.without_timing()));
        // A shard, and a cancelled sweep.
        let shard = sweep(SMALL, &mission, &grid, &SweepOptions { shard: Some((1, 2)), ..Default::default() }, &|_| {}, &|| false).unwrap();
        assert_eq!(shard.rows, all.rows[2..]);
        let cancelled = sweep(SMALL, &mission, &grid, &SweepOptions::default(), &|_| {}, &|| true);
        assert_eq!(cancelled.unwrap_err(), SweepError::Cancelled);
        let bad = Grid { params: vec![ParamGrid::list("nope", vec![1.0]).unwrap()], ..grid };
        assert!(matches!(sweep(SMALL, &mission, &bad, &SweepOptions::default(), &|_| {}, &|| false), Err(SweepError::UnknownParam { .. })));
    }
}
