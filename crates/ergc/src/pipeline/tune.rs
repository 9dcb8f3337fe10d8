//! The tuning entry points: DiffTune on the gains of a loaded mission (docs/method.md#tuning)
//! and its gradient check, with option defaults and checks as values.

use std::time::Instant;

use super::Loaded;
use crate::check::Mission;
use crate::diagnostics::{Code, Diagnostic};
use crate::tune::{self as tuner, GradientCheck, Iteration, TuneOptions, TuneResult};

/// Gradient steps when neither the caller nor the `tune` block says.
pub const DEFAULT_ITERATIONS: usize = 20;
/// Relative step length when neither the caller nor the `tune` block says.
pub const DEFAULT_STEP: f64 = 0.05;

/// The settings of a tuning run: `iterations` and `step` when given, else the `tune` block's,
/// else [`DEFAULT_ITERATIONS`] and [`DEFAULT_STEP`].
pub fn tune_options(mission: &Mission, iterations: Option<usize>, step: Option<f64>) -> TuneOptions {
    let block = mission.tune.as_ref();
    TuneOptions {
        iterations: iterations.or(block.map(|t| t.iterations)).unwrap_or(DEFAULT_ITERATIONS),
        step: step.or(block.map(|t| t.step)).unwrap_or(DEFAULT_STEP),
        from_unsafe: false,
        force_gradient: false,
        line_search: true,
    }
}

/// E0424 for each option value the tuner cannot use: a step `s` and a finite-difference step
/// that are not positive finite numbers, a gradient-check horizon that is not a positive finite
/// time. Empty when all are usable.
pub fn check_options(options: &TuneOptions, fd_step: f64, horizon: Option<f64>) -> Vec<Diagnostic> {
    let bad = |option: &str, value: f64, needs: &str| {
        Diagnostic::error(Code::E0424, format!("`{option} {value}` is out of range")).note(format!("{option} must be {needs}"))
    };
    let mut out = vec![];
    if !(options.step.is_finite() && options.step > 0.0) {
        out.push(bad("--step", options.step, "a positive finite number"));
    }
    if !(fd_step.is_finite() && fd_step > 0.0) {
        out.push(bad("--fd-step", fd_step, "a positive finite number"));
    }
    if let Some(h) = horizon.filter(|h| !(h.is_finite() && *h > 0.0)) {
        out.push(bad("--horizon", h, "a positive finite time in seconds"));
    }
    out
}

/// What the tuner runs on `mission`, when that is not the mission's own `simulate` run: for a
/// quadrotor, the ERG loop of its reference model (the rigid body is not flown).
pub fn what_runs(mission: &Mission) -> Option<&'static str> {
    let plant = mission.plant.as_ref()?;
    crate::sim::quadrotor::QuadrotorParams::from_plant(&plant.kind).map(|_| {
        "tuning the reference model's kp, kd on its ERG loop (the rigid-body vehicle that `ergc simulate` flies is not run, and its own gains are not tuned)"
    })
}

/// A finished tuning run.
#[derive(Clone, Debug)]
pub struct TuneRun {
    /// Every iteration, the first and last traces, why it stopped early.
    pub result: TuneResult,
    /// The settings it ran with.
    pub options: TuneOptions,
    /// [`what_runs`].
    pub note: Option<&'static str>,
    /// Wall time, s.
    pub elapsed_s: f64,
    /// The gradient check at the start, when it failed and the run was forced (W0429).
    pub gradient_mismatch: Option<GradientCheck>,
    /// The mission at the best iterate's gains compiled afresh (funnels built for those gains),
    /// as `simulate` compiles a file written by `--write`; `None` when the best iterate is the
    /// start.
    pub fresh: Option<Fresh>,
}

/// What the compiler says of the tuned mission compiled afresh ([`TuneRun::fresh`]): the tuner
/// held θ₀'s funnels, so its runs are not the ones `simulate` will make at the tuned gains.
#[derive(Clone, Debug)]
pub enum Fresh {
    /// Compiled, and the compiler's own run needed no slack for any task: verified on the
    /// nominal model (docs/method.md#claims).
    Verified,
    /// Compiled with W0311 (a funnel relying on slack, or a deadline the governor misses).
    Slack(Vec<Diagnostic>),
    /// Did not compile; the compiler's errors.
    Failed(Vec<Diagnostic>),
}

impl Fresh {
    /// Compiles `mission` at `theta` of `params` afresh.
    fn of(mission: &Mission, params: &tuner::Parameters, theta: &[f64]) -> Fresh {
        match crate::compile::compile(&params.apply(mission, theta)) {
            Err(errors) => Fresh::Failed(errors.iter().map(Diagnostic::from).collect()),
            Ok((_, warnings)) => {
                let slack: Vec<Diagnostic> = warnings
                    .iter()
                    .filter(|w| {
                        matches!(
                            w,
                            crate::compile::CompileWarning::ReliesOnSlack { .. } | crate::compile::CompileWarning::Unreachable { .. }
                        )
                    })
                    .map(Diagnostic::from)
                    .collect();
                if slack.is_empty() {
                    Fresh::Verified
                } else {
                    Fresh::Slack(slack)
                }
            }
        }
    }

    /// W0425 when the tuned mission compiled afresh leans on slack (W0311: a funnel relying on
    /// slack, or a deadline the governor cannot make) or does not compile.
    pub fn diagnostic(&self) -> Option<Diagnostic> {
        let (what, causes) = match self {
            Fresh::Verified => return None,
            Fresh::Slack(d) => ("is not verified on the nominal model: a task leans on slack", d),
            Fresh::Failed(d) => ("does not compile", d),
        };
        let mut d = Diagnostic::warning(Code::W0425, format!("the mission at the tuned gains, compiled afresh, {what}"))
            .note("the tuner ran every iterate on the funnels built for the mission's own gains; `simulate` builds them again for the gains it is given (docs/method.md#tuning)");
        for c in causes {
            d = d.note(format!("{}: {}", c.code, c.message));
        }
        Some(d)
    }

    /// One line for the tuner's summary.
    pub fn line(&self) -> String {
        match self {
            Fresh::Verified => "the tuned mission compiled afresh: verified on the nominal model (its funnels need no slack)".into(),
            Fresh::Slack(_) => "the tuned mission compiled afresh: not verified, a task leans on slack (W0425)".into(),
            Fresh::Failed(_) => "the tuned mission compiled afresh: does not compile (W0425)".into(),
        }
    }
}

/// Tunes `loaded`'s gains by normalised gradient descent on the tracking loss
/// (`crate::tune::tune`). `progress` gets every iteration; `cancelled` is asked before each
/// step, and once it answers `true` the run stops there (`Stop::Cancelled` in the result).
/// Option values are checked first ([`check_options`]).
pub fn tune(
    loaded: &Loaded,
    options: &TuneOptions,
    progress: &mut dyn FnMut(&Iteration),
    cancelled: &dyn Fn() -> bool,
) -> Result<TuneRun, Vec<Diagnostic>> {
    let bad = check_options(options, 1.0, None);
    if !bad.is_empty() {
        return Err(bad);
    }
    let start = Instant::now();
    // The gradient the tuner will follow, checked against central differences of its loss at
    // the start (docs/method.md#tuning): a descent direction that is not the loss's gradient is
    // refused (E0429) unless forced, and then said (W0429); so is a loss with a kink at the
    // start (κ's repeated eigenvalue split by a tuned gain), which has no gradient to follow.
    let mut gradient_mismatch = None;
    if options.iterations > 0 {
        let check = tuner::check_gradient(&loaded.mission, None, GRADIENT_STEP).map_err(|e| vec![e.diagnostic(&loaded.mission)])?;
        if check.relative_error.is_nan() || check.relative_error > GRADIENT_TOLERANCE || !check.kinks.is_empty() {
            if !options.force_gradient {
                return Err(vec![gradient_diagnostic(Code::E0429, &check)]);
            }
            gradient_mismatch = Some(check);
        }
    }
    let result = tuner::tune_cancellable(&loaded.mission, options, progress, cancelled).map_err(|e| vec![e.diagnostic(&loaded.mission)])?;
    let fresh = (result.best != 0)
        .then(|| tuner::Parameters::of(&loaded.mission).ok())
        .flatten()
        .map(|params| Fresh::of(&loaded.mission, &params, &result.best_iterate().theta));
    Ok(TuneRun {
        result,
        options: options.clone(),
        note: what_runs(&loaded.mission),
        elapsed_s: start.elapsed().as_secs_f64(),
        gradient_mismatch,
        fresh,
    })
}

/// The relative finite-difference step of the gradient check at the start of [`tune`].
pub const GRADIENT_STEP: f64 = 1e-6;
/// The largest relative error `‖∇_sens − ∇_fd‖ / ‖∇_fd‖` the check at the start of [`tune`]
/// accepts. Where the loss is smooth the two agree to 1.3e-6 or better at relative steps 1e-6
/// and 1e-7 on every spec tune accepts (docs/method.md#tuning); the central difference's own
/// truncation and rounding errors stay far below this.
pub const GRADIENT_TOLERANCE: f64 = 1e-4;

/// E0429 (refused) or W0429 (forced): the parameter with the largest disagreement and both
/// numbers, and the relative error.
fn gradient_diagnostic(code: Code, c: &GradientCheck) -> Diagnostic {
    use crate::number::{fixed, scientific};
    let worst = (0..c.names.len())
        .max_by(|&a, &b| {
            let d = |i: usize| (c.sensitivity[i] - c.finite_difference[i]).abs();
            d(a).partial_cmp(&d(b)).unwrap_or(std::cmp::Ordering::Greater)
        })
        .unwrap_or(0);
    let numbers = format!(
        "d loss / d {} is {} by the sensitivities, {} by central differences",
        c.names.get(worst).map_or("θ", String::as_str),
        scientific(c.sensitivity.get(worst).copied().unwrap_or(f64::NAN), 4),
        scientific(c.finite_difference.get(worst).copied().unwrap_or(f64::NAN), 4)
    );
    let kinked = !c.kinks.is_empty();
    let what = if kinked {
        format!(
            "the tuner's loss has no gradient at the mission's gains: κ = λ_max(C P⁻¹ Cᵀ) is a repeated eigenvalue, and {} split{} it",
            c.kinks.join(", "),
            if c.kinks.len() == 1 { "s" } else { "" }
        )
    } else {
        format!("the tuner's gradient does not match its loss: {numbers}")
    };
    let d = if code == Code::E0429 { Diagnostic::error(code, what) } else { Diagnostic::warning(code, what) };
    let d = if kinked {
        d.note(format!(
            "along those gains κ, and the loss through the agent tube and the obstacle terms, has a kink: the sensitivities give its right derivative, central differences the mean of both sides ({numbers})"
        ))
    } else {
        d
    };
    let d = d.note(format!(
        "relative error {} over all {} gains (tolerance {}; central step {} relative; loss {} at the mission's gains)",
        scientific(c.relative_error, 3),
        c.names.len(),
        scientific(GRADIENT_TOLERANCE, 0),
        scientific(GRADIENT_STEP, 0),
        fixed(c.loss, 6)
    ));
    if code == Code::E0429 && kinked {
        d.note("`ergc tune --check-gradient` prints the whole comparison (docs/method.md#tuning)").help(
            "start from gains for which κ is a single eigenvalue (for instance gains that differ between the axes), or pass `--force-gradient` to tune anyway with a warning",
        )
    } else if code == Code::E0429 {
        d.note("descending such a direction can raise the loss at every step; `ergc tune --check-gradient` prints the whole comparison")
            .help("make the run smooth where the tuner steps (a run leaning on slack or stalling is not), or pass `--force-gradient` to tune anyway with a warning")
    } else {
        d.note("tuning went on because of `--force-gradient`: the iterations follow the sensitivities, not the loss's gradient")
    }
}

impl TuneRun {
    /// [`TuneResult::warnings`], W0429 when the gradient check at the start failed and the run
    /// was forced, and W0425 when the tuned mission compiled afresh leans on slack.
    pub fn warnings(&self) -> Vec<Diagnostic> {
        let mut out: Vec<Diagnostic> = self.gradient_mismatch.iter().map(|c| gradient_diagnostic(Code::W0429, c)).collect();
        out.extend(self.result.warnings());
        out.extend(self.fresh.as_ref().and_then(Fresh::diagnostic));
        out
    }
}

/// The sensitivity gradient against central differences of relative step `fd_step`, on the
/// mission cut to `horizon` when given (`crate::tune::check_gradient`).
pub fn check_gradient(loaded: &Loaded, horizon: Option<f64>, fd_step: f64) -> Result<GradientCheck, Vec<Diagnostic>> {
    let bad = check_options(
        &TuneOptions { iterations: 0, step: 1.0, from_unsafe: false, force_gradient: false, line_search: true },
        fd_step,
        horizon,
    );
    if !bad.is_empty() {
        return Err(bad);
    }
    if let Some(h) = horizon {
        // The cut mission goes through the compiler's size check (E0414) before any run.
        let mut cut = loaded.mission.clone();
        cut.simulate.horizon = Some(h);
        if let Err(errors) = crate::compile::compile(&cut) {
            let too_large: Vec<Diagnostic> =
                errors.iter().filter(|e| matches!(e, crate::compile::CompileError::RunTooLarge { .. })).map(Diagnostic::from).collect();
            if !too_large.is_empty() {
                return Err(too_large);
            }
        }
    }
    tuner::check_gradient(&loaded.mission, horizon, fd_step).map_err(|e| vec![e.diagnostic(&loaded.mission)])
}
