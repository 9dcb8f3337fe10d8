//! A mission end to end, one call per step: text → [`load`] (parse, check, compile) →
//! [`simulate`] (the chosen controller; the rigid body for a quadrotor) → [`Run`] (trace,
//! report, vehicle section); [`compare`] (every controller the mission supports), [`sweep()`] (a
//! grid of `param` values), [`tune()`] (DiffTune on the gains) and [`monitor()`] (a spec on a
//! recorded trace). Every command of `ergc`, its language server and any other front end call
//! these functions and only print or write what they return.
//!
//! No IO: callers read files and pass text; problems come back as [`Diagnostic`]s. Nothing here
//! panics on any input.

pub mod monitor;
pub mod perturb;
pub mod shard;
pub mod sweep;
pub mod tune;

use std::time::Instant;

use crate::check::typed::Controller;
use crate::check::{self, CheckError, CheckOptions, Mission};
use crate::compile::hocbf::HocbfProgram;
use crate::compile::{self as compiler, Program};
use crate::diagnostics::{Diagnostic, Severity};
use crate::report::summary::Summary;
use crate::report::vehicle::VehicleReport;
use crate::report::{self, Report, Timing};
use crate::sim::quadrotor::{self, QuadrotorError, QuadrotorOptions, QuadrotorParams, RigidBody, VehicleTrace};
use crate::sim::trace::Trace;
use crate::span::{FileId, Span};
use crate::syntax::{self, ast::SourceFile};

pub use monitor::{monitor, MonitorError, Monitored};
pub use sweep::{sweep, ControllerSet, Grid, ParamGrid, Row, Status, Sweep, SweepError, SweepOptions};
pub use tune::{check_gradient, tune, tune_options, TuneRun};

/// The result of the front end on one file.
#[derive(Debug)]
pub struct FrontEnd {
    /// The AST: the items that parse ([`front_end`]); `None` when nothing could be parsed.
    pub ast: Option<SourceFile>,
    /// The checked mission, if there were no errors.
    pub mission: Option<Mission>,
    /// Every diagnostic, sorted by position.
    pub diagnostics: Vec<Diagnostic>,
    /// The checker's problems as values (the "did you mean" candidates of an editor's quick
    /// fixes), of the items that parse.
    pub problems: Vec<CheckError>,
}

impl FrontEnd {
    /// Whether any diagnostic is an error.
    pub fn has_errors(&self) -> bool {
        self.diagnostics.iter().any(|d| d.severity == Severity::Error)
    }
}

/// Parses and checks `text` (file `file`).
///
/// A syntax error costs its item only ([`syntax::parse_recovering`]): the items that parse are
/// checked, and the diagnostics are every broken item's syntax error with the checker's
/// problems of the others, less those that may only follow from the broken items
/// ([`CheckError::may_follow_from`]). Then `ast` holds the items that parse and `mission` is
/// `None`. `ast` is `None` only for an error about the whole file (nesting too deep).
pub fn front_end(file: FileId, text: &str, options: &CheckOptions) -> FrontEnd {
    let recovered = match syntax::parse_recovering(file, text) {
        Ok(r) => r,
        Err(e) => return FrontEnd { ast: None, mission: None, diagnostics: vec![Diagnostic::from(&e)], problems: vec![] },
    };
    let checked = check::check(&recovered.file, options);
    if recovered.broken.is_empty() {
        let diagnostics = checked.problems.iter().map(Diagnostic::from).collect();
        return FrontEnd { ast: Some(recovered.file), mission: checked.mission, diagnostics, problems: checked.problems };
    }
    let problems: Vec<CheckError> = checked.problems.into_iter().filter(|p| !p.may_follow_from(&recovered.broken)).collect();
    let mut diagnostics: Vec<Diagnostic> = recovered.broken.iter().map(|b| Diagnostic::from(&b.error)).collect();
    diagnostics.extend(problems.iter().map(Diagnostic::from));
    diagnostics.sort_by_key(|d| d.span().map(|s| (s.file, s.start, s.end)));
    FrontEnd { ast: Some(recovered.file), mission: None, diagnostics, problems }
}

/// [`front_end`] on raw bytes: reports non-text input (E0104) instead of parsing it.
pub fn front_end_bytes(file: FileId, bytes: &[u8], options: &CheckOptions) -> FrontEnd {
    match syntax::decode(file, bytes) {
        Ok(text) => front_end(file, text, options),
        Err(e) => FrontEnd { ast: None, mission: None, diagnostics: vec![Diagnostic::from(&e)], problems: vec![] },
    }
}

/// The outcome of [`front_end_and_compile`]: the front end, and the compiler's diagnostics when
/// the file checked cleanly.
#[derive(Debug)]
pub struct Compiled {
    /// Parse + check.
    pub front_end: FrontEnd,
    /// The compiled program, when the front end gave a mission and the compiler accepted it.
    pub program: Option<crate::compile::Program>,
    /// The compiler's errors and warnings as diagnostics (empty when it did not run).
    pub compile_diagnostics: Vec<Diagnostic>,
}

/// Parse → check → compile on raw bytes: the path the fuzz target (`fuzz/`) drives and
/// `tests/fuzz_corpus.rs` replays. Guarantees: returns on every input (no panic), and a file that
/// is rejected carries at least one error diagnostic.
pub fn front_end_and_compile(file: FileId, bytes: &[u8], options: &CheckOptions) -> Compiled {
    let front_end = front_end_bytes(file, bytes, options);
    let mut compile_diagnostics = Vec::new();
    let mut program = None;
    if let Some(mission) = &front_end.mission {
        match crate::compile::compile(mission) {
            Ok((p, warnings)) => {
                compile_diagnostics.extend(warnings.iter().map(Diagnostic::from));
                program = Some(p);
            }
            Err(errors) => compile_diagnostics.extend(errors.iter().map(Diagnostic::from)),
        }
    }
    Compiled { front_end, program, compile_diagnostics }
}

/// How to load a mission.
#[derive(Clone, Debug, Default)]
pub struct LoadOptions {
    /// The mission's name (usually the file stem; default `mission` when empty).
    pub name: String,
    /// `param` values that replace the file's (`--param NAME=VALUE`).
    pub overrides: Vec<(String, f64)>,
    /// The controller to run, replacing the file's `simulate { controller }`.
    pub controller: Option<Controller>,
    /// Also compile the HOCBF baseline whenever the plant supports it ([`hocbf_supported`]):
    /// with the file's `hocbf` block, else with the defaults of [`compiler::hocbf::settings`]
    /// (α₁ = α₂ = 1, the plant's `u_max`). What `ergc compare` runs.
    pub with_baseline: bool,
    /// The HOCBF's class-K gains (α₁, α₂), replacing the `hocbf` block's (or the defaults) when
    /// the HOCBF is compiled.
    pub alphas: Option<(f64, f64)>,
}

/// A loaded mission: the source, the checked mission and its compiled program.
#[derive(Clone, Debug)]
pub struct Loaded {
    /// The file id the diagnostics' spans refer to.
    pub file: FileId,
    /// The source text.
    pub source: String,
    /// The checked mission (with [`LoadOptions`]' controller and HOCBF choices applied).
    pub mission: Mission,
    /// The compiled program.
    pub program: Program,
    /// The warnings of the front end, then the compiler's.
    pub warnings: Vec<Diagnostic>,
    /// Whether the HOCBF baseline was given default settings (the file has no `hocbf` block).
    pub hocbf_defaulted: bool,
    /// Wall time of parse + check + compile, ms.
    pub compile_ms: f64,
}

impl Loaded {
    /// The controller the mission runs by default (its `simulate { controller }`, or
    /// [`LoadOptions::controller`]).
    pub fn controller(&self) -> Controller {
        self.mission.simulate.controller
    }

    /// The vehicle, when the plant is a quadrotor: [`simulate`] then flies the rigid body.
    pub fn quadrotor(&self) -> Option<(QuadrotorParams, Span)> {
        let plant = self.mission.plant.as_ref()?;
        Some((QuadrotorParams::from_plant(&plant.kind)?, plant.span))
    }
}

/// Whether the HOCBF baseline supports the mission's plant: a `double_integrator` or an
/// `integrator_chain` of order ≤ [`compiler::hocbf::MAX_ORDER`] (else E0413).
pub fn hocbf_supported(mission: &Mission) -> bool {
    mission.plant.as_ref().is_some_and(|p| p.kind.hocbf_order().is_some())
}

/// The controllers [`compare`] runs: the ERG always, then the HOCBF baseline when
/// [`hocbf_supported`].
pub fn controllers(mission: &Mission) -> Vec<Controller> {
    let mut v = vec![Controller::Erg];
    if hocbf_supported(mission) {
        v.push(Controller::Hocbf);
    }
    v
}

/// Applies `options`' controller and HOCBF choices to a checked mission; returns whether the
/// HOCBF got default settings.
fn adjust(mission: &mut Mission, options: &LoadOptions) -> bool {
    if let Some(c) = options.controller {
        mission.simulate.controller = c;
    }
    let mut defaulted = false;
    if options.with_baseline && mission.hocbf.is_none() && hocbf_supported(mission) {
        mission.hocbf = compiler::hocbf::settings(mission);
        defaulted = true;
    }
    if let Some((a1, a2)) = options.alphas {
        if mission.hocbf.is_some() || mission.simulate.controller == Controller::Hocbf {
            if let Some(mut h) = compiler::hocbf::settings(mission) {
                h.alpha1 = a1;
                h.alpha2 = a2;
                mission.hocbf = Some(h);
            }
        }
    }
    defaulted
}

/// Parse → check → compile `text` (file `file`).
///
/// Guarantees: returns on every input; `Ok` carries the front end's and the compiler's
/// warnings in that order; `Err` carries every diagnostic found (the same order), at least one
/// of them an error.
pub fn load(file: FileId, text: &str, options: &LoadOptions) -> Result<Loaded, Vec<Diagnostic>> {
    let start = Instant::now();
    let fe = front_end(file, text, &check_options(options));
    finish_load(file, text, fe, options, start)
}

/// [`load`] on raw bytes: non-text input is E0104.
pub fn load_bytes(file: FileId, bytes: &[u8], options: &LoadOptions) -> Result<Loaded, Vec<Diagnostic>> {
    let start = Instant::now();
    match syntax::decode(file, bytes) {
        Ok(text) => {
            let fe = front_end(file, text, &check_options(options));
            finish_load(file, text, fe, options, start)
        }
        Err(e) => Err(vec![Diagnostic::from(&e)]),
    }
}

fn check_options(options: &LoadOptions) -> CheckOptions {
    let name = if options.name.is_empty() { "mission".to_string() } else { options.name.clone() };
    CheckOptions { name, overrides: options.overrides.clone() }
}

fn finish_load(file: FileId, text: &str, fe: FrontEnd, options: &LoadOptions, start: Instant) -> Result<Loaded, Vec<Diagnostic>> {
    let mut diagnostics = fe.diagnostics;
    let Some(mut mission) = fe.mission else {
        return Err(diagnostics);
    };
    let hocbf_defaulted = adjust(&mut mission, options);
    match compiler::compile(&mission) {
        Ok((program, warnings)) => {
            diagnostics.extend(warnings.iter().map(Diagnostic::from));
            let compile_ms = start.elapsed().as_secs_f64() * 1e3;
            Ok(Loaded { file, source: text.to_string(), mission, program, warnings: diagnostics, hocbf_defaulted, compile_ms })
        }
        Err(errors) => {
            diagnostics.extend(errors.iter().map(Diagnostic::from));
            Err(diagnostics)
        }
    }
}

/// One finished run.
#[derive(Clone, Debug)]
pub struct Run {
    /// The controller that ran.
    pub controller: Controller,
    /// The trace at the governor's samples (for a quadrotor: `y` and `clearance` are the
    /// vehicle's, `x` and `u` its reference model's; see [`quadrotor::QuadrotorRun`]).
    pub trace: Trace,
    /// The rigid body's own run, for a quadrotor.
    pub vehicle: Option<Vehicle>,
    /// The report (`report.json` without the vehicle section).
    pub report: Report,
    /// The run in one row (what `compare` tabulates and `sweep` writes).
    pub summary: Summary,
}

impl Run {
    /// Safe and satisfied.
    pub fn success(&self) -> bool {
        self.summary.success()
    }

    /// `report.json`: the report, with the vehicle section for a quadrotor.
    pub fn report_json(&self) -> serde_json::Result<String> {
        match &self.vehicle {
            Some(v) => serde_json::to_string_pretty(&report::vehicle::QuadrotorReport { report: &self.report, vehicle: &v.report }),
            None => serde_json::to_string_pretty(&self.report),
        }
    }

    /// The agent's first-satisfaction times of the spec's conjuncts (the goal visits plotted).
    pub fn visits(&self) -> Vec<f64> {
        self.report.agent.conjuncts.iter().filter_map(|c| c.first_time).collect()
    }
}

/// The rigid body's side of a quadrotor run.
#[derive(Clone, Debug)]
pub struct Vehicle {
    /// The vehicle's parameters.
    pub params: QuadrotorParams,
    /// Its columns (velocity, reference, thrust, moment, tilt, errors).
    pub trace: VehicleTrace,
    /// Its final state (Lee frame).
    pub final_state: RigidBody,
    /// The `vehicle` section of the report.
    pub report: VehicleReport,
}

/// Why a run did not produce a report.
#[derive(Clone, Debug, PartialEq)]
pub enum RunError {
    /// The HOCBF was asked for but the program has none (no `hocbf` block; see
    /// [`LoadOptions::with_baseline`]).
    NoBaseline,
    /// The quadrotor cannot be flown (E0513), labelled at its `plant` item.
    Quadrotor {
        /// What is wrong.
        error: QuadrotorError,
        /// The `plant` item.
        span: Span,
    },
    /// The trace could not be monitored.
    Monitor(crate::monitor::EvalError),
    /// The HOCBF baseline did not compile (when [`compare`] compiles it).
    Baseline(Diagnostic),
}

impl RunError {
    /// The error as a coded diagnostic: E0513 for the quadrotor, the baseline's own, E0413 for
    /// a missing baseline, and E0504 for a trace that could not be monitored (a run stopped by
    /// a non-finite number before it recorded a usable sample: never a verdict). Always `Some`.
    pub fn diagnostic(&self) -> Option<Diagnostic> {
        use crate::diagnostics::Code;
        match self {
            RunError::Quadrotor { error, span } => Some(crate::diagnostics::messages::quadrotor_error(error, *span)),
            RunError::Baseline(d) => Some(d.clone()),
            RunError::NoBaseline => Some(Diagnostic::error(Code::E0413, self.to_string())),
            RunError::Monitor(e) => Some(
                Diagnostic::error(Code::E0504, format!("the run's trace could not be monitored ({e:?}): there is no verdict"))
                    .note("a run stopped by a non-finite number (a state, an input or a distance beyond the range of f64) before it recorded a usable sample"),
            ),
        }
    }
}

impl std::fmt::Display for RunError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            RunError::NoBaseline => write!(f, "the program has no HOCBF controller (no `hocbf` block)"),
            RunError::Quadrotor { .. } => write!(f, "the quadrotor cannot be flown (E0513)"),
            RunError::Monitor(e) => write!(f, "the trace could not be monitored: {e:?}"),
            RunError::Baseline(d) => write!(f, "the HOCBF baseline does not compile: {}", d.message),
        }
    }
}

fn timing(compile_ms: f64, simulate_ms: f64, samples: usize) -> Timing {
    Timing { compile_ms, simulate_ms, report_ms: 0.0, steps_per_second: samples.saturating_sub(1) as f64 / (simulate_ms / 1e3).max(1e-12) }
}

/// Simulates `loaded` with `controller` and reports the run.
///
/// The ERG on a quadrotor plant flies the rigid body under the geometric controller on the ERG
/// loop of its reference model (`sim::quadrotor::simulate`, docs/method.md#quadrotor), and the
/// report is the vehicle's; on every other plant the ERG loop runs on the plant itself
/// (`sim::erg`). The HOCBF runs the baseline's own QP loop (`sim::hocbf`) and needs
/// `loaded.program.hocbf` (compiled when the file has a `hocbf` block, the controller is
/// `hocbf`, or [`LoadOptions::with_baseline`]).
pub fn simulate(loaded: &Loaded, controller: Controller) -> Result<Run, RunError> {
    match controller {
        Controller::Erg => match loaded.quadrotor() {
            Some((params, span)) => fly(loaded, params, span),
            None => {
                let start = Instant::now();
                let trace = crate::sim::erg::simulate(&loaded.program);
                finish_run(loaded, controller, trace, start.elapsed().as_secs_f64() * 1e3)
            }
        },
        Controller::Hocbf => {
            let baseline = loaded.program.hocbf.as_ref().ok_or(RunError::NoBaseline)?;
            run_baseline(loaded, baseline)
        }
    }
}

fn run_baseline(loaded: &Loaded, baseline: &HocbfProgram) -> Result<Run, RunError> {
    let start = Instant::now();
    let trace = crate::sim::hocbf::simulate(&loaded.program, baseline);
    finish_run(loaded, Controller::Hocbf, trace, start.elapsed().as_secs_f64() * 1e3)
}

fn finish_run(loaded: &Loaded, controller: Controller, trace: Trace, simulate_ms: f64) -> Result<Run, RunError> {
    let report_start = Instant::now();
    let mut report = report::report(
        &loaded.mission,
        &loaded.source,
        &loaded.program,
        &trace,
        controller.name(),
        timing(loaded.compile_ms, simulate_ms, trace.len()),
    )
    .map_err(RunError::Monitor)?;
    report.timing.report_ms = report_start.elapsed().as_secs_f64() * 1e3;
    report.compile_events = report::compile_events(&loaded.source, &loaded.warnings);
    let summary = Summary::of(controller, &report, &trace);
    Ok(Run { controller, trace, vehicle: None, report, summary })
}

fn fly(loaded: &Loaded, params: QuadrotorParams, span: Span) -> Result<Run, RunError> {
    let start = Instant::now();
    let run =
        quadrotor::simulate(&loaded.program, &params, &QuadrotorOptions::default()).map_err(|error| RunError::Quadrotor { error, span })?;
    let simulate_ms = start.elapsed().as_secs_f64() * 1e3;
    let report_start = Instant::now();
    let (mut report, vehicle_report) = report::vehicle::quadrotor_report(
        &loaded.mission,
        &loaded.source,
        &loaded.program,
        &params,
        &run,
        timing(loaded.compile_ms, simulate_ms, run.trace.len()),
    )
    .map_err(RunError::Monitor)?;
    report.timing.report_ms = report_start.elapsed().as_secs_f64() * 1e3;
    report.compile_events = report::compile_events(&loaded.source, &loaded.warnings);
    let summary = Summary::of(Controller::Erg, &report, &run.trace);
    let vehicle = Vehicle { params, trace: run.vehicle, final_state: run.final_state, report: vehicle_report };
    Ok(Run { controller: Controller::Erg, trace: run.trace, vehicle: Some(vehicle), report, summary })
}

/// Every controller of a mission on the same mission.
#[derive(Clone, Debug)]
pub struct Comparison {
    /// One run per controller of [`controllers`], ERG first.
    pub runs: Vec<Run>,
    /// The HOCBF baseline's settings, when it ran.
    pub baseline: Option<HocbfProgram>,
    /// Warnings of compiling the baseline here (when `loaded` had none compiled).
    pub warnings: Vec<Diagnostic>,
}

impl Comparison {
    /// Every run safe and satisfied.
    pub fn success(&self) -> bool {
        self.runs.iter().all(Run::success)
    }

    /// `compare.json`.
    pub fn report<'a>(&'a self, loaded: &'a Loaded) -> report::compare::CompareReport<'a> {
        use report::compare::{CompareReport, CompareRun, Settings};
        let runs = self
            .runs
            .iter()
            .map(|r| CompareRun {
                summary: &r.summary,
                settings: match (r.controller, &self.baseline) {
                    (Controller::Erg, _) => Settings::erg(&loaded.program),
                    (Controller::Hocbf, Some(h)) => Settings::hocbf(h),
                    (Controller::Hocbf, None) => Settings::erg(&loaded.program),
                },
                report: &r.report,
                vehicle: r.vehicle.as_ref().map(|v| &v.report),
            })
            .collect();
        CompareReport { schema: report::compare::COMPARE_SCHEMA, mission: &loaded.mission.name, runs }
    }
}

/// Runs every controller of [`controllers`] on `loaded` with [`simulate`] — so the ERG run is
/// exactly `simulate`'s, the rigid body included for a quadrotor. The HOCBF uses
/// `loaded.program.hocbf` when compiled (load with [`LoadOptions::with_baseline`]), else it is
/// compiled here with the defaults of [`compiler::hocbf::settings`].
pub fn compare(loaded: &Loaded) -> Result<Comparison, RunError> {
    let mut runs = vec![simulate(loaded, Controller::Erg)?];
    let mut warnings = Vec::new();
    let mut baseline = None;
    if hocbf_supported(&loaded.mission) {
        let h = match &loaded.program.hocbf {
            Some(h) => h.clone(),
            None => {
                let mut mission = loaded.mission.clone();
                mission.hocbf = compiler::hocbf::settings(&mission);
                let mut ws = Vec::new();
                let h = compiler::hocbf::compile_hocbf(&mission, &loaded.program, &mut ws)
                    .map_err(|e| RunError::Baseline(Diagnostic::from(&e)))?;
                warnings.extend(ws.iter().map(Diagnostic::from));
                h
            }
        };
        runs.push(run_baseline(loaded, &h)?);
        baseline = Some(h);
    }
    Ok(Comparison { runs, baseline, warnings })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn codes(fe: &FrontEnd) -> Vec<String> {
        fe.diagnostics.iter().map(|d| d.code.to_string()).collect()
    }

    #[test]
    fn a_syntax_error_does_not_hide_the_other_items_problems() {
        // A broken region and, in the items that parse, an unknown key and a negative radius.
        let src = "\
plant double_integrator { kp = -6, kd = -4, start = (0, 0), colour = 1 }
region goal = circle((3, 4) 0.5)
obstacle rock = circle((1, 1), -1)
spec F[5, 30] in(goal)
";
        let fe = front_end(0, src, &CheckOptions::default());
        assert_eq!(codes(&fe), ["E0206", "E0101", "E0401"], "{:#?}", fe.diagnostics);
        assert!(fe.mission.is_none());
        // `goal` is not reported unknown: its item is the broken one.
        assert_eq!(fe.ast.as_ref().map(|a| a.items.len()), Some(3));
    }

    #[test]
    fn what_only_follows_from_a_broken_item_is_not_reported() {
        // The plant is broken: no E0214 (no position) for `in(goal)`, no unknown `x`.
        let src = "plant double_integrator { kp -6 }\nregion goal = circle((3, 4), 1)\nspec F[5, 30] in(goal) & G[0, 30] x < 9\n";
        assert_eq!(codes(&front_end(0, src, &CheckOptions::default())), ["E0101"]);
        // The spec is broken: no E0204 (no spec), no W0201 (`goal` unused).
        let src = "signal x, y\nregion goal = circle((3, 4), 1)\nspec F[5, 30] in(goal) &\n";
        assert_eq!(codes(&front_end(0, src, &CheckOptions::default())), ["E0101"]);
        // But a name nothing declares is still unknown.
        let src = "signal x, y\nparam p = 1 +\nspec F[0, p] in(nowhere)\n";
        let fe = front_end(0, src, &CheckOptions::default());
        assert_eq!(codes(&fe), ["E0101", "E0201"], "{:#?}", fe.diagnostics);
    }
}
