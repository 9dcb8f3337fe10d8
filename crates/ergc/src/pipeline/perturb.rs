//! `ergc simulate --perturb N`: the compiled controller against N perturbed copies of its plant
//! (docs/method.md#perturbed-runs).
//!
//! The program is compiled once, for the nominal model. Each copy changes the world it runs in,
//! never the controller's model: the start state (every component offset by at most
//! [`Perturbation::start`]), the gain the plant really applies (every entry of K scaled by
//! 1 + δ, |δ| ≤ [`Perturbation::gain`]), the control period (dt times one of
//! [`Perturbation::dt_factors`]; the controller then samples, predicts and steps at that period)
//! and a bounded input disturbance (|w_i| ≤ [`Perturbation::input`], piecewise constant over
//! [`Perturbation::hold`] seconds). The governor, the DSM and the safe step compute with the
//! nominal model, so a copy may be unsafe: that is what the check measures.
//!
//! Determinism: copy i draws from the ChaCha8 stream i of the seed, so a copy is the same
//! whatever the thread count or the shard it runs in; shard `i/N` runs the i-th of N contiguous
//! slices of the copies ([`shard_range`]), and the shards' rows concatenate to the whole check.

use rand_chacha::rand_core::{Rng, SeedableRng};
use rayon::prelude::*;
use serde::Serialize;

use super::Loaded;
use crate::check::typed::Controller;
use crate::compile::Program;
use crate::report::summary::Summary;
use crate::report::sweep::shard_range;
use crate::sim::erg::{Simulator, Truth};
use crate::sim::quadrotor::{QuadrotorOptions, QuadrotorParams, VehicleTruth};

/// How large the perturbations are.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Perturbation {
    /// Largest offset of each start-state component (the output's unit, and its derivatives').
    pub start: f64,
    /// Largest relative change of each entry of the plant's gain K.
    pub gain: f64,
    /// The control period is dt times one of these, drawn uniformly.
    pub dt_factors: Vec<f64>,
    /// Largest |w_i| of the input disturbance.
    pub input: f64,
    /// The disturbance is drawn anew every `hold` seconds (at least once per step).
    pub hold: f64,
}

impl Default for Perturbation {
    /// ±0.05 on each start component, ±10 % on each gain entry, dt × ½, 1 or 2, |w_i| ≤ 0.1
    /// held 0.5 s: the perturbations of the kind a reviewer tries first (docs/method.md#perturbed-runs).
    fn default() -> Self {
        Perturbation { start: 0.05, gain: 0.1, dt_factors: vec![0.5, 1.0, 2.0], input: 0.1, hold: 0.5 }
    }
}

/// What to run.
#[derive(Clone, Debug, Default)]
pub struct PerturbOptions {
    /// Copies in the whole check.
    pub copies: usize,
    /// The seed of every draw.
    pub seed: u64,
    /// The magnitudes.
    pub perturbation: Perturbation,
    /// Run only slice i of N.
    pub shard: Option<(usize, usize)>,
    /// Worker threads (`None`: rayon's global pool).
    pub threads: Option<usize>,
}

/// Why a check did not run.
#[derive(Clone, Debug, PartialEq)]
pub enum PerturbError {
    /// The mission runs the HOCBF baseline, which has no governor model to hold fixed.
    Baseline,
    /// A magnitude is negative or not finite, a dt factor not positive, or no copy asked for.
    Bad(String),
    /// More copies than [`crate::limits::MAX_SWEEP_RUNS`].
    TooMany(usize),
    /// A shard `i/N` without `i < N`.
    Shard((usize, usize)),
    /// The worker threads could not be started.
    Threads(String),
    /// The caller's cancellation check answered `true`.
    Cancelled,
}

impl std::fmt::Display for PerturbError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            PerturbError::Baseline => write!(f, "--perturb runs the ERG controller only"),
            PerturbError::Bad(why) => write!(f, "{why}"),
            PerturbError::TooMany(n) => write!(f, "--perturb {n}: at most {} copies", crate::limits::MAX_SWEEP_RUNS),
            PerturbError::Shard((i, n)) => write!(f, "shard {i}/{n}: need 0 ≤ i < N"),
            PerturbError::Threads(why) => write!(f, "{why}"),
            PerturbError::Cancelled => write!(f, "the check was cancelled"),
        }
    }
}

impl PerturbError {
    /// The error as a coded diagnostic (E0415, the code of a run request that cannot be made).
    pub fn diagnostic(&self) -> crate::diagnostics::Diagnostic {
        use crate::diagnostics::{Code, Diagnostic};
        let d = Diagnostic::error(Code::E0415, self.to_string());
        match self {
            PerturbError::Baseline => d.help("drop `--controller hocbf` (or the file's `controller = hocbf`) to check the ERG controller"),
            _ => d,
        }
    }
}

/// One copy's draw.
#[derive(Clone, Debug, Serialize)]
pub struct Draw {
    /// The copy's index in the whole check.
    pub index: usize,
    /// The start-state offset δx₀.
    pub start_offset: Vec<f64>,
    /// The largest |δ| over K's entries.
    pub gain_change: f64,
    /// The control period, s.
    pub dt: f64,
    /// The largest |w_i| drawn.
    pub input: f64,
}

/// One copy: its draw and its run's summary (`None`: it could not run, `error` says why).
#[derive(Clone, Debug, Serialize)]
pub struct CopyRun {
    /// The draw.
    pub draw: Draw,
    /// The run.
    pub summary: Option<Summary>,
    /// The report's `satisfaction` (`verified`, `observed`, `not satisfied`, `failed`).
    pub satisfaction: String,
    /// Why it did not run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub error: Option<String>,
}

impl CopyRun {
    /// Safe (a copy that did not run is not).
    pub fn safe(&self) -> bool {
        self.summary.as_ref().is_some_and(|s| s.safe)
    }

    /// Safe and satisfied.
    pub fn success(&self) -> bool {
        self.summary.as_ref().is_some_and(Summary::success)
    }
}

/// A finished check (or shard of one).
#[derive(Clone, Debug, Serialize)]
pub struct Perturbed {
    /// The mission.
    pub mission: String,
    /// The seed.
    pub seed: u64,
    /// The magnitudes.
    pub perturbation: Perturbation,
    /// The plant is a quadrotor: the gain perturbation scales the vehicle's mass and inertia,
    /// the start one its position and velocity, the disturbance is an acceleration.
    pub vehicle: bool,
    /// Copies in the whole check.
    pub total: usize,
    /// The copies of this shard, in index order.
    pub copies: Vec<CopyRun>,
}

/// The worst value of one figure over the copies, and which copy.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Worst {
    /// The value.
    pub value: f64,
    /// The copy's index.
    pub copy: usize,
}

impl Perturbed {
    /// Copies that ran safe.
    pub fn safe(&self) -> usize {
        self.copies.iter().filter(|c| c.safe()).count()
    }

    /// Copies that ran safe and satisfied.
    pub fn satisfied(&self) -> usize {
        self.copies.iter().filter(|c| c.success()).count()
    }

    /// Copies whose satisfaction is `verified`.
    pub fn verified(&self) -> usize {
        self.copies.iter().filter(|c| c.satisfaction == "verified").count()
    }

    /// The smallest value of `f` over the copies that ran (NaN counts as the worst).
    fn worst(&self, f: impl Fn(&Summary) -> Option<f64>) -> Option<Worst> {
        let mut best: Option<Worst> = None;
        for c in &self.copies {
            let Some(v) = c.summary.as_ref().and_then(&f) else { continue };
            let worse = best.is_none_or(|b| v.is_nan() || v < b.value);
            if worse && best.is_none_or(|b| !b.value.is_nan()) {
                best = Some(Worst { value: v, copy: c.draw.index });
            }
        }
        best
    }

    /// The smallest agent robustness.
    pub fn worst_robustness(&self) -> Option<Worst> {
        self.worst(|s| Some(s.robustness))
    }

    /// The smallest Δ.
    pub fn worst_dsm(&self) -> Option<Worst> {
        self.worst(|s| s.min_dsm)
    }

    /// The smallest agent clearance.
    pub fn worst_clearance(&self) -> Option<Worst> {
        self.worst(|s| s.min_clearance.is_finite().then_some(s.min_clearance))
    }

    /// The largest slack (as its negative, the worst being the smallest).
    pub fn most_slack(&self) -> Option<Worst> {
        self.worst(|s| Some(-s.max_slack)).map(|w| Worst { value: -w.value, copy: w.copy })
    }

    /// The text `ergc simulate --perturb` prints.
    pub fn text(&self) -> String {
        use crate::number::fixed;
        use std::fmt::Write;
        let p = &self.perturbation;
        let n = self.copies.len();
        let mut s = String::new();
        let factors: Vec<String> = p.dt_factors.iter().map(|f| crate::number::Plain(*f).to_string()).collect();
        let _ = writeln!(
            s,
            "mission `{}`: {} perturbed cop{} (seed {}{}): start ±{} per {}, {} ±{} %, dt × {{{}}}, {} |w_i| ≤ {} held {} s",
            self.mission,
            n,
            if n == 1 { "y" } else { "ies" },
            self.seed,
            if n == self.total { String::new() } else { format!(", {n} of {}", self.total) },
            crate::number::Plain(p.start),
            if self.vehicle { "component of the vehicle's start position and velocity" } else { "state component" },
            if self.vehicle { "the vehicle's mass and each principal inertia" } else { "gain per entry of K" },
            crate::number::Plain(p.gain * 100.0),
            factors.join(", "),
            if self.vehicle { "acceleration disturbance" } else { "input disturbance" },
            crate::number::Plain(p.input),
            crate::number::Plain(p.hold),
        );
        let _ = writeln!(s, "  safe:                {} / {n}", self.safe());
        let _ = writeln!(s, "  safe and satisfied:  {} / {n} (verified {}, the rest observed)", self.satisfied(), self.verified());
        let line = |s: &mut String, what: &str, w: Option<Worst>| {
            if let Some(w) = w {
                let _ = writeln!(s, "  {what:<17} {:>9}  (copy {})", fixed(w.value, 3), w.copy);
            }
        };
        line(&mut s, "worst robustness", self.worst_robustness());
        line(&mut s, "worst min Δ", self.worst_dsm());
        line(&mut s, "worst clearance", self.worst_clearance());
        match self.most_slack() {
            Some(w) if crate::sim::trace::slack_used(w.value) => line(&mut s, "most slack", Some(w)),
            Some(_) => {
                let _ = writeln!(s, "  no copy used slack");
            }
            None => {}
        }
        let failed: Vec<String> = self.copies.iter().filter(|c| !c.success()).map(|c| c.draw.index.to_string()).take(20).collect();
        if !failed.is_empty() {
            let more = self.copies.iter().filter(|c| !c.success()).count() - failed.len();
            let _ = writeln!(
                s,
                "  not safe and satisfied: copies {}{} (perturb.csv has every draw)",
                failed.join(", "),
                if more > 0 { format!(" and {more} more") } else { String::new() }
            );
        }
        s
    }

    /// `perturb.csv`: one line per copy, its draw and its run's figures.
    pub fn csv(&self) -> String {
        use std::fmt::Write;
        let mut s = String::from(
            "copy,dt,max_start_offset,max_gain_change,max_input,safe,satisfied,satisfaction,robustness,t_a,min_dsm,min_clearance,max_slack,slack_samples,max_input_used\n",
        );
        let num = |v: f64| if v.is_finite() { crate::number::Plain(v).to_string() } else { String::new() };
        for c in &self.copies {
            let d = &c.draw;
            let offset = d.start_offset.iter().fold(0.0f64, |a, v| a.max(v.abs()));
            let _ = write!(s, "{},{},{},{},{},", d.index, num(d.dt), num(offset), num(d.gain_change), num(d.input));
            match &c.summary {
                Some(r) => {
                    let _ = writeln!(
                        s,
                        "{},{},{},{},{},{},{},{},{},{}",
                        r.safe,
                        r.satisfied,
                        c.satisfaction,
                        num(r.robustness),
                        r.t_a.map(num).unwrap_or_default(),
                        r.min_dsm.map(num).unwrap_or_default(),
                        num(r.min_clearance),
                        num(r.max_slack),
                        r.slack_samples,
                        num(r.max_input)
                    );
                }
                None => {
                    let _ = writeln!(s, "false,false,failed,,,,,,,");
                }
            }
        }
        s
    }
}

/// A uniform draw in [−1, 1].
fn symmetric(rng: &mut rand_chacha::ChaCha8Rng) -> f64 {
    let unit = (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
    2.0 * unit - 1.0
}

/// What a copy's controller runs against: the plant's true gain and disturbance, or (a
/// quadrotor) the true vehicle beside the file's, which the controller computes with.
enum World {
    Plant(Truth),
    Vehicle(VehicleTruth, QuadrotorParams),
}

/// The generator of copy `index`: stream `index` of the seed.
fn stream(seed: u64, index: usize) -> rand_chacha::ChaCha8Rng {
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index as u64);
    rng
}

/// A disturbance of `width` components per step, each `|w_i| ≤ size` drawn anew every `hold`
/// steps, over steps 0..=steps; and its largest |w_i|.
fn disturbance(rng: &mut rand_chacha::ChaCha8Rng, size: f64, width: usize, hold: usize, steps: usize) -> (Vec<f64>, f64) {
    let mut w = Vec::with_capacity((steps + 1) * width);
    let mut block = vec![0.0; width];
    let mut largest = 0.0f64;
    for k in 0..=steps {
        if k % hold == 0 {
            for b in block.iter_mut() {
                *b = size * symmetric(rng);
                largest = largest.max(b.abs());
            }
        }
        w.extend_from_slice(&block);
    }
    (w, largest)
}

/// The controller at period `dt`: the nominal program with Φ, Γ of its model re-discretised
/// (the funnels are functions of continuous time).
fn at_period(program: &Program, dt: f64, steps: usize) -> Result<Program, String> {
    let pl = &program.plant;
    let mut controller = program.clone();
    if dt != program.simulate.dt {
        let (a, b, k) = (pl.a.to_dmatrix(), pl.b.to_dmatrix(), pl.k.to_dmatrix());
        let (mx, mu) = (pl.mx.to_dmatrix(), pl.mu.to_dmatrix());
        let (phi, gamma) = crate::linalg::zoh(&(&a + &b * &k), &(&b * (&mu - &k * &mx)), dt).map_err(|e| format!("{e:?}"))?;
        controller.plant.phi = crate::compile::to_matrix(&phi);
        controller.plant.gamma = crate::compile::to_matrix(&gamma);
    }
    controller.simulate.dt = dt;
    controller.simulate.steps = steps;
    Ok(controller)
}

/// Copy `index`'s draw, the controller it runs (the nominal program at the drawn period) and
/// the world the controller does not know.
///
/// A linear plant: the controller starts at the drawn state (it measures x), the plant applies
/// K' and receives u + w. A quadrotor (`vehicle`): the controller — the ERG on its reference
/// model and the geometric controller with the file's mass and inertia — starts as in the file,
/// and the rigid body starts offset in position and velocity, has its mass and each principal
/// inertia scaled by 1 + δ (|δ| ≤ the gain perturbation) and feels an acceleration disturbance.
fn draw(
    program: &Program,
    p: &Perturbation,
    seed: u64,
    index: usize,
    vehicle: Option<&QuadrotorParams>,
) -> Result<(Draw, Program, World), String> {
    use nalgebra::DMatrix;
    let mut rng = stream(seed, index);
    let pl = &program.plant;
    let (n, m) = (pl.n, pl.m);
    // The vehicle's start: 3 position and 3 velocity offsets; its model error: mass and inertia.
    let (offsets, scales, width) = match vehicle {
        Some(_) => (6, 4, 3),
        None => (n, m * n, m),
    };
    let start_offset: Vec<f64> = (0..offsets).map(|_| p.start * symmetric(&mut rng)).collect();
    let scale: Vec<f64> = (0..scales).map(|_| 1.0 + p.gain * symmetric(&mut rng)).collect();
    let factor = p.dt_factors[(rng.next_u64() % p.dt_factors.len() as u64) as usize];
    let dt = program.simulate.dt * factor;
    let steps = crate::limits::steps(dt, program.simulate.horizon).map_err(|e| format!("dt = {dt} s: {e:?}"))?;
    let hold = ((p.hold / dt).round() as usize).max(1);
    let (w, input) = disturbance(&mut rng, p.input, width, hold, steps);
    let gain_change = scale.iter().fold(0.0f64, |acc, s| acc.max((s - 1.0).abs()));
    let mut controller = at_period(program, dt, steps)?;
    let draw = Draw { index, start_offset, gain_change, dt, input };
    if let Some(params) = vehicle {
        let o = &draw.start_offset;
        let truth = VehicleTruth {
            mass: params.mass * scale[0],
            inertia: [params.inertia[0] * scale[1], params.inertia[1] * scale[2], params.inertia[2] * scale[3]],
            start_position: [o[0], o[1], o[2]],
            start_velocity: [o[3], o[4], o[5]],
            w: w.chunks_exact(3).map(|c| [c[0], c[1], c[2]]).collect(),
        };
        return Ok((draw, controller, World::Vehicle(truth, params.clone())));
    }
    for (x, d) in controller.plant.x0.iter_mut().zip(&draw.start_offset) {
        *x += d;
    }
    let (a, b, k) = (pl.a.to_dmatrix(), pl.b.to_dmatrix(), pl.k.to_dmatrix());
    let (mx, mu) = (pl.mx.to_dmatrix(), pl.mu.to_dmatrix());
    let zoh = |a_cl: &DMatrix<f64>, e: &DMatrix<f64>| crate::linalg::zoh(a_cl, e, dt).map_err(|e| format!("{e:?}"));
    let k_true = DMatrix::from_fn(m, n, |i, j| k[(i, j)] * scale[i * n + j]);
    let a_cl = &a + &b * &k_true;
    let (phi, gamma) = zoh(&a_cl, &(&b * (&mu - &k_true * &mx)))?;
    let (_, gamma_w) = zoh(&a_cl, &b)?;
    let truth = Truth {
        k: crate::compile::to_matrix(&k_true),
        phi: crate::compile::to_matrix(&phi),
        gamma: crate::compile::to_matrix(&gamma),
        gamma_w: crate::compile::to_matrix(&gamma_w),
        w,
    };
    Ok((draw, controller, World::Plant(truth)))
}

/// Checks the options before anything runs.
fn validate(loaded: &Loaded, options: &PerturbOptions) -> Result<(), PerturbError> {
    if loaded.controller() != Controller::Erg {
        return Err(PerturbError::Baseline);
    }
    let p = &options.perturbation;
    if options.copies == 0 {
        return Err(PerturbError::Bad("--perturb 0: ask for at least one copy".into()));
    }
    if options.copies as u64 > crate::limits::MAX_SWEEP_RUNS {
        return Err(PerturbError::TooMany(options.copies));
    }
    for (name, v) in [("start", p.start), ("gain", p.gain), ("input", p.input)] {
        if !(v.is_finite() && v >= 0.0) {
            return Err(PerturbError::Bad(format!("the {name} perturbation must be finite and ≥ 0, not {v}")));
        }
    }
    if !(p.hold.is_finite() && p.hold > 0.0) {
        return Err(PerturbError::Bad(format!("the disturbance's hold must be finite and > 0, not {}", p.hold)));
    }
    if p.dt_factors.is_empty() || p.dt_factors.iter().any(|f| !(f.is_finite() && *f > 0.0)) {
        return Err(PerturbError::Bad("the dt factors must be finite and > 0 (at least one)".into()));
    }
    if let Some((i, n)) = options.shard {
        if n == 0 || i >= n {
            return Err(PerturbError::Shard((i, n)));
        }
    }
    Ok(())
}

/// Runs the check of `loaded` (its program compiled once), in parallel. `progress` is called
/// once per finished copy; `cancelled` is asked before each copy starts.
///
/// Guarantees: copies are in index order whatever the thread count; copy i is the same in every
/// shard and thread layout; each copy's verdicts are those of [`crate::report::report`] on its own
/// trace, with its between-sample checks re-integrating the true gain and the disturbance.
pub fn perturb(
    loaded: &Loaded,
    options: &PerturbOptions,
    progress: &(dyn Fn(&CopyRun) + Sync),
    cancelled: &(dyn Fn() -> bool + Sync),
) -> Result<Perturbed, PerturbError> {
    validate(loaded, options)?;
    let range = shard_range(options.copies, options.shard);
    let work = || -> Vec<Option<CopyRun>> {
        range
            .clone()
            .into_par_iter()
            .map(|index| {
                if cancelled() {
                    return None;
                }
                let copy = run_copy(loaded, options, index);
                progress(&copy);
                Some(copy)
            })
            .collect()
    };
    let copies = match options.threads {
        Some(t) => rayon::ThreadPoolBuilder::new().num_threads(t).build().map_err(|e| PerturbError::Threads(e.to_string()))?.install(work),
        None => work(),
    };
    let copies: Option<Vec<CopyRun>> = copies.into_iter().collect();
    let copies = copies.ok_or(PerturbError::Cancelled)?;
    Ok(Perturbed {
        mission: loaded.mission.name.clone(),
        seed: options.seed,
        perturbation: options.perturbation.clone(),
        vehicle: loaded.quadrotor().is_some(),
        total: options.copies,
        copies,
    })
}

fn run_copy(loaded: &Loaded, options: &PerturbOptions, index: usize) -> CopyRun {
    let failed = |draw: Draw, error: String| CopyRun { draw, summary: None, satisfaction: "failed".into(), error: Some(error) };
    let vehicle = loaded.quadrotor().map(|(params, _)| params);
    let (draw, controller, world) = match draw(&loaded.program, &options.perturbation, options.seed, index, vehicle.as_ref()) {
        Ok(d) => d,
        Err(e) => {
            let d = Draw { index, start_offset: vec![], gain_change: f64::NAN, dt: f64::NAN, input: f64::NAN };
            return failed(d, e);
        }
    };
    let timing = crate::report::Timing::default();
    let (report, trace) = match &world {
        World::Plant(truth) => {
            let trace = Simulator::with_truth(&controller, truth).run();
            // The report's re-integration between samples uses the plant's K: the true one.
            let mut plant = controller.clone();
            plant.plant.k = truth.k.clone();
            (crate::report::report(&loaded.mission, &loaded.source, &plant, &trace, Controller::Erg.name(), timing), trace)
        }
        World::Vehicle(truth, params) => {
            let run = match crate::sim::quadrotor::simulate_in(&controller, params, &QuadrotorOptions::default(), Some(truth)) {
                Ok(run) => run,
                Err(e) => return failed(draw, format!("{e:?}")),
            };
            // The report's vehicle is the one flown: its clearance at every sub-step, its
            // tracking error against the reference model's clearance.
            let flown = QuadrotorParams { mass: truth.mass, inertia: truth.inertia, ..params.clone() };
            let report = crate::report::vehicle::quadrotor_report(&loaded.mission, &loaded.source, &controller, &flown, &run, timing)
                .map(|(report, _)| report);
            (report, run.trace)
        }
    };
    match report {
        Ok(report) => {
            let mut summary = Summary::of(Controller::Erg, &report, &trace);
            summary.wall_ms = 0.0;
            CopyRun { draw, summary: Some(summary), satisfaction: report.verdict.satisfaction.clone(), error: None }
        }
        Err(e) => failed(draw, format!("{e:?}")),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn loaded(text: &str) -> Loaded {
        super::super::load(0, text, &Default::default()).expect("compiles")
    }

    const MISSION: &str = "plant double_integrator { kp = -4, kd = -4, start = (0, 0) }\n\
        region goal = circle((3, 0), 0.6)\nobstacle rock = circle((1.5, 1.2), 0.4)\n\
        spec F[0, 15] in(goal)\nsimulate { dt = 0.05, horizon = 15 }\n";

    /// No perturbation at all: every copy is the nominal run, sample for sample.
    #[test]
    fn zero_perturbation_is_the_nominal_run() {
        let l = loaded(MISSION);
        let nominal = crate::sim::erg::simulate(&l.program);
        let p = Perturbation { start: 0.0, gain: 0.0, dt_factors: vec![1.0], input: 0.0, hold: 0.5 };
        let (_, controller, World::Plant(truth)) = draw(&l.program, &p, 7, 3, None).unwrap() else { panic!("a linear plant") };
        let run = Simulator::with_truth(&controller, &truth).run();
        assert_eq!(run.len(), nominal.len());
        for i in 0..l.program.plant.n {
            for (a, b) in run.x[i].iter().zip(&nominal.x[i]) {
                assert!((a - b).abs() <= 1e-12 * (1.0 + b.abs()), "{a} vs {b}");
            }
        }
    }

    /// The truth moves the state by Φ'x + Γ'g + Γ_w w: checked against an independent fine
    /// RK4 integration of ẋ = Ax + B(K'(x − M_x g) + M_u g + w) over one step.
    #[test]
    fn the_truth_is_the_perturbed_continuous_plant() {
        let l = loaded(MISSION);
        let p = Perturbation { start: 0.2, gain: 0.3, dt_factors: vec![2.0], input: 0.5, hold: 0.1 };
        let (_, controller, World::Plant(truth)) = draw(&l.program, &p, 11, 0, None).unwrap() else { panic!("a linear plant") };
        let pl = &controller.plant;
        let (a, b, mx, mu, k) = (pl.a.to_dmatrix(), pl.b.to_dmatrix(), pl.mx.to_dmatrix(), pl.mu.to_dmatrix(), truth.k.to_dmatrix());
        let x0 = nalgebra::DVector::from_vec(pl.x0.clone());
        let g = nalgebra::DVector::from_vec(vec![0.7, -0.3]);
        let w = nalgebra::DVector::from_vec(truth.w[..pl.m].to_vec());
        let f = |x: &nalgebra::DVector<f64>| &a * x + &b * (&k * (x - &mx * &g) + &mu * &g + &w);
        let (mut x, steps) = (x0.clone(), 4000);
        let h = controller.simulate.dt / steps as f64;
        for _ in 0..steps {
            let k1 = f(&x);
            let k2 = f(&(&x + &k1 * (h / 2.0)));
            let k3 = f(&(&x + &k2 * (h / 2.0)));
            let k4 = f(&(&x + &k3 * h));
            x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        }
        let exact = truth.phi.to_dmatrix() * &x0 + truth.gamma.to_dmatrix() * &g + truth.gamma_w.to_dmatrix() * &w;
        assert!((exact - x).amax() < 1e-9);
        assert_eq!(controller.simulate.dt, 0.1);
    }

    /// Copies depend on (seed, index) only: a shard's copies are the whole check's.
    #[test]
    fn copies_do_not_depend_on_shards_or_threads() {
        let l = loaded(MISSION);
        let options = |shard, threads| PerturbOptions { copies: 6, seed: 5, perturbation: Perturbation::default(), shard, threads };
        let whole = perturb(&l, &options(None, Some(2)), &|_| {}, &|| false).unwrap();
        let mut parts = perturb(&l, &options(Some((0, 2)), Some(1)), &|_| {}, &|| false).unwrap().csv();
        let second = perturb(&l, &options(Some((1, 2)), Some(1)), &|_| {}, &|| false).unwrap().csv();
        parts.push_str(second.split_once('\n').unwrap().1);
        assert_eq!(whole.csv(), parts);
        assert_eq!(whole.copies.len(), 6);
        // Different seeds draw differently.
        let other = perturb(&l, &PerturbOptions { seed: 6, ..options(None, None) }, &|_| {}, &|| false).unwrap();
        assert_ne!(other.csv(), whole.csv());
    }

    /// A disturbance far beyond what the margins absorb makes copies unsafe, and the check
    /// says so: a verdict is never more favourable than the trace.
    #[test]
    fn a_large_disturbance_is_seen() {
        let l = loaded(MISSION);
        let p = Perturbation { start: 0.0, gain: 0.0, dt_factors: vec![1.0], input: 20.0, hold: 2.0 };
        let r = perturb(&l, &PerturbOptions { copies: 4, seed: 1, perturbation: p, shard: None, threads: Some(1) }, &|_| {}, &|| false)
            .unwrap();
        assert!(r.safe() < 4 || r.satisfied() < 4, "{}", r.text());
        let small = Perturbation { start: 0.0, gain: 0.0, dt_factors: vec![1.0], input: 0.0, hold: 2.0 };
        let r = perturb(&l, &PerturbOptions { copies: 2, seed: 1, perturbation: small, shard: None, threads: Some(1) }, &|_| {}, &|| false)
            .unwrap();
        assert_eq!((r.safe(), r.satisfied()), (2, 2), "{}", r.text());
    }

    /// A quadrotor's copies perturb the rigid body: with nothing perturbed a copy is the
    /// nominal flight (the vehicle's samples equal), and a disturbance far beyond what the
    /// geometric controller rejects within the obstacles' clearance is seen.
    #[test]
    fn a_quadrotor_copy_perturbs_the_vehicle() {
        let l = loaded(include_str!("../../../../specs/paper/quadrotor.stl"));
        let (params, _) = l.quadrotor().expect("a quadrotor");
        let none = Perturbation { start: 0.0, gain: 0.0, dt_factors: vec![1.0], input: 0.0, hold: 0.5 };
        let (_, controller, World::Vehicle(truth, _)) = draw(&l.program, &none, 4, 2, Some(&params)).unwrap() else {
            panic!("a vehicle world")
        };
        let nominal = crate::sim::quadrotor::simulate(&l.program, &params, &QuadrotorOptions::default()).unwrap();
        let copy = crate::sim::quadrotor::simulate_in(&controller, &params, &QuadrotorOptions::default(), Some(&truth)).unwrap();
        assert_eq!(copy.trace.y, nominal.trace.y);
        let r = perturb(&l, &PerturbOptions { copies: 2, seed: 1, perturbation: none, shard: None, threads: Some(1) }, &|_| {}, &|| false)
            .unwrap();
        assert_eq!((r.safe(), r.satisfied(), r.verified()), (2, 2, 2), "{}", r.text());
        assert!(r.text().contains("the vehicle's mass and each principal inertia"), "{}", r.text());
        let gust = Perturbation { start: 0.0, gain: 0.0, dt_factors: vec![1.0], input: 8.0, hold: 3.0 };
        let r = perturb(&l, &PerturbOptions { copies: 3, seed: 1, perturbation: gust, shard: None, threads: Some(1) }, &|_| {}, &|| false)
            .unwrap();
        assert!(r.copies.iter().any(|c| c.satisfaction != "verified" || !c.success()), "{}", r.text());
    }

    #[test]
    fn bad_options_are_refused() {
        let l = loaded(MISSION);
        let run = |copies, perturbation| {
            perturb(&l, &PerturbOptions { copies, seed: 0, perturbation, shard: None, threads: None }, &|_| {}, &|| false)
        };
        assert!(matches!(run(0, Perturbation::default()), Err(PerturbError::Bad(_))));
        assert!(matches!(run(1, Perturbation { start: -1.0, ..Perturbation::default() }), Err(PerturbError::Bad(_))));
        assert!(matches!(run(1, Perturbation { dt_factors: vec![0.0], ..Perturbation::default() }), Err(PerturbError::Bad(_))));
        assert!(matches!(run(1, Perturbation { hold: f64::NAN, ..Perturbation::default() }), Err(PerturbError::Bad(_))));
    }
}
