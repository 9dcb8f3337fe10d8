//! `ergc compare`: every controller a file declares on the same mission, side by side; and the
//! one-run helper that `simulate`, `compare` and `sweep` share.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use ergc::check::typed::Controller;
use ergc::check::Mission;
use ergc::compile::Program;
use ergc::report::{self, Report, Timing};
use ergc::sim::trace::{EventKind, Trace};
use plotters::style::RGBColor;

use super::output::{default_dir, OutputSet};
use super::Session;

/// Exit status of a completed run that is unsafe or violates its spec.
const EXIT_RUN_FAILED: u8 = 3;

/// The controller's name in reports.
pub(crate) fn controller_name(c: Controller) -> &'static str {
    match c {
        Controller::Erg => "erg",
        Controller::Hocbf => "hocbf",
    }
}

/// One finished run.
pub(crate) struct Outcome {
    pub controller: Controller,
    pub trace: Trace,
    pub report: Report,
    /// Simulation wall time in milliseconds.
    pub wall_ms: f64,
    /// QP steps reported `Infeasible`.
    pub qp_infeasible: usize,
    /// QP steps with solver trouble (`MaxIterations`, `NumericalError`, `InvalidData`).
    pub qp_trouble: usize,
}

impl Outcome {
    /// Smallest agent clearance over every obstacle (+∞ without obstacles).
    pub fn min_clearance(&self) -> f64 {
        self.report.clearance.iter().map(|c| c.extremum.min).fold(f64::INFINITY, f64::min)
    }

    /// Samples with Δ < 0 (E0501), ERG only.
    pub fn dsm_negative(&self) -> usize {
        self.trace.find(EventKind::DsmNegative).map_or(0, |e| e.count)
    }

    /// Safe and satisfied.
    pub fn success(&self) -> bool {
        self.report.verdict.safe && self.report.verdict.satisfied
    }
}

/// Simulates `program` with `controller` and reports the run. The HOCBF needs `program.hocbf`.
pub(crate) fn run_controller(
    mission: &Mission,
    source: &str,
    program: &Program,
    controller: Controller,
    compile_ms: f64,
) -> Result<Outcome, String> {
    let start = Instant::now();
    let trace = match controller {
        Controller::Erg => ergc::sim::erg::simulate(program),
        Controller::Hocbf => {
            let h = program.hocbf.as_ref().ok_or("the program has no HOCBF controller (no `hocbf` block)")?;
            ergc::sim::hocbf::simulate(program, h)
        }
    };
    let wall_ms = start.elapsed().as_secs_f64() * 1e3;
    let report_start = Instant::now();
    let mut timing = Timing {
        compile_ms,
        simulate_ms: wall_ms,
        report_ms: 0.0,
        steps_per_second: (trace.len().saturating_sub(1)) as f64 / (wall_ms / 1e3).max(1e-12),
    };
    let mut rep = report::report(mission, source, program, &trace, controller_name(controller), timing.clone())
        .map_err(|e| format!("the trace could not be monitored: {e:?}"))?;
    timing.report_ms = report_start.elapsed().as_secs_f64() * 1e3;
    rep.timing = timing;
    let (qp_infeasible, qp_trouble) = ergc::sim::hocbf::qp_failures(&trace);
    Ok(Outcome { controller, trace, report: rep, wall_ms, qp_infeasible, qp_trouble })
}

/// The controllers `ergc compare` runs: the ERG always, and the HOCBF baseline whenever the plant
/// supports it (a `double_integrator` or `integrator_chain`): with the file's `hocbf` block, or
/// with the defaults of [`ergc::compile::hocbf::settings`] (α₁ = α₂ = 1, the plant's `u_max`).
pub(crate) fn declared(mission: &Mission) -> Vec<Controller> {
    let mut v = vec![Controller::Erg];
    if hocbf_supported(mission) {
        v.push(Controller::Hocbf);
    }
    v
}

/// Whether the HOCBF baseline supports the mission's plant (see E0413).
pub(crate) fn hocbf_supported(mission: &Mission) -> bool {
    use ergc::check::typed::PlantKind;
    match mission.plant.as_ref().map(|p| &p.kind) {
        Some(PlantKind::DoubleIntegrator { .. }) => true,
        Some(PlantKind::IntegratorChain { order, .. }) => *order <= ergc::compile::hocbf::MAX_ORDER,
        _ => false,
    }
}

fn cell(v: f64, digits: usize) -> String {
    if v.is_finite() {
        format!("{:.*}", digits, report::round(v, digits as i32))
    } else if v.is_nan() {
        "nan".into()
    } else if v > 0.0 {
        "inf".into()
    } else {
        "-inf".into()
    }
}

fn json_num(v: f64) -> serde_json::Value {
    if v.is_finite() {
        serde_json::json!(v)
    } else if v.is_nan() {
        serde_json::json!("nan")
    } else if v > 0.0 {
        serde_json::json!("inf")
    } else {
        serde_json::json!("-inf")
    }
}

/// The side-by-side table.
pub(crate) fn table(outcomes: &[Outcome]) -> String {
    use std::fmt::Write;
    let mut s = String::new();
    let _ = writeln!(
        s,
        "{:<10} {:>5} {:>9} {:>10} {:>8} {:>13} {:>8} {:>9} {:>15} {:>9}",
        "controller", "safe", "satisfied", "robustness", "t_a", "min clearance", "min Δ", "max slack", "QP fail (inf/x)", "wall ms"
    );
    for o in outcomes {
        let r = &o.report;
        let t_a = r.completion.t_a.map_or("never".to_string(), |t| cell(t, 2));
        let dsm = r.dsm.as_ref().map_or("-".to_string(), |d| cell(d.min, 3));
        let _ = writeln!(
            s,
            "{:<10} {:>5} {:>9} {:>10} {:>8} {:>13} {:>8} {:>9} {:>15} {:>9}",
            controller_name(o.controller),
            if r.verdict.safe { "yes" } else { "NO" },
            if r.verdict.satisfied { "yes" } else { "NO" },
            cell(r.agent.robustness, 3),
            t_a,
            cell(o.min_clearance(), 3),
            dsm,
            cell(r.slack.max, 3),
            format!("{}/{}", o.qp_infeasible, o.qp_trouble),
            cell(o.wall_ms, 1),
        );
    }
    s
}

/// `compare.json`: each run's summary and full report.
pub(crate) fn compare_json(mission: &Mission, program: &Program, outcomes: &[Outcome]) -> serde_json::Value {
    let runs: Vec<serde_json::Value> = outcomes
        .iter()
        .map(|o| {
            let r = &o.report;
            let settings = match o.controller {
                Controller::Erg => {
                    serde_json::json!({"gain": program.governor.gain, "alpha": program.governor.alpha, "agent_u_max": program.plant.u_max})
                }
                Controller::Hocbf => match &program.hocbf {
                    Some(h) => serde_json::json!({"alphas": h.alphas, "u_max": h.u_max, "u_max_source": h.u_max_source, "order": h.order}),
                    None => serde_json::Value::Null,
                },
            };
            serde_json::json!({
                "controller": controller_name(o.controller),
                "settings": settings,
                "safe": r.verdict.safe,
                "satisfied": r.verdict.satisfied,
                "robustness": json_num(r.agent.robustness),
                "t_a": r.completion.t_a.map(json_num),
                "min_clearance": json_num(o.min_clearance()),
                "min_dsm": r.dsm.as_ref().map(|d| json_num(d.min)),
                "dsm_negative_samples": o.dsm_negative(),
                "max_slack": json_num(r.slack.max),
                "slack_samples": r.slack.samples,
                "qp_infeasible": o.qp_infeasible,
                "qp_solver_trouble": o.qp_trouble,
                "wall_ms": json_num(o.wall_ms),
                "report": r,
            })
        })
        .collect();
    serde_json::json!({"schema": 1, "mission": mission.name, "runs": runs})
}

/// Colours of the agents in a comparison plot.
pub(crate) fn agent_color(c: Controller) -> RGBColor {
    match c {
        Controller::Erg => RGBColor(20, 20, 20),
        Controller::Hocbf => RGBColor(30, 110, 220),
    }
}

/// Every agent's path (and the ERG governor's) over the scene.
pub(crate) fn compare_svg(mission: &Mission, program: &Program, outcomes: &[Outcome]) -> Result<String, String> {
    use crate::plot::run::{trajectory_svg, Path};
    let regions: Vec<(String, ergc::geometry::Shape, bool)> =
        mission.regions.iter().map(|r| (r.name.clone(), r.shape.clone(), r.obstacle)).collect();
    let labels: Vec<(String, String)> = outcomes
        .iter()
        .map(|o| (format!("{} governor g", controller_name(o.controller)), format!("{} agent y", controller_name(o.controller))))
        .collect();
    let mut paths = Vec::new();
    for (o, (gl, yl)) in outcomes.iter().zip(&labels) {
        if o.trace.g.len() >= 2 {
            paths.push(Path { label: gl, color: RGBColor(230, 130, 0), xy: (&o.trace.g[0], &o.trace.g[1]), dashed: true });
        }
        if o.trace.y.len() >= 2 {
            paths.push(Path { label: yl, color: agent_color(o.controller), xy: (&o.trace.y[0], &o.trace.y[1]), dashed: false });
        }
    }
    trajectory_svg(&format!("{}: ERG vs HOCBF", program.name), &regions, &paths)
}

/// Options of `ergc compare`.
pub(crate) struct CompareArgs {
    pub out: Option<PathBuf>,
    pub force: bool,
    pub no_write: bool,
}

pub(crate) fn compare(session: &mut Session, file: &Path, args: CompareArgs, params: &[(String, f64)]) -> ExitCode {
    let start = Instant::now();
    let mut defaulted = false;
    let Some((mission, program, file_id)) = super::run::compiled_with(session, file, params, |m| {
        if m.hocbf.is_none() && hocbf_supported(m) {
            m.hocbf = ergc::compile::hocbf::settings(m);
            defaulted = true;
        }
    }) else {
        return ExitCode::from(1);
    };
    let compile_ms = start.elapsed().as_secs_f64() * 1e3;
    let source = session.files.text(file_id).to_string();
    let mut outcomes = Vec::new();
    for c in declared(&mission) {
        match run_controller(&mission, &source, &program, c, compile_ms) {
            Ok(o) => outcomes.push(o),
            Err(e) => {
                eprintln!("error: {e}");
                return ExitCode::from(1);
            }
        }
    }
    if outcomes.len() < 2 {
        eprintln!("note: the HOCBF baseline does not support this plant (E0413); only the ERG ran");
    } else if defaulted {
        eprintln!("note: `{}` has no `hocbf` block; the HOCBF runs with alpha1 = alpha2 = 1 and the plant's u_max", file.display());
    }
    if !args.no_write {
        let dir = args.out.unwrap_or_else(|| default_dir(&mission.name));
        let mut set = OutputSet::new(dir);
        match serde_json::to_string_pretty(&compare_json(&mission, &program, &outcomes)) {
            Ok(j) => set.add("compare.json", j + "\n"),
            Err(e) => {
                eprintln!("error: cannot serialise the comparison: {e}");
                return ExitCode::from(1);
            }
        }
        match compare_svg(&mission, &program, &outcomes) {
            Ok(svg) => set.add("trajectory.svg", svg),
            Err(e) => eprintln!("warning: plot not drawn: {e}"),
        }
        if !set.commit(session, args.force, false) {
            return ExitCode::from(1);
        }
    }
    println!("mission `{}`: {} controllers on the same mission", mission.name, outcomes.len());
    print!("{}", table(&outcomes));
    for o in &outcomes {
        for e in &o.report.events {
            println!("  {} [{}]: {}", controller_name(o.controller), e.code, e.message);
        }
    }
    if outcomes.iter().all(Outcome::success) {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(EXIT_RUN_FAILED)
    }
}
