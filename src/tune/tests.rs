use super::*;
use crate::check::CheckOptions;
use crate::pipeline::front_end;

fn mission(src: &str) -> Mission {
    let fe = front_end(0, src, &CheckOptions { name: "t".into(), overrides: vec![] });
    fe.mission.unwrap_or_else(|| panic!("{:?}", fe.diagnostics))
}

const PAPER: &str = include_str!("../../specs/paper/double_integrator.stl");

/// A third-order integrator chain through one obstacle to a goal, with an input bound.
const CHAIN: &str = r#"
plant integrator_chain {
    order = 3
    dim   = 2
    gains = (-6.0, -11.0, -6.0)
    start = (0.0, 0.0)
    u_max = 40.0
}
governor { alpha = 1.0  u_max = 2.0  clearance = 0.1  clearance_range = 1.0  eta = 1.0  slack_weight = 1e3 }
simulate { dt = 0.01, horizon = 12 }
region goal = circle((3.0, 1.0), 0.5)
obstacle rock = circle((1.5, 0.3), 0.4)
spec F[2, 12] in(goal)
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
        let (pp, pm) = (program_at(&params, &m, &plus).unwrap(), program_at(&params, &m, &minus).unwrap());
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

#[test]
fn gradient_check_paper_first_10_s() {
    let m = mission(PAPER);
    let c = check_gradient(&m, Some(10.0), 1e-6).unwrap();
    eprintln!("paper 10 s: {c:?}");
    assert!(c.relative_error <= 1e-4, "{c:?}");
}

#[test]
fn gradient_check_integrator_chain() {
    let m = mission(CHAIN);
    let c = check_gradient(&m, None, 1e-6).unwrap();
    eprintln!("chain: {c:?}");
    assert!(c.relative_error <= 1e-4, "{c:?}");
}

#[test]
fn tuning_keeps_the_loop_stable_and_reports_every_iteration() {
    let m = mission(CHAIN);
    let r = tune(&m, &TuneOptions { iterations: 3, step: 0.05 }, |_| {}).unwrap();
    assert_eq!(r.iterations.len(), 4);
    for row in &r.iterations {
        assert!(row.loss.is_finite() && row.dsm_mean.is_finite());
    }
    let text = csv(&r);
    assert_eq!(text.lines().count(), 5);
    assert_eq!(plot::tune_plots("t", &r).unwrap().len(), 4);
}
