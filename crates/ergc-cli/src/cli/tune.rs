//! `ergc tune`: gradient descent on the gains (docs/method.md#tuning) and its gradient check.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use ergc::diagnostics::{Code, Diagnostic};
use ergc::tune::{self, TuneOptions};

use super::output::{default_dir, OutputSet};
use super::Session;

/// Options of `ergc tune`.
pub(crate) struct TuneArgs {
    pub iterations: Option<usize>,
    pub step: Option<f64>,
    pub check_gradient: bool,
    pub horizon: Option<f64>,
    pub fd_step: f64,
    pub out: Option<PathBuf>,
    pub force: bool,
    pub no_write: bool,
}

fn bar(done: usize, total: usize) -> String {
    let width = 30;
    let filled = (done * width).checked_div(total).unwrap_or(width).min(width);
    format!("[{}{}] {done}/{total}", "#".repeat(filled), ".".repeat(width - filled))
}

/// An E0424 diagnostic for a bad option value.
fn bad_option(option: &str, value: f64, needs: &str) -> Diagnostic {
    Diagnostic::error(Code::E0424, format!("`{option} {value}` is out of range")).note(format!("{option} must be {needs}"))
}

pub(crate) fn tune(session: &mut Session, file: &Path, args: TuneArgs, params: &[(String, f64)]) -> ExitCode {
    // The mission must compile at its own gains first (with the compiler's own diagnostics).
    let Some((mission, _, _)) = super::run::compiled(session, file, params) else {
        return ExitCode::from(1);
    };
    let defaults = mission.tune.as_ref();
    let options = TuneOptions {
        iterations: args.iterations.or(defaults.map(|t| t.iterations)).unwrap_or(20),
        step: args.step.or(defaults.map(|t| t.step)).unwrap_or(0.05),
    };
    let mut bad = vec![];
    if !(options.step.is_finite() && options.step > 0.0) {
        bad.push(bad_option("--step", options.step, "a positive finite number"));
    }
    if !(args.fd_step.is_finite() && args.fd_step > 0.0) {
        bad.push(bad_option("--fd-step", args.fd_step, "a positive finite number"));
    }
    if let Some(h) = args.horizon.filter(|h| !(h.is_finite() && *h > 0.0)) {
        bad.push(bad_option("--horizon", h, "a positive finite time in seconds"));
    }
    if !bad.is_empty() {
        session.emit(&bad);
        return ExitCode::from(2);
    }
    if args.check_gradient {
        let start = Instant::now();
        return match tune::check_gradient(&mission, args.horizon, args.fd_step) {
            Ok(c) => {
                println!(
                    "gradient check of `{}` (loss cut at t_a = {}):",
                    mission.name,
                    c.t_a.map_or("the horizon".to_string(), |t| format!("{t:.2} s"))
                );
                println!("  {:<10} {:>10} {:>16} {:>16}", "param", "value", "sensitivity", "central diff.");
                for i in 0..c.names.len() {
                    println!("  {:<10} {:>10.4} {:>16.9e} {:>16.9e}", c.names[i], c.theta[i], c.sensitivity[i], c.finite_difference[i]);
                }
                println!(
                    "  loss = {:.6}, relative error = {:.3e} (central step {} relative, {:.0} ms)",
                    c.loss,
                    c.relative_error,
                    args.fd_step,
                    start.elapsed().as_secs_f64() * 1e3
                );
                ExitCode::SUCCESS
            }
            Err(e) => {
                session.emit(&[e.diagnostic(&mission)]);
                ExitCode::from(1)
            }
        };
    }
    let terminal = std::io::stderr().is_terminal();
    let total = options.iterations;
    let start = Instant::now();
    let result = tune::tune(&mission, &options, |row| {
        if terminal {
            let mut err = std::io::stderr();
            let _ = write!(err, "\r{} loss {:.5}", bar(row.iteration, total), row.loss);
            let _ = err.flush();
        }
    });
    let elapsed = start.elapsed().as_secs_f64();
    if terminal {
        eprintln!();
    }
    let result = match result {
        Ok(r) => r,
        Err(e) => {
            session.emit(&[e.diagnostic(&mission)]);
            return ExitCode::from(1);
        }
    };
    print!("{}", tune::table(&result));
    if let Some(stop) = &result.stopped {
        session.emit(&[stop.diagnostic()]);
    }
    println!(
        "{} iterations in {:.3} s (step {} relative, normalised gradient)",
        result.iterations.len().saturating_sub(1),
        elapsed,
        options.step
    );
    if !args.no_write {
        let dir = args.out.unwrap_or_else(|| default_dir(&mission.name).join("tune"));
        let mut set = OutputSet::new(dir);
        set.add("tune.csv", tune::csv(&result));
        match crate::plot::tune::tune_plots(&mission.name, &result) {
            Ok(plots) => {
                for (name, svg) in plots {
                    set.add(name, svg);
                }
            }
            Err(e) => eprintln!("warning: plots not drawn: {e}"),
        }
        if !set.commit(session, args.force, false) {
            return ExitCode::from(1);
        }
    }
    ExitCode::SUCCESS
}
