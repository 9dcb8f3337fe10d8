//! Iterative tuning of the feedback gains by gradient descent on the tracking loss (the paper's
//! "Iterative Tuning" with DiffTune; docs/method.md#tuning).
//!
//! `L(θ) = Σ_{t_k ≤ t_a} ‖C x_k − g_k‖² dt`, with t_a (the agent's completion time) fixed per
//! iteration from that iteration's run (the whole horizon when the agent never completes). The
//! gradient is exact for the discrete closed loop ([`sensitivity`], [`plant`]); a step is
//!
//! ```text
//! θ ← θ − s · max(‖θ‖, 1) · ∇L / ‖∇L‖
//! ```
//!
//! — a normalised step of relative length `s` (the loss is in m²·s and the gains in s⁻², so a raw
//! gradient step has no natural scale). A step that makes `A + BK` non-Hurwitz (or the mission
//! not compile) is halved until it does not, up to [`MAX_HALVINGS`] times. With the line search
//! (the default, [`TuneOptions::line_search`]) a stable step is then accepted only when the
//! trial's true loss — its own run, cut at its own t_a — is below the current iterate's, and
//! (from a safe, satisfied iterate) its run stays safe and satisfied; otherwise it is halved
//! again, up to [`MAX_LINE_SEARCH`] times (docs/method.md#tuning). Without it the table is plain
//! normalised gradient descent, and a step may raise the loss (W0421).
//!
//! The library does no IO: [`tune`] returns the iterations and the first and last traces;
//! `ergc tune` prints and writes them (`crate::tune::table::table`, `crate::tune::table::tune_csv`).

pub mod hessian;
pub mod plant;
pub mod sensitivity;
pub mod table;
pub mod write;

use crate::check::typed::Mission;
use crate::compile::{compile, compile_holding_funnels, Program};
use crate::report::{self, Timing};
use crate::sim::trace::Trace;

pub use plant::{Parameters, TuneError};
pub use sensitivity::{simulate_with_sensitivities, trace_loss, SensitivityRun};

/// The most times one step is halved to keep the closed loop stable.
pub const MAX_HALVINGS: usize = 30;
/// The most times a stable step is halved further by the line search before the tuner stops
/// ([`Stop::NoDecrease`]): the shortest step tried is `2⁻¹²` of the first.
pub const MAX_LINE_SEARCH: usize = 12;

/// Settings of a tuning run.
#[derive(Clone, Debug)]
pub struct TuneOptions {
    /// Gradient steps.
    pub iterations: usize,
    /// Relative step length s.
    pub step: f64,
    /// Tune even when the run at the mission's own gains is not safe (otherwise
    /// [`TuneError::UnsafeStart`]): the loss then rewards tracking a run that already fails.
    pub from_unsafe: bool,
    /// Tune even when the gradient check at the start fails
    /// (`crate::pipeline::tune::GRADIENT_TOLERANCE`; otherwise E0429, with W0429 when forced).
    pub force_gradient: bool,
    /// Accept a step only when it lowers the true loss (and keeps a safe, satisfied run so),
    /// halving it otherwise: the loss has jumps the gradient does not see (docs/method.md#tuning).
    /// `false` is plain normalised gradient descent, the paper's iteration.
    pub line_search: bool,
}

impl TuneOptions {
    /// `iterations` steps of relative length `step`, with the line search, from a safe start,
    /// refusing a gradient that fails the check at the start.
    pub fn new(iterations: usize, step: f64) -> TuneOptions {
        TuneOptions { iterations, step, from_unsafe: false, force_gradient: false, line_search: true }
    }
}

/// One row of the tuning table (iteration 0 is the initial gains).
#[derive(Clone, Debug, serde::Serialize)]
pub struct Iteration {
    /// Iteration number.
    pub iteration: usize,
    /// θ at this iteration.
    pub theta: Vec<f64>,
    /// L(θ).
    pub loss: f64,
    /// ∇L(θ).
    pub gradient: Vec<f64>,
    /// Mean Δ over the samples with t_k ≤ t_a.
    pub dsm_mean: f64,
    /// Minimum Δ over the run.
    pub dsm_min: f64,
    /// The governor's completion time.
    pub t_g: Option<f64>,
    /// The agent's completion time.
    pub t_a: Option<f64>,
    /// The agent's spec satisfied (and the run not stopped).
    pub satisfied: bool,
    /// The run is safe (no Δ < 0, collision, QP failure, NaN).
    pub safe: bool,
    /// How many times the step into this iteration was halved, for stability and by the line
    /// search together.
    pub halvings: usize,
}

impl Iteration {
    /// |t_g − t_a| when both exist.
    pub fn gap(&self) -> Option<f64> {
        Some((self.t_g? - self.t_a?).abs())
    }
}

/// The result of [`tune`].
#[derive(Clone, Debug)]
pub struct TuneResult {
    /// Parameter names.
    pub names: Vec<String>,
    /// Every iteration, 0 first.
    pub iterations: Vec<Iteration>,
    /// The first run's trace and its goal visits (agent's first-satisfaction times).
    pub first: (Trace, Vec<f64>),
    /// The index in `iterations` of the best iterate ([`best_iteration`]); the tuned gains are
    /// its θ, not the last iteration's.
    pub best: usize,
    /// The best iterate's trace and its goal visits.
    pub best_run: (Trace, Vec<f64>),
    /// Why the loop stopped before its last iteration, if it did (W0420).
    pub stopped: Option<Stop>,
}

/// Why [`tune`] stopped early.
#[derive(Clone, Debug, PartialEq)]
pub enum Stop {
    /// ∇L was zero or not finite at this iteration.
    NoDescentDirection {
        /// The iteration whose gradient it was.
        iteration: usize,
    },
    /// No step out of this iteration was stable (or compiled) after [`MAX_HALVINGS`] halvings.
    NoStableStep {
        /// The iteration stepped from.
        iteration: usize,
    },
    /// The line search found no step out of this iteration, down to `2⁻¹²` of the first, that
    /// lowers the true loss (and keeps a safe, satisfied run so): a local minimum at this scale,
    /// or a jump of the loss just ahead.
    NoDecrease {
        /// The iteration stepped from.
        iteration: usize,
    },
    /// The caller cancelled after this iteration.
    Cancelled {
        /// The last iteration done.
        iteration: usize,
    },
}

impl Stop {
    /// The warning for this stop.
    pub fn diagnostic(&self) -> crate::diagnostics::Diagnostic {
        use crate::diagnostics::{Code, Diagnostic};
        match self {
            Stop::NoDescentDirection { iteration } => {
                Diagnostic::warning(Code::W0420, format!("tuning stopped after iteration {iteration}: the gradient is zero or not finite"))
            }
            Stop::NoStableStep { iteration } => Diagnostic::warning(
                Code::W0420,
                format!("tuning stopped after iteration {iteration}: no step kept A + BK Hurwitz after {MAX_HALVINGS} halvings"),
            ),
            Stop::NoDecrease { iteration } => Diagnostic::warning(
                Code::W0420,
                format!("tuning stopped after iteration {iteration}: no step along the gradient lowered the loss"),
            )
            .note(format!(
                "the line search halved the step {MAX_LINE_SEARCH} times (to 2⁻{MAX_LINE_SEARCH} of `--step`); the true loss rose or the run lost safety or the spec at every length"
            ))
            .note("the iterate is a local minimum of the loss at these step lengths, or the loss jumps just ahead of it (docs/method.md#tuning)"),
            Stop::Cancelled { iteration } => Diagnostic::warning(Code::W0420, format!("tuning cancelled after iteration {iteration}")),
        }
    }
}

/// Compiles `mission` with parameters `values` (funnels built for these gains).
pub fn program_at(params: &Parameters, mission: &Mission, values: &[f64]) -> Result<Program, TuneError> {
    let m = params.apply(mission, values);
    compile(&m).map(|(p, _)| p).map_err(|errors| compile_error(values, &errors))
}

/// Compiles `mission` with parameters `values`, holding the funnels, η and t* of `held`
/// ([`compile_holding_funnels`]): the closed loop L(θ) whose gradient the sensitivities are.
pub fn program_holding(params: &Parameters, mission: &Mission, values: &[f64], held: &Program) -> Result<Program, TuneError> {
    let m = params.apply(mission, values);
    compile_holding_funnels(&m, held).map_err(|errors| compile_error(values, &errors))
}

fn compile_error(values: &[f64], errors: &[crate::compile::CompileError]) -> TuneError {
    let reason = errors.iter().map(|e| crate::diagnostics::Diagnostic::from(e).message).collect::<Vec<_>>().join("; ");
    TuneError::Compile { theta: values.to_vec(), reason }
}

/// One evaluation: the run with sensitivities, the report's completion times, and the loss and
/// gradient cut at t_a.
pub struct Evaluation {
    /// The compiled program.
    pub program: Program,
    /// The run.
    pub run: SensitivityRun,
    /// The report of the run.
    pub report: report::Report,
    /// Per parameter: κ's repeated eigenvalue splits along it (`plant::PlantDerivative::kappa_split`),
    /// so L has a kink at these gains along that parameter and no gradient.
    pub kappa_split: Vec<bool>,
}

impl Evaluation {
    /// The agent completion time used to cut the loss.
    pub fn t_a(&self) -> Option<f64> {
        self.report.completion.t_a
    }
}

/// Runs `mission` at `values` with sensitivities, and monitors it.
pub fn evaluate(params: &Parameters, mission: &Mission, values: &[f64]) -> Result<Evaluation, TuneError> {
    evaluate_program(params, mission, program_at(params, mission, values)?)
}

/// As [`evaluate`], for a program already compiled at the parameters.
pub fn evaluate_program(params: &Parameters, mission: &Mission, program: Program) -> Result<Evaluation, TuneError> {
    // ∂W only for the input family's members that bind somewhere in the run (each costs
    // semidefinite programs per parameter): a plain run of the same simulator says which.
    let members =
        if program.plant.input_margin.is_empty() { vec![] } else { plant::binding_members(&program, &crate::sim::erg::simulate(&program)) };
    let derivs = plant::plant_derivatives_for(&program, &params.directions, &members)?;
    let run = simulate_with_sensitivities(&program, &derivs);
    let report = report::report(mission, "", &program, &run.trace, "erg", Timing::default())
        .map_err(|e| TuneError::Monitor { reason: format!("{e:?}") })?;
    let kappa_split = derivs.iter().map(|d| d.kappa_split).collect();
    Ok(Evaluation { program, run, report, kappa_split })
}

fn iteration_row(iteration: usize, values: &[f64], ev: &Evaluation, halvings: usize) -> Iteration {
    let t_a = ev.t_a();
    let k = ev.run.last_index(t_a);
    let dsm = &ev.run.trace.dsm;
    let upto = &dsm[..(k + 1).min(dsm.len())];
    let dsm_mean = if upto.is_empty() { f64::NAN } else { upto.iter().sum::<f64>() / upto.len() as f64 };
    Iteration {
        iteration,
        theta: values.to_vec(),
        loss: ev.run.loss(t_a),
        gradient: ev.run.gradient(t_a),
        dsm_mean,
        dsm_min: dsm.iter().copied().fold(f64::INFINITY, f64::min),
        t_g: ev.report.completion.t_g,
        t_a,
        satisfied: ev.report.verdict.satisfied,
        safe: ev.report.verdict.safe,
        halvings,
    }
}

fn visits(ev: &Evaluation) -> Vec<f64> {
    ev.report.agent.conjuncts.iter().filter_map(|c| c.first_time).collect()
}

/// Gradient descent on L(θ) from the mission's gains. `progress(i, row)` is called after each
/// iteration (for a progress bar).
pub fn tune(mission: &Mission, options: &TuneOptions, progress: impl FnMut(&Iteration)) -> Result<TuneResult, TuneError> {
    tune_cancellable(mission, options, progress, &|| false)
}

/// [`tune`], asking `cancelled` before each step: once it answers `true` the loop stops with
/// [`Stop::Cancelled`] and returns the iterations done so far.
pub fn tune_cancellable(
    mission: &Mission,
    options: &TuneOptions,
    mut progress: impl FnMut(&Iteration),
    cancelled: &dyn Fn() -> bool,
) -> Result<TuneResult, TuneError> {
    let params = Parameters::of(mission)?;
    let mut values = params.values.clone();
    let mut ev = evaluate(&params, mission, &values)?;
    // The funnels are built once, for θ₀, and held: every iterate runs the same task barriers,
    // so L(θ) is the smooth map the sensitivities differentiate (a re-planned funnel would make
    // it jump between iterations).
    let held = ev.program.clone();
    let mut rows = vec![iteration_row(0, &values, &ev, 0)];
    if !rows[0].safe && !options.from_unsafe {
        return Err(TuneError::UnsafeStart { dsm_min: rows[0].dsm_min });
    }
    progress(&rows[0]);
    let first = (ev.run.trace.clone(), visits(&ev));
    let mut best_run = first.clone();
    let mut stopped = None;
    for it in 1..=options.iterations {
        if cancelled() {
            stopped = Some(Stop::Cancelled { iteration: it - 1 });
            break;
        }
        let grad = rows[it - 1].gradient.clone();
        let norm = grad.iter().map(|g| g * g).sum::<f64>().sqrt();
        if !(norm > 0.0 && norm.is_finite()) {
            stopped = Some(Stop::NoDescentDirection { iteration: it - 1 });
            break;
        }
        let theta_norm = values.iter().map(|v| v * v).sum::<f64>().sqrt().max(1.0);
        let mut scale = options.step * theta_norm / norm;
        let mut halvings = 0;
        let mut searched = 0;
        let current = &rows[it - 1];
        let keep = current.safe && current.satisfied;
        let next = loop {
            let trial: Vec<f64> = values.iter().zip(&grad).map(|(v, g)| v - scale * g).collect();
            let stable = program_holding(&params, mission, &trial, &held).ok().filter(plant::is_stable);
            if let Some(p) = stable {
                if !options.line_search {
                    break Ok((trial, evaluate_program(&params, mission, p)?));
                }
                // The line search: the trial's true loss (its own run, cut at its own t_a).
                let trial_ev = evaluate_program(&params, mission, p)?;
                let row = iteration_row(it, &trial, &trial_ev, 0);
                if row.loss < current.loss && (!keep || (row.safe && row.satisfied)) {
                    break Ok((trial, trial_ev));
                }
                if searched >= MAX_LINE_SEARCH {
                    break Err(Stop::NoDecrease { iteration: it - 1 });
                }
                searched += 1;
            } else if halvings - searched >= MAX_HALVINGS {
                break Err(Stop::NoStableStep { iteration: it - 1 });
            }
            halvings += 1;
            scale *= 0.5;
        };
        let (next, next_ev) = match next {
            Ok(n) => n,
            Err(stop) => {
                stopped = Some(stop);
                break;
            }
        };
        values = next;
        ev = next_ev;
        let row = iteration_row(it, &values, &ev, halvings);
        progress(&row);
        rows.push(row);
        if best_iteration(&rows) == rows.len() - 1 {
            best_run = (ev.run.trace.clone(), visits(&ev));
        }
    }
    let best = best_iteration(&rows);
    Ok(TuneResult { names: params.names, iterations: rows, first, best, best_run, stopped })
}

/// The best of `rows` (not empty): the lowest loss among the iterations whose run is safe and
/// satisfies the spec; when none does, among the safe ones; when none is safe, among all. Ties
/// go to the earlier iteration. A step that lowers the loss by giving up safety or the spec is
/// never preferred to one that keeps them.
pub fn best_iteration(rows: &[Iteration]) -> usize {
    let class = |r: &Iteration| match (r.safe, r.satisfied) {
        (true, true) => 0,
        (true, false) => 1,
        _ => 2,
    };
    let mut best = 0;
    for (i, r) in rows.iter().enumerate().skip(1) {
        let b = &rows[best];
        // A NaN loss never wins.
        if class(r) < class(b) || (class(r) == class(b) && (r.loss < b.loss || (b.loss.is_nan() && !r.loss.is_nan()))) {
            best = i;
        }
    }
    best
}

impl TuneResult {
    /// The best iterate (`iterations[best]`).
    pub fn best_iterate(&self) -> &Iteration {
        &self.iterations[self.best]
    }

    /// What a user must be told about this run, as warnings: why it stopped early (W0420);
    /// the iterations at which the loss rose, and whether the last loss is above the first
    /// (W0421); the iterations whose run is unsafe or violates the spec when the start was
    /// safe and satisfied (W0422); and, when the best iterate is not the last, which one the
    /// tuned gains are.
    pub fn warnings(&self) -> Vec<crate::diagnostics::Diagnostic> {
        use crate::diagnostics::{Code, Diagnostic};
        use crate::number::fixed;
        let mut out = Vec::new();
        if let Some(stop) = &self.stopped {
            out.push(stop.diagnostic());
        }
        let it = &self.iterations;
        let rose: Vec<usize> = it.windows(2).filter(|w| w[1].loss > w[0].loss).map(|w| w[1].iteration).collect();
        let (first, last) = (&it[0], &it[it.len() - 1]);
        if !rose.is_empty() {
            let mut d = Diagnostic::warning(
                Code::W0421,
                format!("the loss rose at {} of {} steps (iterations {})", rose.len(), it.len() - 1, list(&rose)),
            );
            if last.loss > first.loss {
                d = d.note(format!(
                    "the last iterate's loss {} is above the start's {}: the step is too long for this mission",
                    fixed(last.loss, 5),
                    fixed(first.loss, 5)
                ));
            }
            out.push(d.help("a shorter `--step` (or `tune { step = … }`) follows the gradient more closely"));
        }
        if first.safe && first.satisfied {
            let lost: Vec<usize> = it.iter().filter(|r| !(r.safe && r.satisfied)).map(|r| r.iteration).collect();
            if !lost.is_empty() {
                let unsafe_: Vec<usize> = it.iter().filter(|r| !r.safe).map(|r| r.iteration).collect();
                out.push(
                    Diagnostic::warning(
                        Code::W0422,
                        format!("the start is safe and satisfied, but {} iterate(s) are not (iterations {})", lost.len(), list(&lost)),
                    )
                    .note(if unsafe_.is_empty() {
                        "each of them violates the spec".to_string()
                    } else {
                        format!("unsafe: iterations {}", list(&unsafe_))
                    })
                    .note("those iterates are never chosen as the tuned gains while a safe and satisfied one exists"),
                );
            }
        } else if !first.safe {
            out.push(
                Diagnostic::warning(Code::W0422, "tuning started from an unsafe run (`--from-unsafe`)")
                    .note(format!("min Δ = {} at the mission's own gains", fixed(first.dsm_min, 5))),
            );
        }
        if let Some(d) = self.still_falling() {
            out.push(d);
        }
        if let Some(d) = self.input_growth() {
            out.push(d);
        }
        out
    }

    /// W0423 when the last iterate is the best and its step still lowered the loss by at least
    /// [`STILL_FALLING`] of the loss before it: more iterations would likely go on lowering it.
    fn still_falling(&self) -> Option<crate::diagnostics::Diagnostic> {
        use crate::diagnostics::{Code, Diagnostic};
        use crate::number::fixed;
        let it = &self.iterations;
        let n = it.len();
        if n < 2 || self.stopped.is_some() || self.best != n - 1 {
            return None;
        }
        let (before, last) = (it[n - 2].loss, it[n - 1].loss);
        let drop = (before - last) / before.abs().max(f64::MIN_POSITIVE);
        (drop >= STILL_FALLING).then(|| {
            Diagnostic::warning(
                Code::W0423,
                format!("the loss was still falling at the last iterate ({} % in its last step)", fixed(100.0 * drop, 1)),
            )
            .note(format!("loss {} → {} over iterations {} → {}", fixed(before, 5), fixed(last, 5), n - 2, n - 1))
            .help("more iterations (`--iterations`, or `tune { iterations = … }`) may lower it further")
        })
    }

    /// W0424 when the tuned gains' run uses at least [`INPUT_GROWTH`] times the largest |u_i| of
    /// the run at the mission's own gains.
    fn input_growth(&self) -> Option<crate::diagnostics::Diagnostic> {
        use crate::diagnostics::{Code, Diagnostic};
        use crate::number::fixed;
        let peak = |t: &Trace| t.u.iter().flatten().fold(0.0f64, |a, v| if v.is_nan() { f64::INFINITY } else { a.max(v.abs()) });
        let (first, tuned) = (peak(&self.first.0), peak(&self.best_run.0));
        if first <= 0.0 || self.best == 0 || tuned < INPUT_GROWTH * first {
            return None;
        }
        Some(
            Diagnostic::warning(Code::W0424, format!("the tuned gains use {}× the input of the initial ones", fixed(tuned / first, 2)))
                .note(format!("largest |u_i|: {} at the tuned gains, {} at the mission's own", fixed(tuned, 4), fixed(first, 4)))
                .help("the loss does not price input: declare the robot's bound (`u_max` on the plant) so that every iterate respects it, or keep the gains that need less"),
        )
    }
}

/// [`TuneResult::warnings`]' W0423 threshold: the last step's relative decrease of the loss.
pub const STILL_FALLING: f64 = 0.01;
/// [`TuneResult::warnings`]' W0424 threshold: the tuned run's largest |u_i| over the initial's.
pub const INPUT_GROWTH: f64 = 1.5;

/// `1, 2, 3, 7` (at most ten, then `…`).
fn list(items: &[usize]) -> String {
    let mut s: Vec<String> = items.iter().take(10).map(|i| i.to_string()).collect();
    if items.len() > 10 {
        s.push("…".into());
    }
    s.join(", ")
}

/// The result of a gradient check.
#[derive(Clone, Debug)]
pub struct GradientCheck {
    /// Parameter names.
    pub names: Vec<String>,
    /// θ.
    pub theta: Vec<f64>,
    /// The sensitivity gradient.
    pub sensitivity: Vec<f64>,
    /// Central differences of the product's simulator (`ergc::sim::erg::simulate`).
    pub finite_difference: Vec<f64>,
    /// ‖sensitivity − fd‖ / ‖fd‖.
    pub relative_error: f64,
    /// The t_a the loss was cut at (`None`: the whole horizon).
    pub t_a: Option<f64>,
    /// The loss.
    pub loss: f64,
    /// The parameters along which L has a kink at θ because κ = λ_max(C P⁻¹ Cᵀ) is a repeated
    /// eigenvalue that they split (docs/method.md#tuning): there L has one-sided derivatives
    /// only, the sensitivities give the right one and central differences their mean.
    pub kinks: Vec<String>,
}

/// Compares the sensitivity gradient with central differences `(L(θ + h e_i) − L(θ − h e_i))/2h`,
/// `h = rel_step · max(|θ_i|, 1)`, of the loss of the product's simulator (recompiled at each
/// perturbed θ with the funnels of θ held, [`program_holding`]: the map the sensitivities
/// differentiate), with t_a fixed from the run at θ. `horizon` truncates the mission first.
pub fn check_gradient(mission: &Mission, horizon: Option<f64>, rel_step: f64) -> Result<GradientCheck, TuneError> {
    let mut mission = mission.clone();
    if let Some(h) = horizon {
        mission.simulate.horizon = Some(h);
    }
    let params = Parameters::of(&mission)?;
    let theta = params.values.clone();
    let ev = evaluate(&params, &mission, &theta)?;
    let t_a = if horizon.is_some() { None } else { ev.t_a() };
    let sensitivity = ev.run.gradient(t_a);
    let loss = ev.run.loss(t_a);
    let mut finite_difference = Vec::with_capacity(theta.len());
    for i in 0..theta.len() {
        let h = rel_step * theta[i].abs().max(1.0);
        let mut plus = theta.clone();
        let mut minus = theta.clone();
        plus[i] += h;
        minus[i] -= h;
        let pp = program_holding(&params, &mission, &plus, &ev.program)?;
        let pm = program_holding(&params, &mission, &minus, &ev.program)?;
        let lp = trace_loss(&pp, &crate::sim::erg::simulate(&pp), t_a);
        let lm = trace_loss(&pm, &crate::sim::erg::simulate(&pm), t_a);
        finite_difference.push((lp - lm) / (2.0 * h));
    }
    let diff = sensitivity.iter().zip(&finite_difference).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
    let norm = finite_difference.iter().map(|b| b * b).sum::<f64>().sqrt();
    let relative_error = if norm > 0.0 { diff / norm } else { diff };
    let kinks = params.names.iter().zip(&ev.kappa_split).filter(|(_, s)| **s).map(|(n, _)| n.clone()).collect();
    Ok(GradientCheck { names: params.names, theta, sensitivity, finite_difference, relative_error, t_a, loss, kinks })
}

#[cfg(test)]
mod tests;
