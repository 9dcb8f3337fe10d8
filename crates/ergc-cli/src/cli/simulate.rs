//! `ergc simulate`: one run of a mission ([`ergc::pipeline::simulate`]), its report and files.

use std::path::Path;
use std::process::ExitCode;

use ergc::check::typed::Controller;
use ergc::pipeline::{self, LoadOptions};
use ergc::report::csv::{trace_csv_rows, vehicle_csv_rows};

use crate::plot::html::PageRun;

use super::args::Outputs;
use super::output::{default_dir, OutputSet};
use super::session::{verdict, Session};

/// Options of `ergc simulate`.
pub(crate) struct SimulateArgs {
    pub outputs: Outputs,
    pub json: bool,
    /// `--controller`, overriding the file's `simulate { controller }`.
    pub controller: Option<Controller>,
    /// Which samples trace.csv and vehicle.csv keep (`--trace-every`, `--trace-dt`).
    pub trace: ergc::report::csv::Thinning,
    /// `--figure-width`: the SVGs for the screen or for print.
    pub figure: crate::plot::figure::Size,
}

pub(crate) fn simulate(session: &mut Session, file: &Path, args: SimulateArgs, params: &[(String, f64)]) -> ExitCode {
    let options = LoadOptions { overrides: params.to_vec(), controller: args.controller, ..LoadOptions::default() };
    let Some(loaded) = session.load(file, options) else {
        return ExitCode::from(1);
    };
    // The output directory is checked, created and locked before the run (E0106 now, not
    // after the computation).
    let mut set = None;
    if !args.outputs.no_write {
        let dir = args.outputs.destination.out.clone().unwrap_or_else(|| default_dir(&loaded.mission.name));
        let names = ["trace.csv", "report.json", "trajectory.svg", "dsm.svg", "conjuncts.svg", "vehicle.csv", "vehicle.svg", "report.html"];
        match OutputSet::open_for(session, &dir, &names, args.outputs.destination.force) {
            Some(s) => set = Some(s),
            None => return ExitCode::from(1),
        }
    }
    let run = match pipeline::simulate(&loaded, loaded.controller()) {
        Ok(run) => run,
        Err(e) => {
            session.run_error(&e);
            return ExitCode::from(1);
        }
    };
    let report_json = match run.report_json() {
        Ok(j) => j,
        Err(e) => {
            errln!("error: cannot serialise the report: {e}");
            return ExitCode::from(1);
        }
    };
    if let Some(set) = &mut set {
        let (mission, program, trace) = (&loaded.mission, &loaded.program, &run.trace);
        // Only the files are thinned: the report above and the page below read every sample.
        let rows = args.trace.rows(&trace.t);
        set.add("trace.csv", trace_csv_rows(program, trace, &rows));
        set.add("report.json", format!("{report_json}\n"));
        let reference = run.vehicle.as_ref().map(|v| &v.trace.reference[..]);
        match crate::plot::run::run_plots(mission, program, trace, reference, &run.visits(), args.figure) {
            Ok((traj, dsm)) => {
                set.add("trajectory.svg", traj);
                // A run without a governor (HOCBF) has no Δ to plot.
                if !trace.dsm.is_empty() {
                    set.add("dsm.svg", dsm);
                }
            }
            Err(e) => errln!("warning: plots not drawn: {e}"),
        }
        // The F tasks switched on the output the controller ran on: the quadrotor's reference model.
        let switching = reference.unwrap_or(&trace.y);
        let series =
            ergc::report::conjuncts::conjunct_series(mission, program, &loaded.source, trace, switching).map_err(|e| format!("{e:?}"));
        let conjuncts = series.as_ref().map_err(Clone::clone).and_then(|series| {
            let title = format!("{}: each conjunct over time", program.name);
            crate::plot::conjuncts::conjuncts_svg(&title, series, &run.report.agent, &trace.t, &trace.slack, args.figure)
        });
        match conjuncts {
            Ok(svg) => set.add("conjuncts.svg", svg),
            Err(e) => errln!("warning: conjunct plot not drawn: {e}"),
        }
        let page = serde_json::from_str(&report_json).map_err(|e| e.to_string()).and_then(|report| {
            let trace_rows = (rows.len() < trace.len()).then_some(rows.len());
            let shown = PageRun { controller: run.controller, trace, reference, conjuncts: series.unwrap_or_default(), report, trace_rows };
            crate::plot::html::run_page(&format!("{}: the run", program.name), mission, program, &[shown])
        });
        match page {
            Ok(html) => set.add("report.html", html),
            Err(e) => errln!("warning: report.html not written: {e}"),
        }
        if let Some(v) = &run.vehicle {
            set.add("vehicle.csv", vehicle_csv_rows(trace, &v.trace, &rows));
            match crate::plot::vehicle::vehicle_svg(program, trace, &v.trace, args.figure) {
                Ok(over_time) => set.add("vehicle.svg", over_time),
                Err(e) => errln!("warning: vehicle plot not drawn: {e}"),
            }
        }
        if !set.commit(session, args.outputs.destination.force, args.json) {
            return ExitCode::from(1);
        }
    }
    if args.json {
        outln!("{report_json}");
    } else {
        out!("{}", run.report.text());
        if let Some(v) = &run.vehicle {
            out!("{}", v.report.text());
        }
    }
    verdict(run.report.verdict.safe && run.report.verdict.satisfied)
}

/// `ergc simulate --perturb N`: the compiled controller against N perturbed copies of its plant
/// ([`ergc::pipeline::perturb`]); writes perturb.csv and perturb.json, prints the fractions and
/// the worst margins. Exit 0 only when every copy is safe and satisfied.
pub(crate) fn perturb(
    session: &mut Session,
    file: &Path,
    args: SimulateArgs,
    p: super::args::PerturbArgs,
    params: &[(String, f64)],
) -> ExitCode {
    use ergc::pipeline::perturb::{perturb, PerturbError, PerturbOptions, Perturbation};
    use std::io::IsTerminal;
    let shard = match p.shard {
        None => None,
        Some(super::args::ShardArg::Slice(i, n)) => Some((i, n)),
        Some(super::args::ShardArg::Auto) => match pipeline::shard::slurm_shard(&|name| std::env::var(name).ok()) {
            Ok(s) => Some(s),
            Err(d) => {
                session.emit(&[d]);
                return ExitCode::from(2);
            }
        },
    };
    if let Some(n) = p.jobs.filter(|n| *n > ergc::limits::MAX_JOBS) {
        session.emit(&[ergc::pipeline::sweep::SweepError::TooManyJobs(n).diagnostic()]);
        return ExitCode::from(2);
    }
    let perturbation = Perturbation {
        start: p.perturb_start,
        gain: p.perturb_gain,
        dt_factors: p.perturb_dt.map_or_else(|| Perturbation::default().dt_factors, |f| f.0),
        input: p.perturb_input,
        hold: p.perturb_hold,
    };
    let options = PerturbOptions { copies: p.perturb.unwrap_or(0), seed: p.seed, perturbation, shard, threads: p.jobs };
    let load_options = LoadOptions { overrides: params.to_vec(), controller: args.controller, ..LoadOptions::default() };
    let Some(loaded) = session.load(file, load_options) else {
        return ExitCode::from(1);
    };
    let mut set = None;
    if !args.outputs.no_write {
        let dir = args.outputs.destination.out.clone().unwrap_or_else(|| default_dir(&format!("{}_perturb", loaded.mission.name)));
        match OutputSet::open_for(session, &dir, &["perturb.csv", "perturb.json"], args.outputs.destination.force) {
            Some(s) => set = Some(s),
            None => return ExitCode::from(1),
        }
    }
    let count = shard.map_or(options.copies, |s| pipeline::sweep::shard_range(options.copies, Some(s)).len());
    let bar = if std::io::stderr().is_terminal() { indicatif::ProgressBar::new(count as u64) } else { indicatif::ProgressBar::hidden() };
    if let Ok(style) = indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} copies, {elapsed} elapsed, ETA {eta}") {
        bar.set_style(style);
    }
    let result = perturb(&loaded, &options, &|_| bar.inc(1), &|| false);
    bar.finish_and_clear();
    let checked = match result {
        Ok(c) => c,
        Err(e @ (PerturbError::Baseline | PerturbError::Bad(_) | PerturbError::TooMany(_) | PerturbError::Shard(_))) => {
            session.emit(&[e.diagnostic()]);
            return ExitCode::from(2);
        }
        Err(e) => {
            session.emit(&[e.diagnostic()]);
            return ExitCode::from(1);
        }
    };
    let json = match serde_json::to_string_pretty(&checked) {
        Ok(j) => j,
        Err(e) => {
            errln!("error: cannot serialise the check: {e}");
            return ExitCode::from(1);
        }
    };
    if let Some(set) = &mut set {
        set.add("perturb.csv", checked.csv());
        set.add("perturb.json", format!("{json}\n"));
        if !set.commit(session, args.outputs.destination.force, args.json) {
            return ExitCode::from(1);
        }
    }
    if args.json {
        outln!("{json}");
    } else {
        out!("{}", checked.text());
    }
    verdict(checked.satisfied() == checked.copies.len())
}
