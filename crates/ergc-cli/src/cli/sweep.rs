//! `ergc sweep`: a mission over a grid of its `param` values ([`ergc::pipeline::sweep`]), with a
//! progress bar, `sweep.csv` and `sweep.svg`. Order, sharding and determinism are the library's.

use std::io::IsTerminal;
use std::path::Path;
use std::process::ExitCode;

use ergc::pipeline::sweep::{best, SweepError};
use ergc::pipeline::{self, ControllerSet, Grid, ParamGrid, SweepOptions};
use ergc::report::csv::sweep_csv;
use ergc::report::sweep::best_table;

use super::args::{Destination, ShardArg};
use super::output::{default_dir, OutputSet};
use super::session::Session;

/// `--controller` of `ergc sweep`: `erg`, `hocbf` or `both`, read by `ControllerSet`'s one
/// parser (`FromStr`, which reads a controller's name through `Controller`'s).
pub(crate) fn controller_set_parser() -> impl clap::builder::TypedValueParser<Value = ControllerSet> {
    use clap::builder::{PossibleValue, PossibleValuesParser, TypedValueParser};
    let help = ["the ERG only", "the HOCBF only", "both"];
    PossibleValuesParser::new(ControllerSet::NAMES.iter().zip(help).map(|(n, h)| PossibleValue::new(*n).help(h)))
        .try_map(|s| s.parse::<ControllerSet>())
}

/// Options of `ergc sweep`.
pub(crate) struct SweepArgs {
    pub params: Vec<ParamGrid>,
    pub controllers: ControllerSet,
    pub alpha_grid: Option<Vec<f64>>,
    pub shard: Option<ShardArg>,
    pub jobs: Option<usize>,
    pub destination: Destination,
}

pub(crate) fn sweep(session: &mut Session, file: &Path, args: SweepArgs) -> ExitCode {
    let shard = match args.shard {
        None => None,
        Some(ShardArg::Slice(i, n)) => Some((i, n)),
        Some(ShardArg::Auto) => match pipeline::shard::slurm_shard(&|name| std::env::var(name).ok()) {
            Ok(s) => Some(s),
            Err(d) => {
                session.emit(&[d]);
                return ExitCode::from(2);
            }
        },
    };
    // Check the file once at its default values (diagnostics printed once).
    let Some((fe, file_id)) = session.front_end(file, &[]) else {
        return ExitCode::from(1);
    };
    let Some(mission) = fe.mission else {
        return ExitCode::from(1);
    };
    let grid = Grid { params: args.params, controllers: args.controllers, alphas: args.alpha_grid };
    if let Err(e) = pipeline::sweep::validate(&mission, &grid) {
        session.emit(&[e.diagnostic()]);
        return ExitCode::from(2);
    }
    if let Some(n) = args.jobs.filter(|n| *n > ergc::limits::MAX_JOBS) {
        session.emit(&[SweepError::TooManyJobs(n).diagnostic()]);
        return ExitCode::from(2);
    }
    if grid.controllers != ControllerSet::Erg && mission.hocbf.is_none() && grid.alphas.is_none() {
        errln!("note: `{}` has no `hocbf` block; the HOCBF runs use α₁ = α₂ = 1 and the plant's u_max", file.display());
    }
    if mission.plant.as_ref().is_some_and(|p| ergc::sim::quadrotor::QuadrotorParams::from_plant(&p.kind).is_some()) {
        errln!("note: every ERG run flies the rigid-body quadrotor on the ERG loop of its reference model, as `ergc simulate` does");
    }
    let name = mission.name.clone();
    let dir = args.destination.out.clone().unwrap_or_else(|| default_dir(&format!("{name}_sweep")));
    // Checked, created and locked before the sweep runs (E0106 now, not after it).
    let Some(mut set) = OutputSet::open_for(session, &dir, &["sweep.csv", "sweep.svg", "report.html"], args.destination.force) else {
        return ExitCode::from(1);
    };
    let source = session.files.text(file_id).to_string();
    let total = grid.jobs().len();
    let range = pipeline::sweep::shard_range(total, shard);
    let bar =
        if std::io::stderr().is_terminal() { indicatif::ProgressBar::new(range.len() as u64) } else { indicatif::ProgressBar::hidden() };
    if let Ok(style) = indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} runs, {elapsed} elapsed, ETA {eta}") {
        bar.set_style(style);
    }
    let options = SweepOptions { name: mission.name.clone(), shard, threads: args.jobs };
    let result = pipeline::sweep(&source, &mission, &grid, &options, &|_| bar.inc(1), &|| false);
    bar.finish_and_clear();
    let sweep = match result {
        Ok(s) => s,
        Err(e) => {
            session.emit(&[e.diagnostic()]);
            return ExitCode::from(1);
        }
    };
    let best_rows = best(&sweep.rows);
    let name = &mission.name;
    set.add("sweep.csv", sweep_csv(&sweep));
    match crate::plot::sweep::sweep_svg(name, &sweep.params, &best_rows) {
        Ok(svg) => set.add("sweep.svg", svg),
        Err(e) => errln!("warning: plot not drawn: {e}"),
    }
    match crate::plot::html::sweep_page(&format!("{name}: sweep"), &sweep.params, &best_rows) {
        Ok(html) => set.add("report.html", html),
        Err(e) => errln!("warning: report.html not written: {e}"),
    }
    if !set.commit(session, args.destination.force, false) {
        return ExitCode::from(1);
    }
    let (lo, hi) = (sweep.range.start, sweep.range.end);
    let which = shard.map_or(String::new(), |(i, n)| format!(" (shard {i}/{n}: runs {lo}..{hi} of {})", sweep.total));
    outln!("sweep of `{name}`: {} runs{which}; best run per grid point and controller:", sweep.rows.len());
    out!("{}", best_table(&sweep.params, &best_rows));
    ExitCode::SUCCESS
}

/// `ergc sweep merge DIR…`: the shards' `sweep.csv` files joined into the whole sweep's
/// ([`pipeline::shard::merge`]), written to `--out` (default `runs/merged_sweep/`).
pub(crate) fn merge(session: &mut Session, dirs: &[std::path::PathBuf], destination: Destination) -> ExitCode {
    let mut ids = Vec::new();
    for dir in dirs {
        let path = if dir.is_dir() { dir.join("sweep.csv") } else { dir.clone() };
        match session.read(&path) {
            Ok((id, _)) => ids.push(id),
            Err(d) => session.emit(&[d]),
        }
    }
    if session.errors > 0 {
        return ExitCode::from(1);
    }
    let merged = {
        let files: Vec<pipeline::shard::ShardFile> =
            ids.iter().map(|&id| pipeline::shard::ShardFile { file: id, text: session.files.text(id) }).collect();
        pipeline::shard::merge(&files)
    };
    let csv = match merged {
        Ok(csv) => csv,
        Err(diagnostics) => {
            session.emit(&diagnostics);
            return ExitCode::from(1);
        }
    };
    let dir = destination.out.unwrap_or_else(|| default_dir("merged_sweep"));
    let Some(mut set) = OutputSet::open_for(session, &dir, &["sweep.csv"], destination.force) else {
        return ExitCode::from(1);
    };
    set.add("sweep.csv", csv);
    if !set.commit(session, destination.force, false) {
        return ExitCode::from(1);
    }
    outln!("merged {} shards", ids.len());
    ExitCode::SUCCESS
}
