//! `ergc compile`, `simulate` and `monitor`.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use ergc::compile::{compile as compile_mission, Program};
use ergc::diagnostics::Diagnostic;
use ergc::report::{self, vehicle, Timing};
use ergc::sim::quadrotor::{self, QuadrotorOptions, QuadrotorParams};

use super::output::{default_dir, OutputSet};
use super::{Emit, Session};

/// Exit status of a completed run that is unsafe or violates its spec.
const EXIT_RUN_FAILED: u8 = 3;

/// Front end + compile, printing diagnostics; `None` on any error.
pub(crate) fn compiled(session: &mut Session, file: &Path, params: &[(String, f64)]) -> Option<(ergc::check::Mission, Program, u32)> {
    compiled_with(session, file, params, |_| {})
}

/// [`compiled`], with the checked mission adjusted by `adjust` before compiling (a command-line
/// controller choice).
pub(crate) fn compiled_with(
    session: &mut Session,
    file: &Path,
    params: &[(String, f64)],
    adjust: impl FnOnce(&mut ergc::check::Mission),
) -> Option<(ergc::check::Mission, Program, u32)> {
    let (fe, file_id) = session.front_end(file, params)?;
    let mut mission = fe.mission?;
    adjust(&mut mission);
    match compile_mission(&mission) {
        Ok((program, warnings)) => {
            let ds: Vec<Diagnostic> = warnings.iter().map(Diagnostic::from).collect();
            session.emit(&ds);
            Some((mission, program, file_id))
        }
        Err(errors) => {
            let ds: Vec<Diagnostic> = errors.iter().map(Diagnostic::from).collect();
            session.emit(&ds);
            None
        }
    }
}

pub(crate) fn compile(session: &mut Session, file: &Path, emit: Emit, params: &[(String, f64)]) -> ExitCode {
    let Some((_, program, _)) = compiled(session, file, params) else {
        return ExitCode::from(1);
    };
    let text = match emit {
        Emit::Json => serde_json::to_string_pretty(&program).map_err(|e| e.to_string()),
        Emit::Yaml => serde_yaml_ng::to_string(&program).map_err(|e| e.to_string()),
        Emit::Text => Ok(program_text(&program)),
    };
    match text {
        Ok(t) => {
            println!("{t}");
            ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: cannot serialise the program: {e}");
            ExitCode::from(1)
        }
    }
}

/// A readable summary of a compiled program.
fn program_text(p: &Program) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let pl = &p.plant;
    let _ = writeln!(s, "program `{}` (schema {})", p.name, p.schema);
    let _ = writeln!(s, "plant {}: n = {}, m = {}, p = {}, K from {}", pl.kind, pl.n, pl.m, pl.p, pl.k_source);
    let _ = writeln!(s, "  K = {:?}", pl.k.data.chunks(pl.k.cols).collect::<Vec<_>>());
    let eig: Vec<String> =
        pl.closed_loop_eigenvalues.iter().map(|(r, i)| if *i == 0.0 { format!("{r:.4}") } else { format!("{r:.4}{:+.4}i", i) }).collect();
    let _ = writeln!(s, "  eig(A + BK) = [{}]", eig.join(", "));
    let _ = writeln!(s, "  kappa = lambda_max(C P^-1 C^T) = {:.6} (Lyapunov residual {:.1e})", pl.kappa, pl.lyapunov_residual);
    let _ = writeln!(s, "tasks (eta = {}, margin = {}):", p.eta, p.margin);
    for (i, t) in p.tasks.iter().enumerate() {
        let f = &t.funnel;
        let _ = writeln!(
            s,
            "  b{i}: {:?} window [{}, {}], h(g0) = {:.4}, gamma0 = {:.4} -> gamma_inf = {:.4} rising on [{}, {}], active until {}",
            t.kind, t.window.0, t.window.1, t.h0, f.gamma0, f.gamma_inf, f.rise_start, f.t_star, t.active_until
        );
    }
    let _ = writeln!(s, "  sequencing: {}", p.sequencing);
    let _ = writeln!(s, "obstacles: {}", p.obstacles.iter().map(|o| o.name.as_str()).collect::<Vec<_>>().join(", "));
    let g = &p.governor;
    let _ = writeln!(
        s,
        "governor QP: alpha = {}, u_max = {}, gain = {}, clearance = {} (range {}), slack weight = {}, solver = {:?}",
        g.alpha, g.u_max, g.gain, g.clearance, g.clearance_range, g.slack_weight, g.solver
    );
    let _ = write!(s, "simulate: dt = {}, horizon = {}, {} steps", p.simulate.dt, p.simulate.horizon, p.simulate.steps);
    s
}

/// Options of `ergc simulate`.
pub(crate) struct SimulateArgs {
    pub out: Option<PathBuf>,
    pub force: bool,
    pub no_write: bool,
    pub json: bool,
    /// `--controller`, overriding the file's `simulate { controller }`.
    pub controller: Option<ergc::check::typed::Controller>,
}

pub(crate) fn simulate(session: &mut Session, file: &Path, args: SimulateArgs, params: &[(String, f64)]) -> ExitCode {
    let start = Instant::now();
    let choice = args.controller;
    let Some((mission, program, file_id)) = compiled_with(session, file, params, |m| {
        if let Some(c) = choice {
            m.simulate.controller = c;
        }
    }) else {
        return ExitCode::from(1);
    };
    let compile_ms = start.elapsed().as_secs_f64() * 1e3;
    let source = session.files.text(file_id).to_string();
    // A quadrotor flies a rigid body on the ERG loop of its reference model (the compiler has
    // already refused `controller = hocbf` for it, E0413); every other plant runs its controller.
    let quadrotor = mission.plant.as_ref().and_then(|p| Some((QuadrotorParams::from_plant(&p.kind)?, p.span)));
    let (run, plain, rep, vehicle) = match &quadrotor {
        Some((params, span)) => {
            let sim_start = Instant::now();
            let run = match quadrotor::simulate(&program, params, &QuadrotorOptions::default()) {
                Ok(run) => run,
                Err(e) => {
                    session.emit(&[ergc::diagnostics::messages::quadrotor_error(&e, *span)]);
                    return ExitCode::from(1);
                }
            };
            let simulate_ms = sim_start.elapsed().as_secs_f64() * 1e3;
            let timing = Timing {
                compile_ms,
                simulate_ms,
                report_ms: 0.0,
                steps_per_second: (run.trace.len().saturating_sub(1)) as f64 / (simulate_ms / 1e3).max(1e-12),
            };
            let report_start = Instant::now();
            let (mut rep, v) = match vehicle::quadrotor_report(&mission, &source, &program, params, &run, timing) {
                Ok(r) => r,
                Err(e) => {
                    eprintln!("error: the trace could not be monitored: {e:?}");
                    return ExitCode::from(1);
                }
            };
            rep.timing.report_ms = report_start.elapsed().as_secs_f64() * 1e3;
            (Some(run), None, rep, Some(v))
        }
        None => match super::compare::run_controller(&mission, &source, &program, mission.simulate.controller, compile_ms) {
            Ok(o) => (None, Some(o.trace), o.report, None),
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(1);
            }
        },
    };
    let trace = match (&run, &plain) {
        (Some(run), _) => &run.trace,
        (None, Some(t)) => t,
        (None, None) => unreachable!("one of the two runs exists"),
    };
    let report_json = || match &vehicle {
        Some(v) => serde_json::to_string_pretty(&vehicle::QuadrotorReport { report: &rep, vehicle: v }),
        None => serde_json::to_string_pretty(&rep),
    };
    if !args.no_write {
        let dir = args.out.unwrap_or_else(|| default_dir(&mission.name));
        let visits: Vec<f64> = rep.agent.conjuncts.iter().filter_map(|c| c.first_time).collect();
        let mut set = OutputSet::new(dir);
        set.add("trace.csv", report::csv::trace_csv(&program, trace));
        match report_json() {
            Ok(j) => set.add("report.json", j + "\n"),
            Err(e) => {
                eprintln!("error: cannot serialise the report: {e}");
                return ExitCode::from(1);
            }
        }
        match crate::plot::run::run_plots(&mission, &program, trace, &visits) {
            Ok((traj, dsm)) => {
                set.add("trajectory.svg", traj);
                // A run without a governor (HOCBF) has no Δ to plot.
                if !trace.dsm.is_empty() {
                    set.add("dsm.svg", dsm);
                }
            }
            Err(e) => eprintln!("warning: plots not drawn: {e}"),
        }
        if let Some(run) = &run {
            set.add("vehicle.csv", vehicle::vehicle_csv(run));
            match crate::plot::vehicle::projections_svg(&mission, &program, run)
                .and_then(|p| Ok((p, crate::plot::vehicle::vehicle_svg(&program, run)?)))
            {
                Ok((projections, over_time)) => {
                    set.add("trajectory_3d.svg", projections);
                    set.add("vehicle.svg", over_time);
                }
                Err(e) => eprintln!("warning: vehicle plots not drawn: {e}"),
            }
        }
        if !set.commit(session, args.force, args.json) {
            return ExitCode::from(1);
        }
    }
    if args.json {
        match report_json() {
            Ok(j) => println!("{j}"),
            Err(e) => {
                eprintln!("error: cannot serialise the report: {e}");
                return ExitCode::from(1);
            }
        }
    } else {
        print!("{}", rep.text());
        if let Some(v) = &vehicle {
            print!("{}", v.text());
        }
    }
    if rep.verdict.safe && rep.verdict.satisfied {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(EXIT_RUN_FAILED)
    }
}

pub(crate) fn monitor(session: &mut Session, file: &Path, trace_path: &Path, json: bool, signal: bool) -> ExitCode {
    let Some((fe, spec_id)) = session.front_end(file, &[]) else {
        return ExitCode::from(1);
    };
    let Some(mission) = fe.mission else {
        return ExitCode::from(1);
    };
    let (trace_id, bytes) = match session.read(trace_path) {
        Ok(x) => x,
        Err(d) => {
            session.emit(&[d]);
            return ExitCode::from(1);
        }
    };
    let text = match ergc::syntax::decode(trace_id, &bytes) {
        Ok(t) => t,
        Err(e) => {
            session.emit(&[Diagnostic::from(&e)]);
            return ExitCode::from(1);
        }
    };
    // A mission's outputs may also be read from the columns `ergc simulate` writes.
    let aliases: Vec<Vec<&str>> = mission
        .signals
        .iter()
        .map(|s| match (mission.plant.is_some(), s.name.as_str()) {
            (true, "x") => vec!["y0"],
            (true, "y") => vec!["y1"],
            (true, "z") => vec!["y2"],
            _ => vec![],
        })
        .collect();
    let wanted: Vec<(&str, &[&str])> = mission.signals.iter().zip(&aliases).map(|(s, a)| (s.name.as_str(), a.as_slice())).collect();
    let columns = match ergc::monitor::parse_trace(text, &wanted) {
        Ok(c) => c,
        Err(e) => {
            session.emit(&[ergc::diagnostics::messages::trace_diagnostic(&e, trace_id)]);
            return ExitCode::from(1);
        }
    };
    let options = ergc::monitor::EvalOptions { signals: if signal { vec![mission.spec] } else { vec![] }, ..Default::default() };
    let ev = match ergc::monitor::evaluate(&mission, &columns, &options) {
        Ok(ev) => ev,
        Err(e) => {
            eprintln!("error: cannot evaluate the spec on this trace: {e:?}");
            return ExitCode::from(1);
        }
    };
    let source = session.files.text(spec_id).to_string();
    if json {
        let conjuncts: Vec<serde_json::Value> = ev
            .conjuncts
            .iter()
            .map(|c| {
                serde_json::json!({
                    "clause": source.get(c.span.range()).unwrap_or(""),
                    "robustness": inf_json(c.robustness),
                    "satisfied": c.satisfied,
                    "first_time": c.witness_time,
                })
            })
            .collect();
        let mut out =
            serde_json::json!({"schema": 1, "robustness": inf_json(ev.robustness), "satisfied": ev.satisfied, "conjuncts": conjuncts});
        if signal {
            if let Some(s) = ev.signals.first() {
                out["signal"] = serde_json::json!({
                    "t": columns.times,
                    "robustness": s.robustness.iter().map(|v| inf_json(*v)).collect::<Vec<_>>(),
                    "satisfied": s.satisfied,
                });
            }
        }
        println!("{out}");
    } else {
        print!("{}", ev.summary(&file.display().to_string(), &source));
        if let Some(s) = ev.signals.first() {
            println!("t,robustness,satisfied");
            for ((t, r), b) in columns.times.iter().zip(&s.robustness).zip(&s.satisfied) {
                println!("{t},{},{b}", fmt_inf(*r));
            }
        }
    }
    // Like a test runner: a violated spec is a result, not an input error, but scripts need it.
    if ev.satisfied {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(EXIT_RUN_FAILED)
    }
}

fn inf_json(v: f64) -> serde_json::Value {
    if v.is_finite() {
        serde_json::json!(v)
    } else if v > 0.0 {
        serde_json::json!("inf")
    } else {
        serde_json::json!("-inf")
    }
}

fn fmt_inf(v: f64) -> String {
    if v.is_finite() {
        format!("{v}")
    } else if v > 0.0 {
        "inf".into()
    } else {
        "-inf".into()
    }
}
