//! The tuner's line search (docs/method.md#tuning): on seeded random tunable missions every
//! accepted iterate lowers the true loss — recomputed here independently of the tuner, from a
//! plain run of the product's simulator at the iterate's gains with the funnels of θ₀ held, cut
//! at that run's own t_a — and a safe, satisfied iterate is never followed by one that is not.
//! Plain gradient descent on the same missions does raise the loss, so the property is the line
//! search's, not the missions'.

use ergc::check::CheckOptions;
use ergc::tune::{self, Parameters, TuneOptions};

mod common;
use common::Gen;

/// A random tunable mission: a double integrator, one or two goals in sequence, a few obstacles.
fn mission(g: &mut Gen) -> String {
    let kp = -g.range(1.0, 8.0);
    let kd = -g.range(1.0, 6.0);
    let mut s = format!("plant double_integrator {{ dim = 2, kp = {kp}, kd = {kd}, start = (0, 0) }}\n");
    s += &format!("governor {{ u_max = {}, gain = {} }}\n", g.range(1.0, 3.0), g.range(0.5, 2.0));
    let mut spec = Vec::new();
    let mut t = 0.0;
    for i in 0..1 + g.pick(2) {
        let (x, y) = (g.range(2.0, 6.0), g.range(-3.0, 3.0));
        s += &format!("region goal{i} = circle(({x}, {y}), {})\n", g.range(0.4, 0.8));
        let a = t + g.range(0.0, 5.0);
        let b = a + g.range(8.0, 15.0);
        spec.push(format!("F[{a}, {b}] in(goal{i})"));
        t = b;
    }
    for j in 0..g.pick(4) {
        let (x, y) = (g.range(1.0, 6.0), g.range(-3.0, 3.0));
        s += &format!("obstacle ob{j} = circle(({x}, {y}), {})\n", g.range(0.2, 0.6));
    }
    s += &format!("simulate {{ dt = 0.02, horizon = {t} }}\nspec {}\n", spec.join(" & "));
    s
}

#[test]
fn every_accepted_iterate_lowers_the_true_loss() {
    let mut g = Gen::seeded(29);
    let (mut tuned, mut steps, mut plain_rises) = (0, 0, 0);
    for i in 0..40 {
        let text = mission(&mut g);
        let fe = ergc::pipeline::front_end(0, &text, &CheckOptions { name: format!("tune{i}"), overrides: vec![] });
        let Some(m) = fe.mission else { continue };
        let Ok(params) = Parameters::of(&m) else { continue };
        let Ok(first) = tune::evaluate(&params, &m, &params.values) else { continue };
        if !first.report.verdict.safe {
            continue;
        }
        let held = first.program.clone();
        let options = TuneOptions::new(4, 0.2);
        let Ok(r) = tune::tune(&m, &options, |_| {}) else { continue };
        tuned += 1;
        for w in r.iterations.windows(2) {
            let (before, after) = (&w[0], &w[1]);
            steps += 1;
            assert!(after.loss < before.loss, "mission {i}, iteration {}: {} → {}\n{text}", after.iteration, before.loss, after.loss);
            if before.safe && before.satisfied {
                assert!(after.safe && after.satisfied, "mission {i}, iteration {}\n{text}", after.iteration);
            }
            // The loss the tuner recorded is the true one: a plain run at θ, funnels held, cut
            // at the run's own t_a.
            let p = tune::program_holding(&params, &m, &after.theta, &held).expect("the iterate compiles");
            let trace = ergc::sim::erg::simulate(&p);
            let report = ergc::report::report(&m, "", &p, &trace, "erg", Default::default()).unwrap();
            let loss = tune::trace_loss(&p, &trace, report.completion.t_a);
            assert!((loss - after.loss).abs() <= 1e-9 * loss.abs().max(1.0), "mission {i}: recorded {} against {loss}", after.loss);
        }
        let plain = tune::tune(&m, &TuneOptions { line_search: false, ..options }, |_| {});
        if let Ok(p) = plain {
            plain_rises += p.iterations.windows(2).filter(|w| w[1].loss >= w[0].loss).count();
        }
    }
    eprintln!("{tuned} missions tuned, {steps} accepted steps; plain descent rose at {plain_rises} steps");
    assert!(tuned >= 15 && steps >= 30, "{tuned} missions tuned, {steps} steps");
    assert!(plain_rises > 0, "plain descent never raised the loss on these missions: the test would not see a missing line search");
}

/// The paper mission's first step lowers the loss (with the line search it must; without it, on
/// this build, it does too).
#[test]
fn the_paper_missions_first_step_lowers_the_loss() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../specs/paper/double_integrator.stl");
    let text = std::fs::read_to_string(path).unwrap();
    let m = ergc::pipeline::front_end(0, &text, &CheckOptions { name: "double_integrator".into(), overrides: vec![] }).mission.unwrap();
    for line_search in [true, false] {
        let r = tune::tune(&m, &TuneOptions { line_search, ..TuneOptions::new(1, 0.05) }, |_| {}).unwrap();
        assert_eq!(r.iterations.len(), 2);
        assert!(r.iterations[1].loss < r.iterations[0].loss, "{:?}", r.iterations);
    }
}

/// W0425: after tuning, the mission at the best iterate's gains is compiled afresh, as `simulate`
/// will compile a file written by `--write`. On the hold-then-move chain the tuned gains make the
/// compiler's own run miss the mark's deadline (W0311), and the tuner says so; on the paper
/// mission they compile verified, and it says that. Both checked against a compile made here.
#[test]
fn the_tuned_mission_is_compiled_afresh_and_said_to_be_verified_or_not() {
    use ergc::pipeline::tune::Fresh;
    for (spec, verified) in [("examples/hold_then_move.stl", false), ("paper/double_integrator.stl", true)] {
        let text = std::fs::read_to_string(format!("{}/../../specs/{spec}", env!("CARGO_MANIFEST_DIR"))).unwrap();
        let loaded = ergc::pipeline::load(0, &text, &Default::default()).expect("it compiles");
        let options = ergc::pipeline::tune_options(&loaded.mission, None, None);
        let run = ergc::pipeline::tune::tune(&loaded, &options, &mut |_| {}, &|| false).expect("it tunes");
        let w0425 = run.warnings().iter().any(|d| d.code.to_string() == "W0425");
        assert_ne!(run.result.best, 0, "{spec}");
        let params = Parameters::of(&loaded.mission).unwrap();
        let fresh = ergc::compile::compile(&params.apply(&loaded.mission, &run.result.best_iterate().theta));
        let slack = match &fresh {
            Ok((_, w)) => w.iter().any(|w| ergc::diagnostics::Diagnostic::from(w).code.to_string() == "W0311"),
            Err(_) => true,
        };
        assert_eq!(!slack, verified, "{spec}: the compile here");
        assert_eq!(w0425, !verified, "{spec}: {:?}", run.warnings());
        assert_eq!(matches!(run.fresh, Some(Fresh::Verified)), verified, "{spec}");
    }
}
