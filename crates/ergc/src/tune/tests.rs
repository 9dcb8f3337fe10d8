use super::*;
use crate::check::CheckOptions;
use crate::pipeline::front_end;

fn mission(src: &str) -> Mission {
    let fe = front_end(0, src, &CheckOptions { name: "t".into(), overrides: vec![] });
    fe.mission.unwrap_or_else(|| panic!("{:?}", fe.diagnostics))
}

const PAPER: &str = include_str!("../../../../specs/paper/double_integrator.stl");
const CHAIN_EXAMPLE: &str = include_str!("../../../../specs/examples/integrator_chain.stl");

/// A third-order integrator chain through one obstacle to a goal, with an input bound.
const CHAIN: &str = r#"
plant integrator_chain {
    order = 3
    dim   = 2
    gains = (-6.0, -11.0, -6.0)
    start = (0.0, 0.0)
    u_max = 40.0
}
governor { alpha = 1.0  u_max = 2.0  gain = 0.05  clearance = 0.1  clearance_range = 1.0  eta = 1.0  slack_weight = 1e3 }
simulate { dt = 0.01, horizon = 25 }
region goal = circle((3.0, 1.0), 0.5)
obstacle rock = circle((1.5, 0.3), 0.4)
spec F[2, 25] in(goal)
"#;

#[test]
fn sensitivity_run_reproduces_the_product_trace() {
    let m = mission(PAPER);
    let params = Parameters::of(&m).unwrap();
    let prog = program_at(&params, &m, &params.values).unwrap();
    let derivs = plant::plant_derivatives(&prog, &params.directions).unwrap();
    let run = simulate_with_sensitivities(&prog, &derivs);
    let plain = crate::sim::erg::simulate(&prog);
    assert_eq!(run.trace.t.len(), plain.t.len());
    assert_eq!(run.trace.x, plain.x);
    assert_eq!(run.trace.g, plain.g);
    assert!((run.loss(None) - trace_loss(&prog, &plain, None)).abs() <= 1e-12 * run.loss(None).max(1.0));
}

#[test]
fn plant_derivatives_match_differences() {
    let m = mission(PAPER);
    let params = Parameters::of(&m).unwrap();
    let prog = program_at(&params, &m, &params.values).unwrap();
    let derivs = plant::plant_derivatives(&prog, &params.directions).unwrap();
    for (i, d) in derivs.iter().enumerate() {
        let h = 1e-6;
        let mut plus = params.values.clone();
        let mut minus = params.values.clone();
        plus[i] += h;
        minus[i] -= h;
        let (pp, pm) = (program_holding(&params, &m, &plus, &prog).unwrap(), program_holding(&params, &m, &minus, &prog).unwrap());
        let fd_kappa = (pp.plant.kappa - pm.plant.kappa) / (2.0 * h);
        assert!((d.kappa - fd_kappa).abs() < 1e-6, "kappa {i}: {} vs {fd_kappa}", d.kappa);
        for (name, a, b, dm) in [
            ("P", &pp.plant.p_matrix, &pm.plant.p_matrix, &d.p),
            ("Phi", &pp.plant.phi, &pm.plant.phi, &d.phi),
            ("Gamma", &pp.plant.gamma, &pm.plant.gamma, &d.gamma),
        ] {
            for r in 0..a.rows {
                for c in 0..a.cols {
                    let fd = (a.data[r * a.cols + c] - b.data[r * a.cols + c]) / (2.0 * h);
                    assert!((dm[(r, c)] - fd).abs() < 1e-6 * fd.abs().max(1.0), "{name}[{r},{c}] ({i}): {} vs {fd}", dm[(r, c)]);
                }
            }
        }
    }
}

/// The paper mission's first 10 s: obstacle rows dropped and re-added by the simulator, the
/// governor's box and the task row active (measured 6.5e-9 with h = 1e-6).
#[test]
fn gradient_check_paper_first_10_s() {
    let m = mission(PAPER);
    let c = check_gradient(&m, Some(10.0), 1e-6).unwrap();
    assert!(c.relative_error <= 1e-6, "{c:?}");
}

/// `specs/examples/integrator_chain.stl` over its whole run, the loss cut at t_a (third order,
/// three gains), with the funnels of θ₀ held at the perturbed gains: the compiler's funnels depend
/// on the gains through its reachability run, and the sensitivities treat them as constants.
#[test]
fn gradient_check_integrator_chain_example() {
    let m = mission(CHAIN_EXAMPLE);
    let c = check_gradient(&m, None, 1e-6).unwrap();
    assert!(c.t_a.is_some(), "{c:?}");
    assert_eq!(c.names, ["gains[0]", "gains[1]", "gains[2]"]);
    assert!(c.relative_error <= 1e-4, "{c:?}");
}

/// A chain with an agent input bound, so Δ is sometimes the input term `(u_max − |ū|)² − K_iP⁻¹K_iᵀV`.
#[test]
fn gradient_check_integrator_chain_with_input_bound() {
    let m = mission(CHAIN);
    let c = check_gradient(&m, None, 1e-6).unwrap();
    assert!(c.relative_error <= 1e-4, "{c:?}");
}

/// A wrong gradient must fail the check: perturbing one plant derivative is seen.
#[test]
fn gradient_check_detects_a_wrong_derivative() {
    let m = mission(CHAIN_EXAMPLE);
    let params = Parameters::of(&m).unwrap();
    let prog = program_at(&params, &m, &params.values).unwrap();
    let mut derivs = plant::plant_derivatives(&prog, &params.directions).unwrap();
    let good = simulate_with_sensitivities(&prog, &derivs).gradient(None);
    derivs[0].phi *= 1.01;
    let bad = simulate_with_sensitivities(&prog, &derivs).gradient(None);
    let diff = good.iter().zip(&bad).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
    let norm = good.iter().map(|a| a * a).sum::<f64>().sqrt();
    assert!(diff / norm > 1e-4, "a 1% error in ∂Φ moved the gradient by only {}", diff / norm);
}

#[test]
fn unknown_parameters_are_errors_with_a_label() {
    // The checker rejects unknown names (E0209); a mission built without it gets the same code.
    let mut m = mission(PAPER);
    m.tune = Some(crate::check::typed::Tune {
        params: vec!["kp".into(), "kv".into()],
        iterations: 20,
        step: 0.05,
        span: m.plant.as_ref().unwrap().span,
    });
    match Parameters::of(&m) {
        Err(e @ TuneError::UnknownParameter { .. }) => {
            let d = e.diagnostic(&m);
            assert_eq!(d.code, crate::diagnostics::Code::E0209);
            assert!(!d.labels.is_empty());
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn tuning_keeps_the_loop_stable_and_reports_every_iteration() {
    let m = mission(CHAIN);
    let r =
        tune(&m, &TuneOptions { iterations: 3, step: 0.05, from_unsafe: false, force_gradient: false, line_search: true }, |_| {}).unwrap();
    assert_eq!(r.iterations.len(), 4);
    assert_eq!(r.stopped, None);
    for row in &r.iterations {
        assert!(row.loss.is_finite() && row.dsm_mean.is_finite());
        let p = program_at(&Parameters::of(&m).unwrap(), &m, &row.theta).unwrap();
        assert!(plant::is_stable(&p));
    }
    let text = crate::tune::table::tune_csv(&r);
    assert_eq!(text.lines().count(), 5);
}

/// A step so long that the first trial leaves the Hurwitz region is halved until it does not.
#[test]
fn a_destabilising_step_is_halved() {
    let m = mission(CHAIN_EXAMPLE);
    let r =
        tune(&m, &TuneOptions { iterations: 1, step: 5.0, from_unsafe: false, force_gradient: false, line_search: true }, |_| {}).unwrap();
    assert_eq!(r.iterations.len(), 2, "{:?}", r.stopped);
    let row = &r.iterations[1];
    assert!(row.halvings > 0, "{row:?}");
    let p = program_at(&Parameters::of(&m).unwrap(), &m, &row.theta).unwrap();
    assert!(plant::is_stable(&p));
}

/// Without obstacles d_s = ∞ and the distance term vanishes; the gradient must stay finite and exact.
#[test]
fn gradient_check_without_obstacles() {
    // Without the arena conjunct too: with the rock gone the governor runs at full speed by the
    // arena's corner, where the box's distance gradient switches faces and the agent-level arena
    // barrier makes the governor QP zig-zag between them with slack (see
    // `gradient_through_a_chattering_run_with_slack`).
    let src = CHAIN_EXAMPLE.replace("obstacle rock = circle((2, 1.5), 0.6)", "").replace(" & G[0, 40] in(arena)", "");
    assert_ne!(src, CHAIN_EXAMPLE);
    let m = mission(&src);
    let c = check_gradient(&m, None, 1e-6).unwrap();
    assert!(c.sensitivity.iter().all(|g| g.is_finite()), "{c:?}");
    assert!(c.relative_error <= 1e-4, "{c:?}");
}

fn row(iteration: usize, loss: f64, safe: bool, satisfied: bool) -> super::Iteration {
    super::Iteration {
        iteration,
        theta: vec![iteration as f64],
        loss,
        gradient: vec![1.0],
        dsm_mean: 0.1,
        dsm_min: if safe { 0.01 } else { -0.5 },
        t_g: None,
        t_a: None,
        satisfied,
        safe,
        halvings: 0,
    }
}

#[test]
fn best_iterate_never_trades_safety_or_the_spec_for_loss() {
    use super::best_iteration;
    // The lowest loss is unsafe, the next violates the spec: the safe, satisfied one wins.
    let rows = vec![row(0, 5.0, true, true), row(1, 1.0, false, true), row(2, 2.0, true, false), row(3, 4.0, true, true)];
    assert_eq!(best_iteration(&rows), 3);
    // Among equals, the lowest loss; ties to the earlier; a NaN loss never wins.
    let rows = vec![row(0, 5.0, true, true), row(1, 3.0, true, true), row(2, 3.0, true, true), row(3, f64::NAN, true, true)];
    assert_eq!(best_iteration(&rows), 1);
    // Nothing satisfied: the safe ones; nothing safe: all.
    let rows = vec![row(0, 5.0, false, false), row(1, 6.0, true, false), row(2, 1.0, false, false)];
    assert_eq!(best_iteration(&rows), 1);
    let rows = vec![row(0, 5.0, false, false), row(1, 1.0, false, false)];
    assert_eq!(best_iteration(&rows), 1);
}

#[test]
fn tuning_warnings_say_when_the_loss_rose_and_safety_was_lost() {
    use crate::diagnostics::{Code, Severity};
    let iterations = vec![row(0, 7.61, true, true), row(1, 6.0, true, true), row(2, 10.57, false, false)];
    let trace = crate::sim::trace::Trace::default();
    let result = super::TuneResult {
        names: vec!["kp".into()],
        best: super::best_iteration(&iterations),
        iterations,
        first: (trace.clone(), vec![]),
        best_run: (trace, vec![]),
        stopped: None,
    };
    assert_eq!(result.best, 1);
    let w = result.warnings();
    let codes: Vec<Code> = w.iter().map(|d| d.code).collect();
    assert_eq!(codes, vec![Code::W0421, Code::W0422]);
    assert!(w.iter().all(|d| d.severity == Severity::Warning));
    assert!(w[0].message.contains("iterations 2"), "{}", w[0].message);
    assert!(w[0].notes.iter().any(|n| n.contains("10.57000") && n.contains("7.61000")), "{:?}", w[0].notes);
    assert!(w[1].notes.iter().any(|n| n.contains("unsafe: iterations 2")), "{:?}", w[1].notes);
    assert!(
        crate::tune::table::best_line(&result).starts_with("best: iteration 1 (loss 6.00000 from 7.61000; safe, satisfied): kp = 1.0000")
    );
}

/// A dwell (`G[10, 20]`, agent-level from its t* on, docs/method.md#agent-level-task-barriers):
/// the tube's terms ∂τ, ∂ζ and ∂ω enter the task row, and the gradient stays exact.
#[test]
fn gradient_check_dwell_with_agent_tube() {
    let src = "plant double_integrator { kp = -4, kd = -4, start = (0, 0) }\n\
               region goal = circle((5, 0), 0.6)\n\
               spec G[10, 20] in(goal)\n";
    let m = mission(src);
    let c = check_gradient(&m, None, 1e-6).unwrap();
    assert!(c.relative_error <= 1e-5, "{c:?}");
}

/// A run that leans on slack at every sample while its QP zig-zags between the two faces of a
/// box corner (the chain example without its rock): the forward sensitivities grow without
/// bound (measured 4.6e6 against a finite difference of 1.7e3) — the loss is not differentiable
/// along such a run. Kept as the reproduction for the tuner (docs/method.md#tuning).
#[test]
#[ignore = "the sensitivities of a slack-active, chattering run diverge; the tuner does not yet detect or smooth it"]
fn gradient_through_a_chattering_run_with_slack() {
    let src = CHAIN_EXAMPLE.replace("obstacle rock = circle((2, 1.5), 0.6)", "");
    let m = mission(&src);
    let c = check_gradient(&m, None, 1e-6).unwrap();
    assert!(c.relative_error <= 1e-4, "{c:?}");
}

const BOUNDED_LINE: &str = include_str!("../../../../specs/examples/bounded_straight_line.stl");
const LINEAR_GAIN: &str = include_str!("../../../../specs/examples/linear_gain.stl");

/// The input terms' family (docs/method.md#dynamic-safety-margin) depends on the gains: its
/// members beyond the first are differentiated by central differences of the compiler's own
/// construction. `specs/examples/bounded_straight_line.stl` runs on those members (the check
/// agrees to 1.4e-7); with their ∂W left out, as before, it does not (4.2e-4 measured).
#[test]
fn gradient_check_differentiates_the_input_family() {
    let m = mission(BOUNDED_LINE);
    let c = check_gradient(&m, None, 1e-6).unwrap();
    assert!(c.relative_error <= 1e-5 && c.kinks.is_empty(), "{c:?}");
    let params = Parameters::of(&m).unwrap();
    let prog = program_at(&params, &m, &params.values).unwrap();
    let members = plant::binding_members(&prog, &crate::sim::erg::simulate(&prog));
    assert!(members.iter().any(|r| r.iter().skip(1).any(|b| *b)), "a member beyond the first binds: {members:?}");
    let mut derivs = plant::plant_derivatives_for(&prog, &params.directions, &members).unwrap();
    for d in &mut derivs {
        for family in &mut d.input_margin {
            for w in family.iter_mut().skip(1).flatten() {
                w.fill(0.0);
            }
        }
    }
    let held = simulate_with_sensitivities(&prog, &derivs).gradient(c.t_a);
    let diff = held.iter().zip(&c.finite_difference).map(|(a, b)| (a - b).powi(2)).sum::<f64>().sqrt();
    let norm = c.finite_difference.iter().map(|b| b * b).sum::<f64>().sqrt();
    assert!(diff / norm > 1e-4, "holding ∂W = 0 agrees to {}", diff / norm);
}

/// ∂W of the family's members against central differences of the compiled family itself, at a
/// step (10⁻³ relative) where the semidefinite programs' rounding (~10⁻⁷) is not what is
/// differenced; they agree to 1 % of the member's scale (a held ∂W = 0 is off by its whole size).
#[test]
fn family_derivatives_match_differences_of_the_compiled_family() {
    let m = mission(BOUNDED_LINE);
    let params = Parameters::of(&m).unwrap();
    let prog = program_at(&params, &m, &params.values).unwrap();
    let derivs = plant::plant_derivatives(&prog, &params.directions).unwrap();
    for (i, d) in derivs.iter().enumerate() {
        let h = 1e-3 * params.values[i].abs().max(1.0);
        let mut plus = params.values.clone();
        let mut minus = params.values.clone();
        plus[i] += h;
        minus[i] -= h;
        let (pp, pm) = (program_holding(&params, &m, &plus, &prog).unwrap(), program_holding(&params, &m, &minus, &prog).unwrap());
        let mut moved = 0.0f64;
        for (r, family) in prog.plant.input_margin.iter().enumerate() {
            assert_eq!(pp.plant.input_margin[r].len(), family.len());
            for j in 0..family.len() {
                let dw = d.input_margin[r][j].as_ref().expect("every member asked for");
                let (a, b) = (&pp.plant.input_margin[r][j], &pm.plant.input_margin[r][j]);
                let scale = a.data.iter().fold(0.0f64, |s, v| s.max(v.abs()));
                for e in 0..a.data.len() {
                    let fd = (a.data[e] - b.data[e]) / (2.0 * h);
                    assert!(
                        (dw[(e / a.cols, e % a.cols)] - fd).abs() <= 1e-2 * scale,
                        "W[{r}][{j}] entry {e} ({i}): {} vs {fd}",
                        dw[(e / a.cols, e % a.cols)]
                    );
                    if j > 0 {
                        moved = moved.max(fd.abs() / scale);
                    }
                }
            }
        }
        // The members beyond the first do move with the gain (else this test would not test them).
        assert!(moved > 0.05, "gain {i}: the members move by {moved} of their scale");
    }
}

/// `specs/examples/linear_gain.stl` gives both axes the same gains, so κ = λ_max(C P⁻¹ Cᵀ) is a
/// double eigenvalue that every entry of K splits: the loss has a kink there (the check says so,
/// and the two sides disagree by 1.1e-4). Gains that differ between the axes have no kink and
/// agree to 1e-7.
#[test]
fn a_repeated_kappa_split_by_the_gains_is_a_kink() {
    let c = check_gradient(&mission(LINEAR_GAIN), None, 1e-6).unwrap();
    assert_eq!(c.kinks.len(), 8, "{c:?}");
    assert!(c.relative_error > 1e-5, "{c:?}");
    let split = LINEAR_GAIN.replace("[0, -8, 0, -6]", "[0, -8.05, 0, -6]");
    assert_ne!(split, LINEAR_GAIN);
    let c = check_gradient(&mission(&split), None, 1e-6).unwrap();
    assert!(c.kinks.is_empty() && c.relative_error <= 1e-6, "{c:?}");
    // Gains tuned alike on both axes keep κ repeated: no kink on the paper mission.
    assert!(check_gradient(&mission(PAPER), Some(10.0), 1e-6).unwrap().kinks.is_empty());
}
