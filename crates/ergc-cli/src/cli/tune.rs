//! `ergc tune`: gradient descent on the gains (docs/method.md#tuning) and its gradient check
//! ([`ergc::pipeline::tune`]), with a progress bar, `tune.csv` and the four plots.

use std::io::IsTerminal;
use std::path::Path;
use std::process::ExitCode;
use std::time::Instant;

use ergc::number::{fixed, scientific};
use ergc::pipeline::{self, tune::check_options, LoadOptions};
use ergc::tune::table::tune_csv;

use super::args::Outputs;
use super::output::{default_dir, OutputSet};
use super::session::Session;

/// Options of `ergc tune`.
pub(crate) struct TuneArgs {
    pub iterations: Option<usize>,
    pub step: Option<f64>,
    pub check_gradient: bool,
    pub horizon: Option<f64>,
    pub fd_step: f64,
    pub from_unsafe: bool,
    pub force_gradient: bool,
    pub no_line_search: bool,
    pub write: Option<std::path::PathBuf>,
    pub outputs: Outputs,
}

pub(crate) fn tune(session: &mut Session, file: &Path, args: TuneArgs, params: &[(String, f64)]) -> ExitCode {
    // The mission must compile at its own gains first (with the compiler's own diagnostics).
    let Some(loaded) = session.load(file, LoadOptions { overrides: params.to_vec(), ..LoadOptions::default() }) else {
        return ExitCode::from(1);
    };
    let mission = &loaded.mission;
    let mut options = pipeline::tune_options(mission, args.iterations, args.step);
    options.from_unsafe = args.from_unsafe;
    options.force_gradient = args.force_gradient;
    options.line_search = !args.no_line_search;
    let bad = check_options(&options, args.fd_step, args.horizon);
    if !bad.is_empty() {
        session.emit(&bad);
        return ExitCode::from(2);
    }
    if let Some(note) = pipeline::tune::what_runs(mission) {
        errln!("note: {note}");
    }
    if args.check_gradient {
        let start = Instant::now();
        return match pipeline::check_gradient(&loaded, args.horizon, args.fd_step) {
            Ok(c) => {
                outln!(
                    "gradient check of `{}` (loss cut at t_a = {}):",
                    mission.name,
                    c.t_a.map_or("the horizon".to_string(), |t| format!("{} s", fixed(t, 2)))
                );
                outln!("  {:<10} {:>10} {:>16} {:>16}", "param", "value", "sensitivity", "central diff.");
                for i in 0..c.names.len() {
                    outln!(
                        "  {:<10} {:>10} {:>16} {:>16}",
                        c.names[i],
                        fixed(c.theta[i], 4),
                        scientific(c.sensitivity[i], 9),
                        scientific(c.finite_difference[i], 9)
                    );
                }
                outln!(
                    "  loss = {}, relative error = {} (central step {} relative, {} ms)",
                    fixed(c.loss, 6),
                    scientific(c.relative_error, 3),
                    args.fd_step,
                    fixed(start.elapsed().as_secs_f64() * 1e3, 0)
                );
                if !c.kinks.is_empty() {
                    outln!(
                        "  kink: κ is a repeated eigenvalue that {} split: one-sided derivatives only, no gradient (tune refuses, E0429)",
                        c.kinks.join(", ")
                    );
                }
                ExitCode::SUCCESS
            }
            Err(diagnostics) => {
                session.emit(&diagnostics);
                ExitCode::from(1)
            }
        };
    }
    // Every output is checked, created and locked before the tuning runs (E0106 now, not after
    // the computation): `--out`'s set, and `--write FILE`'s (one set when FILE is in `--out`).
    let write_target = match &args.write {
        None => None,
        Some(path) => {
            let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).map_or_else(|| std::path::PathBuf::from("."), Path::to_path_buf);
            let Some(name) = path.file_name().and_then(|n| n.to_str()) else {
                session.emit(&[ergc::diagnostics::Diagnostic::error(
                    ergc::diagnostics::Code::E0106,
                    format!("`{}` is not a file name to write", path.display()),
                )]);
                return ExitCode::from(1);
            };
            Some((dir, name.to_string()))
        }
    };
    let out_dir =
        (!args.outputs.no_write).then(|| args.outputs.destination.out.clone().unwrap_or_else(|| default_dir(&mission.name).join("tune")));
    let same_dir = match (&out_dir, &write_target) {
        (Some(out), Some((dir, _))) => super::output::resolve(out).ok().is_some_and(|o| super::output::resolve(dir).ok() == Some(o)),
        _ => false,
    };
    let force = args.outputs.destination.force;
    let mut out_set = None;
    if let Some(dir) = &out_dir {
        let mut names: Vec<&str> = std::iter::once("tune.csv").chain(crate::plot::tune::TUNE_PLOTS).collect();
        if let (true, Some((_, name))) = (same_dir, &write_target) {
            names.push(name);
        }
        match OutputSet::open_for(session, dir, &names, force) {
            Some(s) => out_set = Some(s),
            None => return ExitCode::from(1),
        }
    }
    let mut write_set = None;
    if let (false, Some((dir, name))) = (same_dir, &write_target) {
        match OutputSet::open_for(session, dir, &[name.as_str()], force) {
            Some(s) => write_set = Some(s),
            None => return ExitCode::from(1),
        }
    }
    let bar = if std::io::stderr().is_terminal() {
        indicatif::ProgressBar::new(options.iterations as u64 + 1)
    } else {
        indicatif::ProgressBar::hidden()
    };
    if let Ok(style) = indicatif::ProgressStyle::with_template("{bar:30} {pos}/{len} iterations, loss {msg}, {elapsed} elapsed") {
        bar.set_style(style);
    }
    let mut progress = |row: &ergc::tune::Iteration| {
        bar.set_message(fixed(row.loss, 5).to_string());
        bar.inc(1);
    };
    let result = pipeline::tune(&loaded, &options, &mut progress, &|| false);
    bar.finish_and_clear();
    let run = match result {
        Ok(r) => r,
        Err(diagnostics) => {
            session.emit(&diagnostics);
            return ExitCode::from(1);
        }
    };
    let result = &run.result;
    out!("{}", ergc::tune::table::table(result));
    session.emit(&run.warnings());
    outln!(
        "{} iterations in {} s (step {} relative, normalised gradient{})",
        result.iterations.len().saturating_sub(1),
        fixed(run.elapsed_s, 3),
        options.step,
        if options.line_search { ", line search on the true loss" } else { ", no line search" }
    );
    outln!("{}", ergc::tune::table::best_line(result));
    if let Some(fresh) = &run.fresh {
        outln!("{}", fresh.line());
    }
    if let Some((_, name)) = &write_target {
        let best = result.best_iterate();
        let text = match ergc::tune::write::with_gains(loaded.file, &loaded.source, &result.names, &best.theta) {
            Ok(t) => t,
            Err(d) => {
                session.emit(&[d]);
                return ExitCode::from(1);
            }
        };
        match (&mut write_set, &mut out_set) {
            (Some(set), _) => {
                set.add(name, text);
                if !set.commit(session, force, false) {
                    return ExitCode::from(1);
                }
            }
            // In `--out`: written with the table and plots, all or none.
            (None, Some(set)) => set.add(name, text),
            (None, None) => {}
        }
    }
    if let Some(set) = &mut out_set {
        set.add("tune.csv", tune_csv(result));
        match crate::plot::tune::tune_plots(&mission.name, result) {
            Ok(plots) => {
                for (name, svg) in plots {
                    set.add(name, svg);
                }
            }
            Err(e) => errln!("warning: plots not drawn: {e}"),
        }
        if !set.commit(session, force, false) {
            return ExitCode::from(1);
        }
    }
    ExitCode::SUCCESS
}
